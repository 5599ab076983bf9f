"""Bad input gets a typed exception with a readable message."""

from __future__ import annotations

import math

import pytest
from shapely.geometry import LineString, Polygon, box

import planner

SQUARE = [(0, 0), (10, 0), (10, 10), (0, 10)]

BAD_OBSTACLES = [
    ([[(0, 0), (1, math.nan), (1, 1)]], "obstacle 0 has a NaN or infinite coordinate"),
    ([SQUARE, [(0, 0), (math.inf, 0), (1, 1)]], "obstacle 1 has a NaN or infinite coordinate"),
    ([[(0, 0), (1, 1), (0, 0)]], "obstacle 0 has fewer than 3 distinct vertices"),
    ([[(0, 0), (1, 1)]], "obstacle 0 has fewer than 3 distinct vertices"),
    ([[(0, 0), (2, 2), (2, 0), (0, 2)]], r"obstacle 0 is invalid: Self-intersection\[1 1\]"),
    ([[(0, 0), (1, 1), (2, 2)]], "obstacle 0"),
    ([LineString([(0, 0), (1, 1)])], "obstacle 0: expected a polygon, got a LineString"),
    ([Polygon()], "obstacle 0 is empty"),
    ([[(0, 0, 0), (1, 0, 0), (1, 1, 0)]], "obstacle 0: expected a sequence of"),
    ([["a", "b", "c"]], "obstacle 0: expected a sequence of"),
    (5, "obstacles must be an iterable of polygons"),
]


@pytest.mark.parametrize(("obstacles", "message"), BAD_OBSTACLES)
def test_bad_obstacles(obstacles, message):
    with pytest.raises(planner.InvalidGeometryError, match=message) as info:
        planner.plan((-5, -5), (20, 20), obstacles)
    assert isinstance(info.value, ValueError)
    assert isinstance(info.value, planner.PlannerError)


@pytest.mark.parametrize(
    ("fence", "message"),
    [
        ([(0, 0), (10, 10), (10, 0), (0, 10)], r"fence is invalid: Self-intersection\[5 5\]"),
        ([(0, 0), (1, 0)], "fence has fewer than 3 distinct vertices"),
        ([(0, 0), (1, 0), (2, 0)], "fence has zero area"),
    ],
)
def test_bad_fence_is_never_repaired(fence, message):
    with pytest.raises(planner.InvalidGeometryError, match=message):
        planner.ConfigurationSpace([], fence=fence)


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        (dict(start=(math.nan, 0)), planner.InvalidGeometryError, "start has a non-finite coordinate"),
        (dict(goal=(0, math.inf)), planner.InvalidGeometryError, "goal has a non-finite coordinate"),
        (dict(start=(1, 2, 3)), planner.InvalidGeometryError, r"start must be an \(x, y\) pair"),
        (dict(goal="north"), planner.InvalidGeometryError, r"goal must be an \(x, y\) pair"),
        (dict(margin=-1.0), planner.InvalidGeometryError, "margin must be finite and >= 0"),
        (dict(margin=math.nan), planner.InvalidGeometryError, "margin must be finite and >= 0"),
        (dict(method="astar"), planner.InvalidOptionError, "method must be one of 'vg', 'esovg', 'iesovg'"),
        (dict(rho=0.0), planner.InvalidOptionError, r"rho must be in \(0, 180\] degrees"),
        (dict(rho=200.0), planner.InvalidOptionError, r"rho must be in \(0, 180\] degrees"),
        (dict(rho_step=-8.0), planner.InvalidOptionError, r"rho_step must be in \(0, 180\] degrees"),
    ],
)
def test_bad_arguments(kwargs, error, message):
    args = dict(start=(-5, -5), goal=(20, 20), obstacles=[SQUARE]) | kwargs
    with pytest.raises(error, match=message):
        planner.plan(args.pop("start"), args.pop("goal"), args.pop("obstacles"), **args)


@pytest.mark.parametrize(
    ("start", "goal", "margin", "fence", "reason"),
    [
        ((512, 498), (-5, -5), 0.0, None, r"^start \(512.0, 498.0\) is inside obstacle 1$"),
        (
            (-5, -5),
            (512, 498),
            5.0,
            None,
            r"^goal \(512.0, 498.0\) is inside obstacle 1 \(after 5.0 m margin\)$",
        ),
        (
            (-5, -5),
            (503, 495),
            5.0,
            None,
            r"^goal \(503.0, 495.0\) is inside obstacle 1 \(after 5.0 m margin\)",
        ),
        ((-5, -5), (900, 900), 0.0, box(-10, -10, 600, 600), r"^goal \(900.0, 900.0\) is outside the fence$"),
        (
            (-5, -5),
            (20, 20),
            6.0,
            box(-10, -10, 600, 600),
            r"^start \(-5.0, -5.0\) is outside the fence \(after 6.0 m margin\)",
        ),
        ((-50, -5), (20, 20), 6.0, box(-10, -10, 600, 600), r"^start \(-50.0, -5.0\) is outside the fence$"),
    ],
)
def test_unreachable_endpoints_say_why(start, goal, margin, fence, reason):
    obstacles = [SQUARE, box(500, 490, 520, 505)]
    with pytest.raises(planner.NoPathError, match=reason) as info:
        planner.plan(start, goal, obstacles, margin=margin, fence=fence)
    assert info.value.reason == str(info.value)


def test_no_path_names_start_and_goal():
    ring = Polygon(box(-20, -20, 20, 20).exterior.coords, [box(-10, -10, 10, 10).exterior.coords])
    with pytest.raises(planner.NoPathError, match=r"no collision-free path from start \(0.0, 0.0\) to goal"):
        planner.plan((0, 0), (50, 0), [ring])


def test_enum_like_method_is_accepted():
    class Method:
        value = "VG"

    assert planner.plan((0, 0), (1, 1), [], method=Method()).method == "vg"
