"""One search core: A* over a lazily built visibility graph (``heuristic=None`` is Dijkstra).

A settled node's candidate successors are filtered in one vectorised pass — the segment must be
tangent at both ends (bitangent) and the path must stay taut at the node (it may only bend around the
obstacle corner it touches) — and sorted by their A* key (distance so far + segment + straight line to
the goal). The heap holds one entry per settled node pointing at its next unexamined candidate, so
visibility is tested only for the candidates the search actually reaches, in key order. With a
consistent heuristic the first visible candidate popped for a node fixes that node's distance, so it
is settled at once. Visibility is evaluated in small, growing batches of a queue's next candidates (one
vectorised call each, against only the edge chunks within reach), and the answers are kept for when
the search gets there.

Work is put off until the search needs it, since many settled nodes are never returned to before the
goal: a node's queue is built when the search reaches its key g + h (no candidate has a smaller one),
and its candidates meet the shadow envelope of the nearby convex obstacles (``Active.envelope``, which
hides most blocked candidates at one look-up each) when the search first reaches them. The segments to
the goal are tested once per search, from the goal. On a prepared map a corner that a second search
over the same obstacles reaches is learned fully (``planner.memo.Neighbours``): later searches take its
short list of visible neighbours instead of filtering every corner.
"""

from __future__ import annotations

import heapq
import itertools
import math

import numpy as np

from planner.geometry import norm
from planner.jit import compiled
from planner.memo import MemoView, Neighbours, answer
from planner.visibility import BLOCKED, DEGENERATE, UNKNOWN, VISIBLE, Active, in_envelope

FIRST_BATCH = 8
MAX_BATCH = 64
CASTERS = 96  # nearest chunks whose convex obstacles cast shadows over a node's candidates
Vector = np.ndarray | float
ANY_SIDE = (0.0, 0.0, 0.0)  # a ``taut`` line that keeps every side


@compiled
def bitangent(
    xs, ys, prev_dx, prev_dy, next_dx, next_dy, ax, ay, pax, pay, nax, nay, at_corner, skip, skipping, line,
    tol,
):  # fmt: skip
    """The corners (xs, ys) that a segment from (ax, ay) is tangent at — their ring neighbours (offsets
    prev_d*, next_d*) not strictly on opposite sides of its line, beyond ``tol`` times its length — and
    tangent at (ax, ay) too when ``at_corner`` (neighbour offsets pa*, na*), leaving out ``skip`` when
    ``skipping``; with a ``line`` (tx, ty, band) only those on its left, or within band times their
    distance of it (``taut``). Returns their indices and distances from (ax, ay)."""
    ids = np.empty(len(xs), np.intp)
    dist = np.empty(len(xs))
    tx, ty, tb = line
    m = 0
    for i in range(len(xs)):  # branch-free: the test's outcome is written over, or kept
        rx, ry = xs[i] - ax, ys[i] - ay
        d = math.sqrt(rx * rx + ry * ry)
        band = tol * d
        o1, o2 = rx * prev_dy[i] - ry * prev_dx[i], rx * next_dy[i] - ry * next_dx[i]
        keep = (d > 0.0) & ((min(o1, o2) >= -band) | (max(o1, o2) <= band))
        o1, o2 = rx * pay - ry * pax, rx * nay - ry * nax
        keep &= (not at_corner) | (min(o1, o2) >= -band) | (max(o1, o2) <= band)
        keep &= not (skipping & skip[i])
        keep &= tx * ry - ty * rx >= -tb * d
        ids[m] = i
        dist[m] = d
        m += keep
    return ids[:m], dist[:m]


def taut(rx: Vector, ry: Vector, dist: Vector, line: tuple[float, float, float]) -> Vector:
    """Which offsets (rx, ry), at distances ``dist``, lie left of ``line`` (tx, ty, band) or within band
    times their distance of it: where a taut path can go on from a corner it came to along (tx, ty)."""
    tx, ty, tb = line
    return tx * ry - ty * rx >= -tb * dist


