"""path_to_mission: metres back to lat/lon, takeoff, cruise altitude, speed and final actions."""

import math

import pytest

from missions import AltitudeFrame, Command, MissionValidationError, mission_to_items, path_to_mission

from .scenes import FRAME, HOME

PATH = [(0.0, 0.0), (120.5, 80.25), (400.0, -33.0)]


def test_copter_mission_with_everything():
    mission = path_to_mission(
        PATH, FRAME, cruise_altitude_m=30.0, takeoff=True, final_action="land", speed_m_s=8.0, home=HOME
    )
    commands = [item.command for item in mission.items]
    assert commands == [
        Command.NAV_TAKEOFF,
        Command.DO_CHANGE_SPEED,
        Command.NAV_WAYPOINT,
        Command.NAV_WAYPOINT,
        Command.NAV_LAND,
    ]
    assert mission.home == HOME
    assert mission.items[1].params[1] == 8.0
    positioned = [i for i in mission.items if i.position is not None]
    for item, expected in zip(positioned, [*PATH, PATH[-1]], strict=True):
        assert math.dist(FRAME.to_local(*item.position), expected) < 1e-6
    assert all(i.altitude_m == 30.0 and i.frame == AltitudeFrame.RELATIVE for i in positioned[:-1])
    for autopilot in ("px4", "ardupilot"):
        assert mission_to_items(mission, autopilot=autopilot)


@pytest.mark.parametrize(
    ("action", "last"),
    [
        (None, Command.NAV_WAYPOINT),
        ("rtl", Command.NAV_RETURN_TO_LAUNCH),
        ("loiter", Command.NAV_LOITER_UNLIM),
    ],
)
def test_rover_without_takeoff(action, last):
    mission = path_to_mission(
        PATH, FRAME, cruise_altitude_m=1.0, takeoff=False, final_action=action, home=HOME
    )
    assert mission.items[0].command == Command.NAV_WAYPOINT
    assert mission.items[-1].command == last
    assert len([i for i in mission.items if i.command == Command.NAV_WAYPOINT]) == len(PATH)


def test_amsl_altitudes_add_home():
    mission = path_to_mission(
        PATH, FRAME, cruise_altitude_m=30.0, takeoff=False, home=HOME, altitude_frame="amsl"
    )
    assert {(i.altitude_m, i.frame) for i in mission.items} == {(518.0, AltitudeFrame.AMSL)}


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"cruise_altitude_m": 0.0}, "cruise altitude"),
        ({"speed_m_s": -1.0}, "speed"),
        ({"final_action": "crash"}, "'land', 'rtl', 'loiter'"),
    ],
)
def test_bad_requests(kwargs, message):
    arguments = {"cruise_altitude_m": 30.0, "takeoff": True, "home": HOME, **kwargs}
    with pytest.raises(MissionValidationError, match=message):
        path_to_mission(PATH, FRAME, **arguments)
    with pytest.raises(MissionValidationError, match="no points"):
        path_to_mission([], FRAME, cruise_altitude_m=30.0, takeoff=True, home=HOME)
