"""Item and fence checks give the MISSION_ACK result the autopilots give."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from missions.records import Command, Frame, MissionResult, MissionType
from sim_harness.validation import fence_result, item_result
from tests.sim_harness.scenes import fence_items, item, square_mission

WAYPOINT = square_mission()[1]


@pytest.mark.parametrize(
    ("change", "result"),
    [
        ({}, MissionResult.ACCEPTED),
        ({"frame": 8}, MissionResult.UNSUPPORTED_FRAME),  # MAV_FRAME_BODY_NED
        ({"frame": Frame.MISSION}, MissionResult.UNSUPPORTED_FRAME),
        ({"param1": -1.0}, MissionResult.INVALID_PARAM1),
        ({"param2": -5.0}, MissionResult.INVALID_PARAM2),
        ({"x": 91 * 10**7}, MissionResult.INVALID_PARAM5_X),
        ({"y": -181 * 10**7}, MissionResult.INVALID_PARAM6_Y),
        ({"z": math.nan}, MissionResult.INVALID_PARAM7),
        ({"command": Command.NAV_FENCE_CIRCLE_INCLUSION}, MissionResult.UNSUPPORTED),
        ({"mission_type": MissionType.FENCE}, MissionResult.INVALID),
        ({"command": Command.DO_CHANGE_SPEED, "frame": Frame.MISSION, "param2": 5.0}, MissionResult.ACCEPTED),
    ],
)
def test_mission_item_checks(change, result):
    assert item_result(replace(WAYPOINT, **change), MissionType.MISSION) == result


@pytest.mark.parametrize(
    ("change", "result"),
    [
        # RTL uses no position: QGC and missions.path_to_mission write it in MAV_FRAME_MISSION.
        ({"command": Command.NAV_RETURN_TO_LAUNCH, "x": 0, "y": 0, "z": 0.0}, MissionResult.ACCEPTED),
        ({"command": Command.NAV_RETURN_TO_LAUNCH}, MissionResult.ACCEPTED),
        ({"command": Command.NAV_DELAY, "x": 0, "y": 0}, MissionResult.ACCEPTED),
        # LAND at lat/lon 0, 0 lands "here" and ignores the altitude.
        ({"command": Command.NAV_LAND, "x": 0, "y": 0}, MissionResult.ACCEPTED),
        # Items that use a position or an altitude still need a global frame.
        ({"command": Command.NAV_LAND}, MissionResult.UNSUPPORTED_FRAME),
        ({"command": Command.NAV_WAYPOINT, "x": 0, "y": 0}, MissionResult.UNSUPPORTED_FRAME),
        ({"command": Command.NAV_TAKEOFF, "x": 0, "y": 0}, MissionResult.UNSUPPORTED_FRAME),
        ({"command": Command.NAV_LOITER_UNLIM, "x": 0, "y": 0}, MissionResult.UNSUPPORTED_FRAME),
    ],
)
def test_mission_frame_is_accepted_only_where_no_position_is_used(change, result):
    item_in_mission_frame = replace(WAYPOINT, frame=Frame.MISSION, **change)
    assert item_result(item_in_mission_frame, MissionType.MISSION) == result


def test_fence_item_checks():
    vertex = fence_items()[0]
    assert item_result(vertex, MissionType.FENCE) == MissionResult.ACCEPTED
    assert item_result(replace(vertex, frame=8), MissionType.FENCE) == MissionResult.UNSUPPORTED_FRAME
    assert (
        item_result(replace(vertex, command=Command.NAV_WAYPOINT), MissionType.FENCE)
        == MissionResult.UNSUPPORTED
    )


def _fence(*shapes):
    out = []
    for shape in shapes:
        out.extend(replace(it, seq=len(out) + i) for i, it in enumerate(shape))
    return out


def _polygon(n, *, count=None, command=Command.NAV_FENCE_POLYGON_VERTEX_INCLUSION):
    return [
        item(0, command, 50 * math.cos(2 * math.pi * k / n), 50 * math.sin(2 * math.pi * k / n),
             frame=Frame.GLOBAL, mission_type=MissionType.FENCE, param1=float(n if count is None else count))
        for k in range(n)
    ]  # fmt: skip


def _circle(radius):
    fence = MissionType.FENCE
    circle = Command.NAV_FENCE_CIRCLE_EXCLUSION
    return [item(0, circle, 10, 10, frame=Frame.GLOBAL, mission_type=fence, param1=radius)]


@pytest.mark.parametrize(
    ("fence", "result"),
    [
        (fence_items(), MissionResult.ACCEPTED),
        ([], MissionResult.ACCEPTED),
        (_fence(_polygon(3), _circle(5.0)), MissionResult.ACCEPTED),
        (_fence(_polygon(2)), MissionResult.ERROR),  # fewer than 3 vertices
        (_fence(_polygon(4)[:3]), MissionResult.ERROR),  # polygon cut short
        (_fence(_polygon(4, count=4)[:2] + _polygon(4, count=5)[2:]), MissionResult.ERROR),  # counts disagree
        (_fence(_polygon(3, count=3.5)), MissionResult.ERROR),
        (_fence(_circle(0.0)), MissionResult.ERROR),
        (_fence(_circle(-3.0)), MissionResult.ERROR),
        (_fence(_circle(math.nan)), MissionResult.ERROR),
        (_fence([replace(_polygon(3)[0], x=95 * 10**7), *_polygon(3)[1:]]), MissionResult.ERROR),
        (
            _fence(_polygon(3), _polygon(4, command=Command.NAV_FENCE_POLYGON_VERTEX_EXCLUSION)),
            MissionResult.ACCEPTED,
        ),
    ],
)
def test_fence_structure(fence, result):
    assert fence_result(fence) == result
