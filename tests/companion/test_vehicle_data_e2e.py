"""Bad data from the vehicle, end to end over UDP: one line and exit 9 from `route`, `repair` and the
downloads, never a traceback, nothing uploaded; `run` logs it, keeps serving with its last good fence, and a
good fence fixes it. The bad lists are stored in sim_harness through its observer API (no validation);
the impossible item count comes from a scripted pymavlink peer that announces 65,535 items."""

from __future__ import annotations

import asyncio
import math
import threading
import time
from dataclasses import replace

import pytest
from pymavlink import mavutil

import missions
from companion.cli import main
from companion.errors import EXIT_INPUT, EXIT_VEHICLE_DATA
from missions.commands import DO_JUMP
from tests.companion.bad_data import BAD_FENCES, GOOD_FENCE, edit
from tests.companion.scenes import CONCAVE, FRAME, GOAL_M, HOME, clean_mission, flown_points, to_global
from tests.companion.test_run_e2e import CHANGED, _serve, _until
from tests.conftest import free_udp_port

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(120)]
MARGIN = 5.0


def _link(port: int) -> list[str]:
    return ["--connect", f"udpout://127.0.0.1:{port}", "--timeout", "8"]


def _to(point_m) -> str:
    lat, lon = to_global(*point_m)
    return f"{lat:.8f},{lon:.8f}"


def _refused(argv, capsys) -> str:
    """Run one command that must refuse the vehicle's data: exit 9, nothing on stdout, one error line."""
    code = main(argv)
    out, err = capsys.readouterr()
    assert code == EXIT_VEHICLE_DATA, err
    assert out == ""
    assert "Traceback" not in err
    errors = [line for line in err.splitlines() if line.startswith("companion: error:")]
    assert len(errors) == 1, err
    assert errors[0].startswith("companion: error: the vehicle sent bad data: ")
    return errors[0]


@pytest.mark.parametrize("case", list(BAD_FENCES))
def test_a_bad_fence_item_is_one_line_and_exit_9(start_vehicle, capsys, tmp_path, case):
    items, seq, reason = BAD_FENCES[case]
    vehicle = start_vehicle()
    vehicle.call(vehicle.vehicle.set_mission, clean_mission("px4"))
    vehicle.call(vehicle.vehicle.set_fence, items)
    port = vehicle.address[1]
    out = tmp_path / "fence.plan"
    for argv in (["route", "--to", _to(GOAL_M)], ["repair"], ["fence", "download", str(out)]):
        line = _refused([*argv, *_link(port)], capsys)
        assert f"fence item {seq}: " in line and reason in line, line
    assert not out.exists()
    assert list(vehicle.vehicle.mission) == clean_mission("px4")  # nothing was uploaded


def _bad_mission(autopilot: str, case: str) -> tuple[list, int, str]:
    items = clean_mission(autopilot)
    seq = 2  # a waypoint (ArduPilot's seq 0 is home, seq 1 the takeoff)
    assert items[seq].command == missions.Command.NAV_WAYPOINT
    fields, reason = {
        "latitude-95": ({"x": 950_000_000}, "is not a latitude,longitude"),
        "nan-altitude": ({"z": math.nan}, "altitude nan"),
        "frame-9": ({"frame": 9}, "not a global frame"),
    }[case]
    return edit(items, seq, **fields), seq, reason


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
@pytest.mark.parametrize("case", ["latitude-95", "nan-altitude", "frame-9"])
def test_a_bad_mission_item_is_one_line_and_exit_9(start_vehicle, capsys, tmp_path, autopilot, case):
    items, seq, reason = _bad_mission(autopilot, case)
    vehicle = start_vehicle(autopilot)
    vehicle.call(vehicle.vehicle.set_mission, items)
    port = vehicle.address[1]
    out = tmp_path / "mission.plan"
    for argv in (["repair"], ["mission", "download", str(out)]):
        line = _refused([*argv, *_link(port)], capsys)
        assert f"mission item {seq}: " in line and reason in line, line
    assert not out.exists()
    assert len(vehicle.vehicle.mission) == len(items)  # untouched


def _kept(vehicle, autopilot: str) -> bool:
    return CONCAVE.leg_problems(flown_points(vehicle.vehicle.mission, autopilot), MARGIN) == []


