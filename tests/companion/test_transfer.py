"""The upload / download / verify / recover decisions against a fake uploader: no sockets, no clock.

The same driver runs over real UDP in test_session_e2e and test_transfer_faults_e2e; here each fault is
scripted call by call, so every path (a lost link, a landed-then-lost upload, a differing read-back, a
timeout, a rejection, backoff and the deadline) is exact. Backoff is 0 s in the driver tests.
"""

from __future__ import annotations

import asyncio
import enum
import subprocess
import sys
from dataclasses import dataclass, field, replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion import transfer
from companion.errors import (
    EXIT_CONNECTION,
    EXIT_REJECTED,
    EXIT_VERIFICATION,
    ConnectionTimeout,
    TransferLost,
    VehicleRejected,
    VerificationFailed,
)
from companion.uploader import download_retrying, upload_verified
from missions.records import MissionItemRecord, MissionType


class Result(enum.Enum):
    """Stand-ins for mavsdk's MissionRawResult: the decisions look only at the name."""

    TIMEOUT = 1
    DENIED = 2
    INVALID_SEQUENCE = 3
    TOO_MANY_MISSION_ITEMS = 4
    TRANSFER_CANCELLED = 5
    PROTOCOL_ERROR = 6


LOST = TransferLost("upload_mission", Result.TIMEOUT)
NO_WAIT = transfer.TransferPolicy(backoff_s=0.0)
"""The default attempts without the pauses between them."""
LANDED = "landed"
"""An upload that reached the vehicle whole, but whose final ACK was lost."""


def _items(n: int = 3) -> list[MissionItemRecord]:
    return [
        MissionItemRecord(
            seq, 3, 16, int(seq == 0), 1, 0.0, 0.0, 0.0, 0.0, 473_977_000 + seq, 85_455_000, 30.0
        )
        for seq in range(n)
    ]


@dataclass
class FakeUploader:
    """A vehicle's stored list behind a scripted link. Each call of a kind takes the next effect scripted
    for that kind: an exception to raise, LANDED, or a function of the stored list (a tampered read-back);
    once its script is used up, every call succeeds."""

    uploads: list = field(default_factory=list)
    downloads: list = field(default_factory=list)
    waits: list = field(default_factory=list)
    stored: list = field(default_factory=list)
    calls: list[str] = field(default_factory=list)
    bounds: list[float] = field(default_factory=list)
    url: str = "udpout://127.0.0.1:1"
    always: object = None
    """An effect for every download once its script is used up (a vehicle that always tampers)."""

    def _effect(self, kind: str, script: list):
        self.calls.append(kind)
        effect = script.pop(0) if script else None
        if isinstance(effect, Exception):
            raise effect
        return effect

    async def upload(self, mission_type, items, *, bound_s=None) -> None:
        self.bounds.append(bound_s)
        effect = self._effect("upload", self.uploads)
        self.stored = list(items)
        if effect == LANDED:
            raise LOST
        if isinstance(effect, tuple):  # (LANDED, error): stored, and the call failed all the same
            raise effect[1]

    async def download(self, mission_type, *, bound_s=None) -> list[MissionItemRecord]:
        self.bounds.append(bound_s)
        effect = self._effect("download", self.downloads) or self.always
        return effect(list(self.stored)) if callable(effect) else list(self.stored)

    async def wait_connected(self, timeout_s: float) -> None:
        self._effect("wait", self.waits)


def _run(vehicle: FakeUploader, log: list[str] | None = None, **options) -> list[MissionItemRecord]:
    lines = [] if log is None else log
    options.setdefault("policy", NO_WAIT)
    return asyncio.run(
        upload_verified(vehicle, MissionType.MISSION, _items(), autopilot="px4", log=lines.append, **options)
    )


def test_clean_upload_is_returned_as_read_back():
    vehicle, log = FakeUploader(), []
    assert _run(vehicle, log=log) == _items()
    assert vehicle.calls == ["upload", "download"]
    assert log == ["mission: 3 items uploaded and verified"]


def test_lost_link_mid_upload_waits_reads_back_and_uploads_again():
    vehicle, log = FakeUploader(uploads=[LOST]), []
    vehicle.stored = _items(1)  # the vehicle kept its old list
    vehicle.downloads = [lambda _stored: _items(1)]
    assert _run(vehicle, log=log) == _items()
    assert vehicle.calls == ["upload", "wait", "download", "upload", "download"]
    assert "interrupted" in log[0] and "waiting for the link" in log[0]
    assert log[1] == "the vehicle's mission differs from ours; upload attempt 2 of 4 in 0 s"


