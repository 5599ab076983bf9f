"""A* over the corners of the configuration space as arcs: the exact shortest path keeping a margin.

A search state is a corner's arc with the sense of travel and the progress where the path met it (the
start is a state of radius zero). Its candidate successors are the tangents that leave the arc at a later
progress, within the free part of the arc the state is on, towards every other corner's arc in either
sense and towards the goal; their key is the cost so far, the arc, the tangent and a lower bound of
the rest: the straight line to the goal, or, once a queue reaches the tangent, the distance round a few
chords of the nearest obstacles (``planner.barriers``, a consistent heuristic; a tangent whose bound
is larger waits in the heap under it). As in ``planner.search``, candidates are tested for clearance
lazily in key order, in growing batches. A new arrival on an arc is dropped when an earlier one on the
same free part reaches it by hugging the arc at no more cost (it dominates); otherwise it becomes a
state of its own, which leaves only before the next earlier arrival that is no dearer from there on
(that one offers the rest already). So the search is A* on the graph of tangent points, and exact.

The clearance test of a tangent: its distance to every active edge is at least the margin (less the
tolerance), and it crosses no seal. A tangent whose corner-to-corner line is hidden by a nearby convex
obstacle is blocked (every point of the tangent lies within the margin of that line), which the
shadow envelope of the convex obstacles near the state's corner (``Active.envelope``, made once per
corner) rules out before any edge is tested: on a large map, where a state faces thousands of corners,
before their tangents are computed (which spares most of that arithmetic); on a small one after the
tangents' own tests, which leave a few.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from planner.arcs import ANGLE_TOL, Seals, closer_than, corner_frame, normal_angle, progress, tangents
from planner.barriers import goal_barriers
from planner.memo import MemoView, answer
from planner.visibility import RING_GROWTH, Active, Envelope, in_envelope

FIRST_BATCH = 32  # a queue's first clearance batch: one call for 32 costs little more than for 8
MAX_BATCH = 64
ARRIVING_AFTER = 64  # facing corners beyond which their senses are sorted out before the tangents
BARRIERS_AFTER = 8  # settled states before the keys take the barriers' bound (planner.barriers)
# a state's tangents above which they are checked against the shadows of nearby obstacles; fewer are
# left to the clearance test, which a state takes in order and seldom takes all of
SHADOWS_AFTER = 8
EARLY_SHADOWS = 256  # facing corners above which the shadows come before the tangents
FACING_SLACK = 1e-6  # radians a corner may lie beyond the angle its tangents can leave at
ONE_STAGE = 64  # chunks in reach up to which a batch meets them all in one stage (rings would cost more)
CASTERS = 96  # nearest chunks whose convex obstacles cast the shadow envelope of a state's corner
UNKNOWN, CLEAR, BLOCKED = -1, 0, 1


@dataclass(frozen=True, slots=True)
class Turn:
    """Where a path hugs a corner's arc: its centre, the normal's direction where it meets the arc
    and the signed angle it turns (negative clockwise), in radians."""

    centre: tuple[float, float]
    start_angle: float
    sweep: float
    vertex: int  # scene vertex id of the corner


@dataclass(frozen=True, slots=True)
class ArcPath:
    """A shortest path keeping the margin: straight legs between ``points`` (start, then the tangent
    points where each turn begins and ends, then the goal) and the ``turns`` between them."""

    points: tuple[tuple[float, float], ...]
    turns: tuple[Turn, ...]
    length: float


class _Queue:
    """The candidate tangents leaving one state, in key order, with their cached clearance."""

    __slots__ = ("arrive", "batch", "bounded", "chunk_dist", "chunk_order", "cost", "keys", "leave", "sense",
                 "state", "status", "target", "tu", "tv")  # fmt: skip

    def __init__(self, state: int, **arrays: np.ndarray) -> None:
        for name, values in arrays.items():
            setattr(self, name, values)
        self.state = state
        self.status = np.full(len(self.keys), UNKNOWN, dtype=np.int8)
        self.bounded = np.full(len(self.keys), np.nan)
        self.batch = FIRST_BATCH


def arc_key(vertex: int, sense: int) -> int:
    """The memo key of a corner's arc travelled in one sense."""
    return 2 * vertex + (sense > 0)


def arc_keys(nodes: np.ndarray) -> np.ndarray:
    """Every memo key of the corners ``nodes``, sorted."""
    return np.sort(np.concatenate([2 * nodes, 2 * nodes + 1]))


