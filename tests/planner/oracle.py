"""Independent shortest-path oracles for the planner tests.

``naive_length`` builds its own configuration space with shapely (obstacles grown and the fence shrunk
by the planner's inflation, which test_inflation checks on its own against shapely; union,
difference), takes *every* vertex of the free space as a node and tests
*every* pair with shapely's ``covers`` — none of the planner's node selection, tangent filters,
orientation tests or search. ``extremity_length`` asks extremitypathfinder on the same free space.
Neither knows about pinch points; scenes with pinches carry hand-computed lengths instead.
"""

from __future__ import annotations

import heapq
import itertools

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon, box

from planner.geometry import object_array
from planner.inflation import deflate, inflate


def _polygon(obj):
    return obj if isinstance(obj, Polygon | MultiPolygon) else Polygon(obj)


def free_space(start, goal, obstacles, fence=None, margin=0.0):
    """The region a path may use: (deflated fence or a wide box) minus the inflated obstacles."""
    geoms = [_polygon(o) for o in obstacles]
    if margin:
        geoms = list(inflate(object_array(geoms), margin))
    blocked = shapely.union_all(geoms) if geoms else Polygon()
    if fence is not None:
        outer = _polygon(fence)
        if margin:
            outer = deflate(outer, margin)
    else:
        pts = np.array([start, goal], dtype=float)
        lo = pts.min(axis=0)
        hi = pts.max(axis=0)
        if not blocked.is_empty:
            b = blocked.bounds
            lo = np.minimum(lo, b[:2])
            hi = np.maximum(hi, b[2:])
        pad = float(np.max(hi - lo)) + 10.0
        outer = box(lo[0] - pad, lo[1] - pad, hi[0] + pad, hi[1] + pad)
    return outer.difference(blocked)


def _vertices(region):
    pts = []
    for poly in getattr(region, "geoms", [region]):
        for ring in (poly.exterior, *poly.interiors):
            pts.extend(ring.coords[:-1])
    return pts


def naive_length(start, goal, obstacles, fence=None, margin=0.0):
    """Shortest path length by all-pairs visibility over every free-space vertex, or None."""
    region = free_space(start, goal, obstacles, fence, margin)
    shapely.prepare(region)
    pts = np.array([tuple(start), tuple(goal), *_vertices(region)], dtype=float)
    n = len(pts)
    i, j = np.triu_indices(n, 1)
    segs = shapely.linestrings(np.stack([pts[i], pts[j]], axis=1))
    ok = shapely.covers(region, segs)
    adj = [[] for _ in range(n)]
    for a, b in zip(i[ok], j[ok], strict=True):
        w = float(np.hypot(*(pts[a] - pts[b])))
        adj[a].append((b, w))
        adj[b].append((a, w))
    dist = [np.inf] * n
    dist[0] = 0.0
    heap = [(0.0, next(itertools.count()), 0)]
    tie = itertools.count()
    while heap:
        d, _, v = heapq.heappop(heap)
        if v == 1:
            return d
        if d > dist[v]:
            continue
        for w, c in adj[v]:
            if d + c < dist[w]:
                dist[w] = d + c
                heapq.heappush(heap, (d + c, next(tie), w))
    return None


def extremity_length(start, goal, obstacles, fence=None, margin=0.0):
    """Shortest path length from extremitypathfinder on the same free space (one polygon needed)."""
    from extremitypathfinder import PolygonEnvironment

    region = free_space(start, goal, obstacles, fence, margin)
    assert isinstance(region, Polygon), "extremitypathfinder needs one free-space polygon"
    region = shapely.orient_polygons(region)
    env = PolygonEnvironment()
    env.store(
        list(region.exterior.coords[:-1]),
        [list(h.coords[:-1]) for h in region.interiors],
        validate=False,
    )
    _, length = env.find_shortest_path(tuple(map(float, start)), tuple(map(float, goal)))
    return length