def test_upload_that_landed_before_the_link_dropped_is_not_sent_twice():
    vehicle, log = FakeUploader(uploads=[LANDED]), []
    assert _run(vehicle, log=log) == _items()
    assert vehicle.calls == ["upload", "wait", "download"]  # that read-back is the item-by-item check
    assert log[1] == "mission: 3 items uploaded and verified (the failed attempt had landed)"


def test_lost_recovery_read_back_goes_straight_to_the_next_attempt():
    vehicle = FakeUploader(uploads=[LOST], downloads=[TransferLost("download_mission", Result.TIMEOUT)])
    assert _run(vehicle) == _items()
    assert vehicle.calls == ["upload", "wait", "download", "upload", "download"]


def _tamper(stored):
    return [*stored[:2], replace(stored[2], x=stored[2].x + 5)]


def test_differing_read_back_names_the_item_and_field():
    vehicle = FakeUploader(always=_tamper)
    with pytest.raises(VerificationFailed) as info:
        _run(vehicle)
    assert info.value.exit_code == EXIT_VERIFICATION
    assert (info.value.seq, info.value.field) == (2, "x")
    assert str(info.value).startswith("verification failed: mission item 2 x: uploaded")
    assert vehicle.calls == ["upload", "download"] * 4  # an accepted upload that differs is tried again


def test_a_differing_read_back_after_an_accepted_upload_is_uploaded_again():
    vehicle, log = FakeUploader(downloads=[_tamper]), []
    assert _run(vehicle, log=log) == _items()
    assert vehicle.calls == ["upload", "download", "upload", "download"]
    assert log[0].startswith("the upload was accepted but verification failed: mission item 2 x")


def test_rejection_ends_at_once_with_result_and_call_and_says_what_the_vehicle_holds():
    vehicle = FakeUploader(uploads=[VehicleRejected("upload_mission", Result.TOO_MANY_MISSION_ITEMS)])
    vehicle.stored = _items(1)
    with pytest.raises(VehicleRejected) as info:
        _run(vehicle, previous=_items(1))
    assert info.value.exit_code == EXIT_REJECTED and info.value.result is Result.TOO_MANY_MISSION_ITEMS
    assert info.value.call == "upload_mission"
    assert str(info.value) == (
        "vehicle rejected upload_mission: TOO_MANY_MISSION_ITEMS "
        "(the vehicle still holds the previous mission)"
    )
    assert vehicle.calls == ["upload", "download"]  # no retry; one read-back to say what it holds


def test_rejection_whose_upload_landed_all_the_same_is_success():
    refused = VehicleRejected("upload_mission", Result.TOO_MANY_MISSION_ITEMS)
    vehicle = FakeUploader(uploads=[(LANDED, refused)])
    assert _run(vehicle) == _items()
    assert vehicle.calls == ["upload", "download"]


def test_denied_while_another_station_uploads_is_retried():
    denied = VehicleRejected("upload_mission", Result.DENIED)
    vehicle = FakeUploader(uploads=[denied, denied])
    assert _run(vehicle) == _items()
    assert vehicle.calls.count("upload") == 3


def test_invalid_sequence_is_recovered_like_a_lost_link():
    vehicle = FakeUploader(uploads=[VehicleRejected("upload_mission", Result.INVALID_SEQUENCE)])
    vehicle.downloads = [lambda _stored: []]
    assert _run(vehicle) == _items()
    assert vehicle.calls == ["upload", "wait", "download", "upload", "download"]


def test_retryable_rejection_on_the_last_attempt_is_reported_as_the_rejection():
    nack = VehicleRejected("upload_mission", Result.INVALID_SEQUENCE)
    vehicle = FakeUploader(uploads=[nack] * 4, always=lambda _s: [])
    with pytest.raises(VehicleRejected) as info:
        _run(vehicle)
    assert (info.value.call, info.value.result, info.value.__cause__) == ("upload_mission", nack.result, nack)
    assert info.value.exit_code == EXIT_REJECTED
    assert str(info.value).startswith("vehicle rejected upload_mission: INVALID_SEQUENCE (gave up after 4 ")
    assert "the vehicle does not hold the new mission (its 0 items differ at item 0 count" in str(info.value)
    assert vehicle.calls.count("upload") == 4
    assert vehicle.calls[-1] == "download"  # read back after the last attempt too


def test_timeout_on_every_attempt_exits_4_saying_what_the_vehicle_holds():
    vehicle = FakeUploader(uploads=[LOST] * 4, always=lambda _s: [])
    with pytest.raises(ConnectionTimeout) as info:
        _run(vehicle)
    assert info.value.exit_code == EXIT_CONNECTION
    assert "gave up after 4 attempts; the vehicle does not hold the new mission" in str(info.value)
    assert str(info.value).startswith(vehicle.url)
    assert info.value.__cause__ is LOST
    assert vehicle.calls.count("upload") == 4


