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
        return _via(x, self.ends, self.p, self.q, self.to_goal)


@compiled
def _via(a, ends, p, q, to):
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
            ux, uy = bx - ax, by - ay
            crossed = False
            for k in range(len(p)):
                px, py, qx, qy = p[k, 0], p[k, 1], q[k, 0], q[k, 1]
                o1 = ux * (py - ay) - uy * (px - ax)
                o2 = ux * (qy - ay) - uy * (qx - ax)
                vx, vy = qx - px, qy - py
                o3 = vx * (ay - py) - vy * (ax - px)
                o4 = vx * (by - py) - vy * (bx - px)
                if o1 * o2 < 0.0 and o3 * o4 < 0.0:
                    crossed = True
                    break
            if not crossed:
                out[i] = total
    return out


def goal_barriers(active: Active, start: np.ndarray, goal: np.ndarray, radius: float) -> Barriers:
    """The chords of the BARRIERS active convex obstacles (grown by ``radius``) that cover the widest
    angles seen from the goal and of as many seen from the start, and the distances from their ends to
    the goal."""
    p_goal, q_goal = _chords(active, goal, radius, BARRIERS)
    p_start, q_start = _chords(active, start, radius, BARRIERS)
    p, q = np.concatenate([p_goal, p_start]), np.concatenate([q_goal, q_start])
    ends = np.concatenate([p, q, goal[None, :]])
    # shortest distances to the goal over the ends: min-plus relaxation until nothing changes (a path
    # of k legs is found by round k; the graph is small, at most 4 BARRIERS + 1 nodes); each round
    # keeps what it has, each end reaching itself at no length
    direct = np.full(len(ends), np.inf)
    direct[-1] = 0.0
    dist = _via(ends, ends, p, q, direct)
    for _ in range(len(ends)):
        better = _via(ends, ends, p, q, dist)
        if np.array_equal(better, dist):
            break
        dist = better
    return Barriers(p, q, ends, dist)


def _chords(active: Active, eye: np.ndarray, radius: float, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Ends of the chords between the tangent points from ``eye`` of the ``count`` grown convex obstacles
    that cover the widest angles seen from there."""
    scene = active.scene
    r = radius * (1.0 - SHRINK) - 4.0 * active.tol
    ents = np.flatnonzero(active.entity_mask[:-1] & scene.convex[:-1])
    empty = np.zeros((0, 2))
    if not len(ents) or r <= 0.0 or count <= 0:
        return empty, empty
    verts, first, group = _ring_vertices(scene.entity_start[ents], scene.entity_stop[ents])
    rel = scene.vertex[verts] - eye
    dist = np.hypot(rel[:, 0], rel[:, 1])
    # directions measured from each obstacle's first vertex (an obstacle spans less than half a turn)
    base = np.arctan2(rel[first, 1], rel[first, 0])
    turn = np.angle(np.exp(1j * (np.arctan2(rel[:, 1], rel[:, 0]) - base[group])))
    half = np.arcsin(np.minimum(1.0, r / np.maximum(dist, 1e-300)))
    hi, lo = turn + half, turn - half
    top, bottom = np.maximum.reduceat(hi, first), np.minimum.reduceat(lo, first)
    fine = (np.minimum.reduceat(dist, first) > r) & (top - bottom < np.pi - 1e-6)
    ends = []
    for extreme, values in ((top, hi), (bottom, lo)):
        at = np.flatnonzero(values == extreme[group])
        _, once = np.unique(group[at], return_index=True)
        vertex = at[once]  # per obstacle, the vertex whose margin circle the tangent touches
        turn_to = base + extreme
        reach = np.sqrt(np.maximum(dist[vertex] ** 2 - r * r, 0.0))
        ends.append(eye + reach[:, None] * np.column_stack([np.cos(turn_to), np.sin(turn_to)]))
    p, q = ends
    width = np.where(fine & (np.hypot(*(q - p).T) > 0.0), top - bottom, -1.0)
    pick = np.argsort(-width, kind="stable")[:count]
    pick = pick[width[pick] > 0.0]
    return p[pick], q[pick]


def _ring_vertices(begin: np.ndarray, stop: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The vertex ids begin[k]..stop[k] of each entity in a row, where each entity's run starts in that
    row, and the entity each belongs to."""
    group = np.repeat(np.arange(len(begin)), stop - begin)
    first = np.searchsorted(group, np.arange(len(begin)))
    return begin[group] + np.arange(len(group)) - first[group], first, group