class _Queue:
    """The candidate successors of one settled node, in key order, with cached visibility, and the
    active chunks sorted by distance from the node (made when first needed).

    ``status`` None: the candidates are not yet checked against the node's shadows; that happens when
    the search first reaches them (``unshadow``), so a node the search settles but never gets back to
    costs no shadows. Kept visible neighbours come checked, their statuses known.
    """

    __slots__ = ("batch", "chunks", "ids", "keys", "status")

    def __init__(self, keys: np.ndarray, ids: np.ndarray, status: np.ndarray | None) -> None:
        self.keys = keys
        self.ids = ids
        self.status = status
        self.chunks: tuple[np.ndarray, np.ndarray] | None = None
        self.batch = FIRST_BATCH


def shortest_path(
    active: Active,
    start: np.ndarray,
    goal: np.ndarray,
    *,
    heuristic: str | None = "euclidean",
    memo: MemoView | None = None,
) -> list[np.ndarray] | None:
    """The shortest collision-free polyline from start to goal among the active geometry, or None.

    ``heuristic="euclidean"`` is A* with the straight-line distance to the goal (consistent, so the
    result is exact); ``heuristic=None`` is Dijkstra. ``memo`` keeps visibility between corners
    across searches on the same scene (``planner.memo``).
    """
    scene = active.scene
    nodes = active.nodes
    n = len(nodes)
    s_id, g_id = n, n + 1
    pos = np.concatenate([scene.vertex[nodes], start[None, :], goal[None, :]])
    vid = np.append(nodes, [-1, -1])
    prev = scene.prev[nodes]
    nxt = scene.next[nodes]
    if heuristic not in ("euclidean", None):
        raise ValueError(f"heuristic must be 'euclidean' or None, got {heuristic!r}")
    h = np.hypot(*(pos - goal).T) if heuristic else np.zeros(n + 2)
    xs, ys = pos[:n, 0].copy(), pos[:n, 1].copy()
    prev_dx, prev_dy = prev[:, 0] - xs, prev[:, 1] - ys
    next_dx, next_dy = nxt[:, 0] - xs, nxt[:, 1] - ys
    goal_x, goal_y = float(goal[0]), float(goal[1])
    tol = active.tol
    g = np.full(n + 2, np.inf)
    parent = np.full(n + 2, -1, dtype=np.intp)
    settled = np.zeros(n + 2, dtype=bool)
    heap: list[tuple[float, int, int, int]] = []
    counter = itertools.count()
    queues: dict[int, _Queue] = {}

    def candidates(
        v: int, ax: float, ay: float, skip: np.ndarray | None, line: tuple[float, float, float] = ANY_SIDE
    ) -> tuple[np.ndarray, np.ndarray]:
        """The corners whose segment from node v is tangent at both ends (and ``taut`` after ``line``),
        leaving out ``skip``, and their distances from v."""
        pa = prev[v] - (ax, ay) if v < n else (0.0, 0.0)
        na = nxt[v] - (ax, ay) if v < n else (0.0, 0.0)
        leave_out = settled[:n] if skip is None else skip
        return bitangent(
            xs, ys, prev_dx, prev_dy, next_dx, next_dy, ax, ay, float(pa[0]), float(pa[1]), float(na[0]),
            float(na[1]), v < n, leave_out, skip is not None, line, tol,
        )  # fmt: skip

    def unshadowed(v: int, ids: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Which of the corners ``ids`` (at distances ``dist`` from node v) no nearby convex obstacle
        hides from v, and the active chunks sorted by distance from v."""
        a = pos[v]
        chunk_order, chunk_dist = active.chunks_by_distance(a)
        own = int(scene.vertex_entity[vid[v]]) if v < n else -1
        hidden = in_envelope(active.envelope(a, own, chunk_order, CASTERS), a, pos, dist, ids)
        return ~hidden, chunk_order, chunk_dist

    def learn_all(v: int) -> Neighbours:
        """Every visible candidate of corner v (settled or not), tested at once and kept in the memo."""
        assert memo is not None
        a = pos[v]
        ids, dist = candidates(v, float(a[0]), float(a[1]), None)
        seen, chunk_order, chunk_dist = unshadowed(v, ids, dist)
        ids, dist = ids[seen], dist[seen]
        a_id = int(vid[v])

        def test(sel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            blocker = np.empty(len(sel), dtype=np.intp)
            ends = ids[sel]
            return active.fan_status(a, a_id, pos[ends], vid[ends], chunk_order, chunk_dist, blocker), blocker

        status = answer(memo, a_id, vid[ids], test)
        exact = np.flatnonzero(status == DEGENERATE)
        for k in exact:
            status[k] = VISIBLE if active.exact_visible(a, pos[ids[k]]) else BLOCKED
        memo.store(a_id, vid[ids[exact]], status[exact], np.full(len(exact), -1))
        visible = status == VISIBLE
        row = Neighbours(ids[visible], dist[visible])
        memo.keep_neighbours(a_id, row)
        return row

    goal_status: list[np.ndarray] = []

    def to_goal(v: int) -> bool:
        """Whether the segment from corner v to the goal is clear: the first call tests, from the goal,
        every corner that a segment to the goal is tangent at (one staged fan instead of one per node)."""
        if not goal_status:
            ids, dist = candidates(g_id, goal_x, goal_y, None)
            seen, chunk_order, chunk_dist = unshadowed(g_id, ids, dist)
            table = np.full(n, UNKNOWN, dtype=np.int8)
            table[ids] = BLOCKED  # hidden, unless found clear below
            seen = ids[seen]
            if len(seen):
                table[seen] = active.fan_status(goal, -1, pos[seen], vid[seen], chunk_order, chunk_dist)
            goal_status.append(table)
        table = goal_status[0]
        if table[v] == UNKNOWN:  # not in the table (a tangency on the tolerance's edge): from v
            order, dist = active.chunks_by_distance(pos[v])
            table[v] = active.fan_status(pos[v], int(vid[v]), goal[None, :], np.array([-1]), order, dist)[0]
        if table[v] == DEGENERATE:
            table[v] = VISIBLE if active.exact_visible(pos[v], goal) else BLOCKED
        return bool(table[v] == VISIBLE)

    def bends(v: int, via: int) -> tuple[tuple[float, float, float], bool]:
        """The line that the path's next leg must keep ``taut`` after at v (``ANY_SIDE``: none) — it
        bends only around v's own corner — and whether the goal is tangent at v and does."""
        if v >= n:
            return ANY_SIDE, True
        ax, ay = float(pos[v, 0]), float(pos[v, 1])
        gx, gy = goal_x - ax, goal_y - ay
        glen = math.hypot(gx, gy)
        pax, pay = float(prev[v, 0]) - ax, float(prev[v, 1]) - ay
        nax, nay = float(nxt[v, 0]) - ax, float(nxt[v, 1]) - ay
        g1, g2 = gx * pay - gy * pax, gx * nay - gy * nax
        goal_ok = min(g1, g2) >= -tol * glen or max(g1, g2) <= tol * glen
        if via < 0:
            return ANY_SIDE, goal_ok
        dx, dy = ax - float(pos[via, 0]), ay - float(pos[via, 1])
        din_len = math.hypot(dx, dy)
        side = (dx * pay - dy * pax) + (dx * nay - dy * nax)
        if abs(side) <= tol * din_len * (math.hypot(pax, pay) + math.hypot(nax, nay)):
            return ANY_SIDE, goal_ok
        sign = 1.0 if side > 0 else -1.0
        line = (dx * sign, dy * sign, tol * din_len)
        return line, goal_ok and bool(taut(gx, gy, glen, line))

    def settle(v: int, dist: float, via: int) -> None:
        settled[v] = True
        g[v] = dist
        parent[v] = via
        # no candidate of v has a key below g + h (the heuristic is consistent): its queue waits till then
        heapq.heappush(heap, (dist + float(h[v]), next(counter), v, 0))

    def build(v: int) -> _Queue:
        """v's candidates in key order: tangent at both ends, taut at v, not settled (the kept visible
        neighbours, when the memo has them)."""
        dist, via = float(g[v]), int(parent[v])
        a = pos[v]
        row = None
        if memo is not None and v < n:
            row = memo.neighbours(int(vid[v]))
            if row is None and memo.reached_before(int(vid[v])):
                row = learn_all(v)
        line, goal_ok = bends(v, via)
        if row is not None:
            ids, length = row.ids, row.length
            keep = ~settled[ids] & taut(xs[ids] - a[0], ys[ids] - a[1], length, line)
            ids, length = ids[keep], length[keep]
        else:
            ids, length = candidates(v, float(a[0]), float(a[1]), settled[:n], line)
        keys = dist + length + h[ids]
        if goal_ok:
            ids = np.append(ids, g_id)
            keys = np.append(keys, dist + float(np.hypot(*(goal - a))))
        order = np.argsort(keys, kind="stable")
        ids, keys = ids[order], keys[order]
        # kept neighbours are all visible (the goal's entry too: ``walk`` asks ``to_goal``)
        return _Queue(keys, ids, None if row is None else np.full(len(ids), VISIBLE, dtype=np.int8))

    def unshadow(v: int, queue: _Queue) -> None:
        """Leave out of v's queue the corners that nearby convex obstacles hide from v."""
        ids = queue.ids
        corner = ids < n
        seen = ~corner
        ends = ids[corner]
        seen[corner], chunk_order, chunk_dist = unshadowed(v, ends, norm(*(pos[ends] - pos[v]).T))
        queue.chunks = (chunk_order, chunk_dist)
        queue.ids, queue.keys = ids[seen], queue.keys[seen]
        queue.status = np.full(len(queue.ids), UNKNOWN, dtype=np.int8)
        if v < n and not corner.all():
            queue.status[queue.ids == g_id] = VISIBLE  # not tested here: ``walk`` asks ``to_goal``

    def walk(v: int, k: int) -> int:
        """From entry k of v's queue, without heap traffic while it holds the smallest key: the first
        open candidate (-1 when the queue yields to the heap or runs out)."""
        queue = queues.get(v)
        if queue is None:
            queue = queues[v] = build(v)
        while k < len(queue.ids):
            key = float(queue.keys[k])
            if heap and key > heap[0][0]:
                heapq.heappush(heap, (key, next(counter), v, k))
                return -1
            if queue.status is None:  # k is 0: nothing taken yet
                unshadow(v, queue)
                continue
            x = int(queue.ids[k])
            if x == g_id and v < n:
                clear = to_goal(v)
            else:
                clear = not settled[x] and status_of(v, queue, k) != BLOCKED
            if clear:
                heapq.heappush(heap, (key, next(counter), v, k + 1))
                return x
            k += 1
        return -1

    def status_of(v: int, queue: _Queue, k: int) -> int:
        if queue.status[k] == UNKNOWN:
            # k itself is unknown and not settled, so it stays in the span
            span = np.arange(k, min(k + queue.batch, len(queue.ids)))
            span = span[(queue.status[span] == UNKNOWN) & ~settled[queue.ids[span]]]
            queue.batch = min(2 * queue.batch, MAX_BATCH)
            a_id, ends = int(vid[v]), queue.ids[span]
            if queue.chunks is None:
                queue.chunks = active.chunks_by_distance(pos[v])
            chunk_order, chunk_dist = queue.chunks

            def test(sel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                blocker = np.empty(len(sel), dtype=np.intp)
                found = active.fan_status(
                    pos[v], a_id, pos[ends[sel]], vid[ends[sel]], chunk_order, chunk_dist, blocker
                )
                return found, blocker

            queue.status[span] = answer(memo, a_id, vid[ends], test)
        if queue.status[k] == DEGENERATE:
            exact = active.exact_visible(pos[v], pos[queue.ids[k]])
            queue.status[k] = VISIBLE if exact else BLOCKED
            if memo is not None:
                memo.store(int(vid[v]), vid[queue.ids[k : k + 1]], queue.status[k : k + 1], np.array([-1]))
        return int(queue.status[k])

    settle(s_id, 0.0, -1)
    while heap:
        _, _, v, k = heapq.heappop(heap)
        x = walk(v, k)
        if x < 0:
            continue
        if x == g_id:
            parent[x] = v
            path = [x]
            while parent[path[-1]] >= 0:
                path.append(int(parent[path[-1]]))
            return [pos[i] for i in reversed(path)]
        settle(x, g[v] + float(np.hypot(*(pos[x] - pos[v]))), v)
    return None
