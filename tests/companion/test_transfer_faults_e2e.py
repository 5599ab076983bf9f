"""The fault table (issue 14, item 3) over real UDP: the companion's session against sim_harness, with a
scripted relay (tests/companion/relay.py) playing what the harness does not model, message by message.

Loss, duplicates and delay come from sim_harness.netem (seeded, on the vehicle's socket). Every case
asserts its outcome and the invariant: the vehicle holds exactly the old list or exactly the new one, and
success is never reported for a list the vehicle does not hold.
"""

from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field

import pytest

import missions
import sim_harness
from companion.compare import first_difference
from companion.errors import (
    EXIT_CONNECTION,
    EXIT_REJECTED,
    CompanionError,
    VehicleRejected,
)
from companion.session import LinkOptions, VehicleSession
from companion.transfer_types import MAVSDK_ASSISTED_RETRY_S
from companion.urls import parse_url
from missions.records import MissionResult, MissionType
from sim_harness.netem import LinkFaults, NetemConfig
from tests.companion.relay import DOWN, UP, Relay, Script, mavlink
from tests.companion.scenes import FRAME, HOME
from tests.conftest import default_sigint

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(120)]

FLAVOURS = ["px4", "ardupilot"]
REQUESTS = ("MISSION_REQUEST_INT", "MISSION_REQUEST")


def mission(autopilot: str, n: int = 6, altitude_m: float = 30.0) -> list:
    """`n` items: a takeoff and waypoints north of home (ArduPilot: home at seq 0)."""
    home = missions.Waypoint(*HOME, frame="amsl")
    points = [(0.0, 3.0 * i) for i in range(n - (1 if autopilot == "ardupilot" else 0))]
    route = missions.path_to_mission(points, FRAME, cruise_altitude_m=altitude_m, takeoff=True, home=home)
    items = missions.mission_to_items(route, autopilot=autopilot)
    assert len(items) == n
    return items


