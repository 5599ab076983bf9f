"""The configuration space of exact clearance: the obstacles as they are, corners as arcs of the margin.

Where ``planner.inflation`` grows every obstacle into a polygon (six vertices or so per corner), here the
obstacles and the fence are merged as given (margin 0), the margin is kept by the clearance test of
``planner.arcsearch``, and each convex corner stays one node. What a map learns is kept: the free parts
of each corner's arc are computed on first use and cached (the map is immutable, so never invalidated).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from planner.arcs import ArcParts, arc_parts, build_seals, circumscribe, corner_frame, edge_pairs, free_arc
from planner.arcsearch import ArcPath, Turn
from planner.jit import compiled
from planner.merge import merge
from planner.visibility import Scene, box_distance, build_scene

REL = 1e-9  # clearance below margin * (1 - REL) is too close (as in planner.check)
CHORD_STEP = np.pi / 64  # radians per chord when a turn is measured against left-out obstacles
SAG = 1.0 - np.cos(CHORD_STEP / 2.0)  # how far inside the arc a chord runs, as a fraction of the margin
REFINE = 12  # times a turn's chain may be refined where it bulges into another obstacle's margin


class ArcMap:
    """Merged obstacles, their scene, the seals and the per-corner free arcs of one margin."""

    def __init__(self, obstacles: np.ndarray, fence: BaseGeometry | None, margin: float, tol: float) -> None:
        self.margin = margin
        self.tol = tol
        blocked = merge(obstacles, fence)
        self.members = blocked.members
        self.region_members = blocked.region_members
        self.scene: Scene = build_scene(blocked)
        scene = self.scene
        near = _box_pairs(scene.chunk_box, 2.0 * margin + 2.0 * tol)
        lo, hi = np.minimum(scene.vertex, scene.next), np.maximum(scene.vertex, scene.next)
        owner = scene.chunk_entity[near[0]]
        apart = (owner != scene.chunk_entity[near[1]]) | ~scene.convex[owner]  # no seal inside a convex one
        self.seals = build_seals(
            scene.vertex, scene.next, scene.next_id, scene.vertex_entity, scene.convex, 2.0 * margin, tol,
            edge_pairs((near[0][apart], near[1][apart]), scene.chunk_start, scene.chunk_stop, lo, hi,
                       2.0 * margin + 2.0 * tol),
        )  # fmt: skip
        self.seal_lines = (
            shapely.linestrings(self.seals.segments) if len(self.seals.segments) else np.zeros(0, object)
        )
        self.seal_tree = shapely.STRtree(self.seal_lines)
        self._parts: dict[int, ArcParts] = {}
        self._frame = self._frames()
        self._theta_in, self._phi = self._frame[3], self._frame[2]
        self._alone = self._alone_corners(near)

    def intervals(self, entity_mask: np.ndarray) -> Callable[[int], np.ndarray]:
        """The free parts of each corner's arc (sense +1 progress) among the entities in ``entity_mask``."""
        seen: dict[int, np.ndarray] = {}

        def free(vertex: int) -> np.ndarray:
            if vertex not in seen:
                # a corner nothing else comes near is free whole, whatever the search keeps
                alone = self._alone[vertex]
                seen[vertex] = (
                    np.array([[0.0, self._phi[vertex]]]) if alone else self.parts(vertex).free(entity_mask)
                )
            return seen[vertex]

        return free

    def whole(self, vertices: np.ndarray) -> np.ndarray:
        """For each scene vertex: True when its corner's arc is free whole, whatever the search keeps."""
        return self._alone[vertices]

    def parts(self, vertex: int) -> ArcParts:
        """The arc at scene vertex ``vertex`` cut by its nearby edges and seals, cached for the map's life."""
        cached = self._parts.get(vertex)
        if cached is not None:
            return cached
        scene, r, tol = self.scene, self.margin, self.tol
        if self._alone[vertex]:
            # only the corner's own convex obstacle is near: it is exactly the margin from the whole arc
            parts = free_arc(float(self._phi[vertex]))
            self._parts[vertex] = parts
            return parts
        c = scene.vertex[vertex]
        chunks = self._chunks_near(c, 2.0 * r + tol)
        seals = self.seals.segments
        near = (
            self.seal_tree.query(shapely.Point(c), predicate="dwithin", distance=r + tol)
            if len(seals)
            else np.zeros(0, np.intp)
        )
        start, stop = scene.chunk_start[chunks], scene.chunk_stop[chunks]
        count = stop - start
        edges = np.repeat(start - np.cumsum(count) + count, count) + np.arange(int(count.sum()))
        own = (edges == vertex) | (scene.next_id[edges] == vertex)
        edges = edges[~own]
        parts = arc_parts(
            c, float(self._theta_in[vertex]), float(self._phi[vertex]), r,
            (scene.vertex[edges], scene.next[edges], scene.vertex_entity[edges]),
            (seals[near], self.seals.entities[near]), tol,
        )  # fmt: skip
        self._parts[vertex] = parts
        return parts

    def _frames(self) -> tuple[np.ndarray, ...]:
        """Per scene vertex: the normals of its edges in and out (towards free space), its turn phi and
        the directions of the two normals (``corner_frame``)."""
        scene = self.scene
        n_in, n_out, phi = corner_frame(scene.vertex, scene.prev, scene.next)
        return n_in, n_out, phi, np.arctan2(n_in[:, 1], n_in[:, 0]), np.arctan2(n_out[:, 1], n_out[:, 0])

    def frames(self, vertices: np.ndarray) -> tuple[np.ndarray, ...]:
        """``_frames`` of the scene vertices ``vertices``: n_in, n_out, phi, theta_in, theta_out."""
        return tuple(part[vertices] for part in self._frame)

    def _alone_corners(self, near: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        """Per scene vertex, True for a corner of a convex obstacle with no other obstacle's edge within
        twice the margin and no seal within the margin: its arc is free whatever the search keeps.

        ``near`` are the pairs of chunks within that reach of each other (``_box_pairs``): a corner's
        chunk is one of them, so the chunks that may crowd it are the others of its pairs."""
        scene, r, tol = self.scene, self.margin, self.tol
        alone = np.zeros(len(scene.vertex), dtype=bool)
        nodes = scene.nodes
        if not len(nodes):
            return alone
        crowded = ~scene.convex[scene.vertex_entity]
        a, b = np.concatenate(near), np.concatenate(near[::-1])
        foreign = scene.chunk_entity[a] != scene.chunk_entity[b]
        a, b = a[foreign], b[foreign]
        count = scene.chunk_stop[a] - scene.chunk_start[a]
        pair = np.repeat(np.arange(len(a)), count)
        vertex = (
            scene.chunk_start[a][pair]
            + np.arange(int(count.sum()))
            - np.repeat(np.cumsum(count) - count, count)
        )
        close = _box_distance(scene.chunk_box[b][pair], scene.vertex[vertex]) <= 2.0 * r + tol
        crowded[vertex[close]] = True
        if len(self.seals.segments):
            c = scene.vertex[nodes]
            hit, _ = self.seal_tree.query(shapely.points(c), predicate="dwithin", distance=r + tol)
            crowded[nodes[hit]] = True
        alone[nodes] = ~crowded[nodes]
        return alone

    def _chunks_near(self, c: np.ndarray, reach: float) -> np.ndarray:
        """The chunks whose box lies within ``reach`` of ``c``, sorted."""
        return np.flatnonzero(box_distance(self.scene.chunk_box, float(c[0]), float(c[1])) <= reach)

    def blocked_at(self, point: np.ndarray) -> bool:
        """True when ``point`` lies on a seal (where two grown obstacles touch)."""
        if not len(self.seal_lines):
            return False
        return bool(len(self.seal_tree.query(shapely.Point(point), predicate="dwithin", distance=self.tol)))

    def meeting(self, path: ArcPath) -> np.ndarray:
        """Scene entities that the path comes closer than the margin to.

        Legs are measured exactly; each turn by the chords of its arc, fine enough that their sag
        (``SAG`` of the margin) is added to the distance, so a turn can only report more.
        """
        scene, r = self.scene, self.margin
        pts = np.asarray(path.points)
        legs = shapely.linestrings(np.stack([pts[0::2], pts[1::2]], axis=1))
        reach = r * (1.0 - REL)
        ent = [scene.tree.query(legs, predicate="dwithin", distance=reach)[1]]
        turns = [t for t in path.turns if abs(t.sweep) > 0.0]
        if turns:
            points, owner = _chords(turns, r)
            arcs = shapely.linestrings(points, indices=owner)
            ent.append(scene.tree.query(arcs, predicate="dwithin", distance=r * (1.0 + SAG))[1])
        return np.unique(np.concatenate(ent))


@compiled
def _box_pairs(box, reach):
    """The pairs (a, b), a <= b, of boxes (rows minx, miny, maxx, maxy) that come within ``reach`` of
    each other in both axes (a little more, against rounding; each box with itself included), sorted:
    a sweep along x over the boxes sorted by their left side."""
    pad = reach * (1.0 + 1e-6) + 1e-9
    order = np.argsort(box[:, 0], kind="mergesort")
    first = []
    second = []
    for i in range(len(order)):
        a = order[i]
        for j in range(i, len(order)):
            b = order[j]
            if box[b, 0] > box[a, 2] + pad:
                break
            if box[b, 1] <= box[a, 3] + pad and box[a, 1] <= box[b, 3] + pad:
                first.append(min(a, b))
                second.append(max(a, b))
    pairs = np.empty((len(first), 2), np.intp)
    for k in range(len(first)):
        pairs[k, 0], pairs[k, 1] = first[k], second[k]
    keep = np.argsort(pairs[:, 0] * (len(box) + 1) + pairs[:, 1], kind="mergesort")
    return pairs[keep, 0].copy(), pairs[keep, 1].copy()


def _box_distance(box: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Distance from each box (minx, miny, maxx, maxy) to its point c (one, or a row per box)."""
    dx = np.maximum(np.maximum(box[:, 0] - c[..., 0], c[..., 0] - box[:, 2]), 0.0)
    dy = np.maximum(np.maximum(box[:, 1] - c[..., 1], c[..., 1] - box[:, 3]), 0.0)
    return np.hypot(dx, dy)


def _chords(turns: list[Turn], r: float) -> tuple[np.ndarray, np.ndarray]:
    """Points on each turn's arc, CHORD_STEP apart or closer, and the turn each belongs to."""
    sweep = np.array([t.sweep for t in turns])
    steps = np.maximum(1, np.ceil(np.abs(sweep) / CHORD_STEP).astype(int))
    owner = np.repeat(np.arange(len(turns)), steps + 1)
    first = np.cumsum(steps + 1) - (steps + 1)
    fraction = (np.arange(len(owner)) - first[owner]) / steps[owner]
    theta = np.array([t.start_angle for t in turns])[owner] + sweep[owner] * fraction
    centre = np.array([t.centre for t in turns], dtype=float)[owner]
    return centre + r * np.column_stack([np.cos(theta), np.sin(theta)]), owner


def waypoints(
    path: ArcPath, margin: float, step: float, clear: Callable[[np.ndarray], np.ndarray]
) -> np.ndarray:
    """The path's legs with each arc circumscribed by a tangent chain of at most ``step`` per vertex.

    Each turn's tangent points are replaced by the chain's vertices; a turn of (nearly) zero sweep
    leaves its tangent point out, since the legs before and after it are one line. A chain bulges
    beyond the margin by up to the corner error, so where another obstacle comes that close to an arc,
    ``clear(points)`` (False for each leg that comes too close) says so and that turn's steps are
    halved, up to REFINE times.
    """
    steps = [step] * len(path.turns)
    for _ in range(REFINE + 1):
        pts, owner = _chains(path, margin, steps)
        bad = np.flatnonzero(~clear(pts))
        turns = set(owner[bad].tolist()) | set(owner[bad + 1].tolist())
        turns.discard(-1)
        if not turns:
            break
        for k in turns:
            steps[k] /= 2.0
    return pts


def _chains(path: ArcPath, margin: float, steps: list[float]) -> tuple[np.ndarray, np.ndarray]:
    """The waypoints and, for each, the turn whose chain it belongs to (-1 for the start and goal)."""
    pts = np.asarray(path.points)
    turns = path.turns
    centres = np.array([t.centre for t in turns], dtype=float).reshape(-1, 2)
    chains, owner = circumscribe(
        centres, margin, [t.start_angle for t in turns], [t.sweep for t in turns], steps
    )
    return np.concatenate([pts[:1], chains, pts[-1:]]), np.concatenate([[-1], owner, [-1]])
