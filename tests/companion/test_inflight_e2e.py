"""`companion run` re-plans a mission the vehicle is flying: the demo at speed-up, a zone dropped across the
leg it is on, and the flight goes on around it to every remaining target, for both autopilot flavours.

The oracle is the simulated vehicle's own record: its breach counter (FENCE_STATUS), the items it reports
reached (MISSION_ITEM_REACHED) and its current item after each mission change, plus the flown track checked
against the new zone with shapely.
"""

from __future__ import annotations

import asyncio
import itertools
import math
import time

import pytest

import missions
from companion.demo import track_breaches, vehicle_config
from companion.errors import ConnectionTimeout
from companion.files import load_scenario
from companion.inflight import set_current
from companion.options import PlanOptions
from companion.planning import local_fence, plan_route
from companion.route_command import route_live
from companion.service import run_service
from companion.session import LinkOptions, VehicleSession
from companion.urls import parse_url
from tests.companion.events import collected
from tests.companion.scenes import FRAME, HOME, flown_points

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(60)]
SPEEDUP = 12.0
SIDE_M = 30.0
"""The new zone: a square this wide across the active leg, at `AHEAD` of its length."""
AHEAD = 0.75
SCENARIO = load_scenario(str(missions.example_path("demo.yaml")))
VEHICLE_FENCE = vehicle_config(SCENARIO).plan.fence


def demo_items(autopilot: str) -> list:
    """The demo mission as `companion demo` flies it (takeoff, the IESOVG route, land)."""
    home = missions.Waypoint(*HOME, frame="amsl")
    route = plan_route(SCENARIO.fence, FRAME, HOME[:2], SCENARIO.goal, home=home,
                       margin_m=SCENARIO.margin_m, cruise_altitude_m=SCENARIO.cruise_altitude_m,
                       takeoff=True, final_action="land", extra_obstacles=SCENARIO.obstacles)  # fmt: skip
    return missions.mission_to_items(route.mission, autopilot=autopilot)


def longest_leg(items, autopilot: str) -> tuple[int, tuple[float, float], tuple[float, float]]:
    """(seq of its target, start, end) of the longest leg after the first (metres east/north of home)."""
    first = 1 if autopilot == "ardupilot" else 0
    points = flown_points(items, autopilot)[1:]  # one per item from `first`: takeoff, waypoints, land
    legs = [(math.dist(a, b), i + 1) for i, (a, b) in enumerate(itertools.pairwise(points))][1:]
    _length, i = max(legs)
    return first + i, points[i - 1], points[i]


def square_across(a, b) -> tuple[tuple[float, float], ...]:
    """A square of SIDE_M centred on the leg a -> b at AHEAD of its length, turned with the leg."""
    cx, cy = a[0] + AHEAD * (b[0] - a[0]), a[1] + AHEAD * (b[1] - a[1])
    heading = math.atan2(b[1] - a[1], b[0] - a[0])
    h = SIDE_M / 2
    corners = ((-h, -h), (h, -h), (h, h), (-h, h))
    c, s = math.cos(heading), math.sin(heading)
    return tuple((cx + x * c - y * s, cy + x * s + y * c) for x, y in corners)


def with_zone(square_m) -> missions.Fence:
    f = VEHICLE_FENCE
    zone = tuple(FRAME.to_global(e, n) for e, n in square_m)
    return missions.Fence(inclusion_polygons=f.inclusion_polygons,
                          exclusion_polygons=(*f.exclusion_polygons, zone),
                          inclusion_circles=f.inclusion_circles, exclusion_circles=f.exclusion_circles,
                          return_point=f.return_point)  # fmt: skip


