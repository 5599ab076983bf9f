"""Feasibility of a returned plan, judged by the tests alone with shapely."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import shapely
from shapely.geometry import LineString, MultiPolygon, Polygon


def _polygon(obj):
    return obj if isinstance(obj, Polygon | MultiPolygon) else Polygon(obj)


def assert_feasible(plan, start, goal, obstacles, fence=None, margin=0.0):
    """Every leg keeps ``margin`` from every obstacle (none crossed) and stays inside the fence."""
    pts = np.asarray(plan.waypoints, dtype=float)
    assert np.isclose(plan.length, np.sum(np.hypot(*np.diff(pts, axis=0).T)), rtol=1e-12, atol=1e-9)
    assert plan.waypoints[0] == tuple(map(float, start)) and plan.waypoints[-1] == tuple(map(float, goal))
    scale = max(1.0, float(np.max(np.abs(pts))))
    for a, b in pairwise(pts):
        leg = LineString([a, b])
        for k, obj in enumerate(obstacles):
            poly = _polygon(obj)
            if margin > 0:
                assert leg.distance(poly) >= margin * (1 - 1e-9) - 1e-9 * scale, f"leg {a}->{b} near {k}"
            else:
                assert not shapely.relate_pattern(leg, poly, "T********"), f"leg {a}->{b} crosses {k}"
        if fence is not None:
            outer = _polygon(fence)
            assert outer.buffer(1e-9 * scale).covers(leg)
            if margin > 0:
                assert leg.distance(outer.boundary) >= margin * (1 - 1e-9) - 1e-9 * scale
