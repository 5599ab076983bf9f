"""Fence geometry and breach counting on their own (local metres, checked against hand-made tracks)."""

from __future__ import annotations

import pytest

from missions.records import Command, Frame, MissionType
from sim_harness.config import DEFAULT_HOME, VehicleType
from sim_harness.fence import BreachMonitor, FenceGeometry
from sim_harness.flight import Flight
from tests.sim_harness.scenes import fence_items, item

FLIGHT = Flight(home=DEFAULT_HOME, vehicle_type=VehicleType.COPTER, ground_speed_m_s=10, climb_rate_m_s=3,
                home_at_seq0=False)  # fmt: skip


def fix(t, east, north):
    lat, lon = FLIGHT.to_global(east, north)
    return (t, lat, lon, DEFAULT_HOME[2])


def geometry(*, intersect=False):
    # fence_items(): inclusion square +-200 m, exclusion triangle near (e 100..150, n 100..150), circle r 25 m
    # at (e -100, n -100).
    return FenceGeometry(fence_items(), FLIGHT.to_local, intersect=intersect)


@pytest.mark.parametrize(
    ("east", "north", "zone"),
    [
        (0, 0, None),
        (250, 0, "outside inclusion fence"),
        (-100, -100, "exclusion circle 1"),
        (-100, -80, "exclusion circle 1"),
        (-100, -70, None),
        (120, 115, "exclusion polygon 1"),
    ],
)
def test_violation_names_the_zone(east, north, zone):
    assert geometry().violation(east, north) == zone


def test_a_leg_through_an_exclusion_zone_breaks_it_even_when_both_ends_are_clear():
    assert geometry().segment_violation((-150, -100), (-50, -100)) == "exclusion circle 1"
    assert geometry().segment_violation((-150, -50), (-50, -50)) is None


def test_breaches_are_counted_once_per_excursion():
    monitor = BreachMonitor(geometry())
    track = [fix(0, 0, 0), fix(1, 190, 0), fix(2, 250, 0), fix(3, 260, 0), fix(4, 150, 0), fix(5, 250, 0)]
    breaches = monitor.check(track[:4], FLIGHT.to_local)
    assert [b.zone for b in breaches] == ["outside inclusion fence"]
    assert monitor.in_breach
    breaches = monitor.check(track, FLIGHT.to_local)
    assert len(breaches) == 1 and breaches[0].t_s == 5
    assert len(monitor.details) == 2


def test_inclusion_zones_union_for_px4_intersection_for_ardupilot():
    # a second inclusion circle east of the square: inside it but outside the square
    extra = list(fence_items())
    circle = Command.NAV_FENCE_CIRCLE_INCLUSION
    extra.append(
        item(len(extra), circle, 0, 400, frame=Frame.GLOBAL, mission_type=MissionType.FENCE, param1=100.0)
    )
    px4 = FenceGeometry(extra, FLIGHT.to_local, intersect=False)
    ardupilot = FenceGeometry(extra, FLIGHT.to_local, intersect=True)
    assert px4.violation(400, 0) is None
    assert ardupilot.violation(400, 0) == "outside inclusion fence"
    assert ardupilot.violation(0, 0) == "outside inclusion fence", "home is outside the circle: not in both"
