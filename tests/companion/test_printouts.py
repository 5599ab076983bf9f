"""The human printouts say in words what happened: no Python reprs (`uploaded False`), no key dumps."""

from __future__ import annotations

import re

import pytest

import missions
from companion.cli import main
from companion.results import RepairResult, ServiceResult, TransferResult

REPR = re.compile(r"\b(True|False|None)\b|_m\b|replaced_items|repaired_legs")


def _plain(lines: list[str]) -> str:
    text = "\n".join(lines)
    assert not REPR.search(text), text
    return text


@pytest.mark.parametrize(
    ("result", "expected"),
    [
        (
            TransferResult(items=27, file="fence.plan", uploaded=False, verified=None),
            "fence.plan: 27 items downloaded",
        ),
        (
            TransferResult(items=10, file="m.waypoints", uploaded=False, verified=None, length_m=835.04),
            "m.waypoints: 10 items, 835.0 m downloaded",
        ),
        (
            TransferResult(items=1, file="f.plan", uploaded=True, verified=True, replaced_items=27),
            "f.plan: 1 item uploaded and verified (replaced 27 items)",
        ),
        (
            RepairResult(
                items=9,
                repaired_legs=(2, 5),
                inserted=6,
                uploaded=True,
                verified=True,
                method="iesovg",
                plan_ms=19.94,
                length_m=831.2,
                flown_clearance_m=5.01,
            ),
            "re-routed the legs into items 2, 5 (6 waypoints inserted, iesovg, 19.9 ms); 9 items, 831.2 m, "
            "flown clearance 5.01 m; uploaded and verified",
        ),
        (  # nothing to repair: nothing was sent, so nothing was verified on the vehicle either
            RepairResult(
                items=9,
                repaired_legs=(),
                inserted=0,
                uploaded=False,
                verified=True,
                method="iesovg",
                plan_ms=0.0,
                length_m=831.2,
                flown_clearance_m=5.01,
            ),
            "no leg needed re-routing; 9 items, 831.2 m, flown clearance 5.01 m; not uploaded",
        ),
        (ServiceResult(rounds=1, uploads=3), "stopped: 1 round, 0 repairs, 3 uploads, 0 errors"),
    ],
)
def test_results_print_sentences(result, expected):
    assert _plain(result.lines()) == expected


def test_an_offline_plan_says_not_uploaded(capsys):
    assert main(["plan", str(missions.example_path("demo.yaml"))]) == 0
    printed = _plain(capsys.readouterr().out.splitlines())
    assert "; 8 items, not uploaded" in printed
