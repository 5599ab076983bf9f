"""Shared by every test package: MAVLink 2 for pymavlink, and free loopback ports.

pymavlink's `mavutil` loads its MAVLink 1 dialect (no mission_type, so no fences or rally points) unless
the variable below is set before its first import; pytest imports this file before any test module, so
the tests' own pymavlink clients (and the processes they start) speak MAVLink 2.

Markers (registered in pyproject.toml, `--strict-markers`): `e2e` for a test that talks over real
sockets, runs one of our commands as a separate process or runs a whole program (`pytestmark =
pytest.mark.e2e` when the whole module is), so `pytest -m "not e2e"` is the fast part; `peers` for a
test that needs the benchmark peers, run by `make bench-test` in the bench venv.
"""

from __future__ import annotations

import importlib.util
import os
import signal
import socket

import pytest

os.environ["MAVLINK20"] = "1"

PEERS = ("pyvisgraph", "extremitypathfinder")


def pytest_runtest_setup(item: pytest.Item) -> None:
    """A `peers` test outside the bench venv says where it runs instead of failing on an import."""
    if item.get_closest_marker("peers") and not all(importlib.util.find_spec(p) for p in PEERS):
        pytest.skip("needs the benchmark peers: `make bench-test` runs it in .venv-bench")


def default_sigint() -> None:
    """A child's SIGINT back to its default (a `preexec_fn`): a suite started in the background by a
    non-interactive shell ignores SIGINT, the children inherit that, and Python then leaves it ignored."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 that was free a moment ago (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]
