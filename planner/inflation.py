"""Configuration-space inflation and deflation that are exact on edges and circumscribe round corners.

Growing an obstacle by ``margin`` (the Minkowski sum with a disc) moves every edge out by exactly
``margin`` along its normal and puts a circular arc of radius ``margin`` round every convex corner.
Here the edges are offset exactly, and each arc is replaced by a chain of tangents: at a convex
corner whose outward normal turns by phi from the incoming edge to the outgoing one, the turn is cut
into k = ceil(phi / ARC_STEP) equal steps d, and tangent lines to the arc at the normal directions
n_in, n_in + d, ..., n_out meet at radius ``margin / cos(d / 2)``. Those meeting points are the
polygon's vertices at the corner; the first and last lie on the exact offset edges, so straight edges
stay where they belong and the polygon contains the exact offset (it circumscribes every arc, never
cuts inside with a chord).

Error bound (``ARC_BULGE``): no point of the inflated polygon is farther than
``margin * (1 + ARC_BULGE)`` = 1.01 x margin from the obstacle, and a path that wraps a corner is at
most ``tan(d / 2) / (d / 2) - 1`` < 0.7 % longer than the exact arc (about 5 cm for a quarter turn at a
5 m margin); a quarter turn takes 6 vertices. Finer arcs would only add waypoints.

Consequently a corridor between parallel edges closes exactly when it is at most 2 x margin wide: a
narrower one is closed, a wider one open, and one exactly 2 x margin wide is closed too, because
there the inflated obstacles touch, and touching obstacles block passage.

Convex obstacles get their inflated ring directly from the chains. Any other obstacle (concave, with
holes, several parts) is the union of itself, one rectangle per edge (the points within ``margin``
of the edge's line segment, measured square to it) and one fan per convex corner (the corner and its
chain). The fence shrinks the same way
from the inside: the fence minus the rectangles of its edges and the fans at its reflex corners.
"""

from __future__ import annotations

import math

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from planner.geometry import cross, object_array, ring_arrays

ARC_BULGE = 0.01  # largest distance beyond the margin, as a fraction of the margin
ARC_STEP = 2.0 * math.acos(1.0 / (1.0 + ARC_BULGE))  # radians of arc per tangent step (16.1 degrees)
SLIVER = 1e-4  # parts and holes smaller than (SLIVER x margin) squared are rounding slivers of the overlay
STRAIGHTEN = 1e-10  # vertices within STRAIGHTEN x margin of the line through their neighbours are dropped