def test_timeout_whose_last_read_back_is_lost_too_says_the_list_is_unknown():
    lost = TransferLost("download_mission", Result.TIMEOUT)
    vehicle = FakeUploader(uploads=[LOST], downloads=[lost])
    with pytest.raises(ConnectionTimeout) as info:
        _run(vehicle, policy=replace(NO_WAIT, upload_attempts=1))
    assert info.value.exit_code == EXIT_CONNECTION
    assert "the vehicle's mission is unknown: download it before flying" in str(info.value)


def test_the_driver_hands_each_call_its_bound_within_the_deadline():
    vehicle = FakeUploader(uploads=[LOST])
    assert _run(vehicle, deadline_s=5.0, timeout_s=2.0) == _items()
    assert len(vehicle.bounds) == 4 and all(0 < bound <= 5.0 for bound in vehicle.bounds)


def test_a_transfer_lost_is_exit_4_never_a_rejection():
    assert LOST.exit_code == EXIT_CONNECTION
    assert "the vehicle stopped answering" in str(LOST)


def test_verifying_read_back_lost_three_times_exits_4():
    lost = TransferLost("download_mission", Result.TIMEOUT)
    vehicle = FakeUploader(downloads=[lost, lost, lost])
    with pytest.raises(ConnectionTimeout) as info:
        _run(vehicle)
    assert "download_mission failed: the vehicle stopped answering" in str(info.value)
    assert "the vehicle accepted the mission but its read-back was lost" in str(info.value)
    assert vehicle.calls == ["upload", "download", "wait", "download", "wait", "download"]


def test_link_that_never_comes_back_is_reported_as_the_wait_failed():
    gone = ConnectionTimeout("udpout://127.0.0.1:1", "the autopilot did not come back within 8 s")
    vehicle = FakeUploader(uploads=[LOST], waits=[gone])
    with pytest.raises(ConnectionTimeout) as info:
        _run(vehicle)
    assert str(info.value).startswith(f"{gone}; the vehicle's mission is unknown")
    assert info.value.__cause__ is gone
    assert vehicle.calls == ["upload", "wait"]


def test_an_outcome_the_phase_does_not_expect_is_a_bug():
    first = transfer.start(transfer.TransferJob(MissionType.MISSION, tuple(_items()), "px4"))
    assert isinstance(first.action, transfer.Upload) and first.action.attempt == 1
    with pytest.raises(ValueError, match="LinkBack not expected in phase upload"):
        transfer.step(first.state, transfer.LinkBack())


# ----- backoff and the deadline, on the decisions' own clock -------------------------------------------
def _job(**fields) -> transfer.TransferJob:
    return transfer.TransferJob(MissionType.MISSION, tuple(_items()), "px4", timeout_s=2.0, **fields)


def _fail_attempt(now: transfer.Step, t: float) -> transfer.Step:
    """Upload lost, link back, read-back shows the old list: the step after that (a Pause or a Fail)."""
    now = transfer.step(now.state, transfer.Lost(LOST), t)
    now = transfer.step(now.state, transfer.LinkBack(), t)
    return transfer.step(now.state, transfer.Downloaded(()), t)


def test_attempts_are_paused_with_growing_backoff():
    now, pauses = transfer.start(_job(), 0.0), []
    while not isinstance(now.action, transfer.Fail):
        now = _fail_attempt(now, 0.0)
        if isinstance(now.action, transfer.Pause):
            pauses.append(now.action.delay_s)
            now = transfer.step(now.state, transfer.Paused(), 0.0)
            assert isinstance(now.action, transfer.Upload)
    assert pauses == [0.5, 1.0, 2.0]
    assert now.state.uploads == 4


def test_every_bound_is_cut_at_the_deadline_and_no_attempt_starts_after_it():
    now = transfer.start(_job(deadline_s=40.0), 100.0)
    assert now.action.bound_s == transfer.wait_bound_s(2.0, 3) < 40.0
    now = _fail_attempt(now, 135.0)
    assert isinstance(now.action, transfer.Pause)
    now = transfer.step(now.state, transfer.Paused(), 139.0)
    assert now.action == transfer.Upload(2, 1.0)  # the 1 s left
    now = _fail_attempt(now, 141.0)
    assert isinstance(now.action, transfer.Fail)
    assert "gave up at the 40 s deadline; the vehicle does not hold the new mission" in str(now.action.error)
    assert now.action.error.exit_code == EXIT_CONNECTION


def test_the_read_back_after_a_failure_keeps_at_least_the_timeout_past_the_deadline():
    now = transfer.start(_job(deadline_s=5.0), 0.0)
    now = transfer.step(now.state, transfer.Lost(LOST), 6.0)
    now = transfer.step(now.state, transfer.LinkBack(), 6.0)
    assert now.action == transfer.ReadBack(verify=False, bound_s=2.0)


