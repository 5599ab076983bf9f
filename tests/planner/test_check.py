"""The independent leg check rejects what the search must never return."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import box

import planner
from planner.check import check_path


def _check(points, obstacles, fence=None, margin=0.0, blocked=None):
    obstacles = np.array(obstacles, dtype=object)
    blocked = obstacles if blocked is None else np.array(blocked, dtype=object)
    check_path(
        [np.asarray(p, dtype=float) for p in points],
        obstacles=obstacles,
        obstacle_tree=shapely.STRtree(obstacles),
        fence=fence,
        margin=margin,
        blocked=blocked,
        blocked_tree=shapely.STRtree(blocked),
        region=fence,
    )


def test_a_leg_through_an_obstacle_is_an_error():
    with pytest.raises(planner.PathCheckError, match="leg 0"):
        _check([(0, 0), (10, 0)], [box(4, -1, 6, 1)])


def test_a_leg_too_close_is_an_error():
    with pytest.raises(planner.PathCheckError, match=r"comes 0\.5"):
        _check([(0, 0), (10, 0)], [box(4, 0.5, 6, 1)], margin=1.0, blocked=[box(40, 40, 41, 41)])


def test_a_leg_outside_the_fence_is_an_error():
    with pytest.raises(planner.PathCheckError, match="fence"):
        _check([(0, 0), (10, 0), (10, 20)], [box(40, 40, 41, 41)], fence=box(-1, -1, 11, 11))


def test_grazing_and_edge_running_legs_pass():
    _check([(0, 0), (4, 0), (6, 0), (10, 0)], [box(4, 0, 6, 1)])
    _check([(0, 2), (10, 0)], [box(4, -3, 5, 0)])
