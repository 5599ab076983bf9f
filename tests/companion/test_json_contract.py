"""Every command's `--json` is strict JSON (no Infinity / NaN) and starts with the shared summary keys.

Commands run in-process through `main()` against sim_harness over UDP, `run` as the console script stopped
by SIGTERM; the parser refuses the non-standard constants Python's json module would otherwise accept.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

import pytest

import missions
from companion.cli import main
from companion.results import ServiceResult
from companion.route_results import RouteSummary
from tests.companion.scenes import GOAL_M, to_global
from tests.companion.test_cli_e2e import _crossing_mission
from tests.companion.test_run_e2e import _wait

pytestmark = pytest.mark.timeout(90)
SUMMARY_KEYS = ["length_m", "waypoints", "method", "plan_ms", "uploaded", "verified", "replaced_items"]


def _refuse(constant: str) -> None:
    raise ValueError(f"not strict JSON: {constant}")


def strict_loads(text: str) -> dict:
    """`json.loads` that raises on Infinity, -Infinity and NaN."""
    summary = json.loads(text, parse_constant=_refuse)
    assert list(summary)[: len(SUMMARY_KEYS)] == SUMMARY_KEYS
    return summary


def test_strict_loads_refuses_infinity_and_nan():
    for text in ('{"x": Infinity}', '{"x": -Infinity}', '{"x": NaN}'):
        with pytest.raises(ValueError, match="not strict JSON"):
            json.loads(text, parse_constant=_refuse)


def _json(argv: list[str], capsys) -> dict:
    code = main([*argv, "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    return strict_loads(out)


def test_plan_without_zones_has_null_clearance_and_says_there_is_nothing_to_clear(tmp_path, capsys):
    scenario = tmp_path / "open.yaml"
    scenario.write_text("home: [47.397742, 8.545594, 488]\ngoal_m: [300, 100]\n")
    summary = _json(["plan", str(scenario)], capsys)
    assert summary["clearance_m"] is None
    assert summary["length_m"] == pytest.approx(316.228, abs=1e-3)
    assert main(["plan", str(scenario)]) == 0
    out = capsys.readouterr().out
    assert "clearance: no zone or fence to keep clear of (margin 5 m)" in out
    assert "inf" not in out


@pytest.mark.e2e
def test_every_live_command_prints_strict_json(start_vehicle, capsys, tmp_path):
    vehicle = start_vehicle()
    vehicle.call(vehicle.vehicle.set_mission, _crossing_mission("px4"))
    link = ["--connect", f"udpout://127.0.0.1:{vehicle.address[1]}", "--timeout", "8"]
    lat, lon = to_global(*GOAL_M)
    to = ["--to", f"{lat:.8f},{lon:.8f}"]
    fence_file, mission_file = str(tmp_path / "fence.plan"), str(tmp_path / "mission.plan")

    plan = _json(["plan", str(missions.example_path("demo.yaml"))], capsys)
    # corners moved out for the flown path: the legs hug the margin to within the fit's 1 cm slack
    assert 5.0 - 1e-3 <= plan["clearance_m"] <= 5.0 + 0.02 and plan["outputs"] == []
    assert plan["flown_clearance_m"] >= 5.0 - 1e-3 and plan["length_m"] >= plan["optimal_length_m"]
    dry = _json(["route", *to, "--dry-run", *link], capsys)
    assert dry["uploaded"] is False and "started" not in dry
    repair = _json(["repair", *link], capsys)
    assert repair["uploaded"] is True and repair["inserted"] > 0
    fence = _json(["fence", "download", fence_file, *link], capsys)
    assert fence["length_m"] is None and fence["verified"] is None and fence["file"] == fence_file
    assert _json(["fence", "upload", fence_file, *link], capsys)["verified"] is True
    mission = _json(["mission", "download", mission_file, *link], capsys)
    assert mission["items"] == repair["items"] and mission["length_m"] == pytest.approx(repair["length_m"])
    uploaded = _json(["mission", "upload", mission_file, *link], capsys)
    assert uploaded["waypoints"] == mission["waypoints"]
    route = _json(["route", *to, *link], capsys)
    assert route["uploaded"] is True and route["started"] is False


@pytest.mark.e2e
def test_demo_prints_strict_json(tmp_path, capsys):
    summary = _json(["demo", "--out-dir", str(tmp_path)], capsys)
    assert summary["breaches"] == 0 and summary["files"] == [
        str(tmp_path / "demo.plan"),
        str(tmp_path / "demo.svg"),
    ]


@pytest.mark.e2e
def test_run_prints_strict_json_when_stopped(start_vehicle):
    vehicle = start_vehicle()
    argv = [sys.executable, "-m", "companion", "run", "--poll", "0.5", "--json"]
    argv += ["--connect", f"udpout://127.0.0.1:{vehicle.address[1]}"]
    root = Path(__file__).resolve().parents[2]  # `-m` from the root: the tree under test
    with subprocess.Popen(
        argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=root
    ) as process:
        assert _wait(lambda: vehicle.vehicle.counters.get("rx_MISSION_REQUEST_LIST", 0) >= 3, 20.0)
        process.send_signal(signal.SIGTERM)
        try:
            out, err = process.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            process.kill()
            raise
    assert process.returncode == 0, err
    summary = strict_loads(out)
    assert summary["method"] == "iesovg" and summary["rounds"] >= 1 and summary["uploaded"] is False


def test_results_never_carry_infinity():
    summary = RouteSummary(
        length_m=1.0, waypoints=((47.0, 8.0, 30.0),), method="vg", plan_ms=0.5, uploaded=False,
        verified=False, items=1, margin_m=5.0, clearance_m=None, obstacles_used=0, obstacles_total=0,
        rho=None, iterations=1, optimal=True,
    )  # fmt: skip
    assert strict_loads(json.dumps(summary.to_json(), allow_nan=False))["clearance_m"] is None
    assert summary.lines()[1].startswith("clearance: no zone or fence to keep clear of (margin 5 m); ")
    stopped = strict_loads(json.dumps(ServiceResult().to_json(), allow_nan=False))
    assert stopped["method"] is None and stopped["rounds"] == 0 and stopped["uploaded"] is False
    assert ServiceResult().lines() == ["stopped: 0 rounds, 0 repairs, 0 uploads, 0 errors"]
