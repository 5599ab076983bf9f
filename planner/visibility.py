"""Ring, node and edge arrays of the configuration space, and the vectorised segment test.

Every ring is stored with free space on its left, so a vertex where the ring turns right is a convex
corner of the blocked side: only those (convex obstacle vertices, reflex fence corners) can be turning
points of a shortest path. Edges are grouped in short runs ("chunks") with bounding boxes; a segment is
tested against the chunks whose box its line meets, then against their edges with exact-sign
orientation tests. Near-degenerate contacts (a vertex within ``tol`` of the segment, collinear
overlaps, an endpoint on an edge) are settled by shapely's exact predicates instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString
from shapely.geometry.base import BaseGeometry

from planner.merge import Blocked, oriented_rings

CHUNK = 8
VISIBLE, BLOCKED, DEGENERATE = 0, 1, 2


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
    vertex_entity: np.ndarray  # (M,)
    edge_length: np.ndarray  # (M,)
    nodes: np.ndarray  # vertex ids of convex blocked corners
    chunk_start: np.ndarray
    chunk_stop: np.ndarray
    chunk_entity: np.ndarray
    chunk_box: np.ndarray  # (C, 4) minx, miny, maxx, maxy


def build_scene(blocked: Blocked) -> Scene:
    """Arrays for ``blocked`` (built once per configuration space)."""
    rings: list[np.ndarray] = []
    ring_entity: list[int] = []
    for k, geom in enumerate(blocked.entities):
        for ring in oriented_rings(geom, free_inside=False):
            rings.append(ring)
            ring_entity.append(k)
    if blocked.region is not None and not blocked.region.is_empty:
        for ring in oriented_rings(blocked.region, free_inside=True):
            rings.append(ring)
            ring_entity.append(len(blocked.entities))
    if rings:
        vertex = np.concatenate(rings)
        prev = np.concatenate([np.roll(r, 1, axis=0) for r in rings])
        nxt = np.concatenate([np.roll(r, -1, axis=0) for r in rings])
        sizes = np.array([len(r) for r in rings])
        vertex_entity = np.repeat(np.array(ring_entity), sizes)
    else:
        vertex = prev = nxt = np.zeros((0, 2))
        sizes = np.zeros(0, dtype=int)
        vertex_entity = np.zeros(0, dtype=int)
    turn = _cross(vertex - prev, nxt - vertex)
    nodes = np.flatnonzero(turn < 0.0)
    # chunks: runs of up to CHUNK consecutive edges of one ring
    starts, stops = [], []
    offset = 0
    for size in sizes:
        for s in range(0, int(size), CHUNK):
            starts.append(offset + s)
            stops.append(offset + min(s + CHUNK, int(size)))
        offset += int(size)
    chunk_start = np.array(starts, dtype=np.intp)
    chunk_stop = np.array(stops, dtype=np.intp)
    if len(starts):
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
        chunk_entity = vertex_entity[chunk_start]
    else:
        box = np.zeros((0, 4))
        chunk_entity = np.zeros(0, dtype=int)
    return Scene(
        entities=_object_array(blocked.entities),
        region=blocked.region,
        tree=shapely.STRtree(list(blocked.entities)),
        vertex=vertex,
        prev=prev,
        next=nxt,
        vertex_entity=vertex_entity,
        edge_length=np.hypot(*(nxt - vertex).T),
        nodes=nodes,
        chunk_start=chunk_start,
        chunk_stop=chunk_stop,
        chunk_entity=chunk_entity,
        chunk_box=box,
    )


def _object_array(items: tuple[BaseGeometry, ...]) -> np.ndarray:
    arr = np.empty(len(items), dtype=object)
    arr[:] = list(items)
    return arr


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _sign(value: np.ndarray, tol: np.ndarray | float) -> np.ndarray:
    return (value > tol).astype(np.int8) - (value < -tol).astype(np.int8)


@dataclass(frozen=True, slots=True)
class Active:
    """The part of a scene one search uses: a subset of the blocked regions plus the fence region."""

    scene: Scene
    entity_mask: np.ndarray  # (len(entities) + 1,) bool, fence region last (always True)
    chunk_start: np.ndarray
    chunk_stop: np.ndarray
    chunk_box: np.ndarray
    nodes: np.ndarray  # vertex ids
    tol: float  # distance tolerance (metres) below which a contact counts as degenerate

    def segment_status(self, a: np.ndarray, b: np.ndarray) -> int:
        """VISIBLE, BLOCKED or DEGENERATE for the segment a-b against the active edges."""
        box = self.chunk_box
        lo = np.minimum(a, b) - self.tol
        hi = np.maximum(a, b) + self.tol
        hit = (box[:, 0] <= hi[0]) & (box[:, 2] >= lo[0]) & (box[:, 1] <= hi[1]) & (box[:, 3] >= lo[1])
        idx = np.flatnonzero(hit)
        if not len(idx):
            return VISIBLE
        d = b - a
        dlen = float(np.hypot(d[0], d[1]))
        box = box[idx]
        ty0 = d[0] * (box[:, 1] - a[1])
        ty1 = d[0] * (box[:, 3] - a[1])
        tx0 = d[1] * (box[:, 0] - a[0])
        tx1 = d[1] * (box[:, 2] - a[0])
        low = np.minimum(ty0, ty1) - np.maximum(tx0, tx1)
        high = np.maximum(ty0, ty1) - np.minimum(tx0, tx1)
        band = self.tol * dlen
        idx = idx[(low <= band) & (high >= -band)]
        if not len(idx):
            return VISIBLE
        start = self.chunk_start[idx]
        count = self.chunk_stop[idx] - start
        total = int(count.sum())
        edges = np.repeat(start - np.cumsum(count) + count, count) + np.arange(total)
        scene = self.scene
        p = scene.vertex[edges]
        q = scene.next[edges]
        e = q - p
        s1 = _sign(_cross(d, p - a), band)
        s2 = _sign(_cross(d, q - a), band)
        etol = self.tol * scene.edge_length[edges]
        s3 = _sign(_cross(e, a - p), etol)
        s4 = _sign(_cross(e, b - p), etol)
        if np.any((s1 * s2 < 0) & (s3 * s4 < 0)):
            return BLOCKED
        touch = (s1 * s2 <= 0) & (s3 * s4 <= 0)
        if not touch.any():
            return VISIBLE
        incident = (
            np.all(p == a, axis=1) | np.all(q == a, axis=1) | np.all(p == b, axis=1) | np.all(q == b, axis=1)
        )
        touch &= ~incident
        collinear = (s1 == 0) & (s2 == 0)
        if collinear.any():
            dd = dlen * dlen
            tp = ((p - a) @ d) / dd
            tq = ((q - a) @ d) / dd
            lead = self.tol / max(dlen, self.tol)
            overlap = (np.maximum(tp, tq) > lead) & (np.minimum(tp, tq) < 1.0 - lead)
            touch &= ~collinear | overlap
        return DEGENERATE if touch.any() else VISIBLE

    def exact_visible(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Shapely's exact answer: the segment meets no active blocked interior and stays in the fence."""
        seg = LineString([a, b])
        scene = self.scene
        near = scene.tree.query(seg, predicate="intersects")
        near = near[self.entity_mask[near]]
        if len(near) and np.any(shapely.relate_pattern(seg, scene.entities[near], "T********")):
            return False
        return scene.region is None or bool(scene.region.covers(seg))

    def visible(self, a: np.ndarray, b: np.ndarray) -> bool:
        """True when the segment a-b is collision-free among the active geometry."""
        status = self.segment_status(a, b)
        if status == DEGENERATE:
            return self.exact_visible(a, b)
        return status == VISIBLE


def activate(scene: Scene, entity_mask: np.ndarray, tol: float) -> Active:
    """The arrays of ``scene`` restricted to the entities in ``entity_mask`` (the fence always in)."""
    chunks = np.flatnonzero(entity_mask[scene.chunk_entity]) if len(scene.chunk_entity) else np.zeros(0, int)
    nodes = scene.nodes[entity_mask[scene.vertex_entity[scene.nodes]]] if len(scene.nodes) else scene.nodes
    return Active(
        scene=scene,
        entity_mask=entity_mask,
        chunk_start=scene.chunk_start[chunks],
        chunk_stop=scene.chunk_stop[chunks],
        chunk_box=scene.chunk_box[chunks],
        nodes=nodes,
        tol=tol,
    )
