"""The `companion` command line: `main(argv) -> int`; a project error is one stderr line and an exit code."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

EXIT_OK = 0
EXIT_USAGE = 2
EXIT_NOT_READY = 9


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="companion",
        description="Plan collision-free routes with IESOVG and upload them to a MAVLink vehicle.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.add_parser("demo", help="fly the built-in demo scenario against the simulated vehicle")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    print(
        f"companion: '{args.command}' is not implemented yet (the companion issue adds it)", file=sys.stderr
    )
    return EXIT_NOT_READY
