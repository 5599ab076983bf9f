"""One search core: A* over a lazily built visibility graph (``heuristic=None`` is Dijkstra).

When a node is settled, its candidate successors are filtered in one vectorised pass — the segment
must be tangent at both ends (bitangent), the path must stay taut at the node (it may only bend around
the obstacle corner it touches) — and sorted by their A* key. The heap holds one entry per settled node
pointing at its next unexamined candidate, so visibility is tested only for the candidates the search
actually reaches, one segment at a time, in key order. With a consistent heuristic the first visible
candidate popped for a node fixes that node's distance, so it is settled at once. Visibility is
evaluated in small, growing batches of a queue's next candidates (one vectorised call each, against only
the edge chunks within reach), and the answers are kept for when the search gets there.
"""

from __future__ import annotations

import heapq
import itertools

import numpy as np

from planner.geometry import cross
from planner.visibility import BLOCKED, DEGENERATE, UNKNOWN, VISIBLE, Active

FIRST_BATCH = 8
MAX_BATCH = 64


def _not_opposite(o1: np.ndarray, o2: np.ndarray, tol: np.ndarray | float) -> np.ndarray:
    """True where o1 and o2 are not strictly on opposite sides (beyond ``tol``)."""
    return ~(((o1 > tol) & (o2 < -tol)) | ((o1 < -tol) & (o2 > tol)))


class _Queue:
    """The candidate successors of one settled node, in key order, with cached visibility."""

    __slots__ = ("batch", "chunk_dist", "chunk_order", "ids", "keys", "status")

    def __init__(self, keys: np.ndarray, ids: np.ndarray, chunk_order: np.ndarray, chunk_dist: np.ndarray):
        self.keys = keys
        self.ids = ids
        self.status = np.full(len(ids), UNKNOWN, dtype=np.int8)
        self.chunk_order = chunk_order
        self.chunk_dist = chunk_dist
        self.batch = FIRST_BATCH


def shortest_path(
    active: Active, start: np.ndarray, goal: np.ndarray, *, heuristic: bool | None = True
) -> list[np.ndarray] | None:
    """The shortest collision-free polyline from start to goal among the active geometry, or None."""
    scene = active.scene
    nodes = active.nodes
    n = len(nodes)
    s_id, g_id = n, n + 1
    pos = np.concatenate([scene.vertex[nodes], start[None, :], goal[None, :]])
    vid = np.append(nodes, [-1, -1])
    prev = scene.prev[nodes]
    nxt = scene.next[nodes]
    h = np.hypot(*(pos - goal).T) if heuristic else np.zeros(n + 2)
    tol = active.tol
    g = np.full(n + 2, np.inf)
    parent = np.full(n + 2, -1, dtype=np.intp)
    settled = np.zeros(n + 2, dtype=bool)
    heap: list[tuple[float, int, int, int]] = []
    counter = itertools.count()
    queues: dict[int, _Queue] = {}

    def settle(v: int, dist: float, via: int) -> None:
        settled[v] = True
        g[v] = dist
        parent[v] = via
        a = pos[v]
        cand = ~settled[:n]
        rel = pos[:n] - a
        dist_to = np.hypot(rel[:, 0], rel[:, 1])
        band = tol * dist_to
        # tangent at the candidate: its ring neighbours not on opposite sides of the line
        cand &= _not_opposite(cross(rel, prev - a), cross(rel, nxt - a), band)
        goal_ok = True
        if v < n:
            # tangent at v, and taut: the path bends only around v's own corner
            pa, na = prev[v] - a, nxt[v] - a
            cand &= _not_opposite(cross(rel, pa), cross(rel, na), band)
            rg = goal - a
            glen = float(np.hypot(*rg))
            goal_ok = bool(_not_opposite(cross(rg, pa), cross(rg, na), tol * glen))
            if via >= 0:
                d_in = a - pos[via]
                din_len = float(np.hypot(*d_in))
                side = float(cross(d_in, pa) + cross(d_in, na))
                if abs(side) > tol * din_len * (np.hypot(*pa) + np.hypot(*na)):
                    turn = cross(d_in, rel)
                    cand &= turn * np.sign(side) >= -tol * din_len * dist_to
                    goal_ok = goal_ok and float(cross(d_in, rg)) * np.sign(side) >= -tol * din_len * glen
        cand &= dist_to > 0.0
        ids = np.flatnonzero(cand)
        chunk_order, chunk_dist = active.chunks_by_distance(a)
        own = int(scene.vertex_entity[vid[v]]) if v < n else -1
        ids = ids[~active.shadowed(a, own, chunk_order, pos[ids], dist_to[ids])]
        keys = dist + dist_to[ids] + h[ids]
        if goal_ok:
            ids = np.append(ids, g_id)
            keys = np.append(keys, dist + float(np.hypot(*(goal - a))))
        if not len(ids):
            return
        order = np.argsort(keys, kind="stable")
        queues[v] = _Queue(keys[order], ids[order], chunk_order, chunk_dist)
        heapq.heappush(heap, (float(keys[order[0]]), next(counter), v, 0))

    def status_of(v: int, queue: _Queue, k: int) -> int:
        if queue.status[k] == UNKNOWN:
            span = np.arange(k, min(k + queue.batch, len(queue.ids)))
            span = span[(queue.status[span] == UNKNOWN) & ~settled[queue.ids[span]]]
            span = np.union1d(span, [k])
            queue.batch = min(2 * queue.batch, MAX_BATCH)
            ends = pos[queue.ids[span]]
            queue.status[span] = active.fan_status(
                pos[v], int(vid[v]), ends, vid[queue.ids[span]], queue.chunk_order, queue.chunk_dist
            )
        if queue.status[k] == DEGENERATE:
            exact = active.exact_visible(pos[v], pos[queue.ids[k]])
            queue.status[k] = VISIBLE if exact else BLOCKED
        return int(queue.status[k])

    settle(s_id, 0.0, -1)
    while heap:
        _, _, v, k = heapq.heappop(heap)
        queue = queues[v]
        ids, keys, size = queue.ids, queue.keys, len(queue.ids)
        while True:
            # walk v's queue without heap traffic while it holds the smallest key
            x = int(ids[k])
            if not settled[x] and status_of(v, queue, k) != BLOCKED:
                break
            k += 1
            if k == size:
                x = -1
                break
            if heap and keys[k] > heap[0][0]:
                heapq.heappush(heap, (float(keys[k]), next(counter), v, k))
                x = -1
                break
        if x < 0:
            continue
        if k + 1 < size:
            heapq.heappush(heap, (float(keys[k + 1]), next(counter), v, k + 1))
        if x == g_id:
            parent[x] = v
            path = [x]
            while parent[path[-1]] >= 0:
                path.append(int(parent[path[-1]]))
            return [pos[i] for i in reversed(path)]
        settle(x, g[v] + float(np.hypot(*(pos[x] - pos[v]))), v)
    return None