async def _until(predicate, what: str, log: list[str], timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, f"no {what} within {timeout_s:g} s: {log}"
        await asyncio.sleep(0.02)


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_a_zone_dropped_on_the_active_leg_is_flown_around_to_every_remaining_target(start_vehicle, autopilot):
    old = demo_items(autopilot)
    target, a, b = longest_leg(old, autopilot)
    square = square_across(a, b)
    handle = start_vehicle(autopilot, plan=vehicle_config(SCENARIO).plan, speedup=SPEEDUP)
    sim = handle.vehicle
    handle.call(sim.set_mission, old)
    log: list[str] = []

    async def fly() -> object:
        stop = asyncio.Event()
        options = LinkOptions(connect=parse_url(f"udpout://127.0.0.1:{handle.address[1]}"), timeout_s=8.0)
        with collected(log):
            async with VehicleSession(options, log=log.append) as session:
                serving = run_service(session, options=PlanOptions(), stop=stop, poll_s=0.2)
                service = asyncio.create_task(serving)
                try:
                    first_round = lambda: any("clear the fence" in line for line in log)  # noqa: E731
                    await _until(first_round, "first round", log, 10)
                    await session.start_mission()
                    await _until(lambda: sim.current_log[-1][2] == target, f"leg to item {target}", log, 20)
                    changed = sim.current_log[-1]
                    handle.call(sim.set_fence, missions.fence_to_items(with_zone(square)))
                    await _until(lambda: sim.mission_finished or not sim.armed, "end of the mission", log, 30)
                finally:
                    stop.set()
                return await service, changed

    counts, (_t, version, _seq) = asyncio.run(fly())
    assert counts.uploads == 1 and counts.errors == 0, log
    new = sim.mission
    kept = {(i.command, i.x, i.y) for i in old}
    detours = [i.seq for i in new if (i.command, i.x, i.y) not in kept]
    assert detours and detours[0] == target, (detours, target)  # the active leg was re-planned first
    after = [seq for _t, v, seq in sim.current_log if v > version]
    assert after[0] == detours[0], after  # the upload's current item: the detour, never 0 or past it
    assert sorted(after) == after and 0 not in after
    remaining = [(i.x, i.y) for i in old[target:]]
    reached_seqs = [seq for _t, v, seq in sim.reached if v > version]
    assert min(reached_seqs) >= target  # nothing flown before the change is flown again
    reached = [(new[seq].x, new[seq].y) for seq in reached_seqs]
    assert [p for p in reached if p in remaining] == remaining, log  # every target left, in order
    # ArduPilot keeps its index across the upload, so the companion sets the item; PX4 takes the upload's
    # flag, and a set sent after it had flown on would send it back to an item it had reached
    sets = sim.counters.get("rx_MISSION_SET_CURRENT", 0)
    assert sets >= 1 if autopilot == "ardupilot" else sets == 0, sets
    assert sim.breaches.count == 0, sim.breaches
    zone_fence = local_fence(with_zone(square), FRAME, source="test")
    assert track_breaches(sim.track, zone_fence, FRAME) == 0


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_route_in_flight_goes_on_at_its_first_leg_not_at_the_old_index(start_vehicle, autopilot):
    old = demo_items(autopilot)
    handle = start_vehicle(autopilot, plan=vehicle_config(SCENARIO).plan, speedup=SPEEDUP)
    sim = handle.vehicle
    handle.call(sim.set_mission, old)
    first = 1 if autopilot == "ardupilot" else 0
    target, _a, _b = longest_leg(old, autopilot)
    log: list[str] = []

    async def fly() -> int:
        options = LinkOptions(connect=parse_url(f"udpout://127.0.0.1:{handle.address[1]}"), timeout_s=8.0)
        async with VehicleSession(options, log=log.append) as session:
            await session.start_mission()
            await _until(lambda: sim.current_log[-1][2] == target, f"leg to item {target}", log, 20)
            await asyncio.sleep(0.3)  # along it, clear of the corners that hug the zones' margins
            version = sim.current_log[-1][1]
            await route_live(session, FRAME.to_global(650, -150), options=PlanOptions())
            await _until(lambda: any(v > version for _t, v, _s in sim.reached), "an item reached", log, 10)
            return version

    version = asyncio.run(fly())
    after = [seq for _t, v, seq in sim.current_log if v > version]
    if autopilot == "px4":
        assert after[0] == first + 1, after  # flagged in the upload: never seq 0, never the old index
    else:
        assert after[:2] == [min(target, len(sim.mission) - 1), first + 1], after  # kept index, then set
    assert next(seq for _t, v, seq in sim.reached if v > version) == first + 1
    sets = sim.counters.get("rx_MISSION_SET_CURRENT", 0)  # PX4 took the flag: no set to race its flight
    assert sets >= 1 if autopilot == "ardupilot" else sets == 0, sets
    assert sim.breaches.count == 0


def test_set_current_is_confirmed_by_mission_current_or_times_out(start_vehicle):
    handle = start_vehicle("px4", plan=vehicle_config(SCENARIO).plan)
    items = demo_items("px4")
    handle.call(handle.vehicle.set_mission, items)

    async def both() -> str:
        options = LinkOptions(connect=parse_url(f"udpout://127.0.0.1:{handle.address[1]}"), timeout_s=8.0)
        async with VehicleSession(options, log=lambda _line: None) as session:
            await set_current(session, 3, timeout_s=3.0)
            assert session.state.mission_seq == 3
            with pytest.raises(ConnectionTimeout) as refused:
                await set_current(session, len(items), timeout_s=1.2)  # no such item: never confirmed
            return str(refused.value)

    message = asyncio.run(both())
    assert f"did not confirm item {len(items)} within 1.2 s" in message
    assert handle.vehicle.current_log[-1][2] == 3
    assert handle.vehicle.counters["rx_MISSION_SET_CURRENT"] >= 3  # re-sent while unconfirmed
