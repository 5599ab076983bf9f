"""Every user-caused error is one line on stderr with its own exit code, never a traceback."""

from __future__ import annotations

import pytest

from companion.cli import main
from companion.errors import EXIT_CONNECTION, EXIT_USAGE
from tests.companion.conftest import free_udp_port

pytestmark = pytest.mark.timeout(60)


def _one_line_error(capsys) -> str:
    out, err = capsys.readouterr()
    assert out == ""
    lines = [line for line in err.splitlines() if line.startswith("companion: error:")]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        ([], None),
        (["bogus"], "invalid choice"),
        (["route"], "--to"),
        (["route", "--to", "47.4"], "LAT,LON"),
        (["route", "--to", "95,8"], "valid latitude"),
        (["route", "--to", "47.4,8.5", "--method", "astar"], "vg, esovg, iesovg"),
        (["route", "--to", "47.4,8.5", "--margin", "-1"], ">= 0"),
        (["route", "--to", "47.4,8.5", "--timeout", "0"], "> 0"),
        (["route", "--to", "47.4,8.5", "--connect", "udpin://127.0.0.1"], "HOST:PORT"),
        (["route", "--to", "47.4,8.5", "--connect", "http://x:1"], "unknown scheme"),
        (["route", "--to", "47.4,8.5", "--mavlink", "127.0.0.1:14550"], "ambiguous"),
        (["route", "--to", "47.4,8.5", "-o", "out.kml"], "extension"),
        (["fence", "sideways", "f.plan"], "invalid choice"),
        (["demo", "--nope"], "unrecognized"),
    ],
)
def test_usage_errors_exit_2(argv, needle, capsys):
    assert main(argv) == EXIT_USAGE
    if needle is None:
        assert "usage: companion" in capsys.readouterr().out
        return
    assert needle in _one_line_error(capsys)


@pytest.mark.parametrize("style", ["udpin", "udpout+mavlink"])
def test_vehicle_absent_exits_4_naming_the_url(style, capsys):
    port = free_udp_port()
    if style == "udpin":
        link = ["--connect", f"udpin://127.0.0.1:{port}"]
    else:
        link = ["--connect", f"udpout://127.0.0.1:{port}", "--mavlink", f"udpout:127.0.0.1:{port}"]
    assert main(["route", "--to", "47.4,8.5", "--timeout", "1", *link]) == EXIT_CONNECTION
    line = _one_line_error(capsys)
    assert f"127.0.0.1:{port}" in line and "heartbeat" in line


def test_help_lists_exit_codes(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for code in ("2  usage", "3  no collision-free path", "4  no vehicle", "5  the vehicle rejected",
                 "6  read-back verification failed", "7  bad input file"):  # fmt: skip
        assert code in out
