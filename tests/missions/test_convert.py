"""Model <-> MISSION_ITEM_INT-shaped records, both autopilot flavours, and their validation."""

import dataclasses
import math

import pytest

from missions import (
    Command,
    Fence,
    Frame,
    Mission,
    MissionItemRecord,
    MissionType,
    MissionValidationError,
    Waypoint,
    deg_to_e7,
    fence_to_items,
    items_to_fence,
    items_to_mission,
    items_to_rally,
    mission_to_items,
    rally_to_items,
)

from .scenes import FENCE, HOME, MISSION, RALLY, ll


def _close(a: float | None, b: float | None) -> bool:
    return a == b or (a is not None and b is not None and abs(a - b) <= 0.6e-7)


def assert_same_mission(a: Mission, b: Mission) -> None:
    """Equal up to the 1e-7 degree rounding of x/y."""
    assert len(a.items) == len(b.items)
    for x, y in zip(a.items, b.items, strict=True):
        assert _close(x.latitude_deg, y.latitude_deg) and _close(x.longitude_deg, y.longitude_deg)
        assert dataclasses.replace(x, latitude_deg=y.latitude_deg, longitude_deg=y.longitude_deg) == y


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_mission_round_trip(autopilot):
    items = mission_to_items(MISSION, autopilot=autopilot)
    assert [i.seq for i in items] == list(range(len(items)))
    assert [i.current for i in items] == [1] + [0] * (len(items) - 1)
    assert all(i.mission_type == MissionType.MISSION for i in items)
    back = items_to_mission(items, autopilot=autopilot)
    assert_same_mission(back, MISSION)
    assert mission_to_items(back, autopilot=autopilot) == items


def test_ardupilot_seq_0_is_home_px4_has_none():
    ap = mission_to_items(MISSION, autopilot="ardupilot")
    px4 = mission_to_items(MISSION, autopilot="px4")
    assert len(ap) == len(px4) + 1
    assert (ap[0].command, ap[0].frame, ap[0].z) == (Command.NAV_WAYPOINT, Frame.GLOBAL_INT, HOME.altitude_m)
    assert (ap[0].x, ap[0].y) == (deg_to_e7(HOME.latitude_deg), deg_to_e7(HOME.longitude_deg))
    assert items_to_mission(ap, autopilot="ardupilot").home.altitude_m == 488.0
    assert items_to_mission(px4, autopilot="px4").home is None


def test_wire_conventions():
    items = mission_to_items(MISSION, autopilot="px4")
    takeoff, speed, waypoint = items[0], items[1], items[2]
    assert math.isnan(takeoff.param4)  # unset yaw
    assert (speed.frame, speed.x, speed.y, speed.z) == (Frame.MISSION, 0, 0, 0.0)
    assert waypoint.param2 == 2.5 and waypoint.frame == Frame.GLOBAL_RELATIVE_ALT_INT
    assert {i.frame for i in items[3:5]} == {Frame.GLOBAL_INT, Frame.GLOBAL_TERRAIN_ALT_INT}


def test_x_y_are_rounded_not_truncated():
    lat, lon = 47.12345678999, -8.12345678999
    mission = Mission((Waypoint(lat, lon, 10.0),))
    item = mission_to_items(mission, autopilot="px4")[0]
    assert (item.x, item.y) == (471234568, -81234568)


def test_fence_round_trip_is_exact_at_e7():
    items = fence_to_items(FENCE)
    assert all(i.frame == Frame.GLOBAL_INT and i.mission_type == MissionType.FENCE for i in items)
    assert [i.seq for i in items] == list(range(len(items)))
    assert {i.command for i in items} == set(range(5000, 5005))
    back = items_to_fence(items)
    assert fence_to_items(back) == items
    assert len(back.exclusion_polygons) == 2 and back.exclusion_circles[0].radius_m == 35.5


def test_rally_round_trip():
    items = rally_to_items(RALLY)
    assert all(i.command == Command.NAV_RALLY_POINT and i.mission_type == MissionType.RALLY for i in items)
    assert rally_to_items(items_to_rally(items)) == items


def _polygon_items(vertices) -> list[MissionItemRecord]:
    """Exclusion-polygon items for any vertices, even ones the model would refuse."""
    return [
        MissionItemRecord(
            seq, 5, 5002, 0, 1, float(len(vertices)), 0, 0, 0, deg_to_e7(lat), deg_to_e7(lon), 0.0, 1
        )
        for seq, (lat, lon) in enumerate(vertices)
    ]


