"""The margin: edges offset exactly, corners circumscribed within ARC_BULGE, corridors close at 2 x margin."""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
import pytest
import shapely
from shapely import affinity
from shapely.geometry import LineString, Point, Polygon, box

import planner
from planner.geometry import object_array
from planner.inflation import ARC_BULGE, ARC_STEP, deflate, inflate
from tests.planner.checks import assert_feasible
from tests.planner.oracle import naive_length
from tests.planner.scenes import random_field, star

REL = 1e-9

# QA's repro: two 10 m squares with a 2 m gap, start and goal straight through it
A = [(0, 0), (10, 0), (10, 10), (0, 10)]
B = [(12, 0), (22, 0), (22, 10), (12, 10)]
START, GOAL = (11.0, -5.0), (11.0, 15.0)
FENCE = [(0, -10), (22, -10), (22, 20), (0, 20)]


@pytest.mark.parametrize("margin", [0.5, 0.985, 0.99, 0.999])
def test_gap_just_wider_than_twice_the_margin_is_open(margin):
    result = planner.plan(START, GOAL, [A, B], margin=margin)
    assert result.length == pytest.approx(20.0, rel=REL) and len(result.waypoints) == 2 and result.optimal
    fenced = planner.plan(START, GOAL, [A, B], margin=margin, fence=FENCE)
    assert fenced.length == pytest.approx(20.0, rel=REL)
    assert_feasible(fenced, START, GOAL, [A, B], FENCE, margin)


def _corridor(width: float, angle: float):
    """Two 10 m blocks with a ``width`` gap, the start and goal through it, all rotated by ``angle``."""
    a = box(0, 0, 10, 10)
    b = box(10 + width, 0, 20 + width, 10)
    mid = 10 + width / 2
    pts = [Point(mid, -5), Point(mid, 15)]
    fence = box(0, -10, 20 + width, 20)
    geoms = [affinity.rotate(g, angle, origin=(0, 0)) for g in (a, b, *pts, fence)]
    return geoms[:2], geoms[2].coords[0], geoms[3].coords[0], geoms[4]


@pytest.mark.parametrize("angle", [0.0, 30.0, 77.0])
@pytest.mark.parametrize("margin", [0.1, 1.0, 3.0])
def test_corridor_closes_at_twice_the_margin(margin, angle):
    """2m(1 + 1e-6) wide is open, 2m(1 - 1e-6) and exactly 2m are closed (the inflated blocks touch)."""
    obstacles, start, goal, fence = _corridor(2 * margin * (1 + 1e-6), angle)
    straight = planner.plan(start, goal, obstacles, margin=margin)
    assert straight.length == pytest.approx(20.0, rel=REL) and len(straight.waypoints) == 2
    assert planner.plan(start, goal, obstacles, margin=margin, fence=fence).length == pytest.approx(20.0)
    for width in (2 * margin * (1 - 1e-6), 2 * margin):
        obstacles, start, goal, fence = _corridor(width, angle)
        detour = planner.plan(start, goal, obstacles, margin=margin)
        assert detour.length > 20.0 + 2 * margin and detour.optimal
        assert_feasible(detour, start, goal, obstacles, None, margin)
        with pytest.raises(planner.NoPathError, match="no collision-free path"):
            planner.plan(start, goal, obstacles, margin=margin, fence=fence)


@pytest.mark.parametrize("margin", [0.5, 2.0])
def test_fence_corridor_closes_at_twice_the_margin(margin):
    """Two rooms of the fence joined by a passage: open when wider than 2m, closed when narrower."""

    def rooms(width):
        half = width / 2
        return [(0, -20), (20, -20), (20, -half), (40, -half), (40, -20), (60, -20),
                (60, 20), (40, 20), (40, half), (20, half), (20, 20), (0, 20)]  # fmt: skip

    result = planner.plan((10, 0), (50, 0), [], fence=rooms(2 * margin * (1 + 1e-6)), margin=margin)
    assert result.length == pytest.approx(40.0, rel=REL)
    with pytest.raises(planner.NoPathError):
        planner.plan((10, 0), (50, 0), [], fence=rooms(2 * margin * (1 - 1e-6)), margin=margin)


def _shapes():
    rng = np.random.default_rng(7)
    shapes = list(random_field(rng, 6, size=200.0))
    shapes += [Polygon(star(0, 0, 9, 3, n=6)), Polygon([(0, 0), (20, 0), (20, 4), (4, 4), (4, 20), (0, 20)])]
    shapes.append(Polygon(box(0, 0, 30, 30).exterior.coords, [box(8, 8, 22, 22).exterior.coords]))
    shapes.append(shapely.MultiPolygon([box(0, 0, 5, 5), box(9, 0, 14, 5)]))
    return shapes


def _near_points(geom, margin, rng, count=4000):
    lo = np.asarray(geom.bounds[:2]) - 1.5 * margin
    hi = np.asarray(geom.bounds[2:]) + 1.5 * margin
    pts = shapely.points(rng.uniform(lo, hi, (count, 2)))
    return pts, shapely.distance(geom, pts)


