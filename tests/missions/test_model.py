"""The model normalises and validates what it is given."""

import math

import pytest

from missions import (
    AltitudeFrame,
    Circle,
    Command,
    Fence,
    Mission,
    MissionValidationError,
    Scenario,
    VehicleType,
    Waypoint,
)

from .scenes import HOME, ll, square

TRIANGLE = (ll(0, 0), ll(100, 0), ll(0, 100))


def test_polygons_are_tuples_and_lose_the_closing_vertex():
    fence = Fence(exclusion_polygons=[[*TRIANGLE, TRIANGLE[0]]])
    assert fence.exclusion_polygons == (TRIANGLE,)
    assert isinstance(fence.exclusion_polygons[0], tuple)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"exclusion_polygons": [TRIANGLE[:2]]}, "fence exclusion polygon 1: 2 vertices"),
        (
            {"inclusion_polygons": [TRIANGLE, ((91.0, 8.0), (47, 8.1), (47.1, 8.1))]},
            "inclusion polygon 2 vertex 1: latitude",
        ),
        ({"exclusion_polygons": [(ll(0, 0), ll(100, 100), ll(100, 0), ll(0, 150))]}, "intersects itself"),
        ({"exclusion_polygons": [((47.0, 8.0), (47.0, 8.001), (47.0, 8.002))]}, "no area"),
        ({"return_point": (47.0, 181.0)}, "fence return point: longitude"),
    ],
)
def test_bad_fences_name_the_element(kwargs, message):
    with pytest.raises(MissionValidationError, match=message):
        Fence(**kwargs)


def test_circle_radius_must_be_positive():
    for radius in (0.0, -1.0, math.nan):
        with pytest.raises(MissionValidationError, match="radius"):
            Circle(47.0, 8.0, radius)


def test_waypoint_keeps_acceptance_radius_out_of_params():
    wp = Waypoint(47.0, 8.0, 10.0, params=(0.0, 3.0, 0.0, None))
    assert wp.acceptance_radius_m == 3.0
    assert wp.params == (0.0, 0.0, 0.0, None)
    assert Waypoint(47.0, 8.0, 10.0, acceptance_radius_m=0.0).acceptance_radius_m is None


def test_waypoint_rejects_nan_and_unknown_values():
    with pytest.raises(MissionValidationError, match="not finite"):
        Waypoint(47.0, 8.0, math.nan)
    with pytest.raises(MissionValidationError, match="unknown command"):
        Waypoint(47.0, 8.0, 10.0, command=12345)
    with pytest.raises(MissionValidationError, match="does not belong"):
        Waypoint(47.0, 8.0, 10.0, command=Command.NAV_FENCE_CIRCLE_EXCLUSION)
    with pytest.raises(MissionValidationError, match="'relative', 'amsl', 'terrain'"):
        Waypoint(47.0, 8.0, 10.0, frame="relativ")
    with pytest.raises(MissionValidationError, match="takes no position"):
        Waypoint(47.0, 8.0, None, command=Command.NAV_RETURN_TO_LAUNCH)


def test_strings_become_enums():
    assert Waypoint(47.0, 8.0, 1.0, frame="AMSL").frame is AltitudeFrame.AMSL
    scenario = Scenario(HOME, None, ll(500, 0), vehicle_type="rover")
    assert scenario.vehicle_type is VehicleType.ROVER
    assert scenario.start_position == HOME.position


def test_mission_home_is_amsl():
    mission = Mission((Waypoint(47.0, 8.0, 10.0),), home=Waypoint(47.0, 8.0, 400.0))
    assert mission.home.frame is AltitudeFrame.AMSL


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"margin_m": -1}, "margin_m"),
        ({"cruise_altitude_m": 0}, "cruise_altitude_m"),
        ({"vehicle_type": "boat"}, "'copter', 'plane', 'rover'"),
        ({"obstacles": [square(0, 0, 10)[:2]]}, "scenario obstacle 1"),
    ],
)
def test_bad_scenarios(kwargs, message):
    with pytest.raises(MissionValidationError, match=message):
        Scenario(HOME, None, ll(500, 0), **kwargs)
