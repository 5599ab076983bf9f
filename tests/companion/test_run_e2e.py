"""`companion run`: the service reacts to a fence change within seconds, and stops cleanly on SIGTERM."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest

import missions
from companion.options import PlanOptions
from companion.results import ServiceResult
from companion.service import run_service
from companion.session import LinkOptions, VehicleSession
from companion.urls import parse_url
from tests.companion.events import collected
from tests.companion.scenes import (
    CONCAVE,
    FRAME,
    HOME,
    WIDE,
    Scene,
    clean_mission,
    flown_points,
    square_on_last_leg,
    straight_mission,
)
from tests.conftest import free_udp_port

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(60)]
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


async def _until(predicate, log: list[str], timeout_s: float = 8.0) -> float:
    """Wait (asynchronously) until predicate(); the seconds it took; fail with the service log."""
    began = time.monotonic()
    while not predicate():
        assert time.monotonic() - began < timeout_s, log
        await asyncio.sleep(0.1)
    return time.monotonic() - began


async def _serve(port: int, log: list[str], poll_s: float, script) -> tuple[ServiceResult, object]:
    """Run the service on the vehicle at `port` while `await script()` acts; (its counts, script's result)."""
    stop = asyncio.Event()
    options = LinkOptions(connect=parse_url(f"udpout://127.0.0.1:{port}"), timeout_s=8.0)
    with collected(log):
        async with VehicleSession(options, log=log.append) as session:
            task = asyncio.create_task(run_service(session, options=PlanOptions(), stop=stop, poll_s=poll_s))
            try:
                result = await script()
            finally:
                stop.set()
            return await task, result


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_run_repairs_after_a_fence_or_mission_change(start_vehicle, autopilot):
    vehicle = start_vehicle(autopilot)
    vehicle.call(vehicle.vehicle.set_mission, clean_mission(autopilot))
    assert _repaired(vehicle, CONCAVE, autopilot) and not _repaired(vehicle, CHANGED, autopilot)
    log: list[str] = []

    async def script():
        await _until(lambda: any("checking every leg" in line for line in log), log)
        await asyncio.sleep(0.5)
        vehicle.call(vehicle.vehicle.set_fence, missions.fence_to_items(CHANGED.fence))
        reacted_s = await _until(lambda: _repaired(vehicle, CHANGED, autopilot), log)
        # the round ends with its read-back: a change before that is part of this upload, not a new one
        await _until(lambda: any(line.endswith("uploaded and verified") for line in log), log)
        # a ground station puts the old mission back: it crosses the new circle again
        vehicle.call(vehicle.vehicle.set_mission, clean_mission(autopilot))
        await asyncio.sleep(0.2)
        await _until(lambda: _repaired(vehicle, CHANGED, autopilot), log)
        await asyncio.sleep(1.5)  # a few more rounds: the repaired mission is not touched again
        return reacted_s

    counts, reacted_s = asyncio.run(_serve(vehicle.address[1], log, 0.5, script))
    assert counts.uploads == 2, log
    assert reacted_s < 8.0
    assert any("fence changed" in line for line in log)
    assert any("mission changed" in line for line in log)
    assert log[-1] == "stopped"


def test_run_reacts_to_a_new_item_count_before_the_next_poll(start_vehicle):
    vehicle = start_vehicle()
    log: list[str] = []
    home = missions.Waypoint(*HOME, frame="amsl")
    crossing = missions.path_to_mission(
        [(0, 0), (200, 0)], FRAME, cruise_altitude_m=30, takeoff=True, home=home
    )
    crossing_items = missions.mission_to_items(crossing, autopilot="px4")  # through polygon 1

    async def script():
        await _until(lambda: any("nothing to repair" in line for line in log), log)
        vehicle.call(vehicle.vehicle.set_mission, crossing_items)
        return await _until(lambda: _repaired(vehicle, CONCAVE, "px4"), log)  # long before the 60 s poll

    counts, _seconds = asyncio.run(_serve(vehicle.address[1], log, 60.0, script))
    assert counts.uploads == 1, log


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
    summary = json.loads(out)
    assert {"length_m", "waypoints", "method", "plan_ms", "uploaded", "verified"} <= set(summary)
    assert summary["uploaded"] is True and summary["verified"] is True


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_run_repairs_its_own_repair_after_a_second_fence_change(start_vehicle, autopilot):
    vehicle = start_vehicle(autopilot, plan=WIDE.plan)
    vehicle.call(vehicle.vehicle.set_mission, straight_mission(autopilot))
    log: list[str] = []

    async def script():
        await _until(lambda: _repaired(vehicle, WIDE, autopilot), log)
        changed = square_on_last_leg(WIDE, list(vehicle.vehicle.mission), autopilot=autopilot)
        await asyncio.sleep(0.5)
        vehicle.call(vehicle.vehicle.set_fence, missions.fence_to_items(changed.fence))
        await _until(lambda: _repaired(vehicle, changed, autopilot), log)
        await asyncio.sleep(1.0)
        return changed

    counts, _changed = asyncio.run(_serve(vehicle.address[1], log, 0.5, script))
    assert counts.uploads == 2 and counts.errors == 0, log


@pytest.mark.parametrize(("command", "code"), [(["run"], 0), (["route", "--to", "47.4,8.5"], 143)])
def test_sigterm_while_waiting_for_the_first_heartbeat_stops_cleanly(command, code):
    script = str(Path(sys.executable).with_name("companion"))
    root = str(Path(__file__).resolve().parents[2])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([root, os.environ.get("PYTHONPATH", "")])}
    argv = [script, *command, "--connect", f"udpin://127.0.0.1:{free_udp_port()}", "--timeout", "30"]
    process = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        assert "waiting for the autopilot" in process.stderr.readline()  # no vehicle will ever answer
        process.send_signal(signal.SIGTERM)
        _out, err = process.communicate(timeout=15)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == code, err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err
