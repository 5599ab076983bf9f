"""The prepared configuration space: repeated queries, degenerate cases, the result type."""

from __future__ import annotations

import copy
import dataclasses
import pickle

import numpy as np
import pytest
from shapely.geometry import box

import planner
from tests.planner.scenes import CONCAVE, CUP_TRAP, random_field


def _state(space):
    return pickle.dumps({k: v for k, v in vars(space).items() if not k.startswith("_scene")}) + pickle.dumps(
        {f.name: getattr(space._scene, f.name) for f in dataclasses.fields(space._scene) if f.name != "tree"}
    )


def test_repeated_queries_do_not_change_the_space():
    rng = np.random.default_rng(7)
    space = planner.ConfigurationSpace(random_field(rng, 30, size=300.0), margin=2.0)
    before = _state(space)
    queries = [((1.0, 1.0), (299.0, 299.0)), ((299.0, 1.0), (1.0, 299.0)), ((1.0, 150.0), (299.0, 150.0))]
    first = []
    for method in ("iesovg", "vg", "iesovg"):
        for s, g in queries:
            try:
                first.append(space.plan(s, g, method=method).length)
            except planner.NoPathError as exc:
                first.append(exc.reason)
    assert _state(space) == before
    again = []
    for method in ("iesovg", "vg", "iesovg"):
        for s, g in queries:
            try:
                again.append(space.plan(s, g, method=method).length)
            except planner.NoPathError as exc:
                again.append(exc.reason)
    assert again == first


def test_plan_is_a_thin_wrapper_of_the_space():
    space = planner.ConfigurationSpace(CUP_TRAP.obstacles)
    once = planner.plan(CUP_TRAP.start, CUP_TRAP.goal, CUP_TRAP.obstacles)
    assert space.plan(CUP_TRAP.start, CUP_TRAP.goal) == once


def test_start_equal_goal_is_one_waypoint():
    result = planner.plan((3.0, 4.0), (3.0, 4.0), [box(10, 10, 20, 20)])
    assert result.waypoints == ((3.0, 4.0),)
    assert result.length == 0.0


def test_start_equal_goal_inside_an_obstacle_is_still_refused():
    with pytest.raises(planner.NoPathError, match="inside obstacle 0"):
        planner.plan((15.0, 15.0), (15.0, 15.0), [box(10, 10, 20, 20)])


@pytest.mark.parametrize("method", planner.METHODS)
def test_direct_visibility_is_two_waypoints(method):
    result = planner.plan((0, 0), (30, 5), [box(10, 10, 20, 20)], method=method)
    assert result.waypoints == ((0.0, 0.0), (30.0, 5.0))
    assert result.length == pytest.approx(np.hypot(30, 5), rel=1e-12)


def test_no_obstacles_at_all():
    assert planner.plan((0, 0), (3, 4), []).length == 5.0


def test_plan_is_frozen_and_complete():
    result = planner.plan(CONCAVE.start, CONCAVE.goal, CONCAVE.obstacles)
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.length = 0.0  # type: ignore[misc]
    assert isinstance(result.waypoints, tuple) and all(isinstance(w, tuple) for w in result.waypoints)
    assert result.obstacles_total == 3 and 0 < result.obstacles_used <= 3
    assert result.iterations >= 1 and result.rho is not None
    vg = planner.plan(CONCAVE.start, CONCAVE.goal, CONCAVE.obstacles, method="vg")
    assert vg.rho is None and vg.iterations == 1 and vg.obstacles_used == 3
    assert copy.deepcopy(result) == result


def test_shapely_and_vertex_lists_and_multipolygons_agree():
    from shapely.geometry import MultiPolygon

    a, b = box(10, -5, 12, 5), box(20, -2, 22, 8)
    as_lists = [list(a.exterior.coords), list(b.exterior.coords)[::-1]]
    one = planner.plan((0, 0), (30, 1), [a, b])
    two = planner.plan((0, 0), (30, 1), as_lists)
    three = planner.plan((0, 0), (30, 1), [MultiPolygon([a, b])])
    assert one.length == two.length == three.length