def _crossing(autopilot: str) -> list:
    """Takeoff at home, then straight east through CONCAVE's square (polygon 1)."""
    home = missions.Waypoint(*HOME, frame="amsl")
    mission = missions.path_to_mission(
        [(0, 0), (200, 0)], FRAME, cruise_altitude_m=30, takeoff=True, home=home
    )
    return missions.mission_to_items(mission, autopilot=autopilot)


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_run_keeps_its_last_good_fence_until_a_good_one_comes(start_vehicle, autopilot):
    vehicle = start_vehicle(autopilot)
    vehicle.call(vehicle.vehicle.set_mission, clean_mission(autopilot))
    log: list[str] = []
    bad, _seq, _reason = BAD_FENCES["negative-radius"]

    async def script():
        await _until(lambda: any("clear the fence and zones" in line for line in log), log)
        vehicle.call(vehicle.vehicle.set_fence, bad)
        await _until(lambda: any("keeping the last good fence" in line for line in log), log)
        # a ground station uploads a mission through the square: repaired against the kept fence
        vehicle.call(vehicle.vehicle.set_mission, _crossing(autopilot))
        await _until(lambda: _kept(vehicle, autopilot) and any("verified" in line for line in log), log)
        # a good fence with a new circle on the clean mission's second leg: that fence is used now
        vehicle.call(vehicle.vehicle.set_mission, clean_mission(autopilot))
        vehicle.call(vehicle.vehicle.set_fence, missions.fence_to_items(CHANGED.fence))
        await _until(
            lambda: CHANGED.leg_problems(flown_points(vehicle.vehicle.mission, autopilot), MARGIN) == [], log
        )

    counts, _ = asyncio.run(_serve(vehicle.address[1], log, 0.5, script))
    assert counts.uploads == 2, "\n".join(log)
    assert len([line for line in log if "keeping the last good fence" in line]) == 1, log  # logged once
    assert log[-1] == "stopped"


def test_run_with_a_bad_fence_from_the_start_waits_for_a_good_one(start_vehicle):
    vehicle = start_vehicle()
    vehicle.call(vehicle.vehicle.set_fence, BAD_FENCES["bowtie"][0])
    vehicle.call(vehicle.vehicle.set_mission, _crossing("px4"))
    log: list[str] = []

    async def script():
        await _until(lambda: any("cannot check the mission" in line for line in log), log)
        await asyncio.sleep(1.5)  # more rounds: still serving, nothing uploaded, logged once
        assert vehicle.vehicle.mission == tuple(_crossing("px4"))
        vehicle.call(vehicle.vehicle.set_fence, GOOD_FENCE)
        await _until(lambda: _kept(vehicle, "px4"), log)

    counts, _ = asyncio.run(_serve(vehicle.address[1], log, 0.5, script))
    assert counts.uploads == 1, log
    assert len([line for line in log if "cannot check the mission" in line]) == 1, log


class CountPeer:
    """A scripted vehicle (sysid 1, compid 1, PX4) over pymavlink: heartbeat, position and home at 4 Hz,
    the AUTOPILOT_VERSION mavsdk asks for, and MISSION_COUNT 65,535 for every MISSION_REQUEST_LIST; every
    item it is asked for is a valid fence vertex, so only the count is wrong."""

    COUNT = 65_535

    def __init__(self) -> None:
        self.port = free_udp_port()
        self.conn = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{self.port}", source_system=1, source_component=1, dialect="common"
        )
        self.item_requests = 0
        self.lists = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, daemon=True)

    def __enter__(self) -> CountPeer:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(5.0)
        self.conn.close()

    def _streams(self) -> None:
        mav = self.conn.mav
        mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_QUADROTOR, mavutil.mavlink.MAV_AUTOPILOT_PX4, 0, 0, 3)
        lat, lon = round(HOME[0] * 1e7), round(HOME[1] * 1e7)
        mav.global_position_int_send(0, lat, lon, round(HOME[2] * 1000), 0, 0, 0, 0, 0)
        mav.home_position_send(lat, lon, round(HOME[2] * 1000), 0, 0, 0, [1, 0, 0, 0], 0, 0, 0)

    def _answer(self, msg) -> None:
        mav, kind = self.conn.mav, msg.get_type()
        if kind == "COMMAND_LONG":
            mav.command_ack_send(msg.command, 0)
            if msg.command == mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE and int(msg.param1) == 148:
                mav.autopilot_version_send(4 | 8192, 0, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0)
        elif kind == "MISSION_REQUEST_LIST":
            self.lists += 1
            mav.mission_count_send(msg.get_srcSystem(), msg.get_srcComponent(), self.COUNT, msg.mission_type)
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            self.item_requests += 1
            lat, lon = round(HOME[0] * 1e7) + msg.seq, round(HOME[1] * 1e7)
            mav.mission_item_int_send(
                msg.get_srcSystem(), msg.get_srcComponent(), msg.seq, 0, 5001, 0, 0,
                4, 0, 0, 0, lat, lon, 0, msg.mission_type,
            )  # fmt: skip

    def _serve(self) -> None:
        last = 0.0
        while not self._stop.is_set():
            if time.monotonic() - last > 0.25 and self.conn.clients:  # once the companion has spoken
                last = time.monotonic()
                self._streams()
            msg = self.conn.recv_match(blocking=True, timeout=0.05)
            if msg is not None:
                self._answer(msg)