def clear(
    active: Active,
    seals: Seals,
    radius: float,
    starts: np.ndarray,
    ends: np.ndarray,
    centre: np.ndarray,
    chunk_order: np.ndarray,
    chunk_dist: np.ndarray,
    blocker: np.ndarray | None = None,
) -> np.ndarray:
    """CLEAR or BLOCKED for each segment starts[k] -> ends[k], all within ``radius`` of ``centre``.

    Edge chunks are tested ring by ring outwards from ``centre`` and blocked segments drop out, as in
    ``Active.fan_status``. ``blocker``, if given, receives for each segment blocked by coming too
    close to an edge that edge's entity (-1 for a seal).
    """
    tol = active.tol
    status = np.full(len(ends), CLEAR, dtype=np.int8)
    near = np.full(len(ends), -1, dtype=np.intp)
    if len(seals.segments):
        live = active.entity_mask[seals.entities].all(axis=1)
        seg = seals.segments[live]
        if len(seg):
            hit = _crosses(starts[:, None, :], ends[:, None, :], seg[None, :, 0], seg[None, :, 1], tol)
            status[hit.any(axis=1)] = BLOCKED
    reach_each = np.hypot(*(ends - centre).T) + 2.0 * radius + tol
    stop = int(np.searchsorted(chunk_dist, float(np.max(reach_each, initial=0.0)), side="right"))
    begin = 0
    ring = active.scene.chunk_scale + 2.0 * radius if stop > ONE_STAGE else np.inf
    todo = np.flatnonzero(status == CLEAR)
    while begin < stop and len(todo):
        end = min(stop, int(np.searchsorted(chunk_dist, ring, side="right")))
        if end > begin:
            part, by = _stage(active, radius, starts[todo], ends[todo], chunk_order[begin:end])
            status[todo[part]] = BLOCKED
            near[todo[part]] = by[part]
            todo = todo[~part & (reach_each[todo] >= ring)]
            begin = end
        ring *= RING_GROWTH
    if blocker is not None:
        blocker[:] = near
    return status