def big_fence(zones: int = 50) -> list:
    """An inclusion square and `zones` small exclusion squares: 4 + 4 * zones fence items."""

    def square(e: float, n: float, h: float) -> tuple:
        corners = ((e - h, n - h), (e + h, n - h), (e + h, n + h), (e - h, n + h))
        return tuple(FRAME.to_global(*p) for p in corners)

    holes = tuple(square(40.0 * (i % 10) - 180, 40.0 * (i // 10) - 80, 5.0) for i in range(zones))
    fence = missions.Fence(inclusion_polygons=(square(0, 0, 400),), exclusion_polygons=holes)
    return missions.fence_to_items(fence)


@dataclass
class Run:
    autopilot: str
    old: list
    new: list
    readback: list | None
    error: CompanionError | None
    stored: tuple
    log: list[str]
    counters: dict
    script: Script
    kind: MissionType = MissionType.MISSION
    link: dict = field(default_factory=dict)
    """sim_harness.netem's counts, `<direction>_<fate>` -> datagrams."""

    def faulted(self, fate: str) -> int:
        return sum(n for key, n in self.link.items() if key.endswith(f"_{fate}"))

    def holds_new(self) -> bool:
        return first_difference(self.new, list(self.stored), autopilot=self.autopilot) is None

    def check_invariant(self) -> None:
        """Exactly the old list or exactly the new one; success only for what the vehicle holds."""
        assert self.holds_new() or self.stored == tuple(self.old), "the vehicle holds a mix"
        if self.error is None:
            assert self.holds_new()
            assert first_difference(self.new, self.readback, autopilot=self.autopilot) is None

    def succeeded(self) -> bool:
        self.check_invariant()
        return self.error is None

    @property
    def attempts(self) -> int:
        return 1 + sum("upload attempt" in line and " in " in line for line in self.log)


@dataclass
class Case:
    autopilot: str = "px4"
    rule: object = None
    new: list | None = None
    kind: MissionType = MissionType.MISSION
    timeout_s: float = 3.0
    deadline_s: float = 60.0
    max_items: int = 500
    faults: sim_harness.Faults = field(default_factory=sim_harness.Faults)
    netem: LinkFaults | None = None
    """Link faults on the vehicle's socket, both ways (sim_harness.netem), seeded with `seed`."""
    seed: int = 0
    before: object = None
    """async before(session, relay, vehicle): run after connecting, before the upload (True: no upload)."""


def run(case: Case) -> Run:
    netem = None if case.netem is None else NetemConfig.both_ways(case.netem, seed=case.seed)
    config = sim_harness.VehicleConfig(
        home=HOME, outs=(), autopilot=case.autopilot, max_items=case.max_items, faults=case.faults,
        netem=netem,
    )  # fmt: skip
    vehicle = sim_harness.run_in_thread(config)
    kind = case.kind
    old = mission(case.autopilot, 4, altitude_m=20.0) if kind == MissionType.MISSION else big_fence(1)
    new = case.new or mission(case.autopilot)
    setter = vehicle.vehicle.set_mission if kind == MissionType.MISSION else vehicle.vehicle.set_fence
    vehicle.call(setter, old)
    script = Script(case.rule)
    relay = Relay(vehicle.address, script)
    log: list[str] = []
    options = LinkOptions(
        connect=parse_url(f"udpout://127.0.0.1:{relay.port}"), timeout_s=case.timeout_s,
        deadline_s=case.deadline_s,
    )  # fmt: skip

    async def upload():
        async with VehicleSession(options, log=log.append) as session:
            if case.before is not None and await case.before(session, relay, vehicle):
                return None
            return await session.upload(kind, new, previous=old)

    readback, error = None, None
    try:
        readback = asyncio.run(upload())
    except CompanionError as exc:
        error = exc
    finally:
        relay.stop()
        stored = vehicle.vehicle.mission if kind == MissionType.MISSION else vehicle.vehicle.fence
        counters = vehicle.vehicle.counters
        link = vehicle.vehicle.fault_log.counts if vehicle.vehicle.fault_log is not None else {}
        vehicle.stop()
    return Run(case.autopilot, old, new, readback, error, stored, log, counters, script, kind, link)


# ----- rules --------------------------------------------------------------------------------------------
def is_request(message, seq: int | None = None) -> bool:
    return message is not None and message.get_type() in REQUESTS and seq in (None, message.seq)


def counted(predicate, action, times: int = 1):
    """A rule applying `action` to the first `times` messages for which `predicate(direction, message)`."""
    left = [times]

    def rule(relay, direction, message, data):
        if left[0] > 0 and predicate(direction, message):
            left[0] -= 1
            return action(relay, direction, message, data)
        return None

    return rule


def drop(relay, direction, message, data):
    return []


def twice(relay, direction, message, data):
    return [(0.0, data), (0.0, data)]


# ----- the table ----------------------------------------------------------------------------------------
def test_silence_after_mission_count_is_retried(tmp_path):
    """No request answers any COUNT for 12 s: longer than mavsdk waits behind raw:// (5 steps of
    MAVSDK_ASSISTED_RETRY_S, while the assist repeats the COUNT every second), so attempt 1 ends and
    attempt 2 lands once the vehicle answers."""
    first = []

    def rule(relay, direction, message, data):
        if direction == UP and message is not None and message.get_type() == "MISSION_COUNT" and not first:
            first.append(time.monotonic())
        silent = first and time.monotonic() - first[0] < 5 * MAVSDK_ASSISTED_RETRY_S + 2.0
        return [] if direction == DOWN and is_request(message) and silent else None

    got = run(Case(rule=rule))
    assert got.succeeded()
    assert got.attempts == 2
    assert any("upload attempt 1 interrupted" in line for line in got.log)


@pytest.mark.parametrize("autopilot", FLAVOURS)
def test_a_lost_request_that_is_re_requested_costs_no_attempt(autopilot):
    got = run(Case(autopilot, counted(lambda d, m: d == DOWN and is_request(m, 1), drop)))
    assert got.succeeded()
    assert got.attempts == 1


def test_a_request_never_re_requested_ends_the_attempt_and_the_next_one_lands():
    state = {"dropping": True, "dropped": 0}

    def rule(relay, direction, message, data):
        if direction == UP and message is not None and message.get_type() == "MISSION_COUNT":
            state["dropping"] = state["dropped"] == 0
        if state["dropping"] and direction == DOWN and is_request(message, 1):
            state["dropped"] += 1
            return []
        return None

    got = run(Case(rule=rule))
    assert got.succeeded()
    assert got.attempts == 2
    assert state["dropped"] > 1  # the vehicle did re-request; none of them arrived


@pytest.mark.parametrize("autopilot", FLAVOURS)
@pytest.mark.parametrize("what", ["request", "item"])
def test_a_duplicated_request_or_item_costs_no_attempt(autopilot, what):
    if what == "request":
        rule = counted(lambda d, m: d == DOWN and is_request(m, 1), twice)
    else:
        rule = counted(lambda d, m: d == UP and m is not None and m.get_type() == "MISSION_ITEM_INT"
                       and m.seq == 1, twice)  # fmt: skip
    got = run(Case(autopilot, rule))
    assert got.succeeded()
    # PX4 drops the duplicate; ArduPilot NACKs it INVALID_SEQUENCE and keeps going, and the companion
    # keeps that NACK from mavsdk (which would take it as final): no attempt is lost either way
    assert got.attempts == 1
    nacks = got.script.seen.count((DOWN, "MISSION_ACK")) - 1  # the last one accepts the list
    assert nacks == (1 if autopilot == "ardupilot" else 0)


@pytest.mark.parametrize("autopilot", FLAVOURS)
def test_a_30_item_mission_lands_through_10_percent_duplicates(autopilot):
    got = run(Case(autopilot, new=mission(autopilot, 30), netem=LinkFaults(duplicate=0.1), seed=6))
    assert got.succeeded(), got.error
    assert got.faulted("duplicated") > 10


@pytest.mark.parametrize("autopilot", FLAVOURS)
def test_a_request_that_skips_ahead_is_ignored(autopilot):
    def skip(relay, direction, message, data):
        cls = type(message)
        ahead = cls(message.target_system, message.target_component, 3, message.mission_type)
        return [(0.0, relay.pack(DOWN, ahead))]

    got = run(Case(autopilot, counted(lambda d, m: d == DOWN and is_request(m, 1), skip)))
    assert got.succeeded()
    assert got.attempts == 1


def test_an_ack_before_all_items_is_a_retry_case():
    def early(relay, direction, message, data):
        ack = mavlink.MAVLink_mission_ack_message(
            message.target_system, message.target_component, mavlink.MAV_MISSION_ACCEPTED, 0
        )
        return [(0.0, relay.pack(DOWN, ack))]

    got = run(Case(rule=counted(lambda d, m: d == DOWN and is_request(m, 2), early)))
    assert got.succeeded()
    assert got.attempts == 2
    assert any("PROTOCOL_ERROR" in line for line in got.log)


def test_late_acks_and_stray_mission_messages_while_idle_are_ignored():
    async def strays(session, relay, vehicle):
        target = (1, 195)
        for message in (
            mavlink.MAVLink_mission_ack_message(*target, mavlink.MAV_MISSION_OPERATION_CANCELLED, 0),
            mavlink.MAVLink_mission_ack_message(*target, mavlink.MAV_MISSION_ACCEPTED, 0),
            mavlink.MAVLink_mission_request_int_message(*target, 3, 0),
            mavlink.MAVLink_mission_count_message(*target, 7, 0),
            mavlink.MAVLink_mission_item_int_message(*target, 4, 3, 16, 0, 1, 0, 0, 0, 0, 1, 1, 10.0, 0),
        ):
            relay.inject(DOWN, message)
        await asyncio.sleep(0.5)

    got = run(Case(before=strays))
    assert got.succeeded()
    assert got.attempts == 1


RESULTS = {
    MissionResult.ERROR: ("PROTOCOL_ERROR", True),
    MissionResult.UNSUPPORTED_FRAME: ("UNSUPPORTED", False),
    MissionResult.UNSUPPORTED: ("UNSUPPORTED", False),
    MissionResult.NO_SPACE: ("TOO_MANY_MISSION_ITEMS", False),
    MissionResult.INVALID: ("INVALID_ARGUMENT", False),
    **{MissionResult(code): ("INVALID_ARGUMENT", False) for code in range(6, 13)},
    MissionResult.INVALID_SEQUENCE: ("INVALID_SEQUENCE", True),
    MissionResult.DENIED: ("DENIED", True),
    MissionResult.OPERATION_CANCELLED: ("TRANSFER_CANCELLED", True),
}
"""The vehicle's final NACK -> mavsdk's result, and whether it is a retry case."""


def test_every_nack_code_exits_5_naming_the_result_and_keeps_the_old_list():
    reports = {}

    async def nacks(session, relay, vehicle):
        transfer = vehicle.vehicle._core.transfer  # swap the fault per code on one vehicle
        for code, (_name, retried) in RESULTS.items():
            vehicle.call(setattr, transfer, "faults", sim_harness.Faults(reject_uploads=code))
            old = list(vehicle.vehicle.mission)
            with pytest.raises(VehicleRejected) as info:
                await session.upload(MissionType.MISSION, mission("px4"), previous=old)
            reports[code] = (info.value, retried)
            assert vehicle.vehicle.mission == tuple(old)
        vehicle.call(setattr, transfer, "faults", sim_harness.Faults())

    got = run(Case(before=nacks, deadline_s=1.0))
    assert got.succeeded()  # and the last, unrefused upload lands
    for code, (error, retried) in reports.items():
        name = RESULTS[code][0]
        assert error.exit_code == EXIT_REJECTED, code
        assert str(error).startswith(f"vehicle rejected upload_mission: {name} ("), (code, str(error))
        assert f"the vehicle answered item 5 of 6 with MAV_MISSION_{code.name}; " in str(error), str(error)
        assert str(error).endswith("the vehicle still holds the previous mission)"), (code, str(error))
        assert ("gave up at the 1 s deadline" in str(error)) is retried, (code, str(error))


def test_more_items_than_the_vehicle_stores_is_a_rejection_and_keeps_the_old_list():
    got = run(Case(max_items=5, new=mission("px4", 8)))
    assert not got.succeeded()
    assert got.stored == tuple(got.old)
    assert got.error.exit_code == EXIT_REJECTED
    assert str(got.error) == (
        "vehicle rejected upload_mission: TOO_MANY_MISSION_ITEMS "
        "(the vehicle answered MAV_MISSION_NO_SPACE; the vehicle still holds the previous mission)"
    )


def test_a_slow_link_at_0_8_timeout_per_step_finishes():
    """Every answer of the vehicle's in the mission protocol comes 0.8 x --timeout late: each wait is
    bounded per step, not per transfer, so the upload and its read-back go through in one attempt."""
    timeout_s = 1.5

    def slow(relay, direction, message, data):
        if direction == DOWN and message is not None and message.get_type().startswith("MISSION_"):
            return [(0.8 * timeout_s, data)]
        return None

    got = run(Case("ardupilot", slow, new=mission("ardupilot", 4), timeout_s=timeout_s))
    assert got.succeeded(), got.error
    assert got.attempts == 1


def test_another_ground_station_uploading_during_ours_is_denied_then_retried_never_a_mix():
    rival_items = mission("px4", 5, altitude_m=50.0)
    started = threading.Event()

    def rival(vehicle_address):
        from pymavlink import mavutil

        gcs = mavutil.mavlink_connection(
            f"udpout:{vehicle_address[0]}:{vehicle_address[1]}",
            source_system=255, source_component=190, dialect="common",
        )  # fmt: skip
        try:
            gcs.mav.mission_count_send(1, 1, len(rival_items), 0)
            started.set()
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline:
                msg = gcs.recv_match(type=["MISSION_REQUEST_INT", "MISSION_ACK"], blocking=True, timeout=0.5)
                if msg is None:
                    continue
                if msg.get_type() == "MISSION_ACK":
                    return
                time.sleep(0.2)  # a slow radio: ours arrives while the rival's transfer runs
                it = rival_items[msg.seq]
                gcs.mav.mission_item_int_send(
                    1,
                    1,
                    it.seq,
                    it.frame,
                    it.command,
                    it.current,
                    it.autocontinue,
                    it.param1,
                    it.param2,
                    it.param3,
                    it.param4,
                    it.x,
                    it.y,
                    it.z,
                    0,
                )
        finally:
            gcs.close()

    def rule(relay, direction, message, data):
        ours = direction == UP and message is not None and message.get_type() == "MISSION_COUNT"
        if ours and not started.is_set():
            threading.Thread(target=rival, args=(relay.vehicle,), daemon=True).start()
            started.wait(2.0)
            return [(0.1, data)]
        return None

    got = run(Case(rule=rule))
    assert got.succeeded()
    assert got.counters.get("denied", 0) >= 1
    assert got.counters.get("uploads_accepted", 0) == 2  # the rival's list, then ours: each whole


@pytest.mark.parametrize(
    ("autopilot", "loss", "items", "seed"), [("ardupilot", 0.05, 30, 2), ("px4", 0.2, 20, 3)]
)
def test_a_mission_lands_through_loss_both_ways(autopilot, loss, items, seed):
    """PX4 at 5 % is the fence case below; ArduPilot at 20 % lands 30 items too (20 s here), and so does
    PX4 (19 s): left smaller for the CI budget."""
    lossy = LinkFaults(loss=loss)
    tries = 1 if loss < 0.1 else 2  # issue 14 asks 20 % loss to land "nearly always", not always
    for attempt in range(tries):  # each run checks the old-or-new invariant itself
        case = Case(autopilot, new=mission(autopilot, items), timeout_s=5.0, netem=lossy, seed=seed + attempt)
        got = run(case)
        if got.succeeded():
            break
    assert got.succeeded(), got.error
    assert got.faulted("lost") > 0


def test_a_mission_lands_through_200_ms_of_delay_with_100_ms_of_jitter():
    """PX4's 250 ms re-request is shorter than the round trip: mavsdk answers every re-request (30 items
    land too, in 27 s on either flavour; 6 here for the CI budget)."""
    delay = LinkFaults(delay_ms=200, jitter_ms=100)
    got = run(Case("px4", new=mission("px4", 6), netem=delay, seed=7))
    assert got.succeeded(), got.error


def test_a_204_item_fence_lands_through_5_percent_loss():
    loss = LinkFaults(loss=0.05)
    got = run(Case("px4", new=big_fence(50), kind=MissionType.FENCE, timeout_s=5.0, netem=loss, seed=5))
    assert len(got.new) == 204
    assert got.succeeded(), got.error
    assert got.faulted("lost") > 10
    assert "uploading geofence: 204 items" in got.log
    assert any(line.startswith("uploading geofence: ") and "% of 204 items" in line for line in got.log)
    # every attempt is accepted, or interrupted (a lost final ACK: the read-back then tells it landed)
    ended = sum("upload attempt" in line and "interrupted" in line for line in got.log)
    assert got.log.count("uploading geofence: accepted by the vehicle") + ended == got.attempts


def test_a_truncated_datagram_before_each_first_request_is_survived():
    seen = set()

    def truncate(relay, direction, message, data):
        if direction == DOWN and is_request(message) and message.seq not in seen:
            seen.add(message.seq)
            return [(0.0, data[: len(data) // 2]), (0.0, data)]
        return None

    got = run(Case("px4", truncate))
    assert got.succeeded()
    assert len(seen) == len(got.new)


@pytest.mark.parametrize("autopilot", ["ardupilot"])  # the slower re-requester; PX4 passes too (7 s)
def test_a_5_s_outage_mid_upload_is_resumed_or_retried(autopilot):
    outage = {"until": None}

    def blackhole(relay, direction, message, data):
        now = time.monotonic()
        if outage["until"] is None and direction == UP and message is not None \
                and message.get_type() == "MISSION_ITEM_INT" and message.seq == 10:  # fmt: skip
            outage["until"] = now + 5.0
        return [] if outage["until"] is not None and now < outage["until"] else None

    got = run(Case(autopilot, blackhole, new=mission(autopilot, 30), timeout_s=8.0))
    assert outage["until"] is not None
    assert got.succeeded(), got.error


# ----- the companion as a process: SIGINT, and an upload abandoned by a killed companion ---------------
def _upload_process(tmp_path, port: int, autopilot: str) -> subprocess.Popen:
    items = mission(autopilot, 30)
    path = tmp_path / "new.plan"
    doc = missions.PlanDocument(mission=missions.items_to_mission(items, autopilot=autopilot),
                                fence=missions.Fence(), rally=())  # fmt: skip
    missions.save_document(str(path), doc)
    return subprocess.Popen(
        [sys.executable, "-m", "companion", "mission", "upload", str(path), "--margin", "0",
         "--connect", f"udpout://127.0.0.1:{port}", "--timeout", "3"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"}, preexec_fn=default_sigint,
    )  # fmt: skip


@pytest.mark.parametrize("how", [signal.SIGINT, signal.SIGKILL])
def test_a_companion_stopped_mid_upload_leaves_the_previous_list(tmp_path, how):
    config = sim_harness.VehicleConfig(home=HOME, outs=(), autopilot="px4")
    vehicle = sim_harness.run_in_thread(config)
    old = mission("px4", 4, altitude_m=20.0)
    vehicle.call(vehicle.vehicle.set_mission, old)
    midway = threading.Event()

    def slow(relay, direction, message, data):
        if direction == UP and message is not None and message.get_type() == "MISSION_ITEM_INT" \
                and message.seq >= 5:  # fmt: skip
            midway.set()
        if direction == DOWN and is_request(message):
            return [(0.15, data)]
        return None

    relay = Relay(vehicle.address, Script(slow))
    try:
        process = _upload_process(tmp_path, relay.port, "px4")
        assert midway.wait(60), process.communicate(timeout=10)
        process.send_signal(how)
        _out, err = process.communicate(timeout=30)
        if how == signal.SIGINT:
            assert process.returncode == 130, err
            assert err.strip().endswith("companion: interrupted"), err
        else:
            assert process.returncode == -signal.SIGKILL
        assert vehicle.vehicle.mission == tuple(old)
        # the vehicle's upload ends (cancelled by mavsdk on SIGINT, the vehicle's own give-up after a kill)
        vehicle.call(lambda: None)
        deadline = time.monotonic() + 10
        while vehicle.vehicle.counters.get("uploads_failed", 0) < 1 and time.monotonic() < deadline:
            time.sleep(0.1)
        assert vehicle.vehicle.counters.get("uploads_failed", 0) >= 1
        assert vehicle.vehicle.mission == tuple(old)
    finally:
        relay.stop()
        vehicle.stop()


def test_a_fence_read_that_is_never_answered_is_retried_then_exits_4():
    """The read before `route` / `mission upload`: a vehicle that stops answering is exit 4 (it was 5)."""
    caught = {}

    async def read_fence(session, relay, vehicle):
        with pytest.raises(CompanionError) as info:
            await session.download(MissionType.FENCE)
        caught["error"] = info.value
        return True

    def mute(relay, direction, message, data):
        counts = direction == DOWN and message is not None and message.get_type() == "MISSION_COUNT"
        return [] if counts else None

    got = run(Case(rule=mute, before=read_fence, timeout_s=2.0, deadline_s=4.0))
    error = caught["error"]
    assert error.exit_code == EXIT_CONNECTION
    assert "download_geofence failed: the vehicle stopped answering" in str(error)
    assert "gave up at the 4 s deadline; the vehicle's geofence could not be read" in str(error)
    assert any("download attempt 2" in line for line in got.log)


def _one_download(fence: list, caught: dict):
    """A `before` hook: put `fence` on the vehicle, then read it in one mavsdk download (no retry)."""

    async def read_fence(session, relay, vehicle):
        vehicle.call(vehicle.vehicle.set_fence, fence)
        caught["items"] = await session.uploader.download(MissionType.FENCE)
        return True

    return read_fence


@pytest.mark.parametrize(
    ("autopilot", "faults", "zones"),
    [("ardupilot", LinkFaults(loss=0.2), 50), ("px4", LinkFaults(delay_ms=200, jitter_ms=100), 5)],
    ids=["20-percent-loss", "200-ms-delay"],
)
def test_a_fence_is_read_in_one_download_through_loss_or_delay(autopilot, faults, zones):
    """The download assist. At 20 % loss both ways mavsdk alone loses most 204-item reads (5 tries of one
    item all lost; this seed fails without the assist's re-asks; `--timeout` 10 s, the default, bounds the
    silence on one item). At 200 +- 100 ms mavsdk's default 0.5 s
    re-requests overtake PX4's answers and PX4 ends the download on the first one that arrives after the
    next request (about 9 reads in 10 of 24 items): the assist asks again only after the round trip."""
    caught = {}
    fence = big_fence(zones)
    read = _one_download(fence, caught)
    got = run(Case(autopilot, kind=MissionType.FENCE, timeout_s=10.0, netem=faults, seed=11, before=read))
    assert got.error is None, got.error
    assert first_difference(fence, caught["items"], autopilot=autopilot) is None
    assert (got.faulted("lost") > 20) == (faults.loss > 0)
