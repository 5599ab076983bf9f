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

from planner.arcs import ANGLE_TOL, Seals, corner_frame, ends_apart, normal_angle
from planner.barriers import Barriers, goal_barriers, via
from planner.jit import compiled
from planner.memo import MemoView, answer
from planner.visibility import Active, envelope_pieces, hidden_ends

FIRST_BATCH = 32  # a queue's first clearance batch: one call for 32 costs little more than for 8
MAX_BATCH = 64
ARRIVING_AFTER = 64  # facing corners beyond which their senses are sorted out before the tangents
BARRIERS_AFTER = 8  # settled states before the keys take the barriers' bound (planner.barriers)
# a state's tangents above which they are checked against the shadows of nearby obstacles; fewer are
# left to the clearance test, which a state takes in order and seldom takes all of
SHADOWS_AFTER = 8
EARLY_SHADOWS = 256  # facing corners above which the shadows come before the tangents
FACING_SLACK = 1e-6  # radians a corner may lie beyond the angle its tangents can leave at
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

    __slots__ = ("batch", "floats", "ints", "keys", "state", "status")

    def __init__(self, state: int, ints: np.ndarray, floats: np.ndarray) -> None:
        """``ints`` and ``floats``: the columns ``_leaving`` returns (keys and statuses viewed by name)."""
        self.ints, self.floats = ints, floats
        self.keys, self.status = floats[:, 3], ints[:, 3]
        self.state = state
        self.batch = FIRST_BATCH


def arc_key(vertex: int, sense: int) -> int:
    """The memo key of a corner's arc travelled in one sense."""
    return 2 * vertex + (sense > 0)


def arc_keys(nodes: np.ndarray) -> np.ndarray:
    """Every memo key of the corners ``nodes``, sorted."""
    return np.sort(np.concatenate([2 * nodes, 2 * nodes + 1]))


@compiled
def arriving(centre, corners, theta_in, theta_out, phi, radius):
    """Masks of the ``corners`` whose arc (radius ``radius``, normals from theta_in clockwise over phi to
    theta_out) a common tangent from a circle of radius at most ``radius`` round ``centre`` can meet,
    travelling with the ring (sense +1) and against it (sense -1).

    The tangent's direction is within asin(2r / distance) of the centre-to-centre direction, so its
    normal at the target (left of it with the ring, right against) is within as much of the normal
    that direction gives; that normal must lie on the target's arc.
    """
    count = len(corners)
    plus = np.empty(count, np.bool_)
    minus = np.empty(count, np.bool_)
    for i in range(count):
        dx, dy = corners[i, 0] - centre[0], corners[i, 1] - centre[1]
        left = math.atan2(dx, -dy)  # the direction of left(centre to corner)
        slack = math.asin(min(1.0, 2.0 * radius / max(math.hypot(dx, dy), 1e-300))) + 1e-6
        top = phi[i] + slack
        wide = top >= math.pi
        with_ring = (theta_in[i] - left + math.pi) % (2.0 * math.pi) - math.pi
        against = (left - theta_out[i]) % (2.0 * math.pi) - math.pi  # the normal is right(d), at left + pi
        plus[i] = (with_ring >= -slack and with_ring <= top) or wide
        minus[i] = (against >= -slack and against <= top) or wide
    return plus, minus


@compiled
def _facing(xs, ys, cx, cy, s, mid, half, radius):
    """The corners (xs, ys) whose tangent from the arc round (cx, cy) in sense ``s`` can leave within the
    progress whose normals lie within ``half`` of the direction ``mid``: the normal towards a corner
    turns by at most asin(2r / distance) to become the tangent's normal.

    That normal, s * left(d) for d the centre-to-centre vector, lies within half + asin(2r / |d|) of
    the middle normal; the cosine of that angle times |d| is cos(half) sqrt(|d|^2 - 4r^2) - 2r
    sin(half), so the test needs no angles per corner (and keeps a corner FACING_SLACK radians beyond,
    as well as every corner within 2r).
    """
    ids = np.empty(len(xs), np.intp)
    sin_mid, cos_mid = math.sin(mid), math.cos(mid)
    cos_half, sin_half = math.cos(half), math.sin(half)
    four = 4.0 * radius * radius
    m = 0
    for i in range(len(xs)):
        dx, dy = xs[i] - cx, ys[i] - cy
        along = s * (dx * sin_mid - dy * cos_mid)  # s * left(d) . the middle normal
        root = math.sqrt(max(dx * dx + dy * dy - four, 0.0))
        least = cos_half * root - 2.0 * radius * sin_half - FACING_SLACK * (root + 2.0 * radius)
        if along >= least or root == 0.0:
            ids[m] = i
            m += 1
    return ids[:m]