@pytest.mark.parametrize("margin", [0.3, 2.5])
def test_inflated_obstacle_is_the_offset_within_the_documented_bulge(margin):
    rng = np.random.default_rng(1)
    shapes = _shapes()
    for shape, grown in zip(shapes, inflate(object_array(shapes), margin), strict=True):
        assert grown.is_valid
        # never cuts inside the exact offset: its edge keeps >= margin, and it covers every point within
        assert shapely.distance(grown.boundary, shape) >= margin * (1 - 1e-12)
        pts, dist = _near_points(shape, margin, rng)
        inside = shapely.covers(grown, pts)
        assert inside[dist <= margin].all()
        # and reaches no farther than margin * (1 + ARC_BULGE)
        assert not inside[dist > margin * (1 + ARC_BULGE) * (1 + 1e-9)].any()
        vertices = shapely.points(shapely.get_coordinates(grown))
        assert shapely.distance(shape, vertices).max() <= margin * (1 + ARC_BULGE) * (1 + 1e-12)


def test_inflated_edges_are_offset_exactly():
    margin = 1.7
    shapes = random_field(np.random.default_rng(3), 8, size=200.0)
    for shape, grown in zip(shapes, inflate(object_array(shapes), margin), strict=True):
        ring = np.asarray(shape.exterior.coords)
        pts = np.asarray(grown.exterior.coords)
        for p, q in pairwise(ring):
            n = np.array([q[1] - p[1], p[0] - q[0]]) / math.dist(p, q)
            n = n if shape.contains(Point(*(p + q) / 2 - 1e-6 * n)) else -n  # outward
            # the support of the grown polygon along each edge normal is exactly the edge + margin
            assert float(np.max(pts @ n)) == pytest.approx(float(p @ n) + margin, rel=0, abs=1e-12 * 200)
    square = inflate(object_array([box(0, 0, 10, 10)]), 1.0)[0]
    assert square.bounds == (-1.0, -1.0, 11.0, 11.0)
    # a quarter turn takes ceil(90 degrees / ARC_STEP) = 6 vertices (16.1 degrees a step)
    assert math.ceil(math.pi / 2 / ARC_STEP) == 6 and len(square.exterior.coords) - 1 == 4 * 6


@pytest.mark.parametrize("margin", [0.4, 3.0])
def test_deflated_fence_is_the_inner_offset_within_the_documented_bulge(margin):
    rng = np.random.default_rng(2)
    fences = [
        Polygon([(0, 0), (60, 0), (60, 25), (25, 25), (25, 60), (0, 60)]),
        Polygon(star(0, 0, 40, 20, n=7)),
        Polygon(box(-10, -10, 60, 60).exterior.coords, [box(10, 10, 30, 30).exterior.coords]),
    ]
    for fence in fences:
        shrunk = deflate(fence, margin)
        assert shrunk.is_valid and fence.covers(shrunk)
        assert shapely.distance(shrunk.boundary, fence.boundary) >= margin * (1 - 1e-12)
        pts = shapely.points(rng.uniform(fence.bounds[:2], fence.bounds[2:], (4000, 2)))
        inside = shapely.covers(fence, pts)
        dist = shapely.distance(fence.boundary, pts)
        kept = shapely.covers(shrunk, pts)
        assert kept[inside & (dist > margin * (1 + ARC_BULGE) * (1 + 1e-9))].all()
        assert not kept[dist < margin].any()


def _clearance(result, obstacles):
    legs = [LineString(leg) for leg in pairwise(result.waypoints)]
    polys = [o if isinstance(o, Polygon) else Polygon(o) for o in obstacles]
    return min(float(shapely.distance(leg, poly)) for leg in legs for poly in polys)


@pytest.mark.parametrize("seed", range(6))
def test_random_fields_keep_the_margin_and_hug_it(seed):
    """Clearance (shapely) >= margin, and the path is tight: some leg comes within the bulge of it."""
    rng = np.random.default_rng(300 + seed)
    margin = float(rng.uniform(0.5, 4.0))
    polys = random_field(rng, 10, size=200.0, r=(6.0, 18.0))
    polys += [star(*rng.uniform(40, 160, 2), 10, 4, n=5)]
    start, goal = (-10.0, -10.0), (210.0, 210.0)
    space = planner.ConfigurationSpace(polys, margin=margin)
    best = naive_length(start, goal, polys, None, margin)
    for method in ("vg", "iesovg"):
        result = space.plan(start, goal, method=method)
        assert result.length == pytest.approx(best, rel=REL)
        clearance = _clearance(result, polys)
        assert clearance >= margin * (1 - 1e-9)
        if len(result.waypoints) > 2:
            assert clearance <= margin * (1 + ARC_BULGE)


CUP = Polygon([(-60, -80), (80, -80), (80, 80), (-60, 80), (-60, 50), (50, 50), (50, -50), (-60, -50)])
L_FENCE = Polygon([(-300, -300), (600, -300), (600, 100), (200, 100), (200, 300), (-300, 300)])


@pytest.mark.parametrize("angle", [0.37 * k for k in range(24)])
def test_legs_along_the_offset_edges_of_concave_shapes_are_valid(angle):
    """The cup of missions/examples/cup_trap.yaml (start inside), rotated: the path runs along offset
    edges that the union of rectangles and fans made, where rounding once left a vertex a hair inside."""
    cup, fence = (affinity.rotate(g, angle, origin=(0, 0)) for g in (CUP, L_FENCE))
    goal = affinity.rotate(Point(400, 0), angle, origin=(0, 0)).coords[0]
    best = naive_length((0, 0), goal, [cup], fence, 5.0)
    for method in ("vg", "iesovg"):
        result = planner.plan((0, 0), goal, [cup], fence=fence, margin=5.0, method=method)
        assert_feasible(result, (0, 0), goal, [cup], fence, 5.0)
        assert result.length == pytest.approx(best, rel=REL)