TRIANGLE = (ll(0, 0), ll(100, 0), ll(50, 100))
BASE = fence_to_items(Fence(exclusion_polygons=(TRIANGLE,), exclusion_circles=()))


def _edit(items, index, **changes):
    items = list(items)
    items[index] = dataclasses.replace(items[index], **changes)
    return items


def _circle(**changes):
    item = MissionItemRecord(0, 5, 5004, 0, 1, 20.0, 0, 0, 0, 473977420, 85455940, 0.0, 1)
    return [dataclasses.replace(item, **changes)]


@pytest.mark.parametrize(
    ("items", "message"),
    [
        (_edit(BASE, 1, param1=4.0), "fence item 1: expected vertex 2 of 3"),
        (BASE[:2], "fence item 0: the polygon needs 3 vertices, only 2 follow"),
        ([dataclasses.replace(i, param1=2.0) for i in BASE[:2]], "fence item 0: vertex count 2"),
        (_edit(BASE, 2, x=910000000), "fence item 2: latitude 91.0 out of range"),
        (_edit(BASE, 2, y=-1810000000), "fence item 2: longitude"),
        (_circle(param1=0.0), "fence item 0: circle radius 0.0"),
        (_circle(param1=-5.0), "fence item 0: circle radius -5.0"),
        (_circle(command=5099), "fence item 0: unknown fence command 5099"),
        (_circle(frame=7), "fence item 0: unknown or unsupported frame 7"),
        (_circle(seq=3), "fence item 0: seq 3, expected 0"),
        (_circle(mission_type=0), "fence item 0: mission_type 0, expected 1"),
        (
            _polygon_items((ll(0, 0), ll(100, 100), ll(100, 0), ll(0, 150))),
            "fence item 0: the polygon intersects itself",
        ),
        ([*_circle(command=5000), *_circle(command=5000, seq=1)], "fence item 1: a second return point"),
    ],
)
def test_bad_fence_items_name_the_item(items, message):
    with pytest.raises(MissionValidationError, match=message):
        items_to_fence(items)


MISSION_ITEMS = mission_to_items(MISSION, autopilot="px4")


@pytest.mark.parametrize(
    ("items", "message"),
    [
        (_edit(MISSION_ITEMS, 2, command=4242), "mission item 2: unknown command 4242"),
        (_edit(MISSION_ITEMS, 2, command=177), "mission item 2: unknown command 177"),  # DO_JUMP: refused
        (_edit(MISSION_ITEMS, 2, command=5001), "mission item 2: command NAV_FENCE_POLYGON_VERTEX_INCLUSION"),
        (_edit(MISSION_ITEMS, 2, frame=1), "mission item 2: unknown or unsupported frame 1"),
        (_edit(MISSION_ITEMS, 3, x=-950000000), "mission item 3: latitude -95.0"),
        (_edit(MISSION_ITEMS, 2, x=0, y=0), "mission item 2: NAV_WAYPOINT has no position"),
        (_edit(MISSION_ITEMS, 4, seq=9), "mission item 4: seq 9"),
        (_edit(MISSION_ITEMS, 0, mission_type=1), "mission item 0: mission_type 1"),
    ],
)
def test_bad_mission_items_name_the_item(items, message):
    with pytest.raises(MissionValidationError, match=message):
        items_to_mission(items, autopilot="px4")


def test_unwritable_missions():
    with pytest.raises(
        MissionValidationError, match="mission item 0: NAV_WAYPOINT needs a position and an altitude"
    ):
        mission_to_items(Mission((Waypoint(47.0, 8.0, None),)), autopilot="px4")
    with pytest.raises(MissionValidationError, match="no items"):
        mission_to_items(Mission(()), autopilot="px4")
    with pytest.raises(MissionValidationError, match="'px4', 'ardupilot'"):
        mission_to_items(MISSION, autopilot="inav")


def test_bad_rally_items():
    items = rally_to_items(RALLY)
    with pytest.raises(MissionValidationError, match="rally item 1: frame 5"):
        items_to_rally(_edit(items, 1, frame=5))
    with pytest.raises(MissionValidationError, match="rally item 0: command 16"):
        items_to_rally(_edit(items, 0, command=16))
