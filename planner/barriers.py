"""A lower bound of the distance to the goal that sees the largest obstacles: chords as barriers.

A path keeping the margin never enters an obstacle grown by the margin, so it never crosses the chord
between the two points where the tangents from the goal (or from the start) touch a convex grown
obstacle. The shortest way from a point x to the goal in the plane less a few such chords bends only at
their ends (a small visibility graph, solved once per search): it is at most the true distance and, as
the geodesic distance of a larger free space, changes along any path by no more than the path's length.
So it is a consistent A* heuristic (the search stays exact, every state settled at its first arrival). The
barriers are the active convex obstacles that cover the widest angles seen from the goal (the chords
that bound the last part of every path) and from the start (the first part).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.jit import compiled
from planner.visibility import Active

BARRIERS = 8  # chords from the obstacles seen widest from the goal, and as many from the start
SHRINK = 1e-6  # the chords' margin shrunk by this share (and the tolerance): inside the grown obstacle


@dataclass(frozen=True, slots=True)
class Barriers:
    """Chords p[k]-q[k] (K, 2) and, for their ends (p then q) and the goal last, the distance to the goal
    in the plane less the chords."""

    p: np.ndarray
    q: np.ndarray
    ends: np.ndarray  # (2K + 1, 2)
    to_goal: np.ndarray  # (2K + 1,)

    def bound(self, x: np.ndarray) -> np.ndarray:
        """For each row of x: a lower bound of the shortest path from there to the goal."""
        return via(x, self.ends, self.p, self.q, self.to_goal)


@compiled
def via(a, ends, p, q, to):
    """For each row of a: the least |a[i] - ends[j]| + to[j] over the ends whose segment from a[i]
    properly crosses no chord p[k]-q[k] (inf if none). An end that would not improve on the least so
    far is not tested against the chords."""
    out = np.full(len(a), np.inf)
    for i in range(len(a)):
        ax, ay = a[i, 0], a[i, 1]
        for j in range(len(ends)):
            bx, by = ends[j, 0], ends[j, 1]
            total = math.hypot(ax - bx, ay - by) + to[j]
            if not total < out[i]:
                continue
            if _sees(ax, ay, bx, by, p, q):
                out[i] = total
    return out


@compiled
def _sees(ax, ay, bx, by, p, q):
    """Whether the segment a-b properly crosses none of the chords p[k]-q[k]."""
    ux, uy = bx - ax, by - ay
    for k in range(len(p)):
        px, py, qx, qy = p[k, 0], p[k, 1], q[k, 0], q[k, 1]
        o1 = ux * (py - ay) - uy * (px - ax)
        o2 = ux * (qy - ay) - uy * (qx - ax)
        vx, vy = qx - px, qy - py
        o3 = vx * (ay - py) - vy * (ax - px)
        o4 = vx * (by - py) - vy * (bx - px)
        if o1 * o2 < 0.0 and o3 * o4 < 0.0:
            return False
    return True


@compiled
def _to_goal(ends, p, q):
    """The shortest distance from each end to the last one (the goal) in the plane less the chords
    p[k]-q[k]: min-plus relaxation until nothing changes (a path of k legs is found by round k; the
    graph is small, at most 4 BARRIERS + 1 nodes), over the pairs that see each other, found once."""
    count = len(ends)
    seen = np.empty((count, count), np.bool_)
    for i in range(count):
        for j in range(count):
            seen[i, j] = _sees(ends[i, 0], ends[i, 1], ends[j, 0], ends[j, 1], p, q)
    dist = np.full(count, np.inf)
    dist[count - 1] = 0.0
    for _ in range(count + 1):
        better = dist.copy()
        for i in range(count):
            for j in range(count):
                total = math.hypot(ends[i, 0] - ends[j, 0], ends[i, 1] - ends[j, 1]) + dist[j]
                if total < better[i] and seen[i, j]:
                    better[i] = total
        if np.array_equal(better, dist):
            break
        dist = better
    return dist


def goal_barriers(active: Active, start: np.ndarray, goal: np.ndarray, radius: float) -> Barriers:
    """The chords of the BARRIERS active convex obstacles (grown by ``radius``) that cover the widest
    angles seen from the goal and of as many seen from the start, and the distances from their ends to
    the goal."""
    p_goal, q_goal = _chords(active, goal, radius, BARRIERS)
    p_start, q_start = _chords(active, start, radius, BARRIERS)
    p, q = np.concatenate([p_goal, p_start]), np.concatenate([q_goal, q_start])
    ends = np.concatenate([p, q, goal[None, :]])
    return Barriers(p, q, ends, _to_goal(ends, p, q))


def _chords(active: Active, eye: np.ndarray, radius: float, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Ends of the chords between the tangent points from ``eye`` of the ``count`` grown convex obstacles
    that cover the widest angles seen from there."""
    scene = active.scene
    r = radius * (1.0 - SHRINK) - 4.0 * active.tol
    ents = np.flatnonzero(active.entity_mask[:-1] & scene.convex[:-1])
    empty = np.zeros((0, 2))
    if not len(ents) or r <= 0.0 or count <= 0:
        return empty, empty
    p, q, width = _tangent_chords(
        scene.vertex, scene.entity_start[ents], scene.entity_stop[ents], float(eye[0]), float(eye[1]), r
    )
    pick = np.argsort(-width, kind="stable")[:count]
    pick = pick[width[pick] > 0.0]
    return p[pick], q[pick]


@compiled
def _tangent_chords(vertex, begin, stop, ex, ey, r):
    """Per convex obstacle (vertices begin[k] to stop[k]), the ends of the chord between the tangent
    points from (ex, ey) of the circles of radius r round its vertices (the widest either way, directions
    measured from its first vertex's: an obstacle spans less than half a turn) and the angle it covers
    (-1 where the eye is within r of a vertex, the angle is within 1e-6 of half a turn or more, or the
    chord is a point)."""
    count = len(begin)
    p = np.empty((count, 2))
    q = np.empty((count, 2))
    width = np.empty(count)
    for k in range(count):
        base = math.atan2(vertex[begin[k], 1] - ey, vertex[begin[k], 0] - ex)
        top, bottom, least = -math.inf, math.inf, math.inf
        top_dist = bottom_dist = 0.0
        for v in range(begin[k], stop[k]):
            rx, ry = vertex[v, 0] - ex, vertex[v, 1] - ey
            dist = math.hypot(rx, ry)
            x = math.atan2(ry, rx) - base
            turn = math.atan2(math.sin(x), math.cos(x))
            half = math.asin(min(1.0, r / max(dist, 1e-300)))
            if turn + half > top:  # the first vertex whose circle the tangent touches
                top, top_dist = turn + half, dist
            if turn - half < bottom:
                bottom, bottom_dist = turn - half, dist
            least = min(least, dist)
        for end, extreme, dist in ((p, top, top_dist), (q, bottom, bottom_dist)):
            reach = math.sqrt(max(dist * dist - r * r, 0.0))
            end[k, 0] = ex + reach * math.cos(base + extreme)
            end[k, 1] = ey + reach * math.sin(base + extreme)
        fine = least > r and top - bottom < math.pi - 1e-6
        width[k] = top - bottom if fine and math.hypot(q[k, 0] - p[k, 0], q[k, 1] - p[k, 1]) > 0.0 else -1.0
    return p, q, width
