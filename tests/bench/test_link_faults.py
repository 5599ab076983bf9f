"""A smoke test of the link-fault benchmark: one cell, one seed, through the real CLI and harness."""

from __future__ import annotations

import pytest

from bench.link_faults import (
    CASES,
    MISSION_ITEMS,
    PX4_FENCE_ITEMS,
    Profile,
    Table,
    make_files,
    render,
    run_once,
)
from missions import fence_to_items, load_document


@pytest.mark.e2e
def test_one_clean_cell_succeeds_and_keeps_the_invariants(tmp_path):
    """The 227-item fence fits the ArduPilot vehicle only through its microSD setting, which the companion
    reads from the vehicle (BRD_SD_FENCE) before it would refuse the upload."""
    files = make_files(tmp_path)
    assert len(load_document(str(files.mission)).mission.items) == MISSION_ITEMS
    fences = {f: fence_to_items(load_document(str(files.fence_for(f))).fence) for f in ("ardupilot", "px4")}
    assert (len(fences["ardupilot"]), len(fences["px4"])) == (227, PX4_FENCE_ITEMS)
    run = run_once(CASES[0], "fence upload", "ardupilot", 0, files, cap_s=90.0, timeout_s=20.0)
    assert run.success, run.note
    assert run.invariant
    assert run.transfer_s is not None and run.transfer_s[0] <= run.transfer_s[1]
    table = render(Table([run]), Profile(seeds=1, cap_s=90.0, cases=CASES[:1], commands=("fence upload",),
                                         flavours=("ardupilot",)))  # fmt: skip
    assert "| no faults | 1, " in table
    assert "invariant violations: 0" in table
