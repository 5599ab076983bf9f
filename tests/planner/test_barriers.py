"""The arc search's heuristic (``planner.barriers``): a lower bound of the exact-clearance distance to the
goal that never drops faster than a path moves, so the search it guides stays exact.

Exact distances come from the arc search itself run as VG (every obstacle, no heuristic rounds), checked
against the inscribed lower bound in tests/planner/test_arcs.py; segments are checked with shapely.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point, box

import planner
import planner.arcsearch
from planner.barriers import goal_barriers
from planner.clearance import ArcMap
from planner.esovg import iterate
from planner.visibility import activate
from tests.planner.scenes import random_field
from tests.planner.test_arcs import ERROR, assert_clear, lower_bound

TOL = 1e-9


def _barriers(polys, start, goal, margin):
    arcs = ArcMap(np.asarray(polys, dtype=object), None, margin, TOL)
    active = activate(arcs.scene, np.ones(len(arcs.scene.entities) + 1, dtype=bool), TOL)
    return goal_barriers(active, np.asarray(start, float), np.asarray(goal, float), margin)


def _free_points(rng, polys, margin, count, size):
    union = shapely.union_all(polys)
    out = []
    while len(out) < count:
        p = rng.uniform(0.0, size, 2)
        if union.distance(Point(p)) > margin * 1.01:
            out.append(p)
    return np.asarray(out)


@pytest.mark.parametrize("seed", range(3))
def test_bound_lies_between_the_straight_line_and_the_exact_distance(seed):
    rng = np.random.default_rng(seed)
    polys = random_field(rng, 14, size=150.0)
    margin = float(rng.uniform(0.5, 3.0))
    start, goal = (-10.0, -10.0), (160.0, 160.0)
    bound = _barriers(polys, start, goal, margin).bound
    points = _free_points(rng, polys, margin, 12, 150.0)
    values = bound(points)
    straight = np.hypot(*(points - goal).T)
    assert np.all(values >= straight * (1 - 1e-12))
    for x, value in zip(points, values, strict=True):
        exact = planner.plan(tuple(x), goal, polys, margin=margin, corner_error=ERROR, method="vg").length
        assert value <= exact * (1 + 1e-9)


@pytest.mark.parametrize("seed", range(3))
def test_bound_changes_by_no_more_than_a_free_segment_is_long(seed):
    """Consistency: across a segment that keeps the margin the bound changes by at most its length."""
    rng = np.random.default_rng(10 + seed)
    polys = random_field(rng, 14, size=150.0)
    margin = 2.0
    bound = _barriers(polys, (-10.0, -10.0), (160.0, 160.0), margin).bound
    grown = shapely.union_all(polys)
    points = _free_points(rng, polys, margin, 40, 150.0)
    values = bound(points)
    pairs = 0
    for i in range(len(points)):
        for j in range(i + 1, len(points)):
            if grown.distance(LineString([points[i], points[j]])) < margin:
                continue
            pairs += 1
            step = math.dist(points[i], points[j])
            assert abs(values[i] - values[j]) <= step + 1e-9 * max(values[i], values[j])
    assert pairs > 20


def test_a_wall_across_the_way_lifts_the_bound_to_its_end():
    """Behind a wall the bound goes round the wall's end: it beats the straight line and stays below
    the exact length."""
    margin = 2.0
    wall = box(48.0, -40.0, 52.0, 40.0)
    start, goal = (0.0, 0.0), (100.0, 0.0)
    value = float(_barriers([wall], start, goal, margin).bound(np.array([start]))[0])
    exact = planner.plan(start, goal, [wall], margin=margin, corner_error=ERROR).length
    assert 100.0 + 20.0 < value <= exact * (1 + 1e-9)


def test_slalom_walls_plan_exactly():
    """Walls with alternating gaps (where the heuristic prunes most): IESOVG equals the all-obstacles
    search and lies within [L, 1.001 L] of the inscribed lower bound."""
    walls = []
    for k, x in enumerate((30.0, 60.0, 90.0)):
        gap = 20.0 if k % 2 == 0 else 80.0
        walls += [box(x - 1.5, -200.0, x + 1.5, gap - 6.0), box(x - 1.5, gap + 6.0, x + 1.5, 300.0)]
    rng = np.random.default_rng(3)
    clutter = [
        p for p in random_field(rng, 10, size=110.0, r=(2.0, 5.0)) if all(p.distance(w) > 2.0 for w in walls)
    ]
    obstacles = walls + clutter
    start, goal, margin = (0.0, 50.0), (120.0, 50.0), 1.5
    ies = planner.plan(start, goal, obstacles, margin=margin, corner_error=ERROR)
    vg = planner.plan(start, goal, obstacles, margin=margin, corner_error=ERROR, method="vg")
    assert ies.length == pytest.approx(vg.length, rel=1e-9) and ies.optimal
    low = lower_bound(start, goal, obstacles, margin)
    assert low * (1 - 1e-9) <= ies.length <= 1.001 * low
    assert_clear(ies, obstacles, margin)


def test_blunted_tips_take_the_obstacles_beside_start_and_goal():
    """``iterate(tip=...)``: the first round's space also holds a band round the base line, so an
    obstacle just beside the start, outside the rhombus's thin tip, is searched at once."""
    beside = box(30.0, 6.0, 40.0, 12.0)  # 6 m off the line, where the tip is at most 4.9 m wide
    far = box(500.0, 300.0, 510.0, 310.0)
    entities = np.asarray([beside, far], dtype=object)
    tree = shapely.STRtree(entities)
    start, goal = np.array([0.0, 0.0]), np.array([1000.0, 0.0])
    masks = []

    def search(mask):
        masks.append(mask.copy())
        return [start, goal]

    def meeting(path):
        return np.zeros(0, dtype=np.intp)

    plain = iterate(start, goal, rho=14.0, rho_step=8.0, rounds=1, entities=entities, tree=tree,
                    search=search, meeting=meeting, reach=0.0)  # fmt: skip
    blunt = iterate(start, goal, rho=14.0, rho_step=8.0, rounds=1, entities=entities, tree=tree,
                    search=search, meeting=meeting, reach=0.0, tip=0.25)  # fmt: skip
    assert plain.certified and blunt.certified
    assert masks[0].tolist() == [False, False] and masks[1].tolist() == [True, False]


@pytest.mark.parametrize("seed", range(4))
def test_lengths_do_not_depend_on_when_the_barriers_start(seed, monkeypatch):
    """Keys take the barriers' bound after a few settled states; from the first state, from the third
    or never, the search finds the same exact length."""
    rng = np.random.default_rng(20 + seed)
    polys = random_field(rng, 16, size=150.0)
    start, goal, margin = (-10.0, -10.0), (160.0, 160.0), float(rng.uniform(1.0, 3.0))
    lengths = []
    for after in (0, 3, 10**9):
        monkeypatch.setattr(planner.arcsearch, "BARRIERS_AFTER", after)
        lengths.append(planner.plan(start, goal, polys, margin=margin, corner_error=ERROR).length)
    assert lengths[0] == pytest.approx(lengths[2], rel=1e-9)
    assert lengths[1] == pytest.approx(lengths[2], rel=1e-9)