@compiled
def _leaving(chunk_order, own, casters, chunk_x, chunk_y, chunk_whole, chunk_entity, corner_x, corner_y,
             theta_in, theta_out, pos, n_in, n_out, phi, nodes, first_a, first_g, first_hi, node, s, a, hi, g,
             radius, tol, gx, gy, arriving_after, early_shadows, shadows_after):  # fmt: skip
    """The tangents a state (``node``'s arc in sense s, met at progress a at cost g, left no later than
    hi) queues, in key order (``_tangents``): to the corners it faces (``_facing``; every corner from the
    start) and to the goal, less those hidden by the shadows of the convex obstacles among the
    ``casters`` chunks nearest the state's corner (``chunk_order``; ``own`` is its entity, -1 for the
    start): for more than ``early_shadows`` facing corners they are dropped before any tangent is
    computed, else the tangents' targets are, if more than ``shadows_after``.
    """
    n = len(phi)
    cux, cuy = pos[node, 0], pos[node, 1]
    if node < n:  # a tangent leaves within [a, hi] of the arc: its normal is within half that of the middle
        mid = theta_in[node] - (a + hi) / 2.0 if s > 0 else theta_out[node] + (a + hi) / 2.0
        near = _facing(corner_x, corner_y, cux, cuy, s, mid, (hi - a) / 2.0, radius)
    else:
        near = np.arange(n)
    early = len(near) > early_shadows
    measure = np.empty(0)  # hidden_ends measures the ends' distances
    if early:
        breaks, far = envelope_pieces(chunk_x, chunk_y, chunk_order[:casters], chunk_whole, chunk_entity, own,
                                      cux, cuy, tol)  # fmt: skip
        near = near[~hidden_ends(breaks, far, cux, cuy, pos, near, measure)]
    ints, floats = _tangents(near, theta_in, theta_out, pos, n_in, n_out, phi, nodes, first_a, first_g,
                             first_hi, node, s, a, hi, g, radius, tol, gx, gy, arriving_after)  # fmt: skip
    if early or len(ints) <= shadows_after:
        return ints, floats
    breaks, far = envelope_pieces(chunk_x, chunk_y, chunk_order[:casters], chunk_whole, chunk_entity, own,
                                  cux, cuy, tol)  # fmt: skip
    keep = np.nonzero(~hidden_ends(breaks, far, cux, cuy, pos, ints[:, 0], measure))[0]
    return ints[keep], floats[keep]


