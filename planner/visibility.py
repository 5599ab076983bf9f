"""Ring, node and edge arrays of the configuration space, and the compiled segment test.

Every ring is stored with free space on its left, so a vertex where the ring turns right is a convex
corner of the blocked side: only those (convex obstacle vertices, reflex fence corners) can be turning
points of a shortest path. Edges are grouped in short runs ("chunks") with bounding boxes; a fan of
segments from one node is tested against the chunks whose box overlaps each segment's, nearest first,
then against their edges with orientation tests. Near-degenerate contacts (a
vertex within ``tol`` of the segment, collinear overlaps, an endpoint on an edge) are settled by
shapely's exact predicates instead. Nearby convex obstacles also cast angular shadows that rule out
hidden candidates before any segment is tested. All arrays are read-only once built.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
import shapely
from shapely.geometry import LineString
from shapely.geometry.base import BaseGeometry

from planner.geometry import cross, object_array, ring_arrays
from planner.jit import compiled
from planner.merge import Blocked

CHUNK = 8
SHADOW_CHUNKS = 32  # nearest chunks whose convex obstacles cast shadows at each settled node
SHADOW_EPS = 1e-9  # radians kept clear of a shadow's edges
UNKNOWN, VISIBLE, BLOCKED, DEGENERATE = -1, 0, 1, 2


@dataclass(frozen=True, slots=True)
class Scene:
    """Arrays over the vertices of all rings (one edge per vertex, to its successor).

    Entity ``k < len(entities)`` is blocked region k; entity ``len(entities)`` is the fence region.
    """

    entities: np.ndarray  # object array of blocked regions
    region: BaseGeometry | None
    tree: shapely.STRtree
    vertex: np.ndarray  # (M, 2)
    prev: np.ndarray  # (M, 2) coordinates of the previous vertex of the ring
    next: np.ndarray  # (M, 2) coordinates of the next vertex (edge end)
    next_id: np.ndarray  # (M,) id of the next vertex
    vertex_entity: np.ndarray  # (M,)
    edge_length: np.ndarray  # (M,)
    nodes: np.ndarray  # vertex ids of convex blocked corners
    chunk_start: np.ndarray
    chunk_stop: np.ndarray
    chunk_entity: np.ndarray
    chunk_box: np.ndarray  # (C, 4) minx, miny, maxx, maxy
    chunk_corners: np.ndarray  # (C, CHUNK, 2) the chunk's vertices, the last repeated to fill the row
    chunk_whole: np.ndarray  # (C,) bool: the chunk is a whole convex obstacle (it can cast a shadow envelope)
    chunk_scale: float  # a typical chunk size: the unit of the staged test's ring radii
    entity_start: np.ndarray  # first vertex id of each entity (fence region last)
    entity_stop: np.ndarray
    convex: np.ndarray  # (len(entities) + 1,) bool: a single convex ring (the fence region: False)


def build_scene(blocked: Blocked) -> Scene:
    """Arrays for ``blocked`` (built once per configuration space)."""
    entities = object_array(blocked.entities)
    coords, ring, ring_geom = ring_arrays(entities, free_inside=False)
    if blocked.region is not None and not blocked.region.is_empty:
        rc, rr, _ = ring_arrays(object_array((blocked.region,)), free_inside=True)
        offset = int(ring.max()) + 1 if len(ring) else 0
        coords = np.concatenate([coords, rc])
        ring = np.concatenate([ring, rr + offset])
        ring_geom = np.concatenate([ring_geom, np.full(int(rr.max()) + 1 if len(rr) else 0, len(entities))])
    m = len(coords)
    sizes = np.bincount(ring, minlength=len(ring_geom)) if m else np.zeros(0, dtype=np.intp)
    first = np.cumsum(sizes) - sizes
    local = np.arange(m) - first[ring] if m else np.zeros(0, dtype=np.intp)
    nxt_id = first[ring] + (local + 1) % np.maximum(sizes[ring], 1)
    prev_id = first[ring] + (local - 1) % np.maximum(sizes[ring], 1)
    vertex = coords.reshape(-1, 2)
    nxt = vertex[nxt_id]
    prev = vertex[prev_id]
    vertex_entity = ring_geom[ring] if m else np.zeros(0, dtype=np.intp)
    turn = cross(vertex - prev, nxt - vertex)
    nodes = np.flatnonzero(turn < 0.0)
    # chunks: runs of up to CHUNK consecutive edges of one ring
    if m:
        key = ring * (int(sizes.max()) // CHUNK + 1) + local // CHUNK
        chunk_start = np.flatnonzero(np.append(True, key[1:] != key[:-1]))
        chunk_stop = np.append(chunk_start[1:], m)
        lo = np.minimum(vertex, nxt)
        hi = np.maximum(vertex, nxt)
        box = np.column_stack(
            [
                np.minimum.reduceat(lo[:, 0], chunk_start),
                np.minimum.reduceat(lo[:, 1], chunk_start),
                np.maximum.reduceat(hi[:, 0], chunk_start),
                np.maximum.reduceat(hi[:, 1], chunk_start),
            ]
        )
        scale = float(np.median(np.hypot(box[:, 2] - box[:, 0], box[:, 3] - box[:, 1]))) * 2.0 + 1e-9
    else:
        chunk_start = chunk_stop = np.zeros(0, dtype=np.intp)
        box = np.zeros((0, 4))
        scale = 1.0
    convex = np.append(_convex(turn, ring, vertex_entity, len(entities)), False)
    entity_start = np.searchsorted(vertex_entity, np.arange(len(entities) + 1), side="left")
    entity_stop = np.searchsorted(vertex_entity, np.arange(len(entities) + 1), side="right")
    owner = vertex_entity[chunk_start] if m else np.zeros(0, dtype=np.intp)
    whole = convex[owner] & (entity_stop[owner] - entity_start[owner] == chunk_stop - chunk_start)
    scene = Scene(
        entities=entities,
        region=blocked.region,
        tree=shapely.STRtree(entities),
        vertex=vertex,
        prev=prev,
        next=nxt,
        next_id=nxt_id,
        vertex_entity=vertex_entity,
        edge_length=np.hypot(*(nxt - vertex).T),
        nodes=nodes,
        chunk_start=chunk_start,
        chunk_stop=chunk_stop,
        chunk_entity=vertex_entity[chunk_start],
        chunk_box=box,
        chunk_corners=vertex[np.minimum(chunk_start[:, None] + np.arange(CHUNK), chunk_stop[:, None] - 1)],
        chunk_whole=whole,
        chunk_scale=scale,
        entity_start=entity_start,
        entity_stop=entity_stop,
        convex=convex,
    )
    for item in fields(scene):
        value = getattr(scene, item.name)
        if isinstance(value, np.ndarray):
            value.flags.writeable = False
    return scene


def _convex(turn: np.ndarray, ring: np.ndarray, vertex_entity: np.ndarray, count: int) -> np.ndarray:
    """True for each of ``count`` entities with a single ring that never turns left (no reflex corner)."""
    if not len(turn):
        return np.zeros(count, dtype=bool)
    reflex = np.bincount(vertex_entity, weights=turn > 0.0, minlength=count)[:count]
    first_ring = np.full(count, -1)
    last_ring = np.full(count, -1)
    starts = np.searchsorted(vertex_entity, np.arange(count), side="left")
    stops = np.searchsorted(vertex_entity, np.arange(count), side="right")
    nonempty = stops > starts
    first_ring[nonempty] = ring[starts[nonempty]]
    last_ring[nonempty] = ring[stops[nonempty] - 1]
    return nonempty & (reflex == 0) & (first_ring == last_ring)


@dataclass(frozen=True, slots=True)
class Envelope:
    """The shadows of nearby convex obstacles seen from one node, merged over the angle: between
    consecutive ``breaks`` (as ``pseudo_angle``: -2 for -pi first, 2 for pi last) an end farther than
    ``far`` is hidden."""

    breaks: np.ndarray  # (P + 1,) sorted
    far: np.ndarray  # (P,) inf where no shadow falls


_NO_SHADOW = Envelope(np.array([-2.0, 2.0]), np.array([np.inf]))


def in_envelope(
    envelope: Envelope,
    a: np.ndarray,
    points: np.ndarray,
    dist: np.ndarray | None = None,
    ids: np.ndarray | None = None,
) -> np.ndarray:
    """True for each end (the rows ``points[ids]``, or every row) that ``envelope`` hides from ``a``;
    ``dist`` are their distances from ``a``, measured here when not given."""
    ids = np.arange(len(points)) if ids is None else ids
    measured = _MEASURE if dist is None else dist
    return hidden_ends(envelope.breaks, envelope.far, float(a[0]), float(a[1]), points, ids, measured)


_MEASURE = np.zeros(0)  # ``hidden_ends``'s dist when the ends' distances are to be measured


@compiled
def pseudo_angle(dx, dy):
    """A number in [-2, 2] that grows with the direction of (dx, dy) as atan2 does over [-pi, pi], with
    no trigonometry: dy / (|dx| + |dy|), folded for dx < 0."""
    size = abs(dx) + abs(dy)
    if size == 0.0:
        return 0.0
    p = dy / size
    if dx >= 0.0:
        return p
    return 2.0 - p if dy >= 0.0 else -2.0 - p


@compiled
def hidden_ends(breaks, far, ax, ay, points, ids, dist):
    """``in_envelope`` for the ends points[ids[k]], at distances dist[k] (or, when dist is empty, their
    hypot).

    An end's piece is found by its ``pseudo_angle`` among the breaks (``envelope_pieces`` gives them
    so), which spares an atan2 per end.
    """
    hidden = np.empty(len(ids), dtype=np.bool_)
    last = len(far) - 1
    measure = len(dist) == 0
    for k in range(len(ids)):
        dx, dy = points[ids[k], 0] - ax, points[ids[k], 1] - ay
        piece = min(np.searchsorted(breaks, pseudo_angle(dx, dy), side="right") - 1, last)
        hidden[k] = (math.hypot(dx, dy) if measure else dist[k]) > far[piece]
    return hidden


@compiled
def box_distance(box, ax, ay):
    """The distance of each box (rows minx, miny, maxx, maxy) from (ax, ay)."""
    dist = np.empty(len(box))
    for c in range(len(box)):
        dx = max(box[c, 0] - ax, ax - box[c, 2], 0.0)
        dy = max(box[c, 1] - ay, ay - box[c, 3], 0.0)
        dist[c] = math.sqrt(dx * dx + dy * dy)
    return dist


@dataclass(frozen=True, slots=True)
class Active:
    """The part of a scene one search uses: a subset of the blocked regions plus the fence region."""

    scene: Scene
    entity_mask: np.ndarray  # (len(entities) + 1,) bool, fence region last (always True)
    chunk_start: np.ndarray
    chunk_stop: np.ndarray
    chunk_box: np.ndarray
    chunk_entity: np.ndarray
    chunk_corners: np.ndarray
    chunk_x: np.ndarray  # (CHUNK, C) chunk_corners' x, a column per chunk: reductions over corners run fast
    chunk_y: np.ndarray
    chunk_whole: np.ndarray
    nodes: np.ndarray  # vertex ids
    tol: float  # distance tolerance (metres) below which a contact counts as degenerate

    def chunks_by_distance(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Active chunk indices sorted by the distance of their box from ``a``, and those distances."""
        dist = box_distance(self.chunk_box, float(a[0]), float(a[1]))
        order = np.argsort(dist)  # numpy's sort: several times numba's on a thousand chunks
        return order, dist[order]

    def shadowed(
        self, a: np.ndarray, own: int, chunk_order: np.ndarray, ends: np.ndarray, dist: np.ndarray
    ) -> np.ndarray:
        """True for each end that a nearby convex obstacle hides from ``a`` (so the segment is blocked).

        For a convex obstacle seen from outside, every ray strictly inside its angular extent crosses
        its interior, which lies within the distance of its farthest vertex; an end beyond that, in
        that angular range, is hidden. ``own`` is the entity ``a`` lies on (-1 for none).
        """
        scene = self.scene
        near = np.unique(self.chunk_entity[chunk_order[:SHADOW_CHUNKS]])
        near = near[scene.convex[near] & (near != own)]
        hidden = np.zeros(len(ends), dtype=bool)
        if not len(near) or not len(ends):
            return hidden
        start, stop = scene.entity_start[near], scene.entity_stop[near]
        count = stop - start
        verts = np.repeat(start - np.cumsum(count) + count, count) + np.arange(int(count.sum()))
        rel = scene.vertex[verts] - a
        ang = np.arctan2(rel[:, 1], rel[:, 0])
        first = np.cumsum(count) - count
        group = np.repeat(np.arange(len(near)), count)
        turn = (ang - ang[first][group] + np.pi) % (2 * np.pi) - np.pi
        # the extreme rays of each obstacle's angular extent, as vectors to its extreme vertices
        order = np.argsort(group * 8.0 + turn)
        left = rel[order[first]]
        right = rel[order[first + count - 1]]
        reach = np.hypot(rel[:, 0], rel[:, 1])
        far = np.maximum.reduceat(reach, first) + self.tol
        # an obstacle that a itself touches casts no shadow (its extent is not a proper cone)
        far[np.minimum.reduceat(reach, first) <= self.tol] = np.inf
        rx, ry = ends[:, 0] - a[0], ends[:, 1] - a[1]
        slack = SHADOW_EPS * dist[:, None]
        past_left = np.multiply.outer(ry, left[:, 0]) - np.multiply.outer(rx, left[:, 1])
        before_right = np.multiply.outer(rx, right[:, 1]) - np.multiply.outer(ry, right[:, 0])
        hidden = (
            (past_left > slack * np.hypot(left[:, 0], left[:, 1]))
            & (before_right > slack * np.hypot(right[:, 0], right[:, 1]))
            & (dist[:, None] > far)
        ).any(axis=1)
        return hidden

    def envelope(self, a: np.ndarray, own: int, chunk_order: np.ndarray, chunks: int) -> Envelope:
        """The shadow envelope at ``a`` of the convex obstacles among the ``chunks`` chunks nearest it
        that are one chunk each (``own``, the entity ``a`` lies on, left out): what ``shadowed`` tests,
        for many obstacles at the cost of one look-up per end. Each obstacle's angular extent is narrowed
        by SHADOW_EPS on both sides, so only ends strictly behind it are hidden."""
        breaks, nearest = envelope_pieces(
            self.chunk_x, self.chunk_y, chunk_order[:chunks], self.chunk_whole, self.chunk_entity, own,
            float(a[0]), float(a[1]), self.tol,
        )  # fmt: skip
        return _NO_SHADOW if len(nearest) == 1 and nearest[0] == np.inf else Envelope(breaks, nearest)

    def fan_status(
        self,
        a: np.ndarray,
        a_id: int,
        ends: np.ndarray,
        end_ids: np.ndarray,
        chunk_order: np.ndarray,
        chunk_dist: np.ndarray,
        blocker: np.ndarray | None = None,
    ) -> np.ndarray:
        """VISIBLE, BLOCKED or DEGENERATE for each segment from ``a`` to a row of ``ends``.

        ``a_id`` / ``end_ids`` are the vertex ids of the endpoints (-1 for start and goal), so the
        edges that merely touch them at their own corner are recognised. ``chunk_order`` /
        ``chunk_dist`` are the active chunks sorted by distance from ``a``. Chunks are tested nearest
        first, and a segment's test ends at its first crossing, so the many segments that a nearby
        obstacle blocks never meet the far edges. ``blocker``, if given, receives for each BLOCKED
        segment an entity one of whose edges it crosses.
        """
        scene = self.scene
        status, crossed = _fan(
            float(a[0]), float(a[1]), a_id, ends, end_ids, chunk_order, chunk_dist, self.chunk_box,
            self.chunk_start, self.chunk_stop, scene.vertex, scene.next, scene.next_id, scene.edge_length,
            scene.vertex_entity, self.tol,
        )  # fmt: skip
        if blocker is not None:
            blocker[:] = crossed
        return status

    def exact_visible(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Shapely's exact answer: the segment meets no active blocked interior and stays in the fence."""
        seg = LineString([a, b])
        scene = self.scene
        near = scene.tree.query(seg, predicate="intersects")
        near = near[self.entity_mask[near]]
        if len(near) and np.any(shapely.relate_pattern(seg, scene.entities[near], "T********")):
            return False
        return scene.region is None or bool(scene.region.covers(seg))


@compiled
def _fan(ax, ay, a_id, ends, end_ids, chunk_order, chunk_dist, box, chunk_start, chunk_stop, vertex, nxt,
         next_id, edge_length, vertex_entity, tol):  # fmt: skip
    """``Active.fan_status``'s statuses and blockers, one segment at a time: the chunks in order of
    distance, as far as the segment reaches; a chunk whose box meets the segment's (grown by ``tol``) has
    its edges tested, and the first proper crossing ends the segment's scan."""
    status = np.full(len(ends), VISIBLE, dtype=np.int8)
    crossed = np.full(len(ends), -1, dtype=np.intp)
    for i in range(len(ends)):
        bx, by = ends[i, 0], ends[i, 1]
        b_id = end_ids[i]
        dx, dy = bx - ax, by - ay
        dd = dx * dx + dy * dy
        length = math.sqrt(dd)
        band = tol * length
        lead = tol / max(length, tol)
        x0, x1, y0, y1 = min(ax, bx) - tol, max(ax, bx) + tol, min(ay, by) - tol, max(ay, by) + tol
        for j in range(len(chunk_order)):
            if chunk_dist[j] > length + tol or status[i] == BLOCKED:
                break
            c = chunk_order[j]
            if box[c, 0] > x1 or box[c, 1] > y1 or box[c, 2] < x0 or box[c, 3] < y0:
                continue
            for e in range(chunk_start[c], chunk_stop[c]):
                px, py, qx, qy = vertex[e, 0], vertex[e, 1], nxt[e, 0], nxt[e, 1]
                o1 = dx * (py - ay) - dy * (px - ax)
                o2 = dx * (qy - ay) - dy * (qx - ax)
                lo12, hi12 = min(o1, o2), max(o1, o2)
                if lo12 > band or hi12 < -band:
                    continue
                ux, uy = qx - px, qy - py
                o3 = ux * (ay - py) - uy * (ax - px)
                o4 = ux * (by - py) - uy * (bx - px)
                lo34, hi34 = min(o3, o4), max(o3, o4)
                etol = tol * edge_length[e]
                if lo34 > etol or hi34 < -etol:
                    continue
                if lo12 < -band and hi12 > band and lo34 < -etol and hi34 > etol:
                    status[i] = BLOCKED
                    crossed[i] = vertex_entity[e]
                    break
                own = e in (a_id, b_id) or next_id[e] in (a_id, b_id)  # an edge at the segment's own corner
                if status[i] == DEGENERATE or own:
                    continue
                if abs(o1) <= band and abs(o2) <= band:  # collinear: degenerate only where they overlap
                    tp = ((px - ax) * dx + (py - ay) * dy) / dd
                    tq = ((qx - ax) * dx + (qy - ay) * dy) / dd
                    if not (max(tp, tq) > lead and min(tp, tq) < 1.0 - lead):
                        continue
                status[i] = DEGENERATE
    return status, crossed


@compiled
def envelope_pieces(chunk_x, chunk_y, near, whole, entity, own, ax, ay, tol):
    """``Active.envelope``'s breaks and nearest reach over the pieces, for the chunks ``near`` (columns of
    chunk_x / chunk_y) that are ``whole`` convex obstacles other than entity ``own``, seen from (ax, ay)."""
    count = len(near)
    lo = np.empty(2 * count)
    hi = np.empty(2 * count)
    far = np.empty(2 * count)
    m = 0
    for j in range(count):
        c = near[j]
        if not whole[c] or entity[c] == own:
            continue
        fx, fy = chunk_x[0, c] - ax, chunk_y[0, c] - ay
        # the corners seen furthest clockwise and anticlockwise: a convex obstacle not holding (ax, ay)
        # spans less than half a turn, so a cross product orders any two of its corners
        lo_x, lo_y, hi_x, hi_y = fx, fy, fx, fy
        most, least = 0.0, np.inf
        for k in range(chunk_x.shape[0]):
            rx, ry = chunk_x[k, c] - ax, chunk_y[k, c] - ay
            if lo_x * ry - lo_y * rx < 0.0:
                lo_x, lo_y = rx, ry
            if hi_x * ry - hi_y * rx > 0.0:
                hi_x, hi_y = rx, ry
            reach = rx * rx + ry * ry
            most, least = max(most, reach), min(least, reach)
        t_lo = min(math.atan2(fx * lo_y - fy * lo_x, fx * lo_x + fy * lo_y), 0.0)
        t_hi = max(math.atan2(fx * hi_y - fy * hi_x, fx * hi_x + fy * hi_y), 0.0)
        base = math.atan2(fy, fx)
        low, high = base + t_lo + SHADOW_EPS, base + t_hi - SHADOW_EPS
        # an obstacle that a itself touches casts no shadow (its extent is not a proper cone)
        if not (high > low and least > tol * tol):
            continue
        # to [-pi, pi), splitting the extents that wrap round
        shift = math.floor((low + math.pi) / (2 * math.pi)) * (2 * math.pi)
        low, high = low - shift, high - shift
        lo[m], hi[m], far[m] = low, min(high, math.pi), math.sqrt(most) + tol
        m += 1
        if high > math.pi:
            lo[m], hi[m], far[m] = -math.pi, high - 2 * math.pi, far[m - 1]
            m += 1
    breaks = np.empty(2 * m + 2)
    breaks[0], breaks[1] = -math.pi, math.pi
    breaks[2 : m + 2] = lo[:m]
    breaks[m + 2 :] = hi[:m]
    breaks.sort()
    # an extent covers the pieces between the breaks from its lo to its hi; each piece takes the
    # nearest obstacle's reach among those covering it
    nearest = np.full(2 * m + 1, np.inf)
    first = np.searchsorted(breaks, lo[:m])
    last = np.searchsorted(breaks, hi[:m])
    for j in range(m):
        for piece in range(first[j], last[j]):
            nearest[piece] = min(nearest[piece], far[j])
    # the breaks as pseudo-angles, for ``hidden_ends``: the two orders can differ only within rounding of
    # a break, well inside the SHADOW_EPS that every shadow keeps clear of its edges
    marks = np.empty(len(breaks))
    for j in range(len(breaks)):  # ascending, as the breaks are (rounding may not undo that)
        marks[j] = pseudo_angle(math.cos(breaks[j]), math.sin(breaks[j]))
        if j > 0:
            marks[j] = max(marks[j], marks[j - 1])
    marks[0], marks[-1] = -2.0, 2.0  # the breaks at -pi and pi
    return marks, nearest


def activate(scene: Scene, entity_mask: np.ndarray, tol: float) -> Active:
    """The arrays of ``scene`` restricted to the entities in ``entity_mask`` (the fence always in)."""
    chunks = np.flatnonzero(entity_mask[scene.chunk_entity]) if len(scene.chunk_entity) else np.zeros(0, int)
    nodes = scene.nodes[entity_mask[scene.vertex_entity[scene.nodes]]] if len(scene.nodes) else scene.nodes
    corners = scene.chunk_corners[chunks]
    return Active(
        scene=scene,
        entity_mask=entity_mask,
        chunk_start=scene.chunk_start[chunks],
        chunk_stop=scene.chunk_stop[chunks],
        chunk_box=scene.chunk_box[chunks],
        chunk_entity=scene.chunk_entity[chunks],
        chunk_corners=corners,
        chunk_x=np.ascontiguousarray(corners[..., 0].T),
        chunk_y=np.ascontiguousarray(corners[..., 1].T),
        chunk_whole=scene.chunk_whole[chunks],
        nodes=nodes,
        tol=tol,
    )
