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


def _point_segment(px: np.ndarray, py: np.ndarray, ax, ay, bx, by) -> np.ndarray:
    """Distance from points (px, py) to segments (a, b), all broadcast."""
    ux, uy = bx - ax, by - ay
    uu = ux * ux + uy * uy
    t = np.clip(((px - ax) * ux + (py - ay) * uy) / np.where(uu > 0.0, uu, 1.0), 0.0, 1.0)
    return np.hypot(px - (ax + t * ux), py - (ay + t * uy))


@compiled
def segment_distance(a, b, p, q):
    """Distance between segments a[k]-b[k] and p[k]-q[k]: 0 where they cross, else the least distance of
    an end of one from the other."""
    out = np.empty(len(a))
    for k in range(len(a)):
        ax, ay, bx, by = a[k, 0], a[k, 1], b[k, 0], b[k, 1]
        px, py, qx, qy = p[k, 0], p[k, 1], q[k, 0], q[k, 1]
        ux, uy, vx, vy = bx - ax, by - ay, qx - px, qy - py
        o1 = ux * (py - ay) - uy * (px - ax)
        o2 = ux * (qy - ay) - uy * (qx - ax)
        o3 = vx * (ay - py) - vy * (ax - px)
        o4 = vx * (by - py) - vy * (bx - px)
        out[k] = 0.0 if o1 * o2 < 0.0 and o3 * o4 < 0.0 else math.inf
        for end in range(4 if out[k] > 0.0 else 0):
            x, y, sx, sy, dx, dy = (ax, ay, px, py, vx, vy) if end < 2 else (px, py, ax, ay, ux, uy)
            if end % 2:
                x, y = (bx, by) if end == 1 else (qx, qy)
            dd = dx * dx + dy * dy
            t = min(max(((x - sx) * dx + (y - sy) * dy) / (dd if dd > 0.0 else 1.0), 0.0), 1.0)
            out[k] = min(out[k], math.hypot(x - (sx + t * dx), y - (sy + t * dy)))
    return out


def _circle_hits(c: np.ndarray, r: float, pts: np.ndarray) -> np.ndarray:
    """Directions from c where the circle (c, r) meets the circles of radius r round ``pts``."""
    rel = pts - c
    dist = np.hypot(rel[:, 0], rel[:, 1])
    near = (dist <= 2.0 * r) & (dist > 0.0)
    base = np.arctan2(rel[near, 1], rel[near, 0])
    half = np.arccos(np.clip(dist[near] / (2.0 * r), -1.0, 1.0))
    return np.concatenate([base - half, base + half])


def _line_hits(c: np.ndarray, r: float, p: np.ndarray, q: np.ndarray, offset: float) -> np.ndarray:
    """Directions from c where the circle (c, r) meets the lines through p-q moved by +-offset."""
    u = q - p
    length = np.hypot(u[:, 0], u[:, 1])
    m = np.column_stack([-u[:, 1], u[:, 0]]) / np.where(length > 0.0, length, 1.0)[:, None]
    h = np.einsum("ij,ij->i", m, c - p)
    base = np.arctan2(m[:, 1], m[:, 0])
    out = []
    for side in (offset, -offset):
        cos = (side - h) / r
        ok = np.abs(cos) <= 1.0
        half = np.arccos(cos[ok])
        out += [base[ok] - half, base[ok] + half]
    return np.concatenate(out)


def _seal_hits(
    c: np.ndarray, r: float, seals: np.ndarray, pairs: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Directions from c where the circle (c, r) crosses a seal segment, and the seal's entity pair."""
    if not len(seals):
        return np.zeros(0), np.zeros((0, 2), dtype=np.intp)
    a, b = seals[:, 0], seals[:, 1]
    u = b - a
    f = a - c
    qa = np.einsum("ij,ij->i", u, u)
    qb = 2.0 * np.einsum("ij,ij->i", f, u)
    qc = np.einsum("ij,ij->i", f, f) - r * r
    disc = qb * qb - 4.0 * qa * qc
    ok = (disc >= 0.0) & (qa > 0.0)
    out, owners = [], []
    for sign in (-1.0, 1.0):
        t = (-qb[ok] + sign * np.sqrt(disc[ok])) / (2.0 * qa[ok])
        inside = (t >= 0.0) & (t <= 1.0)
        pt = a[ok][inside] + t[inside, None] * u[ok][inside] - c
        out.append(np.arctan2(pt[:, 1], pt[:, 0]))
        owners.append(pairs[ok][inside])
    return np.concatenate(out), np.concatenate(owners)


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
    cuts = [_circle_hits(c, r, np.concatenate([p, q])), _line_hits(c, r, p, q, r)]
    barrier, barrier_entities = _seal_hits(c, r, seal_segments, seal_entities)
    angles = np.concatenate([*cuts, barrier])
    prog = (theta_in - angles + np.pi) % (2.0 * np.pi) - np.pi
    prog = np.unique(np.concatenate([[0.0, phi], prog[(prog > 0.0) & (prog < phi)]]))
    bars = (theta_in - barrier + np.pi) % (2.0 * np.pi) - np.pi
    mids = (prog[:-1] + prog[1:]) / 2.0
    theta = theta_in - mids
    pts = c + r * np.column_stack([np.cos(theta), np.sin(theta)])
    dist = _point_segment(
        pts[:, None, 0], pts[:, None, 1], p[None, :, 0], p[None, :, 1], q[None, :, 0], q[None, :, 1]
    )
    return ArcParts(prog, dist < r - tol, entity, bars, barrier_entities)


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
    centre: np.ndarray, r: float, start_angle: float, sweep: float, max_step: float
) -> np.ndarray:
    """Vertices of the tangent chain round an arc: tangent lines at evenly spaced normals from
    ``start_angle`` over ``sweep`` (signed radians) meet at radius r / cos(step / 2).

    The chain never cuts inside the arc; no vertex is farther than r / cos(max_step / 2) from the centre.
    """
    if abs(sweep) <= ANGLE_TOL:
        return np.zeros((0, 2))
    k = max(1, math.ceil(abs(sweep) / max_step - 1e-12))
    step = sweep / k
    theta = start_angle + (np.arange(k) + 0.5) * step
    radius = r / math.cos(step / 2.0)
    return centre + radius * np.column_stack([np.cos(theta), np.sin(theta)])


def max_step(r: float, corner_error: float) -> float:
    """The largest angle one circumscribing vertex may cover so it lies within ``corner_error`` of the arc."""
    return min(MAX_STEP, 2.0 * math.acos(r / (r + corner_error)))