@compiled
def _tangents(near, theta_in, theta_out, pos, n_in, n_out, phi, nodes, first_a, first_g, first_hi, node, s,
              a, hi, g, radius, tol, gx, gy, arriving_after):  # fmt: skip
    """The tangents from a state to the corners ``near``, in either sense (more than ``arriving_after``
    corners have their senses sorted out first, ``arriving``), then to the goal (pos[len(phi) + 1]).

    A directed common tangent of the circles (c, r_u) and (c', r_v) (signed radii, +r with the ring)
    has direction u = (l d + w left(d)) / |d|^2, for d = c' - c, w = r_v - r_u and l^2 = |d|^2 - w^2;
    its points are c + r left(u). It is kept if it leaves within [a, hi] (ANGLE_TOL either side, on a
    corner's arc), meets the target's arc within [0, phi] (as much) and no first arrival on the same
    free part of the target's arc reaches its arrival hugging the arc at no more cost (plus ``tol``).
    Returns per tangent, sorted by key (stable), the columns ints (target, sense, memo key: ``arc_key``
    of ``nodes``' vertex or -1 for the goal, clearance UNKNOWN) and floats (arrival and leave progress,
    cost, key = cost + the straight line to (gx, gy), both tangent points, the barrier key NaN).
    """
    n = len(phi)
    on_arc = node < n
    cux, cuy = pos[node, 0], pos[node, 1]
    senses = len(near) > arriving_after
    plus = minus = np.ones(0, np.bool_)
    if senses:
        plus, minus = arriving(pos[node], pos[near], theta_in[near], theta_out[near], phi[near], radius)
    size = 2 * len(near) + 1
    ints = np.empty((size, 4), np.intp)
    floats = np.empty((size, 9))
    keys = np.empty(size)
    ru = s * radius
    ix = iy = ox = oy = 0.0
    if on_arc:
        ix, iy, ox, oy = n_in[node, 0], n_in[node, 1], n_out[node, 0], n_out[node, 1]
    m = 0
    for c in range(size):
        if c == size - 1:
            t, sv, slot = n + 1, 0.0, 2 * n
        else:
            i = c % len(near)
            if senses and not (plus[i] if c < len(near) else minus[i]):
                continue
            t = near[i]
            sv, slot = (1.0, t) if c < len(near) else (-1.0, t + n)
        if t == node:
            continue
        rv = sv * radius
        cvx, cvy = pos[t, 0], pos[t, 1]
        dx, dy = cvx - cux, cvy - cuy
        w = rv - ru
        dd = dx * dx + dy * dy
        l2 = dd - w * w
        if not (l2 > 0.0 and dd > 0.0):
            continue
        length = math.sqrt(l2)
        ux = (length * dx - w * dy) / dd
        uy = (length * dy + w * dx) / dd
        out = 0.0
        if on_arc:  # leave within the free part of this arc, no earlier than the arrival
            nux, nuy = -s * uy, s * ux
            if s > 0:
                pu = math.atan2(nux * iy - nuy * ix, nux * ix + nuy * iy)
            else:
                pu = math.atan2(ox * nuy - oy * nux, ox * nux + oy * nuy)
            if not (pu >= a - ANGLE_TOL and pu <= hi + ANGLE_TOL):
                continue
            out = min(max(pu, a), max(hi, a))
        at = 0.0
        if t < n:  # arrive within the target's arc
            nvx, nvy = sv * -uy, sv * ux
            if sv > 0:
                pv = math.atan2(nvx * n_in[t, 1] - nvy * n_in[t, 0], nvx * n_in[t, 0] + nvy * n_in[t, 1])
            else:
                pv = math.atan2(n_out[t, 0] * nvy - n_out[t, 1] * nvx, n_out[t, 0] * nvx + n_out[t, 1] * nvy)
            if not (pv >= -ANGLE_TOL and pv <= phi[t] + ANGLE_TOL):
                continue
            at = min(max(pv, 0.0), phi[t])
        total = g + radius * (out - a) + length
        if t < n:  # dominated by the first arrival on the same free part of the target's arc
            fa = first_a[slot]
            if (
                fa <= at + ANGLE_TOL
                and at <= first_hi[slot] + ANGLE_TOL
                and first_g[slot] + radius * max(at - fa, 0.0) <= total + tol
            ):
                continue
        ints[m, 0], ints[m, 1], ints[m, 3] = t, int(sv), UNKNOWN
        ints[m, 2] = 2 * nodes[t] + (sv > 0) if t < n else -1
        fl = floats[m]
        fl[0], fl[1], fl[2] = at, out, total
        fl[4], fl[5], fl[6], fl[7] = cux + ru * -uy, cuy + ru * ux, cvx + rv * -uy, cvy + rv * ux
        fl[3] = keys[m] = total + math.hypot(fl[6] - gx, fl[7] - gy)
        fl[8] = np.nan
        m += 1
    order = np.argsort(keys[:m], kind="mergesort")
    return ints[order], floats[order]