def arriving(
    centre: np.ndarray,
    corners: np.ndarray,
    theta_in: np.ndarray,
    theta_out: np.ndarray,
    phi: np.ndarray,
    radius: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Masks of the ``corners`` whose arc (radius ``radius``, normals from theta_in clockwise over phi to
    theta_out) a common tangent from a circle of radius at most ``radius`` round ``centre`` can meet,
    travelling with the ring (sense +1) and against it (sense -1).

    The tangent's direction is within asin(2r / distance) of the centre-to-centre direction, so its
    normal at the target (left of it with the ring, right against) is within as much of the normal
    that direction gives; that normal must lie on the target's arc.
    """
    dx, dy = corners[:, 0] - centre[0], corners[:, 1] - centre[1]
    left = np.arctan2(dx, -dy)  # the direction of left(centre to corner)
    slack = np.arcsin(np.minimum(1.0, 2.0 * radius / np.maximum(np.hypot(dx, dy), 1e-300))) + 1e-6
    top = phi + slack
    wide = top >= np.pi
    with_ring = (theta_in - left + np.pi) % (2.0 * np.pi) - np.pi
    against = (left - theta_out) % (2.0 * np.pi) - np.pi  # the normal is right(d), at left + pi
    plus = ((with_ring >= -slack) & (with_ring <= top)) | wide
    minus = ((against >= -slack) & (against <= top)) | wide
    return plus, minus


def _next_open(status: np.ndarray, k: int) -> int:
    """The first index from k on whose tangent is not known to be blocked (len(status) if none)."""
    rest = np.flatnonzero(status[k:] != BLOCKED)
    return k + int(rest[0]) if len(rest) else len(status)


def _crosses(a, b, p, q, tol: float) -> np.ndarray:
    """True where segment a-b meets segment p-q (touching included, within ``tol``)."""
    o1 = (b[..., 0] - a[..., 0]) * (p[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (p[..., 0] - a[..., 0])
    o2 = (b[..., 0] - a[..., 0]) * (q[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (q[..., 0] - a[..., 0])
    o3 = (q[..., 0] - p[..., 0]) * (a[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (a[..., 0] - p[..., 0])
    o4 = (q[..., 0] - p[..., 0]) * (b[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (b[..., 0] - p[..., 0])
    band_ab = tol * np.hypot(b[..., 0] - a[..., 0], b[..., 1] - a[..., 1])
    band_pq = tol * np.hypot(q[..., 0] - p[..., 0], q[..., 1] - p[..., 1])
    return (
        (np.minimum(o1, o2) <= band_ab)
        & (np.maximum(o1, o2) >= -band_ab)
        & (np.minimum(o3, o4) <= band_pq)
        & (np.maximum(o3, o4) >= -band_pq)
    )


def _stage(
    active: Active, radius: float, a: np.ndarray, b: np.ndarray, chunks: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """True for each segment a[k]-b[k] that comes closer than ``radius`` to an edge of the chunks, and
    that edge's entity."""
    tol = active.tol
    grow = radius + tol
    reach = np.concatenate([np.maximum(a, b), -np.minimum(a, b)], axis=1) + grow
    seg, edges = active.edge_pairs(reach, chunks, a, b, grow + tol)
    blocked = np.zeros(len(a), dtype=bool)
    by = np.full(len(a), -1, dtype=np.intp)
    if not len(seg):
        return blocked, by
    scene = active.scene
    too_close = closer_than(a[seg], b[seg], scene.vertex[edges], scene.next[edges], radius - tol)
    blocked[seg[too_close]] = True
    by[seg[too_close]] = scene.vertex_entity[edges[too_close]]
    return blocked, by


def shortest_arc_path(
    active: Active,
    seals: Seals,
    radius: float,
    start: np.ndarray,
    goal: np.ndarray,
    intervals: Callable[[int], np.ndarray],
    memo: MemoView | None = None,
) -> ArcPath | None:
    """The shortest path from start to goal keeping ``radius`` from the active geometry, or None.

    ``intervals(vertex_id)`` gives the free parts of a corner's arc in sense +1 progress; ``memo`` keeps
    the clearance of tangents between arcs across searches (keys from ``arc_key``).
    """
    scene = active.scene
    nodes = active.nodes
    n = len(nodes)
    s_id, g_id = n, n + 1
    pos = np.concatenate([scene.vertex[nodes], start[None, :], goal[None, :]])
    n_in, n_out, phi = corner_frame(scene.vertex[nodes], scene.prev[nodes], scene.next[nodes])
    theta_in = np.arctan2(n_in[:, 1], n_in[:, 0])
    theta_out = np.arctan2(n_out[:, 1], n_out[:, 0])
    # candidate targets: every corner in both senses, then the goal
    target = np.concatenate([np.arange(n), np.arange(n), [g_id]])
    sense = np.concatenate([np.ones(n), -np.ones(n), [0.0]])
    sense8 = sense.astype(np.int8)
    target_pos = pos[target]
    target_r = sense * radius
    tin = np.concatenate([n_in, n_in, [[1.0, 0.0]]])
    tout = np.concatenate([n_out, n_out, [[1.0, 0.0]]])
    tphi = np.concatenate([phi, phi, [0.0]])
    corner_x, corner_y = pos[:n, 0].copy(), pos[:n, 1].copy()
    every = np.arange(n)
    barriers: list[Callable[[np.ndarray], np.ndarray]] = []  # the bound, once the search is long enough
    # states
    st_node: list[int] = []
    st_sense: list[int] = []
    st_arrive: list[float] = []
    st_cost: list[float] = []
    st_parent: list[int] = []
    st_leave: list[float] = []  # progress on the parent's arc where the tangent to this state leaves
    st_points: list[tuple[np.ndarray, np.ndarray]] = []
    st_until: list[float] = []  # the last progress at which a tangent may leave this state
    arrivals: dict[tuple[int, int], list[tuple[float, float, float]]] = {}  # (node, sense) -> (a, g, hi)
    first_a = np.full(2 * n + 1, np.nan)  # the last slot stands for the goal, never settled
    first_g = np.full(2 * n + 1, np.nan)
    first_hi = np.full(2 * n + 1, np.nan)
    queues: list[_Queue] = []
    chunks: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    shadows: dict[int, Envelope] = {}  # per node, kept for every state on its arc
    heap: list[tuple[float, int, int, int]] = []  # (key, tie, queue, index)
    counter = itertools.count()
    tol = active.tol

    def span(node: int, s: int, a: float) -> tuple[float, float]:
        """The free part (lo, hi) of the arc, in the state's own progress, holding progress a."""
        if node >= n:
            return 0.0, np.inf
        f = float(phi[node])
        for lo, hi in intervals(int(nodes[node])).tolist():  # a few parts: plain floats are quicker
            if s < 0:
                lo, hi = f - hi, f - lo
            if lo <= a + ANGLE_TOL and hi >= a - ANGLE_TOL:
                return lo, hi
        return a, a

    def dominated(node: int, s: int, a: float, g: float) -> bool:
        for a1, g1, hi1 in arrivals.get((node, s), ()):
            if a1 <= a + ANGLE_TOL and a <= hi1 + ANGLE_TOL and g1 + radius * max(a - a1, 0.0) <= g + tol:
                return True
        return False

    def until(node: int, s: int, a: float, g: float, hi: float) -> float:
        """The last progress worth leaving from: where an earlier arrival further along the same free
        part reaches the arc at no more cost, everything it offers from there on it offers already."""
        last = hi
        for a1, g1, hi1 in arrivals.get((node, s), ()):
            if a < a1 <= hi + ANGLE_TOL and hi1 == hi and g1 - radius * a1 <= g - radius * a + tol:
                last = min(last, a1)
        return last

    def _key(node: int, s: int) -> int:
        return arc_key(int(nodes[node]), s) if node < n else -1

    def _keys(tgt: np.ndarray, sv: np.ndarray) -> np.ndarray:
        corner = tgt < n
        out = np.full(len(tgt), -1, dtype=np.intp)
        out[corner] = 2 * nodes[tgt[corner]] + (sv[corner] > 0)
        return out

    def _facing(node: int, s: int, a: float, hi: float) -> np.ndarray:
        """Corners whose tangent from this arc can leave within progress [a, hi]: the normal towards a
        target's centre turns by at most asin(2r / distance) to become the tangent's normal.

        That normal, s * left(d) for d the centre-to-centre vector, lies within w + asin(2r / |d|) of
        the normal at the middle of [a, hi], w being half its width; the cosine of that angle times
        |d| is cos(w) sqrt(|d|^2 - 4r^2) - 2r sin(w), so the test needs no angles per corner (and
        keeps a corner FACING_SLACK radians beyond, as well as every corner within 2r).
        """
        dx, dy = corner_x - pos[node, 0], corner_y - pos[node, 1]
        half = (hi - a) / 2.0
        mid = theta_in[node] - (a + hi) / 2.0 if s > 0 else theta_out[node] + (a + hi) / 2.0
        along = s * (dx * math.sin(mid) - dy * math.cos(mid))  # s * left(d) . the middle normal
        root = np.sqrt(np.maximum(dx * dx + dy * dy - 4.0 * radius * radius, 0.0))
        least = math.cos(half) * root - 2.0 * radius * math.sin(half) - FACING_SLACK * (root + 2.0 * radius)
        return np.flatnonzero((along >= least) | (root == 0.0))

    def chunks_of(node: int) -> tuple[np.ndarray, np.ndarray]:
        if node not in chunks:
            chunks[node] = active.chunks_by_distance(pos[node])
        return chunks[node]

    def hidden(node: int, corners: np.ndarray) -> np.ndarray:
        """Which ``corners`` the convex obstacles near ``node`` hide from it (its envelope is kept)."""
        cu = pos[node]
        if node not in shadows:
            own = int(scene.vertex_entity[nodes[node]]) if node < n else -1
            shadows[node] = active.envelope(cu, own, chunks_of(node)[0], CASTERS)
        ends = pos[corners]
        return in_envelope(shadows[node], cu, ends, np.hypot(ends[:, 0] - cu[0], ends[:, 1] - cu[1]))

    def candidates(state: int) -> tuple[np.ndarray, bool]:
        """The targets of a state: the corners its arc faces, in the senses whose arc the tangent can
        meet, and the goal; and whether they met the shadows already (many corners do here, where it
        spares their tangents; a few after the tangents' own tests, which leave fewer)."""
        node = st_node[state]
        near = every if node >= n else _facing(node, st_sense[state], st_arrive[state], st_until[state])
        early = len(near) > EARLY_SHADOWS
        if early:
            near = near[~hidden(node, near)]
        if len(near) <= ARRIVING_AFTER:
            return np.concatenate([near, near + n, [2 * n]]), early
        plus, minus = arriving(pos[node], pos[near], theta_in[near], theta_out[near], phi[near], radius)
        return np.concatenate([near[plus], near[minus] + n, [2 * n]]), early

    def settle(node: int, s: int, a: float, g: float, parent: int, leave: float, pts) -> None:
        state = len(st_node)
        st_node.append(node)
        st_sense.append(s)
        st_arrive.append(a)
        st_cost.append(g)
        st_parent.append(parent)
        st_leave.append(leave)
        st_points.append(pts)
        hi = span(node, s, a)[1]
        st_until.append(until(node, s, a, g, hi) if node < n else hi)
        if node < n:
            arrivals.setdefault((node, s), []).append((a, g, hi))
            slot = node if s > 0 else node + n
            if np.isnan(first_a[slot]):
                first_a[slot], first_g[slot], first_hi[slot] = a, g, hi
        expand(state)

    def expand(state: int) -> None:
        """Queue the tangents leaving a state, in key order."""
        sel, early = candidates(state)
        if not len(sel):
            return
        node, s, a, g = st_node[state], st_sense[state], st_arrive[state], st_cost[state]
        cu = pos[node]
        tgt, sv = target[sel], sense[sel]
        ok, d, length, tu, tv = tangents(cu, s * radius, target_pos[sel], target_r[sel])
        ok &= tgt != node
        leave_at = np.zeros(len(sel))
        if node < n:
            # leave within the free part of this arc, no earlier than the arrival
            hi = st_until[state]
            nux, nuy = -s * d[:, 1], s * d[:, 0]
            ix, iy, ox, oy = n_in[node, 0], n_in[node, 1], n_out[node, 0], n_out[node, 1]
            if s > 0:
                pu = np.arctan2(nux * iy - nuy * ix, nux * ix + nuy * iy)
            else:
                pu = np.arctan2(ox * nuy - oy * nux, ox * nux + oy * nuy)
            ok &= (pu >= a - ANGLE_TOL) & (pu <= hi + ANGLE_TOL)
            leave_at = np.clip(pu, a, max(hi, a))
        # arrive within the target's arc (measured for the tangents that leave in time only)
        j = np.flatnonzero(ok)  # local to sel
        sj, tgt, sv = sel[j], tgt[j], sv[j]
        at = tgt < n
        nv = sv[:, None] * np.column_stack([-d[j, 1], d[j, 0]])
        pv = progress(nv, tin[sj], tout[sj], sv)
        lim = tphi[sj]
        ok = ~at | ((pv >= -ANGLE_TOL) & (pv <= lim + ANGLE_TOL))
        arrive = np.where(at, np.clip(pv, 0.0, lim), 0.0)
        cost = g + radius * (leave_at[j] - a) + length[j]
        # dominated by the first arrival on the same free part of the target's arc
        slot = np.where(at, np.where(sv > 0, tgt, tgt + n), 2 * n)
        fa, fg, fh = first_a[slot], first_g[slot], first_hi[slot]
        beaten = (fa <= arrive + ANGLE_TOL) & (arrive <= fh + ANGLE_TOL)
        beaten &= fg + radius * np.maximum(arrive - fa, 0.0) <= cost + tol
        keep = np.flatnonzero(ok & ~(beaten & at))
        if not len(keep):
            return
        k = j[keep]  # local to sel
        ids, arrive, cost = sel[k], arrive[keep], cost[keep]
        if not early and len(ids) > SHADOWS_AFTER:
            seen = ~hidden(node, target[ids])
            k, ids, arrive, cost = k[seen], ids[seen], arrive[seen], cost[seen]
            if not len(ids):
                return
        chunk_order, chunk_dist = chunks_of(node)
        keys = cost + np.hypot(tv[k, 0] - goal[0], tv[k, 1] - goal[1])
        order = np.argsort(keys, kind="stable")
        ids, k = ids[order], k[order]  # the queue in key order
        queue = _Queue(
            state, keys=keys[order], target=target[ids], sense=sense8[ids], arrive=arrive[order],
            leave=leave_at[k], cost=cost[order], tu=tu[k], tv=tv[k], chunk_order=chunk_order,
            chunk_dist=chunk_dist,
        )  # fmt: skip
        queues.append(queue)
        heapq.heappush(heap, (float(queue.keys[0]), next(counter), len(queues) - 1, 0))

    def key_of(queue: _Queue, k: int) -> float:
        """The key of tangent k with the barriers' bound to the goal, computed for a batch from k on.

        A short search (fewer than BARRIERS_AFTER states) keeps the straight-line keys: the barriers
        would cost more than they save. Turning them on later keeps the search exact: the states
        settled so far have their shortest costs, and from then on every tangent is taken in order of
        its barrier key.
        """
        if not barriers:
            if len(st_node) < BARRIERS_AFTER:
                return float(queue.keys[k])
            barriers.append(goal_barriers(active, start, goal, radius).bound)
        if np.isnan(queue.bounded[k]):
            idx = np.arange(k, min(k + queue.batch, len(queue.keys)))
            idx = idx[np.isnan(queue.bounded[idx])]
            queue.bounded[idx] = np.maximum(queue.keys[idx], queue.cost[idx] + barriers[0](queue.tv[idx]))
        return float(queue.bounded[k])

    def status_of(state: int, queue: _Queue, k: int) -> int:
        if queue.status[k] == UNKNOWN:
            idx = np.arange(k, min(k + queue.batch, len(queue.keys)))
            idx = idx[queue.status[idx] == UNKNOWN]  # k among them: its status is unknown
            queue.batch = min(2 * queue.batch, MAX_BATCH)
            node = st_node[state]

            def test(sel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                blocker = np.empty(len(sel), dtype=np.intp)
                found = clear(
                    active, seals, radius, queue.tu[idx[sel]], queue.tv[idx[sel]], pos[node],
                    queue.chunk_order, queue.chunk_dist, blocker,
                )  # fmt: skip
                return found, blocker

            ends = _keys(queue.target[idx], queue.sense[idx])
            queue.status[idx] = answer(memo, _key(node, st_sense[state]), ends, test)
        return int(queue.status[k])

    def trace(state: int, leave: float, last: tuple[np.ndarray, np.ndarray], total: float) -> ArcPath:
        chain = [state]
        while st_parent[chain[-1]] >= 0:
            chain.append(st_parent[chain[-1]])
        chain = chain[::-1][1:]  # the corner states, start excluded
        leaves = [st_leave[x] for x in chain[1:]] + [leave] if chain else []
        exits = [st_points[x][0] for x in chain[1:]] + [last[0]] if chain else []
        points = [start]
        turns = []
        for x, b, out in zip(chain, leaves, exits, strict=True):
            node, s, a = st_node[x], st_sense[x], st_arrive[x]
            points += [st_points[x][1], out]
            angle = normal_angle(float(theta_in[node]), float(theta_out[node]), s, a)
            sweep = -(b - a) if s > 0 else b - a
            turns.append(Turn(tuple(map(float, pos[node])), angle, sweep, int(nodes[node])))
        points.append(goal)
        return ArcPath(tuple((float(p[0]), float(p[1])) for p in points), tuple(turns), total)

    settle(s_id, 0, 0.0, 0.0, -1, 0.0, (start, start))
    while heap:
        # a queue's walk (index k >= 0) takes its tangents in order of their straight-line keys; a
        # tangent whose barrier key is larger waits in the heap under that key (index -1 - k)
        _, _, qid, k = heapq.heappop(heap)
        queue = queues[qid]
        state = queue.state
        size = len(queue.keys)
        walk = k >= 0
        k = k if walk else -1 - k
        found = -1
        while True:
            if queue.status[k] == BLOCKED:  # tested already with an earlier batch: never taken
                if not walk:
                    break
                k = _next_open(queue.status, k)
                if k == size:
                    break
                if heap and queue.keys[k] > heap[0][0]:
                    heapq.heappush(heap, (float(queue.keys[k]), next(counter), qid, k))
                    break
            x, sx = int(queue.target[k]), int(queue.sense[k])
            fresh = x == g_id or not dominated(x, sx, float(queue.arrive[k]), float(queue.cost[k]))
            if fresh and walk:
                key = key_of(queue, k)
                if heap and key > heap[0][0]:
                    heapq.heappush(heap, (key, next(counter), qid, -1 - k))
                    fresh = False
            if fresh and status_of(state, queue, k) == CLEAR:
                found = k
                break
            k += 1
            if k == size or not walk:
                break
            if heap and queue.keys[k] > heap[0][0]:
                heapq.heappush(heap, (float(queue.keys[k]), next(counter), qid, k))
                break
        if found < 0:
            continue
        if walk and k + 1 < size:
            heapq.heappush(heap, (float(queue.keys[k + 1]), next(counter), qid, k + 1))
        pts = (queue.tu[k], queue.tv[k])
        if x == g_id:
            return trace(state, float(queue.leave[k]), pts, float(queue.cost[k]))
        settle(x, sx, float(queue.arrive[k]), float(queue.cost[k]), state, float(queue.leave[k]), pts)
    return None
