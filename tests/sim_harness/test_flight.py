"""The kinematic vehicle on its own: simulated time stepped directly, no sockets."""

from __future__ import annotations

import pytest

from missions.records import Command, Frame
from sim_harness.config import DEFAULT_HOME, VehicleType
from sim_harness.flight import Disarmed, Flight, ItemReached, LandedState
from sim_harness.modes import Mode
from tests.sim_harness.scenes import HOME_ALT, item, passes_in_order, square_mission, waypoint_targets


def make_flight(*, vehicle_type=VehicleType.COPTER, home_at_seq0=False, speed=10.0, climb=3.0) -> Flight:
    return Flight(
        home=DEFAULT_HOME, vehicle_type=vehicle_type, ground_speed_m_s=speed, climb_rate_m_s=climb,
        home_at_seq0=home_at_seq0,
    )  # fmt: skip


def fly(flight: Flight, *, step_s: float = 0.7, limit_s: float = 2000.0):
    events = []
    while flight.t_s < limit_s:
        events += flight.advance(step_s)
        if not flight.armed:
            break
    return events


@pytest.mark.parametrize("home_at_seq0", [False, True])
@pytest.mark.parametrize("step_s", [0.05, 0.7, 13.0])
def test_square_mission_passes_every_waypoint_in_order_and_lands(home_at_seq0, step_s):
    flight = make_flight(home_at_seq0=home_at_seq0)
    items = square_mission(home_item=home_at_seq0)
    flight.set_mission(tuple(items))
    flight.arm()
    flight.set_mode(Mode.MISSION)
    events = fly(flight, step_s=step_s)
    reached = [e.seq for e in events if isinstance(e, ItemReached)]
    first = 1 if home_at_seq0 else 0
    assert reached == list(range(first, len(items)))
    assert passes_in_order(flight.track, waypoint_targets(items, skip_home=home_at_seq0))
    assert isinstance(events[-1], Disarmed)
    assert flight.landed_state == LandedState.ON_GROUND
    assert flight.position[2] == pytest.approx(HOME_ALT)
    assert flight.mission_finished
    # Takeoff to 20 m at 3 m/s, 240 m at 10 m/s, land from 20 m: about 37 s of simulated time.
    assert 36.0 < flight.t_s < 40.0 + step_s


def test_leg_time_is_the_slower_of_horizontal_and_vertical():
    flight = make_flight(speed=5.0, climb=1.0)
    flight.set_mission((item(0, Command.NAV_WAYPOINT, 50, 0, 10.0, current=1),))
    flight.arm()
    flight.set_mode(Mode.MISSION)
    flight.advance(9.9)
    assert not flight.mission_finished
    flight.advance(0.2)
    assert flight.mission_finished  # max(50 m / 5 m/s, 10 m / 1 m/s) = 10 s
    assert flight.mode == Mode.HOLD


def test_loiter_time_holds_before_the_next_item():
    flight = make_flight()
    items = (
        item(0, Command.NAV_LOITER_TIME, 0, 0, 3.0, param1=20.0, current=1),
        item(1, Command.NAV_WAYPOINT, 10, 0, 3.0),
    )
    flight.set_mission(items)
    flight.arm()
    flight.set_mode(Mode.MISSION)
    flight.advance(10.0)
    assert flight.current_seq == 0
    flight.advance(12.0)
    assert flight.mission_finished


def test_do_jump_repeats_a_leg():
    flight = make_flight()
    items = (
        item(0, Command.NAV_WAYPOINT, 20, 0, 5.0, current=1),
        item(1, Command.NAV_WAYPOINT, 0, 0, 5.0),
        item(2, 177, frame=Frame.MISSION, param1=0, param2=2),  # DO_JUMP to 0, twice
    )
    flight.set_mission(items)
    flight.arm()
    flight.set_mode(Mode.MISSION)
    events = []
    while not flight.mission_finished and flight.t_s < 200:
        events += flight.advance(1.0)
    assert [e.seq for e in events if isinstance(e, ItemReached)] == [0, 1, 0, 1, 0, 1]


def test_rover_stays_on_the_ground():
    flight = make_flight(vehicle_type=VehicleType.ROVER)
    flight.set_mission(tuple(square_mission()))
    flight.arm()
    flight.set_mode(Mode.MISSION)
    for _ in range(100):
        flight.advance(1.0)
        assert flight.up_m == 0.0
    assert flight.mission_finished
    assert flight.armed, "a rover has nothing to land"


def test_takeoff_then_rtl_lands_at_home():
    flight = make_flight()
    flight.arm()
    flight.takeoff(12.0)
    flight.advance(10.0)
    assert flight.up_m == pytest.approx(12.0)
    assert flight.mode == Mode.HOLD
    flight.east_m, flight.north_m = 100.0, -50.0
    flight.set_mode(Mode.RTL)
    events = fly(flight)
    assert isinstance(events[-1], Disarmed)
    assert (flight.east_m, flight.north_m, flight.up_m) == (0.0, 0.0, 0.0)
    assert max(alt for *_, alt in flight.track) == pytest.approx(HOME_ALT + 15.0), "RTL climbs to 15 m first"


def test_disarmed_vehicle_does_not_move():
    flight = make_flight()
    flight.set_mission(tuple(square_mission()))
    flight.set_mode(Mode.MISSION)
    flight.advance(100.0)
    assert (flight.east_m, flight.north_m, flight.up_m) == (0.0, 0.0, 0.0)


def test_breaches_behave_as_their_count():
    from sim_harness import Breach, Breaches

    none = Breaches(0, ())
    one = Breaches(1, (Breach(1.0, 47.0, 8.0, 500.0, "exclusion circle 1"),))
    assert none == 0 and not none and len(none) == 0
    assert one == 1 and one and int(one) == 1 and len(one) == 1
    assert [b.zone for b in one] == ["exclusion circle 1"]
