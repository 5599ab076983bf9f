"""A lower bound of the distance to the goal that sees the obstacles nearest the goal: chords as barriers.

A path keeping the margin never enters an obstacle grown by the margin, so it never crosses the chord
between the two points where the tangents from the goal touch a convex grown obstacle. The shortest way
from a point x to the goal in the plane less that one chord is |x - goal| when the segment misses the
chord, else round one of its ends: min over the ends e of |x - e| + |e - goal|. That distance is a lower
bound of the true one and, being the geodesic distance of a larger free space, it changes along any
path by no more than the path's length; so is the largest of several such bounds, which makes it a
consistent A* heuristic (exact search, every state settled at its first arrival). The barriers are the
convex obstacles that cover the widest angles seen from the goal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.visibility import Active

BARRIERS = 8  # convex obstacles per search whose chords bound the distance to the goal
SHRINK = 1e-6  # the chords' margin shrunk by this share (and the tolerance): inside the grown obstacle


@dataclass(frozen=True, slots=True)
class Barriers:
    """Chord ends p, q (K, 2) and their distances to the goal."""

    goal: np.ndarray
    p: np.ndarray
    q: np.ndarray
    p_goal: np.ndarray
    q_goal: np.ndarray

    def bound(self, x: np.ndarray) -> np.ndarray:
        """For each row of x: a lower bound of the shortest path from there to the goal."""
        gx, gy = float(self.goal[0]), float(self.goal[1])
        direct = np.hypot(x[:, 0] - gx, x[:, 1] - gy)
        if not len(self.p):
            return direct
        px, py, qx, qy = self.p[:, 0], self.p[:, 1], self.q[:, 0], self.q[:, 1]
        xx, xy = x[:, 0, None], x[:, 1, None]
        # segment x-goal against chord p-q: a proper crossing only (touching changes nothing)
        ux, uy = gx - xx, gy - xy
        o1 = ux * (py - xy) - uy * (px - xx)
        o2 = ux * (qy - xy) - uy * (qx - xx)
        vx, vy = qx - px, qy - py
        o3 = vx * (xy - py) - vy * (xx - px)
        o4 = vx * (gy - py) - vy * (gx - px)
        crossing = (o1 * o2 < 0.0) & (o3 * o4 < 0.0)
        via_p = np.hypot(xx - px, xy - py) + self.p_goal
        around = np.minimum(via_p, np.hypot(xx - qx, xy - qy) + self.q_goal)
        return np.maximum(direct, np.where(crossing, around, 0.0).max(axis=1))


def goal_barriers(active: Active, goal: np.ndarray, radius: float, count: int = BARRIERS) -> Barriers:
    """The chords of the ``count`` active convex obstacles (grown by ``radius``) widest seen from the goal."""
    scene = active.scene
    r = radius * (1.0 - SHRINK) - 4.0 * active.tol
    ents = np.flatnonzero(active.entity_mask[:-1] & scene.convex[:-1])
    empty = np.zeros((0, 2))
    if not len(ents) or r <= 0.0:
        return Barriers(goal, empty, empty, np.zeros(0), np.zeros(0))
    start, stop = scene.entity_start[ents], scene.entity_stop[ents]
    counts = stop - start
    verts = np.repeat(start - np.cumsum(counts) + counts, counts) + np.arange(int(counts.sum()))
    rel = scene.vertex[verts] - goal
    dist = np.hypot(rel[:, 0], rel[:, 1])
    first = np.cumsum(counts) - counts
    group = np.repeat(np.arange(len(ents)), counts)
    base = np.arctan2(rel[:, 1], rel[:, 0])[first]
    turn = (np.arctan2(rel[:, 1], rel[:, 0]) - base[group] + np.pi) % (2.0 * np.pi) - np.pi
    half = np.arcsin(np.minimum(1.0, r / np.maximum(dist, 1e-300)))
    hi, lo = turn + half, turn - half
    top, bottom = np.maximum.reduceat(hi, first), np.minimum.reduceat(lo, first)
    width = top - bottom
    fine = (np.minimum.reduceat(dist, first) > r) & (width < np.pi - 1e-6)
    pick = np.flatnonzero(fine)
    pick = pick[np.argsort(-width[pick], kind="stable")[:count]]
    ends = []
    for extreme, values in ((top, hi), (bottom, lo)):
        at = np.flatnonzero(values == extreme[group])
        _, once = np.unique(group[at], return_index=True)
        vertex = at[once][pick]  # the vertex whose margin circle the tangent touches
        angle = base[pick] + extreme[pick]
        reach = np.sqrt(np.maximum(dist[vertex] ** 2 - r * r, 0.0))
        ends.append((goal + reach[:, None] * np.column_stack([np.cos(angle), np.sin(angle)]), reach))
    (p, p_goal), (q, q_goal) = ends
    return Barriers(goal, p, q, p_goal, q_goal)
