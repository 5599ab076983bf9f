"""The sim-harness command: a real process on free ports, pymavlink listening on its --out."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from contextlib import contextmanager

import pytest
from pymavlink import mavutil

from missions.records import MissionResult, MissionType
from sim_harness.cli import EXIT_TRACK, check_track_path, config_from_argv, main
from sim_harness.core import VehicleCore
from sim_harness.transfer import MissionAck, MissionCount
from tests.conftest import free_udp_port

pytestmark = pytest.mark.e2e


@contextmanager
def harness(*flags):
    """A sim-harness process sending to a free port where pymavlink listens; killed if still running."""
    port = free_udp_port()
    link = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=250, source_component=190)
    process = subprocess.Popen(
        [sys.executable, "-m", "sim_harness", "--out", f"127.0.0.1:{port}", *flags],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        yield process, link
    finally:
        link.close()
        if process.poll() is None:
            process.kill()
            process.communicate()


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_process_sends_heartbeats_to_its_out_and_writes_the_track_after_duration(tmp_path, autopilot):
    track = tmp_path / "track.geojson"
    flags = ["--autopilot", autopilot, "--duration", "2", "--track", str(track)]
    with harness(*flags, "--home", "-35.363261,149.165230,584", "--vehicle-type", "rover") as (process, link):
        heartbeat = link.recv_match(type="HEARTBEAT", blocking=True, timeout=15)
        assert heartbeat is not None
        expected = {
            "px4": mavutil.mavlink.MAV_AUTOPILOT_PX4,
            "ardupilot": mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
        }
        assert heartbeat.autopilot == expected[autopilot]
        assert heartbeat.type == mavutil.mavlink.MAV_TYPE_GROUND_ROVER
        position = link.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=5)
        assert abs(position.lat / 1e7 + 35.363261) < 1e-6
        out, err = process.communicate(timeout=20)
    assert process.returncode == 0, err
    assert f"{autopilot} rover on udp 127.0.0.1:" in out
    document = json.loads(track.read_text())
    assert document["type"] == "FeatureCollection"
    assert document["features"][0]["geometry"]["coordinates"] == [149.16523, -35.363261, 584.0]


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_stops_cleanly(tmp_path, signum):
    track = tmp_path / "t.geojson"
    with harness("--track", str(track)) as (process, link):
        assert link.recv_match(type="HEARTBEAT", blocking=True, timeout=15) is not None
        process.send_signal(signum)
        out, err = process.communicate(timeout=15)
    assert process.returncode == 0, err
    assert "stopped" in out
    assert track.exists()
    assert "Traceback" not in err


@pytest.mark.parametrize(
    ("argv", "code", "message"),
    [
        (["--home", "95,8,400"], 2, "not a valid latitude"),
        (["--out", "localhost"], 2, "expected HOST:PORT"),
        (["--speedup", "0"], 2, "must be > 0"),
        (["--autopilot", "betaflight"], 2, "invalid choice"),
        (["--reject-uploads", "nope"], 2, "unknown MISSION_ACK result"),
        (["--max-items", "0"], 2, "max_items must be >= 1"),
        (["--sd-fence-kb", "65"], 2, "0..64"),
        (["--plan", "no/such/file.plan"], 7, "no/such/file.plan"),
        (["--out", "no-such-host.invalid:14550", "--duration", "1"], 2, "cannot resolve out address"),
    ],
)
def test_bad_arguments_give_one_line_and_an_exit_code(capsys, argv, code, message):
    assert main(argv) == code
    err = capsys.readouterr().err
    assert message in err
    assert len(err.strip().splitlines()) == 1, err  # no usage block before it
    assert "Traceback" not in err


@pytest.mark.parametrize("where", ["no/such/dir/t.geojson", "."], ids=["missing-dir", "a-directory"])
def test_unwritable_track_fails_at_start_with_one_line_and_exit_8(tmp_path, capsys, where):
    track = tmp_path / where
    # --duration 30: the check must come before the session, or this test would take 30 s
    assert main(["--track", str(track), "--duration", "30", "--out", "127.0.0.1:9"]) == EXIT_TRACK
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"sim-harness: --track {track}: cannot write")
    assert "Errno" not in err and "Traceback" not in err


def test_the_start_check_leaves_no_file_behind_and_keeps_an_existing_one(tmp_path):
    check_track_path(tmp_path / "new.geojson")
    assert not (tmp_path / "new.geojson").exists()
    (tmp_path / "old.geojson").write_text("kept")
    check_track_path(tmp_path / "old.geojson")
    assert (tmp_path / "old.geojson").read_text() == "kept"


def test_a_late_track_write_failure_is_one_line_and_exit_8(tmp_path):
    folder = tmp_path / "gone"
    folder.mkdir()
    track = folder / "t.geojson"
    with harness("--track", str(track), "--duration", "3") as (process, _link):
        assert process.stdout.readline().startswith("sim-harness: ")  # running
        folder.rmdir()  # the folder goes away while the vehicle runs
        _out, err = process.communicate(timeout=20)
    assert process.returncode == EXIT_TRACK
    assert err.count("\n") == 1 and err.startswith(f"sim-harness: --track {track}: cannot write the track")
    assert "Errno" not in err and "Traceback" not in err


@pytest.mark.parametrize(
    "home",
    [(-35.363261, 149.16523, 584.0), (47.397742, -122.3, 10.0), (-33.9, -70.6, 500.0), (47.4, 8.5, 488.0)],
)
@pytest.mark.parametrize("spelling", ["separate", "joined"])
def test_home_in_every_quadrant_in_both_spellings(home, spelling):
    from sim_harness.cli import _config, parse_args

    text = ",".join(str(v) for v in home)
    argv = ["--home", text] if spelling == "separate" else [f"--home={text}"]
    assert _config(parse_args([*argv, "--seed", "3"])).home == home


@pytest.mark.e2e
def test_link_fault_flags_reach_the_process_and_its_fault_log(tmp_path):
    log = tmp_path / "faults.jsonl"
    flags = ["--loss", "1", "--duration", "2", "--seed", "4", "--fault-log", str(log)]
    with harness(*flags) as (process, link):
        assert link.recv_match(type="HEARTBEAT", blocking=True, timeout=3) is None, "every datagram lost"
        _out, err = process.communicate(timeout=20)
    assert process.returncode == 0, err
    records = [json.loads(line) for line in log.read_text().splitlines()]
    assert records and {r["fate"] for r in records} == {"lost"}
    assert {r["direction"] for r in records} == {"from_vehicle"}
    assert mavutil.mavlink.MAVLINK_MSG_ID_HEARTBEAT in {r["msgid"] for r in records}


def test_an_ardupilot_fence_on_microsd_is_sized_by_the_file_and_served_as_brd_sd_fence():
    """BRD_SD_FENCE 4 kB: 4096 / 8 = 512 items, at most 255 (AC_PolyFence_loader); PX4 has no such setting."""
    config = config_from_argv(["--autopilot", "ardupilot", "--sd-fence-kb", "4", "--max-items", "100"])
    assert config.capacity(MissionType.FENCE) == 255
    assert config.capacity(MissionType.MISSION) == 100
    core = VehicleCore(config, clock=lambda: 0.0)
    assert core.params.values["BRD_SD_FENCE"] == 4
    for count, result in ((255, None), (256, MissionResult.NO_SPACE)):
        out = core.transfer.receive(MissionCount(count, MissionType.FENCE), 0.0, peer=(255, 190))
        acks = [s.message for s in out.sends if isinstance(s.message, MissionAck)]
        assert [a.result for a in acks] == ([] if result is None else [result])
    px4 = config_from_argv(["--autopilot", "px4", "--sd-fence-kb", "4", "--max-items", "100"])
    assert px4.capacity(MissionType.FENCE) == 100
