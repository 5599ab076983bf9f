"""fence_to_local: metres, orientation, labels, circles that never let the vehicle into forbidden space."""

import math

import pytest
from shapely.geometry import Point, Polygon

from missions import (
    CIRCLE_ERROR_M,
    Circle,
    Fence,
    MissionValidationError,
    circle_polygon,
    circle_sides,
    fence_to_local,
)

from .scenes import FENCE, FRAME, ll, square


@pytest.mark.parametrize("radius_m", [1.0, 20.0, 35.5, 100.0, 1000.0])
@pytest.mark.parametrize("error_m", [0.05, CIRCLE_ERROR_M, 2.0])
def test_circle_polygons_bound_the_chord_error(radius_m, error_m):
    outer = circle_polygon((3.0, -4.0), radius_m, circumscribe=True, error_m=error_m)
    inner = circle_polygon((3.0, -4.0), radius_m, circumscribe=False, error_m=error_m)
    # circumscribing: contains the circle, vertices at most error_m out
    assert outer.buffer(1e-9).contains(Point(3.0, -4.0).buffer(radius_m, quad_segs=64))
    assert max(math.dist(c, (3.0, -4.0)) for c in outer.exterior.coords) <= radius_m + error_m + 1e-9
    # inscribed: inside the circle, edges at most error_m in
    assert all(math.dist(c, (3.0, -4.0)) <= radius_m + 1e-9 for c in inner.exterior.coords)
    assert inner.exterior.distance(Point(3.0, -4.0)) >= radius_m - error_m - 1e-9
    # the fewest sides: one side fewer would break the bound
    for circumscribe, polygon in ((True, outer), (False, inner)):
        sides = len(polygon.exterior.coords) - 1
        assert sides == circle_sides(radius_m, circumscribe=circumscribe, error_m=error_m)
        fewer = sides - 1
        if fewer >= 8:
            worse = (
                radius_m / math.cos(math.pi / fewer) - radius_m
                if circumscribe
                else radius_m * (1 - math.cos(math.pi / fewer))
            )
            assert worse > error_m


def test_local_fence_labels_orientation_and_semantics():
    extra = square(-300, -200, 10)
    local = fence_to_local(FENCE, FRAME, extra_obstacles=[extra])
    assert local.labels == (
        "exclusion polygon 1",
        "exclusion polygon 2",
        "exclusion circle 1",
        "exclusion circle 2",
        "obstacle 1",
    )
    for polygon in (local.inclusion, *local.exclusions):
        assert polygon.is_valid and polygon.exterior.is_ccw
    # several inclusion zones are intersected: the 600 m circle clips a corner of the polygon
    polygon = Polygon(FRAME.polygon_to_local(FENCE.inclusion_polygons[0]))
    assert local.inclusion.area < polygon.area
    assert local.inclusion.area == pytest.approx(
        polygon.intersection(Point(0, 0).buffer(600, quad_segs=256)).area, rel=1e-3
    )
    # metres are right: a 80 m square stays an 80 m square
    assert local.exclusions[0].area == pytest.approx(80.0 * 80.0, rel=1e-9)
    assert local.exclusions[2].contains(Point(250, 150).buffer(35.5))


def test_no_inclusion_is_unbounded():
    assert fence_to_local(Fence(exclusion_circles=(Circle(*ll(0, 0), 5.0),)), FRAME).inclusion is None


def test_inclusions_that_do_not_overlap():
    fence = Fence(inclusion_polygons=(square(0, 0, 10), square(100, 0, 10)))
    with pytest.raises(MissionValidationError, match="do not overlap"):
        fence_to_local(fence, FRAME)


def test_inclusions_overlapping_in_pieces():
    u_shape = tuple(
        ll(e, n) for e, n in ((0, 0), (30, 0), (30, 30), (20, 30), (20, 10), (10, 10), (10, 30), (0, 30))
    )
    bar = tuple(ll(e, n) for e, n in ((-5, 20), (35, 20), (35, 25), (-5, 25)))
    with pytest.raises(MissionValidationError, match="several pieces"):
        fence_to_local(Fence(inclusion_polygons=(u_shape, bar)), FRAME)


def test_bad_extra_obstacle_is_named():
    with pytest.raises(MissionValidationError, match="obstacle 2"):
        fence_to_local(Fence(), FRAME, extra_obstacles=[square(0, 0, 5), square(0, 0, 5)[:2]])