@pytest.mark.parametrize(
    "argv",
    [["fence", "download", "FILE"], ["mission", "download", "FILE"], ["route", "--to", "GOAL"], ["repair"]],
)
def test_a_count_of_65535_is_refused_before_any_item_is_fetched(capsys, tmp_path, argv):
    out = tmp_path / "list.plan"
    argv = [str(out) if a == "FILE" else _to(GOAL_M) if a == "GOAL" else a for a in argv]
    with CountPeer() as peer:
        line = _refused([*argv, *_link(peer.port)], capsys)
    assert "announced 65,535 items" in line, line
    assert peer.lists >= 1 and peer.item_requests == 0
    assert not out.exists()


class ReadBackCountPeer(CountPeer):
    """A `CountPeer` that holds an empty list until it accepts an upload (it asks for every item in turn
    and ACKs the last), and announces 65,535 items only for the read-back that follows."""

    def __init__(self) -> None:
        super().__init__()
        self.uploaded = False
        self.upload_count = 0

    def _answer(self, msg) -> None:
        mav, kind = self.conn.mav, msg.get_type()
        to = (msg.get_srcSystem(), msg.get_srcComponent())
        if kind == "MISSION_REQUEST_LIST" and not self.uploaded:
            mav.mission_count_send(*to, 0, msg.mission_type)
        elif kind == "MISSION_COUNT":
            self.upload_count = msg.count
            mav.mission_request_int_send(*to, 0, msg.mission_type)
        elif kind == "MISSION_ITEM_INT" and self.upload_count:
            if msg.seq + 1 < self.upload_count:
                mav.mission_request_int_send(*to, msg.seq + 1, msg.mission_type)
            else:
                self.uploaded, self.upload_count = True, 0
                mav.mission_ack_send(*to, 0, msg.mission_type)
        else:
            super()._answer(msg)


def test_a_count_of_65535_in_an_uploads_read_back_is_refused_before_any_item(capsys, tmp_path):
    """The verification's read-back is bounded like a plain download: exit 9 at once, no item fetched."""
    path = tmp_path / "fence.plan"
    missions.save_document(str(path), missions.PlanDocument(mission=None, fence=CONCAVE.fence, rally=()))
    with ReadBackCountPeer() as peer:
        started = time.monotonic()
        line = _refused(["fence", "upload", str(path), *_link(peer.port)], capsys)
        elapsed = time.monotonic() - started
    assert peer.uploaded and "announced 65,535 items" in line, line
    assert peer.item_requests == 0
    assert elapsed < 5.0


def test_run_logs_a_count_of_65535_and_keeps_serving():
    log: list[str] = []
    with CountPeer() as peer:

        async def script():
            await _until(lambda: any("announced 65,535 items" in line for line in log), log)
            await asyncio.sleep(1.5)  # more rounds, each refused quietly

        counts, _ = asyncio.run(_serve(peer.port, log, 0.5, script))
        assert peer.item_requests == 0
    assert counts.errors >= 2 and counts.uploads == 0, log
    assert len([line for line in log if "announced 65,535" in line]) == 1, log
    assert log[-1] == "stopped"


def _with_jump(items: list) -> list:
    """The mission with a DO_JUMP (back to its first waypoint, twice) inserted before the last item."""
    first = next(i for i in items if i.command == missions.Command.NAV_WAYPOINT)
    jump = replace(
        items[-1], command=DO_JUMP, frame=missions.Frame.MISSION, param1=float(first.seq), param2=2.0,
        param3=0.0, param4=0.0, x=0, y=0, z=0.0, current=0,
    )  # fmt: skip
    out = [*items[:-1], jump, items[-1]]
    return [replace(item, seq=seq) for seq, item in enumerate(out)]


def test_a_mission_with_a_do_jump_is_legal_vehicle_data(start_vehicle, capsys, tmp_path):
    """DO_JUMP carries no position and a seq in param1: `repair` checks the mission and keeps it (exit 0,
    not 9); the mission files cannot carry it, so `mission download` and `repair -o` write nothing and
    say so with exit 7 (input/output), before anything is uploaded, never as bad vehicle data. ArduPilot:
    its downloads add home at seq 0, so the jump's seq is the vehicle's own numbering."""
    autopilot = "ardupilot"
    items = _with_jump(clean_mission(autopilot))
    vehicle = start_vehicle(autopilot)
    vehicle.call(vehicle.vehicle.set_mission, items)
    link = _link(vehicle.address[1])
    code = main(["repair", *link])
    err = capsys.readouterr().err
    assert code == 0 and "bad data" not in err, err
    out = tmp_path / "mission.plan"
    for argv in (["mission", "download", str(out)], ["repair", "-o", str(out)]):
        code = main([*argv, *link])
        err = capsys.readouterr().err
        assert code == EXIT_INPUT, err
        line = err.strip().splitlines()[-1]
        assert line.startswith(f"companion: error: {out}: not written: "), line
        assert f"mission item {len(items) - 2} is command {DO_JUMP} (DO_JUMP)" in line, line
        assert not out.exists()
    assert list(vehicle.vehicle.mission) == items
