"""The `sim-harness` command line: a simulated MAVLink vehicle on loopback."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence


def build_parser() -> argparse.ArgumentParser:
    return argparse.ArgumentParser(
        prog="sim-harness",
        description="A simulated MAVLink 2 vehicle (PX4 or ArduPilot flavour) on loopback UDP.",
    )


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    print("sim-harness: the vehicle is not implemented yet (the sim_harness issue adds it)", file=sys.stderr)
    return 9
