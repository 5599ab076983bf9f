"""The benchmark fields are deterministic, well formed and non-overlapping."""

import itertools
import math

import pytest
import shapely

from bench.fields import (
    CLEAR_M,
    MIN_GAP_M,
    RADIUS_M,
    clutter_field,
    paper_side_m,
    random_field,
    slalom_field,
)


def _shapes(field):
    return [shapely.Polygon(ring) for ring in field.obstacles]


def _min_gap(shapes):
    tree = shapely.STRtree(shapes)
    pairs = tree.query(shapes, predicate="dwithin", distance=MIN_GAP_M * 0.999)
    return [(int(i), int(j)) for i, j in pairs.T if i < j]


@pytest.mark.parametrize(
    "make",
    [lambda s: random_field(40, s), lambda s: slalom_field(3, 20, s), lambda s: clutter_field(30, 3, s)],
)
def test_same_seed_same_field_other_seed_other_field(make):
    assert make(1) == make(1)
    assert make(1).obstacles != make(2).obstacles


@pytest.mark.parametrize("field", [random_field(150), slalom_field(4, 40), clutter_field(60, pairs=4)])
def test_obstacles_are_valid_convex_ccw_and_keep_apart(field):
    shapes = _shapes(field)
    assert all(s.is_valid and s.area > 0 for s in shapes)
    assert all(s.exterior.is_ccw for s in shapes)
    assert all(s.convex_hull.area == pytest.approx(s.area, rel=1e-9) for s in shapes)
    assert _min_gap(shapes) == []


def test_paper_field_shape():
    field = random_field(200, seed=3)
    assert field.n == 200
    assert field.start == (0.0, 0.0) and field.goal == (1000.0, 1000.0)
    square = shapely.box(0.0, 0.0, 1000.0, 1000.0)
    for ring in field.obstacles:
        assert 4 <= len(ring) <= 8
        shape = shapely.Polygon(ring)
        assert square.contains(shape)
        assert RADIUS_M[0] * 0.7 <= shapely.minimum_bounding_radius(shape) <= RADIUS_M[1] + 1e-9
        assert shape.distance(shapely.Point(field.start)) >= CLEAR_M
        assert shape.distance(shapely.Point(field.goal)) >= CLEAR_M


def test_large_fields_keep_the_density_of_the_densest_paper_table():
    assert paper_side_m(500) == 1000.0
    assert paper_side_m(1000) ** 2 / 1000 == pytest.approx(1000.0**2 / 200)
    field = random_field(1000)
    side = paper_side_m(1000)
    assert field.goal == (side, side)
    assert _min_gap(_shapes(field)) == []


def test_slalom_walls_block_the_straight_line():
    field = slalom_field(6, 30)
    line = shapely.LineString([field.start, field.goal])
    walls = _shapes(field)[: 2 * 6]
    assert sum(line.intersects(w) for w in walls) == 6


def test_clutter_queries_are_free_and_far_apart():
    field = clutter_field(80, pairs=6, seed=4)
    side = field.bounds[2]
    union = shapely.union_all(_shapes(field))
    assert len(field.queries) == 6
    for a, b in field.queries:
        assert math.dist(a, b) >= side / 2
        assert union.distance(shapely.Point(a)) > 0 and union.distance(shapely.Point(b)) > 0


def test_obstacle_pairs_exactly_apart_in_a_small_field():
    shapes = _shapes(random_field(25, seed=9))
    assert all(a.distance(b) >= MIN_GAP_M for a, b in itertools.combinations(shapes, 2))