@compiled
def _clear(tu, tv, todo, cx, cy, radius, tol, seals, chunk_order, chunk_dist, chunk_box, chunk_start,
           chunk_stop, vertex, nxt, vertex_entity):  # fmt: skip
    """CLEAR or BLOCKED for each tangent tu[k] -> tv[k], k in ``todo`` (all within ``radius`` of (cx, cy)),
    and for each one that an edge blocks, that edge's entity (else -1).

    A tangent is blocked if it crosses or touches (within ``tol``) one of the ``seals``, or if it comes
    closer than ``radius - tol`` to an edge of the chunks ``chunk_order`` (at box distances
    ``chunk_dist`` from the centre, ascending) within its reach: none beyond its far end's distance
    + 2 radius + tol can. Chunks are met nearest first, and a tangent stops at its first blocking edge.
    An (edge, tangent) pair is measured only when neither lies wholly beyond the limit on one side of
    the other's line and they do not properly cross (four orientation tests settle those); a chunk's
    edges only when its box is within radius + tol of the tangent's and of its line, within radius +
    2 tol (a long diagonal tangent's box holds many chunks far from it).
    """
    status = np.full(len(todo), CLEAR, np.int8)
    blocker = np.full(len(todo), -1, np.intp)
    limit = radius - tol
    grow = radius + tol
    for k in range(len(todo)):
        ax, ay, bx, by = tu[todo[k], 0], tu[todo[k], 1], tv[todo[k], 0], tv[todo[k], 1]
        ux, uy = bx - ax, by - ay
        length = math.hypot(ux, uy)
        band_ab = tol * length
        for j in range(len(seals)):
            px, py, qx, qy = seals[j, 0, 0], seals[j, 0, 1], seals[j, 1, 0], seals[j, 1, 1]
            o1 = ux * (py - ay) - uy * (px - ax)
            o2 = ux * (qy - ay) - uy * (qx - ax)
            vx, vy = qx - px, qy - py
            o3 = vx * (ay - py) - vy * (ax - px)
            o4 = vx * (by - py) - vy * (bx - px)
            band_pq = tol * math.hypot(vx, vy)
            ab = min(o1, o2) <= band_ab and max(o1, o2) >= -band_ab
            if ab and min(o3, o4) <= band_pq and max(o3, o4) >= -band_pq:
                status[k] = BLOCKED
                break
        reach = math.hypot(bx - cx, by - cy) + 2.0 * radius + tol
        lo_x, hi_x = min(ax, bx) - grow, max(ax, bx) + grow
        lo_y, hi_y = min(ay, by) - grow, max(ay, by) + grow
        band_u = limit * length
        side = (grow + tol) * length
        j = 0
        while status[k] == CLEAR and j < len(chunk_order) and chunk_dist[j] <= reach:
            c = chunk_order[j]
            j += 1
            x0, y0, x1, y1 = chunk_box[c, 0], chunk_box[c, 1], chunk_box[c, 2], chunk_box[c, 3]
            if x0 > hi_x or y0 > hi_y or x1 < lo_x or y1 < lo_y:
                continue
            # the cross product with the tangent, linear over the box, is largest and least at corners
            most = ux * ((y1 if ux > 0.0 else y0) - ay) - uy * ((x1 if uy < 0.0 else x0) - ax)
            least = ux * ((y0 if ux > 0.0 else y1) - ay) - uy * ((x0 if uy < 0.0 else x1) - ax)
            if least > side or most < -side:
                continue
            for e in range(chunk_start[c], chunk_stop[c]):
                px, py, qx, qy = vertex[e, 0], vertex[e, 1], nxt[e, 0], nxt[e, 1]
                o1 = ux * (py - ay) - uy * (px - ax)
                o2 = ux * (qy - ay) - uy * (qx - ax)
                if (o1 > band_u and o2 > band_u) or (o1 < -band_u and o2 < -band_u):
                    continue
                vx, vy = qx - px, qy - py
                o3 = vx * (ay - py) - vy * (ax - px)
                o4 = vx * (by - py) - vy * (bx - px)
                band_v = limit * math.hypot(vx, vy)
                if (o3 > band_v and o4 > band_v) or (o3 < -band_v and o4 < -band_v):
                    continue
                crossing = o1 * o2 < 0.0 and o3 * o4 < 0.0
                if crossing or ends_apart(ax, ay, bx, by, px, py, qx, qy, limit) < limit:
                    status[k] = BLOCKED
                    blocker[k] = vertex_entity[e]
                    break
    return status, blocker


@compiled
def _clear_batch(ints, floats, k, batch, cx, cy, radius, tol, seals, chunk_order, chunk_dist, chunk_box,
                 chunk_start, chunk_stop, vertex, nxt, vertex_entity):  # fmt: skip
    """``_clear`` for the tangents of a queue (``_leaving``'s columns) from row k on, ``batch`` rows, whose
    clearance is UNKNOWN; their statuses are written into the queue. Returns the rows tested, their
    statuses and blockers."""
    stop = min(k + batch, len(ints))
    idx = np.empty(stop - k, np.intp)
    m = 0
    for row in range(k, stop):
        if ints[row, 3] == UNKNOWN:
            idx[m] = row
            m += 1
    idx = idx[:m]
    status, blocker = _clear(floats[:, 4:6], floats[:, 6:8], idx, cx, cy, radius, tol, seals, chunk_order,
                             chunk_dist, chunk_box, chunk_start, chunk_stop, vertex, nxt,
                             vertex_entity)  # fmt: skip
    for j in range(m):
        ints[idx[j], 3] = status[j]
    return idx, status, blocker


