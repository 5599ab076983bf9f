"""Merge touching and overlapping obstacles into disjoint blocked regions, and seal pinch points.

Free space is the plane (or the deflated fence) minus the closed obstacles. Where two obstacles touch
at a single point, a path through that point would slip between them; the point is a *pinch*. Each
pinch is sealed with a tiny triangle laid into every free wedge narrower than 180 degrees at the point
(its two sides run along the wedge's own edges), which joins the touching parts into one region. A
shortest path can only visit a pinch point from a free wedge of at least 180 degrees, which is left
open, so sealing changes no shortest path: it only removes the slip-through.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Point, Polygon
from shapely.geometry.base import BaseGeometry

from planner.geometry import object_array

SEAL_FRACTION = 1e-3
TUCK = 1e-6  # radians
MAX_ROUNDS = 4


@dataclass(frozen=True, slots=True)
class Blocked:
    """Disjoint blocked regions (``entities``, each with the input obstacles it holds) and the region
    the fence allows (``region``; ``None`` without a fence) with the obstacles merged into its edge."""

    entities: tuple[BaseGeometry, ...]
    members: tuple[tuple[int, ...], ...]
    region: BaseGeometry | None
    region_members: tuple[int, ...]


def _groups(geoms: np.ndarray) -> list[list[int]]:
    """Indices of geometries that intersect, transitively (union-find over STRtree pairs)."""
    n = len(geoms)
    if not n:
        return []
    pairs = shapely.STRtree(geoms).query(geoms, predicate="intersects")
    pairs = pairs[:, pairs[0] < pairs[1]]
    if not pairs.shape[1]:
        return [[i] for i in range(n)]
    parent = list(range(n))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i, j in pairs.T.tolist():
        ri, rj = find(i), find(j)
        if ri != rj:
            parent[max(ri, rj)] = min(ri, rj)
    groups: dict[int, list[int]] = {}
    for i in range(n):
        groups.setdefault(find(i), []).append(i)
    return list(groups.values())


def oriented_rings(geom: BaseGeometry, *, free_inside: bool) -> list[np.ndarray]:
    """The rings of a (Multi)Polygon as open coordinate arrays, oriented with free space on the left.

    For a blocked region (``free_inside=False``) shells run clockwise and holes counter-clockwise; for
    the fence region the other way round.
    """
    oriented = shapely.orient_polygons(geom, exterior_cw=not free_inside)
    rings = []
    for poly in getattr(oriented, "geoms", [oriented]):
        if poly.is_empty:
            continue
        for ring in (poly.exterior, *poly.interiors):
            rings.append(np.asarray(ring.coords)[:-1])
    return rings


def _seals(geom: BaseGeometry, *, free_inside: bool) -> list[Polygon]:
    """Triangles sealing each pinch of ``geom`` (a vertex visited more than once by its rings)."""
    rings = oriented_rings(geom, free_inside=free_inside)
    if len(rings) < 2:
        return []
    coords = np.concatenate(rings)
    _, inverse, counts = np.unique(coords, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    if counts.max() < 2:
        return []
    prev = np.concatenate([np.roll(r, 1, axis=0) for r in rings])
    nxt = np.concatenate([np.roll(r, -1, axis=0) for r in rings])
    seals = []
    two_pi = 2.0 * np.pi
    for key in np.flatnonzero(counts > 1):
        at = np.flatnonzero(inverse == key)
        p = coords[at[0]]
        to_prev, to_next = prev[at] - p, nxt[at] - p
        reach = SEAL_FRACTION * float(min(np.min(np.hypot(*to_prev.T)), np.min(np.hypot(*to_next.T))))
        # The edges at p split the plane into sectors, each blocked or free (a probe tells); a free
        # sector narrower than 180 degrees gets a seal whose sides lean a hair into the neighbouring
        # sectors (an exact fit would leave rounding slivers).
        ends = np.concatenate([to_prev, to_next])
        angles = np.unique(np.arctan2(ends[:, 1], ends[:, 0]))
        sweeps = (np.roll(angles, -1) - angles) % two_pi
        for i, (start, sweep) in enumerate(zip(angles, sweeps, strict=True)):
            mid = start + sweep / 2.0
            probe = Point(p[0] + reach * np.cos(mid), p[1] + reach * np.sin(mid))
            free = geom.contains(probe) if free_inside else not geom.covers(probe)
            if free and 0.0 < sweep < np.pi:
                ta = start - min(TUCK, sweeps[i - 1] / 4.0)
                tb = start + sweep + min(TUCK, sweeps[(i + 1) % len(sweeps)] / 4.0)
                a = p + reach * np.array([np.cos(ta), np.sin(ta)])
                b = p + reach * np.array([np.cos(tb), np.sin(tb)])
                seals.append(Polygon([tuple(p), tuple(a), tuple(b)]))
    return seals


def _node(geom: BaseGeometry) -> BaseGeometry:
    """The same region with every touching point a vertex of each ring through it."""
    return shapely.buffer(geom, 0.0)


def _is_simple(geoms: np.ndarray) -> np.ndarray:
    """True for plain polygons without holes: they cannot pinch themselves."""
    return (shapely.get_type_id(geoms) == 3) & (shapely.get_num_interior_rings(geoms) == 0)


def _merge_obstacles(inflated: np.ndarray) -> tuple[list[BaseGeometry], list[tuple[int, ...]]]:
    """Disjoint blocked regions without pinches, each with the inputs it holds."""
    pieces = object_array(inflated)
    owners: list[tuple[int, ...]] = [(i,) for i in range(len(pieces))]
    for _ in range(MAX_ROUNDS):
        entities, members, seals, seal_owners = [], [], [], []
        groups = _groups(pieces)
        singles = np.array([g[0] for g in groups if len(g) == 1], dtype=np.intp)
        simple = singles[_is_simple(pieces[singles])] if len(singles) else singles
        entities += list(pieces[simple])
        members += [owners[i] for i in simple]
        plain = set(simple.tolist())
        for group in groups:
            if len(group) == 1 and group[0] in plain:
                continue
            geom = shapely.union_all(pieces[group]) if len(group) > 1 else _node(pieces[group[0]])
            owner = tuple(sorted({m for i in group for m in owners[i]}))
            new = _seals(geom, free_inside=False)
            seals += new
            seal_owners += [owner] * len(new)
            entities.append(geom)
            members.append(owner)
        if not seals:
            return entities, members
        pieces = object_array(entities + seals)
        owners = members + seal_owners
    raise AssertionError("pinch sealing did not settle")  # pragma: no cover


def merge(inflated: np.ndarray, fence: BaseGeometry | None) -> Blocked:
    """Blocked regions and the fence region from inflated obstacles and the deflated fence."""
    entities, members = _merge_obstacles(inflated)
    if fence is None:
        return Blocked(tuple(entities), tuple(members), None, ())
    region = fence
    region_members: set[int] = set()
    for _ in range(MAX_ROUNDS):
        arr = object_array(entities)
        inside = np.flatnonzero(shapely.intersects(region, arr)) if len(arr) else np.zeros(0, np.intp)
        edge = shapely.boundary(region)
        meets_edge = shapely.intersects(edge, arr[inside]) if len(inside) else np.zeros(0, bool)
        touching = inside[meets_edge].tolist()
        entities_left = inside[~meets_edge].tolist()
        if touching:
            region = shapely.difference(region, shapely.union_all([entities[k] for k in touching]))
            for k in touching:
                region_members.update(members[k])
        elif len(shapely.get_rings(region)) > 1:
            region = _node(region)
        entities = [entities[k] for k in entities_left]
        members = [members[k] for k in entities_left]
        seals = _seals(region, free_inside=True) if not region.is_empty else []
        if not seals:
            return Blocked(tuple(entities), tuple(members), region, tuple(sorted(region_members)))
        region = shapely.difference(region, shapely.union_all(seals))
    raise AssertionError("pinch sealing did not settle")  # pragma: no cover
