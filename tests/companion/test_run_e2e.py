"""`companion run`: the service reacts to a fence change within seconds, and stops cleanly on SIGTERM."""

from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest

import missions
from companion.service import run_service
from companion.session import LinkOptions, VehicleSession
from companion.urls import parse_url
from companion.workflow import PlanOptions
from tests.companion.scenes import CONCAVE, FRAME, HOME, Scene, clean_mission, flown_points

pytestmark = pytest.mark.timeout(60)
MARGIN = 5.0
NEW_CIRCLE = (100.0, 92.0, 15.0)  # dropped onto the second leg of the clean mission below
CHANGED = replace(CONCAVE, name="changed", circles_m=(*CONCAVE.circles_m, NEW_CIRCLE))


def _repaired(vehicle, scene: Scene, autopilot: str) -> bool:
    return scene.leg_problems(flown_points(vehicle.vehicle.mission, autopilot), MARGIN) == []


def _wait(predicate, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.1)
    return predicate()


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_run_repairs_after_a_fence_or_mission_change(start_vehicle, autopilot):
    vehicle = start_vehicle(autopilot)
    vehicle.call(vehicle.vehicle.set_mission, clean_mission(autopilot))
    assert _repaired(vehicle, CONCAVE, autopilot) and not _repaired(vehicle, CHANGED, autopilot)
    log: list[str] = []
    options = LinkOptions(connect=parse_url(f"udpout://127.0.0.1:{vehicle.address[1]}"), timeout_s=8.0)

    async def service():
        stop = asyncio.Event()
        async with VehicleSession(options, log=log.append) as session:
            task = asyncio.create_task(
                run_service(session, options=PlanOptions(), stop=stop, poll_s=0.5, log=log.append)
            )
            while not any("checking every leg" in line for line in log):
                await asyncio.sleep(0.1)
            await asyncio.sleep(0.5)
            changed_at = time.monotonic()
            vehicle.call(vehicle.vehicle.set_fence, missions.fence_to_items(CHANGED.fence))
            while not _repaired(vehicle, CHANGED, autopilot):
                assert time.monotonic() - changed_at < 8.0, log
                await asyncio.sleep(0.1)
            reacted_s = time.monotonic() - changed_at
            # a ground station puts the old mission back: it crosses the new circle again
            vehicle.call(vehicle.vehicle.set_mission, clean_mission(autopilot))
            changed_at = time.monotonic()
            await asyncio.sleep(0.2)
            while not _repaired(vehicle, CHANGED, autopilot):
                assert time.monotonic() - changed_at < 8.0, log
                await asyncio.sleep(0.1)
            await asyncio.sleep(1.5)  # a few more rounds: the repaired mission is not touched again
            stop.set()
            return await task, reacted_s

    counts, reacted_s = asyncio.run(service())
    assert counts["uploads"] == 2, log
    assert reacted_s < 8.0
    assert any("fence changed" in line for line in log)
    assert any("mission changed" in line for line in log)
    assert log[-1] == "stopped"


def test_console_script_run_reacts_and_stops_on_sigterm(start_vehicle):
    vehicle = start_vehicle()
    vehicle.call(vehicle.vehicle.set_mission, clean_mission("px4"))
    script = str(Path(sys.executable).with_name("companion"))
    argv = [script, "run", "--connect", f"udpout://127.0.0.1:{vehicle.address[1]}", "--poll", "0.5", "--json"]
    root = str(Path(__file__).resolve().parents[2])  # the tree under test, even beside an installed copy
    env = {
        **os.environ,
        "PYTHONUNBUFFERED": "1",
        "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")]),
    }
    process = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        assert _wait(lambda: vehicle.vehicle.counters.get("rx_MISSION_REQUEST_LIST", 0) >= 4, 20.0)
        vehicle.call(vehicle.vehicle.set_fence, missions.fence_to_items(CHANGED.fence))
        assert _wait(lambda: _repaired(vehicle, CHANGED, "px4"), 10.0)
        process.send_signal(signal.SIGTERM)
        out, err = process.communicate(timeout=15)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, err
    assert "fence changed" in err and "stopped" in err
    assert "Traceback" not in err
    assert '"uploads": 1' in out


def test_run_reacts_to_a_new_item_count_before_the_next_poll(start_vehicle):
    vehicle = start_vehicle()
    log: list[str] = []
    options = LinkOptions(connect=parse_url(f"udpout://127.0.0.1:{vehicle.address[1]}"), timeout_s=8.0)
    home = missions.Waypoint(*HOME, frame="amsl")
    crossing = missions.path_to_mission(
        [(0, 0), (200, 0)], FRAME, cruise_altitude_m=30, takeoff=True, home=home
    )
    crossing_items = missions.mission_to_items(crossing, autopilot="px4")  # through polygon 1

    async def service():
        stop = asyncio.Event()
        async with VehicleSession(options, log=log.append) as session:
            task = asyncio.create_task(
                run_service(session, options=PlanOptions(), stop=stop, poll_s=60.0, log=log.append)
            )
            while not any("nothing to repair" in line for line in log):
                await asyncio.sleep(0.1)
            vehicle.call(vehicle.vehicle.set_mission, crossing_items)
            changed_at = time.monotonic()
            while not _repaired(vehicle, CONCAVE, "px4"):
                assert time.monotonic() - changed_at < 8.0, log
                await asyncio.sleep(0.1)
            stop.set()
            return await task

    counts = asyncio.run(service())
    assert counts["uploads"] == 1, log