def _ring_neighbours(ring: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Indices of each vertex's successor and predecessor within its ring (rings stored contiguously)."""
    m = len(ring)
    sizes = np.bincount(ring)
    first = np.cumsum(sizes) - sizes
    local = np.arange(m) - first[ring]
    size = sizes[ring]
    return first[ring] + (local + 1) % size, first[ring] + (local - 1) % size


def _chains(coords: np.ndarray, ring: np.ndarray, margin: float) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Per-vertex geometry of rings with free space on the left, and the tangent-chain points.

    Returns the edge offsets and corner data (``offset``, ``nxt``, ``prv``, ``turn``, ``count``) and the
    chain points of every convex corner, in ring order (``count[i]`` points for vertex i).
    """
    nxt, prv = _ring_neighbours(ring)
    edge = coords[nxt] - coords
    length = np.hypot(edge[:, 0], edge[:, 1])
    normal = np.column_stack([-edge[:, 1], edge[:, 0]]) / length[:, None]  # towards free space
    offset = margin * normal
    edge_in = edge[prv]
    turn = cross(edge_in, edge)
    phi = np.arctan2(np.abs(turn), np.einsum("ij,ij->i", edge_in, edge))
    convex = (turn < 0.0) & (phi > 0.0)
    count = np.where(convex, np.ceil(phi / ARC_STEP), 0).astype(np.intp)
    step = np.where(convex, phi / np.maximum(count, 1), 0.0)
    owner = np.repeat(np.arange(len(coords)), count)
    j = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    theta_in = np.arctan2(normal[prv, 1], normal[prv, 0])
    # the normal turns clockwise at a right turn (free space on the left)
    theta = theta_in[owner] - (j + 0.5) * step[owner]
    radius = margin / np.cos(step[owner] / 2.0)
    points = coords[owner] + radius[:, None] * np.column_stack([np.cos(theta), np.sin(theta)])
    data = {"offset": offset, "nxt": nxt, "prv": prv, "turn": turn, "count": count}
    return data, points


def _pieces(coords: np.ndarray, ring: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """The rectangles round every edge and the fans of every convex corner, with each one's vertex."""
    data, points = _chains(coords, ring, margin)
    offset, nxt, prv, count = data["offset"], data["nxt"], data["prv"], data["count"]
    m = len(coords)
    # two-sided, so the ring itself lies inside the pieces and no sliver survives along it
    ends = coords[nxt]
    rect = np.stack([coords - offset, ends - offset, ends + offset, coords + offset], axis=1)
    rects = shapely.polygons(rect)
    corners = np.flatnonzero(count)
    starts = np.cumsum(count) - count
    fans = [
        shapely.Polygon(
            np.vstack(
                [
                    coords[i],
                    coords[i] + offset[prv[i]],
                    points[starts[i] : starts[i] + count[i]],
                    coords[i] + offset[i],
                ]
            )
        )
        for i in corners
    ]
    pieces = np.concatenate([rects, object_array(fans)])
    return pieces, np.concatenate([np.arange(m), corners])


def inflate(geoms: np.ndarray, margin: float) -> np.ndarray:
    """Each obstacle grown by ``margin``: exact on edges, tangent chains round convex corners."""
    if margin == 0.0 or not len(geoms):
        return geoms
    coords, ring, ring_geom = ring_arrays(geoms, free_inside=False)
    vertex_geom = ring_geom[ring]
    data, points = _chains(coords, ring, margin)
    rings_per_geom = np.bincount(ring_geom, minlength=len(geoms))
    reflex = np.bincount(vertex_geom, weights=data["turn"] > 0.0, minlength=len(geoms))
    convex = (shapely.get_type_id(geoms) == 3) & (rings_per_geom == 1) & (reflex == 0)
    out = np.empty(len(geoms), dtype=object)
    point_geom = np.repeat(vertex_geom, data["count"])
    keep = convex[point_geom]
    if keep.any():
        index = np.unique(point_geom[keep], return_inverse=True)[1].reshape(-1)
        rings = shapely.linearrings(points[keep], indices=index)
        out[np.flatnonzero(convex)] = shapely.polygons(rings)
    other = np.flatnonzero(~convex)
    if len(other):
        take = ~convex[vertex_geom]
        sub_ring = np.unique(ring[take], return_inverse=True)[1].reshape(-1)
        pieces, owner = _pieces(coords[take], sub_ring, margin)
        piece_geom = vertex_geom[take][owner]
        order = np.argsort(piece_geom, kind="stable")
        bounds = np.searchsorted(piece_geom[order], other)
        groups = np.split(pieces[order], bounds[1:])
        for g, group in zip(other, groups, strict=True):
            out[g] = _without_slivers(shapely.union_all(np.append(group, geoms[g])), margin)
    return out


def deflate(fence: BaseGeometry, margin: float) -> BaseGeometry:
    """The fence shrunk by ``margin``: exact on edges, tangent chains round its reflex corners."""
    if margin == 0.0:
        return fence
    coords, ring, _ = ring_arrays(object_array([fence]), free_inside=True)
    pieces, _ = _pieces(coords, ring, margin)
    return _without_slivers(shapely.difference(fence, shapely.union_all(pieces)), margin)


def _without_slivers(geom: BaseGeometry, margin: float) -> BaseGeometry:
    """``geom`` without the near-zero-area parts and holes that rounding in the overlay leaves behind,
    and without the (nearly) collinear vertices where rectangles and fans meet along an offset edge.

    Filling a hole only blocks more and dropping a part only frees less. A collinear vertex that
    rounding put a hair inside would let a leg along the edge graze the interior; dropping it moves
    the edge by at most STRAIGHTEN x margin, far below the 1e-9 relative tolerance of the checks.
    """
    least = (SLIVER * margin) ** 2
    parts = []
    for poly in getattr(geom, "geoms", [geom]):
        if poly.is_empty or poly.area <= least:
            continue
        holes = [_straight(h, STRAIGHTEN * margin) for h in poly.interiors if shapely.Polygon(h).area > least]
        parts.append(shapely.Polygon(_straight(poly.exterior, STRAIGHTEN * margin), holes))
    if len(parts) == 1:
        return parts[0]
    return shapely.MultiPolygon(parts) if parts else shapely.Polygon()


def _straight(ring: shapely.LinearRing, tol: float) -> np.ndarray:
    """The ring's open coordinates without vertices within ``tol`` of the line through their neighbours."""
    pts = np.asarray(ring.coords)[:-1]
    while len(pts) > 3:
        before, after = np.roll(pts, 1, axis=0), np.roll(pts, -1, axis=0)
        chord = after - before
        off = np.abs(cross(chord, pts - before)) <= tol * np.hypot(chord[:, 0], chord[:, 1])
        off &= ~np.roll(off, 1)  # never two neighbours in one pass, so each test stays valid
        if not off.any() or np.count_nonzero(~off) < 3:
            break
        pts = pts[~off]
    return pts
