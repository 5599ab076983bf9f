"""Exact clearance: the corners of the grown obstacles as circular arcs of radius ``margin``.

Growing an obstacle by ``margin`` (the Minkowski sum with a disc) moves every edge out by ``margin`` and
puts an arc of radius ``margin`` round every convex corner; a shortest path that keeps the margin is made
of straight tangents between those arcs (and the start and the goal) and of pieces of the arcs. Each
corner stays one node: a path meets its arc at one angle and leaves it at a later one.

Angles on an arc are measured as *progress*: the angle the outward normal has turned since the arc's
beginning in the direction of travel. Travelling with the ring (sense +1, clockwise round the obstacle:
free space is on the ring's left) the normal turns from the incoming edge's normal ``n_in`` clockwise to
the outgoing edge's ``n_out``; against it (sense -1) from ``n_out`` counter-clockwise to ``n_in``. Both
run over [0, phi], phi being the corner's turn. Free intervals are kept in sense +1 progress.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from planner.geometry import cross
from planner.jit import compiled

ANGLE_TOL = 1e-9  # radians: a tangent this far outside its arc still touches it
MAX_STEP = math.pi / 2.0  # largest angle one circumscribing vertex covers


@dataclass(frozen=True, slots=True)
class Seals:
    """Segments across the points where two grown obstacles (or one and the grown fence) only touch.

    A path that keeps exactly the margin could slip through such a point; crossing a seal is forbidden,
    so a gap exactly 2 x margin wide is closed, as it is for the polygonal inflation.
    """

    segments: np.ndarray  # (S, 2, 2)
    entities: np.ndarray  # (S, 2) scene entity of each end (the fence region is len(entities))


def corner_frame(scene_vertex: np.ndarray, prev: np.ndarray, nxt: np.ndarray) -> tuple[np.ndarray, ...]:
    """Unit normals (towards free space) of the edges into and out of each corner, and its turn phi."""
    e_in = scene_vertex - prev
    e_out = nxt - scene_vertex
    n_in = np.column_stack([-e_in[:, 1], e_in[:, 0]]) / np.hypot(e_in[:, 0], e_in[:, 1])[:, None]
    n_out = np.column_stack([-e_out[:, 1], e_out[:, 0]]) / np.hypot(e_out[:, 0], e_out[:, 1])[:, None]
    phi = np.arctan2(cross(n_out, n_in), np.einsum("ij,ij->i", n_in, n_out))
    return n_in, n_out, phi


def normal_angle(theta_in: float, theta_out: float, sense: int, p: float) -> float:
    """The direction (radians) of the normal at progress ``p`` of an arc."""
    return theta_in - p if sense > 0 else theta_out + p


@compiled
def segment_distance(a, b, p, q):
    """Distance between segments a[k]-b[k] and p[k]-q[k]: 0 where they cross, else ``ends_apart``."""
    out = np.empty(len(a))
    for k in range(len(a)):
        ax, ay, bx, by = a[k, 0], a[k, 1], b[k, 0], b[k, 1]
        px, py, qx, qy = p[k, 0], p[k, 1], q[k, 0], q[k, 1]
        ux, uy, vx, vy = bx - ax, by - ay, qx - px, qy - py
        o1 = ux * (py - ay) - uy * (px - ax)
        o2 = ux * (qy - ay) - uy * (qx - ax)
        o3 = vx * (ay - py) - vy * (ax - px)
        o4 = vx * (by - py) - vy * (bx - px)
        crossing = o1 * o2 < 0.0 and o3 * o4 < 0.0
        out[k] = 0.0 if crossing else ends_apart(ax, ay, bx, by, px, py, qx, qy, -math.inf)
    return out


@compiled
def ends_apart(ax, ay, bx, by, px, py, qx, qy, limit):
    """The least distance of an end of segment a-b from segment p-q, or of an end of p-q from a-b (the
    segments' distance, if they do not cross), or the first of those found below ``limit``."""
    ux, uy, vx, vy = bx - ax, by - ay, qx - px, qy - py
    least = math.inf
    for end in range(4):
        x, y, sx, sy, dx, dy = (ax, ay, px, py, vx, vy) if end < 2 else (px, py, ax, ay, ux, uy)
        if end % 2:
            x, y = (bx, by) if end == 1 else (qx, qy)
        least = min(least, _point_segment(x, y, sx, sy, dx, dy))
        if least < limit:
            break
    return least


@compiled
def _point_segment(x, y, sx, sy, dx, dy):
    """The distance of point (x, y) from the segment from (sx, sy) along (dx, dy)."""
    dd = dx * dx + dy * dy
    t = min(max(((x - sx) * dx + (y - sy) * dy) / (dd if dd > 0.0 else 1.0), 0.0), 1.0)
    return math.hypot(x - (sx + t * dx), y - (sy + t * dy))


@dataclass(frozen=True, slots=True)
class ArcParts:
    """A corner's arc cut where its clearance from a nearby edge or a seal changes.

    ``cuts`` are the sense +1 progress values from 0 to phi; ``blocked[i, j]`` says piece i (between
    cuts i and i + 1) comes closer than the margin to nearby edge j; ``barriers`` are the progress
    values where a seal crosses the arc, with the two entities each seal joins.
    """

    cuts: np.ndarray
    blocked: np.ndarray
    edge_entity: np.ndarray
    barriers: np.ndarray
    barrier_entities: np.ndarray

    def free(self, entity_mask: np.ndarray) -> np.ndarray:
        """The free parts (k, 2) of the arc among the entities in ``entity_mask``."""
        cuts = self.cuts
        if len(cuts) < 2:
            return np.zeros((1, 2))
        ok = ~(self.blocked & entity_mask[self.edge_entity][None, :]).any(axis=1)
        bars = (
            self.barriers[entity_mask[self.barrier_entities].all(axis=1)]
            if len(self.barriers)
            else self.barriers
        )
        intervals: list[list[float]] = []
        for lo, hi, free in zip(cuts[:-1], cuts[1:], ok, strict=True):
            if not free:
                continue
            if intervals and intervals[-1][1] == lo and not np.any(np.abs(bars - lo) <= ANGLE_TOL):
                intervals[-1][1] = hi
            else:
                intervals.append([lo, hi])
        return np.asarray(intervals, dtype=float).reshape(-1, 2)


def free_arc(phi: float) -> ArcParts:
    """The parts of an arc of turn ``phi`` that nothing comes near: one free piece."""
    return ArcParts(
        np.array([0.0, phi]), np.zeros((1, 0), dtype=bool), np.zeros(0, dtype=np.intp), np.zeros(0),
        np.zeros((0, 2), dtype=np.intp),
    )  # fmt: skip


def arc_parts(
    c: np.ndarray,
    theta_in: float,
    phi: float,
    r: float,
    edges: tuple[np.ndarray, np.ndarray, np.ndarray],
    seals: tuple[np.ndarray, np.ndarray],
    tol: float,
) -> ArcParts:
    """A corner's arc cut by the ``edges`` (ends p, q and entity) near it, other than its own two, and
    by the ``seals`` (segments and their entity pairs) near it."""
    p, q, entity = edges
    seal_segments, seal_entities = seals
    prog, blocked, bars, crossed = _arc_cuts(c[0], c[1], theta_in, phi, r, p, q, seal_segments, tol)
    return ArcParts(prog, blocked, entity, bars, seal_entities[crossed])


@compiled
def _arc_cuts(cx, cy, theta_in, phi, r, p, q, seals, tol):
    """The progress values (sorted, from 0 to phi) where the arc of radius r round (cx, cy), normals
    from theta_in over phi, meets the margin of an edge p[j]-q[j] (the circles round its ends, the lines
    beside it) or crosses a seal; per piece between them whether its middle comes closer than r - tol
    to each edge; and the progress of each seal crossing with that seal's row."""
    count = len(p)
    angles = np.empty(8 * count)
    m = 0
    for end in range(2 * count):  # where the circles of radius r round the edges' ends meet the arc's
        x, y = (p[end, 0], p[end, 1]) if end < count else (q[end - count, 0], q[end - count, 1])
        dist = math.hypot(x - cx, y - cy)
        if dist <= 2.0 * r and dist > 0.0:
            base = math.atan2(y - cy, x - cx)
            half = math.acos(min(max(dist / (2.0 * r), -1.0), 1.0))
            angles[m], angles[m + 1] = base - half, base + half
            m += 2
    for j in range(count):  # where the lines beside each edge, r either side, meet it
        ux, uy = q[j, 0] - p[j, 0], q[j, 1] - p[j, 1]
        length = math.hypot(ux, uy)
        length = length if length > 0.0 else 1.0
        mx, my = -uy / length, ux / length
        h = mx * (cx - p[j, 0]) + my * (cy - p[j, 1])
        base = math.atan2(my, mx)
        for side in (r, -r):
            cos = (side - h) / r
            if abs(cos) <= 1.0:
                half = math.acos(cos)
                angles[m], angles[m + 1] = base - half, base + half
                m += 2
    bars = np.empty(2 * len(seals))
    crossed = np.empty(2 * len(seals), np.intp)
    b = 0
    for sign in (-1.0, 1.0):  # where the circle crosses a seal segment
        for k in range(len(seals)):
            ax, ay = seals[k, 0, 0], seals[k, 0, 1]
            ux, uy = seals[k, 1, 0] - ax, seals[k, 1, 1] - ay
            fx, fy = ax - cx, ay - cy
            qa = ux * ux + uy * uy
            qb = 2.0 * (fx * ux + fy * uy)
            disc = qb * qb - 4.0 * qa * (fx * fx + fy * fy - r * r)
            if disc >= 0.0 and qa > 0.0:
                t = (-qb + sign * math.sqrt(disc)) / (2.0 * qa)
                if t >= 0.0 and t <= 1.0:
                    bars[b] = (theta_in - math.atan2(ay + t * uy - cy, ax + t * ux - cx) + math.pi) % (
                        2.0 * math.pi
                    ) - math.pi
                    crossed[b] = k
                    b += 1
    prog = np.empty(m + b + 2)
    prog[0], prog[1] = 0.0, phi
    k = 2
    for i in range(m + b):
        x = (theta_in - angles[i] + math.pi) % (2.0 * math.pi) - math.pi if i < m else bars[i - m]
        if x > 0.0 and x < phi:
            prog[k] = x
            k += 1
    prog = np.unique(prog[:k])
    blocked = np.empty((len(prog) - 1, count), np.bool_)
    for i in range(len(prog) - 1):  # each piece's middle against each edge
        theta = theta_in - (prog[i] + prog[i + 1]) / 2.0
        x, y = cx + r * math.cos(theta), cy + r * math.sin(theta)
        for j in range(count):
            gap = _point_segment(x, y, p[j, 0], p[j, 1], q[j, 0] - p[j, 0], q[j, 1] - p[j, 1])
            blocked[i, j] = gap < r - tol
    return prog, blocked, bars[:b], crossed[:b]


def build_seals(scene_vertex: np.ndarray, nxt: np.ndarray, next_id: np.ndarray, vertex_entity: np.ndarray,
                convex: np.ndarray, reach: float, tol: float,
                pairs: tuple[np.ndarray, np.ndarray]) -> Seals:  # fmt: skip
    """Seals between the edges (vertex[k] -> nxt[k]) that lie exactly ``reach`` apart, among the edge
    ``pairs`` (i, j) given: a superset of those within ``reach`` + 2 ``tol`` (``edge_pairs``).

    Every point of such a seal is within reach / 2 of one of its edges, so it only ever blocks the one
    point where the two grown edges touch. Edges closer than ``reach - 4 tol`` need none: the clearance
    test itself closes the gap; nor do two edges of one convex entity (free space never lies between).
    """
    none = Seals(np.zeros((0, 2, 2)), np.zeros((0, 2), dtype=np.intp))
    i, j = pairs
    grow = reach + 2.0 * tol
    ei, ej = vertex_entity[i], vertex_entity[j]
    keep = (i < j) & (next_id[i] != j) & (next_id[j] != i) & ~((ei == ej) & convex[ei])
    i, j = i[keep], j[keep]
    dist = segment_distance(scene_vertex[i], nxt[i], scene_vertex[j], nxt[j])
    keep = (dist >= reach - 4.0 * tol) & (dist <= grow)
    i, j = i[keep], j[keep]
    if not len(i):
        return none
    edges = shapely.linestrings(np.stack([scene_vertex, nxt], axis=1)[np.concatenate([i, j])])
    lines = shapely.shortest_line(edges[: len(i)], edges[len(i) :])
    coords = shapely.get_coordinates(lines).reshape(-1, 2, 2)
    return Seals(coords, np.column_stack([vertex_entity[i], vertex_entity[j]]).astype(np.intp))


@compiled
def edge_pairs(box_pairs, run_start, run_stop, lo, hi, grow):
    """The edge pairs (i, j), i < j, whose boxes (corners ``lo``, ``hi`` per edge) come within ``grow``
    of each other in both axes, from the pairs (a, b), a <= b, of runs of consecutive edges
    (run_start[a] to run_stop[a]) whose boxes do: one box per run to index instead of one per edge."""
    a, b = box_pairs
    size = 0
    for k in range(len(a)):
        size += (run_stop[a[k]] - run_start[a[k]]) * (run_stop[b[k]] - run_start[b[k]])
    first = np.empty(size, np.intp)
    second = np.empty(size, np.intp)
    m = 0
    for k in range(len(a)):
        for i in range(run_start[a[k]], run_stop[a[k]]):
            for j in range(max(run_start[b[k]], i + 1), run_stop[b[k]]):
                near = lo[j, 0] <= hi[i, 0] + grow and lo[j, 1] <= hi[i, 1] + grow
                if near and lo[i, 0] <= hi[j, 0] + grow and lo[i, 1] <= hi[j, 1] + grow:
                    first[m], second[m] = i, j
                    m += 1
    return first[:m], second[:m]


def circumscribe(
    centres: np.ndarray, r: float, start_angles: list[float], sweeps: list[float], max_steps: list[float]
) -> tuple[np.ndarray, np.ndarray]:
    """Vertices of the tangent chains round arcs (centres[i], radius r, normals from start_angles[i] over
    sweeps[i], signed radians), in order, and the arc each belongs to: tangent lines at evenly spaced
    normals meet at radius r / cos(step / 2), with steps of at most max_steps[i].

    A chain never cuts inside its arc; no vertex is farther than r / cos(max_step / 2) from the centre. An
    arc of (nearly) no sweep has no vertex.
    """
    counts = [
        0 if abs(sweep) <= ANGLE_TOL else max(1, math.ceil(abs(sweep) / most - 1e-12))
        for sweep, most in zip(sweeps, max_steps, strict=True)
    ]
    steps = np.array([sweep / k if k else 0.0 for sweep, k in zip(sweeps, counts, strict=True)])
    radius = np.array([r / math.cos(step / 2.0) for step in steps.tolist()])
    owner = np.repeat(np.arange(len(counts)), counts)
    local = np.arange(len(owner)) - np.repeat(np.cumsum(counts) - counts, counts)
    theta = np.asarray(start_angles, dtype=float)[owner] + (local + 0.5) * steps[owner]
    chains = centres[owner] + radius[owner, None] * np.column_stack([np.cos(theta), np.sin(theta)])
    return chains.reshape(-1, 2), owner


def max_step(r: float, corner_error: float) -> float:
    """The largest angle one circumscribing vertex may cover so it lies within ``corner_error`` of the arc."""
    return min(MAX_STEP, 2.0 * math.acos(r / (r + corner_error)))