@compiled
def _bounded(floats, k, batch, ends, p, q, to_goal):
    """The barrier keys (column 8) of a queue's tangents from row k on, ``batch`` rows: the larger of the
    straight-line key and the cost plus the barriers' bound from the tangent's end (``via``)."""
    stop = min(k + batch, len(floats))
    bound = via(floats[k:stop, 6:8], ends, p, q, to_goal)
    for row in range(k, stop):
        floats[row, 8] = max(floats[row, 3], floats[row, 2] + bound[row - k])


def _next_open(status: np.ndarray, k: int) -> int:
    """The first index from k on whose tangent is not known to be blocked (len(status) if none)."""
    rest = np.flatnonzero(status[k:] != BLOCKED)
    return k + int(rest[0]) if len(rest) else len(status)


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
    corner_x, corner_y = pos[:n, 0].copy(), pos[:n, 1].copy()
    live = seals.segments[active.entity_mask[seals.entities].all(axis=1)]  # the seals among these entities
    barriers: list[Barriers] = []  # the bound, once the search is long enough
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
    # the first arrival on each corner's arc with the ring, then against it (slots c and c + n); the last
    # slot stands for the goal, never settled
    first_a = np.full(2 * n + 1, np.nan)
    first_g = np.full(2 * n + 1, np.nan)
    first_hi = np.full(2 * n + 1, np.nan)
    queues: list[_Queue] = []
    chunks: dict[int, tuple[np.ndarray, np.ndarray]] = {}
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

    def chunks_of(node: int) -> tuple[np.ndarray, np.ndarray]:
        if node not in chunks:
            chunks[node] = active.chunks_by_distance(pos[node])
        return chunks[node]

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
        node = st_node[state]
        own = int(scene.vertex_entity[nodes[node]]) if node < n else -1
        ints, floats = _leaving(
            chunks_of(node)[0], own, CASTERS, active.chunk_x, active.chunk_y, active.chunk_whole,
            active.chunk_entity, corner_x, corner_y, theta_in, theta_out, pos, n_in, n_out, phi, nodes,
            first_a, first_g, first_hi, node, float(st_sense[state]), st_arrive[state], st_until[state],
            st_cost[state], radius, tol, goal[0], goal[1], ARRIVING_AFTER, EARLY_SHADOWS, SHADOWS_AFTER,
        )  # fmt: skip
        if not len(ints):
            return
        queues.append(_Queue(state, ints, floats))
        heapq.heappush(heap, (float(floats[0, 3]), next(counter), len(queues) - 1, 0))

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
            barriers.append(goal_barriers(active, start, goal, radius))
        floats = queue.floats
        if math.isnan(floats[k, 8]):  # the batch from k (any bounded already get the same again)
            bound = barriers[0]
            _bounded(floats, k, queue.batch, bound.ends, bound.p, bound.q, bound.to_goal)
        return float(floats[k, 8])

    def status_of(state: int, queue: _Queue, k: int) -> int:
        if queue.status[k] == UNKNOWN:
            node = st_node[state]
            row = _key(node, st_sense[state])
            batch = queue.batch
            queue.batch = min(2 * batch, MAX_BATCH)
            chunk_order, chunk_dist = chunks_of(node)
            clearance = (
                pos[node, 0], pos[node, 1], radius, tol, live, chunk_order, chunk_dist, active.chunk_box,
                active.chunk_start, active.chunk_stop, scene.vertex, scene.next, scene.vertex_entity,
            )  # fmt: skip
            if memo is None or not memo.knows(row):  # nothing kept from here: the batch is tested at once
                idx, found, blocker = _clear_batch(queue.ints, queue.floats, k, batch, *clearance)
                if memo is not None:
                    memo.store(row, queue.ints[idx, 2], found, blocker)
            else:
                idx = k + (queue.status[k : k + batch] == UNKNOWN).nonzero()[0]  # k among them
                floats = queue.floats

                def test(sel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                    return _clear(floats[:, 4:6], floats[:, 6:8], idx[sel], *clearance)

                queue.status[idx] = answer(memo, row, queue.ints[idx, 2], test)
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
            x, sx = int(queue.ints[k, 0]), int(queue.ints[k, 1])
            fresh = x == g_id or not dominated(x, sx, float(queue.floats[k, 0]), float(queue.floats[k, 2]))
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
        arrive, leave, cost = queue.floats[k, :3].tolist()
        pts = (queue.floats[k, 4:6], queue.floats[k, 6:8])
        if x == g_id:
            return trace(state, leave, pts, cost)
        settle(x, sx, arrive, cost, state, leave, pts)
    return None