@pytest.mark.parametrize(("autopilot", "pause_s"), [("px4", 5.5 - 3.0), ("ardupilot", 0.5)])
def test_after_a_protocol_error_px4_is_left_until_its_stale_upload_expired(autopilot, pause_s):
    job = transfer.TransferJob(MissionType.MISSION, tuple(_items()), autopilot, timeout_s=2.0)
    now = transfer.start(job, 0.0)
    early = VehicleRejected("upload_mission", Result.PROTOCOL_ERROR)
    now = transfer.step(now.state, transfer.Refused(early), 10.0)
    now = transfer.step(now.state, transfer.LinkBack(), 10.0)
    now = transfer.step(now.state, transfer.Lost(TransferLost("download_mission", Result.TIMEOUT)), 13.0)
    assert now.action == transfer.Pause(pytest.approx(pause_s))


def test_a_stale_cancel_from_an_abandoned_attempt_is_a_retry_case():
    now = transfer.start(_job(), 0.0)
    cancelled = VehicleRejected("upload_mission", Result.TRANSFER_CANCELLED)
    now = transfer.step(now.state, transfer.Refused(cancelled), 1.0)
    assert isinstance(now.action, transfer.WaitForLink)


# ----- downloads ----------------------------------------------------------------------------------------
def _download(vehicle: FakeUploader, **options) -> list[MissionItemRecord]:
    options.setdefault("policy", NO_WAIT)
    download = download_retrying(vehicle, MissionType.FENCE, autopilot="px4", log=[].append, **options)
    return asyncio.run(download)


def test_a_lost_download_is_tried_again():
    lost = TransferLost("download_geofence", Result.TIMEOUT)
    vehicle = FakeUploader(downloads=[lost, lost], stored=_items())
    assert _download(vehicle) == _items()
    assert vehicle.calls == ["download", "wait", "download", "wait", "download"]


def test_a_download_that_never_answers_exits_4():
    lost = TransferLost("download_geofence", Result.TIMEOUT)
    vehicle = FakeUploader(downloads=[lost] * 4)
    with pytest.raises(ConnectionTimeout) as info:
        _download(vehicle)
    assert info.value.exit_code == EXIT_CONNECTION
    assert str(info.value) == (
        "udpout://127.0.0.1:1: download_geofence failed: the vehicle stopped answering (TIMEOUT); "
        "gave up after 4 attempts; the vehicle's geofence could not be read"
    )


def test_a_refused_download_is_reported_at_once():
    vehicle = FakeUploader(downloads=[VehicleRejected("download_geofence", Result.TOO_MANY_MISSION_ITEMS)])
    with pytest.raises(VehicleRejected) as info:
        _download(vehicle)
    assert info.value.exit_code == EXIT_REJECTED
    assert vehicle.calls == ["download"]


OUTCOMES = st.sampled_from(
    [
        transfer.Uploaded(),
        transfer.LinkBack(),
        transfer.Lost(LOST),
        transfer.Refused(VehicleRejected("upload_mission", Result.INVALID_SEQUENCE)),
        transfer.Downloaded(tuple(_items())),
        transfer.Downloaded(tuple(_items(2))),
        transfer.LinkDown(ConnectionTimeout("u", "gone")),
        transfer.Paused(),
    ]
)


@settings(derandomize=True, max_examples=400)
@given(st.lists(st.tuples(OUTCOMES, st.floats(0.0, 30.0)), max_size=40), st.sampled_from([None, 60.0]))
def test_done_only_ever_follows_a_matching_read_back(outcomes, deadline_s):
    job = transfer.TransferJob(MissionType.MISSION, tuple(_items()), "px4", deadline_s=deadline_s)
    now, previous, clock, started_late = transfer.start(job, 0.0), None, 0.0, False
    for outcome, elapsed in outcomes:
        if isinstance(now.action, transfer.Done | transfer.Fail):
            break
        previous = now
        clock += elapsed
        try:
            now = transfer.step(now.state, outcome, clock)
        except ValueError:
            now = previous  # an outcome this action cannot produce: the driver never reports it
            continue
        if isinstance(now.action, transfer.Upload) and now.action.attempt > 1:
            started_late |= deadline_s is not None and clock >= deadline_s
    if isinstance(now.action, transfer.Done):
        assert isinstance(previous.action, transfer.ReadBack)
        assert now.action.readback == job.items
    assert now.state.uploads <= job.policy.upload_attempts
    assert now.state.readbacks <= job.policy.readback_attempts
    assert not started_late


def test_the_decisions_import_no_io():
    impure = ("mavsdk", "pymavlink", "asyncio", "socket")
    code = (
        "import sys, companion.transfer\n"
        f"print(','.join(m for m in sys.modules if m.split('.')[0] in {impure!r}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
