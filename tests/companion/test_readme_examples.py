"""The README's `companion` and `sim-harness` example commands, extracted from its sh blocks and run.

Offline commands run as written. Live ones run against the README's own `sim-harness` commands (the
PX4 one at Zurich, the ArduPilot one at CMAC for the southern-hemisphere examples), with these
substitutions, which the README itself names:
- the ports 14540 and 14550 become free ports chosen at run time (other programs on this machine may
  use the real ones), and a command without `--connect` gets the default `udpin://127.0.0.1:14540`'s;
- `serial:///dev/ttyACM0:921600` becomes `udpin://127.0.0.1:14540` (no board on USB here);
- `sim-harness` without `--out` gets its default outs (14540 and 14550, substituted), `--duration 120`
  becomes 3 s, and one that runs until Ctrl-C is stopped with SIGINT once it is up (exit 0 asserted);
- `companion run` is stopped with SIGTERM after its first round;
- `nofly.geojson` (a square no-fly zone between home and the README's target), `survey.plan` (a short
  mission north of home) and `plane.yaml` (an open field, `vehicle_type: plane`) are written first;
  `missions/examples/` is the package's; the CMAC `plan fence.plan` example plans from a `fence.plan`
  that the README's `companion fence download fence.plan` wrote from the CMAC vehicle just before.
Each command's exit code is asserted; the README must hold exactly the commands listed here.
"""

from __future__ import annotations

import os
import re
import shlex
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

import missions
from companion.cli import main
from tests.conftest import default_sigint, free_udp_port

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
SIM_HOME = (47.397742, 8.545594, 488.0)  # sim-harness's default home, PX4 SITL's
TARGET = (47.3990, 8.5480)  # the README's --to
PX4 = "sim-harness"
CMAC = "sim-harness --autopilot ardupilot --home -35.363261,149.165230,584 --out 127.0.0.1:14550"
PLANE = """\
name: plane
vehicle_type: plane
home: [47.397742, 8.545594, 488.0]
goal_m: [1500, 300]
fence:
  inclusion:
    - polygon_m: [[-1000, -1000], [2500, -1000], [2500, 1500], [-1000, 1500]]
"""


@dataclass(frozen=True)
class Example:
    """One README command: how it is run, on which of the README's vehicles, the exit code it must give."""

    command: str
    how: str = "main"
    """"main" in-process, "until-signal" a process stopped by a signal once it is up, "process" a
    process run to its end, "vehicle" a sim-harness command that the next examples run against."""
    vehicle: str | None = PX4
    code: int = 0
    setup: tuple[str, ...] = ()
    """README commands run again first (see the module docstring)."""


EXAMPLES = (  # in the order they run: the vehicle and the files carry over from one to the next
    Example("companion plan missions/examples/demo.yaml -o route.plan -o route.svg", vehicle=None),
    Example("companion plan plane.yaml --turn-radius 45 -o plane.plan", vehicle=None),
    Example("companion demo --out-dir demo-out", vehicle=None),
    Example("companion demo", vehicle=None),
    Example(PX4, "vehicle"),
    Example("companion fence upload nofly.geojson"),
    Example("companion fence download fence.plan"),
    Example("companion plan fence.plan --to 47.3990,8.5480 --method vg --margin 8 --json"),
    Example("companion mission upload survey.plan"),
    Example("companion mission download current.waypoints"),
    Example("companion route --to 47.3990,8.5480 --alt 40 --connect udpin://127.0.0.1:14540"),
    Example(
        "companion route --to 47.3990,8.5480 --connect serial:///dev/ttyACM0:921600 "
        "--obstacles nofly.geojson --dry-run"
    ),
    Example("companion route --to 47.3990,8.5480 --final-action rtl"),
    Example("companion route --to 47.3990,8.5480 --yes"),
    Example("companion route --to 47.3990,8.5480 --min-leg 5"),
    Example("companion repair --connect udpin://127.0.0.1:14540 -o repaired.plan"),
    Example("companion run --connect udpin://127.0.0.1:14540 --poll 1", "until-signal"),
    Example(
        "companion route --to 47.3990,8.5480 --connect udpin://127.0.0.1:14540 "
        "--mavlink udpin:127.0.0.1:14550 --start"
    ),
    Example(CMAC, "vehicle", vehicle=CMAC),
    Example(
        "companion route --to -35.362100,149.168000 --connect udpin://127.0.0.1:14550 --dry-run", vehicle=CMAC
    ),
    Example(
        "companion plan fence.plan --to=-35.362100,149.168000 -o route.plan",
        vehicle=CMAC,
        setup=("companion fence download fence.plan --connect udpin://127.0.0.1:14550",),
    ),
    Example(
        "sim-harness --loss 0.05 --duplicate 0.1 --delay-ms 200 --jitter-ms 100 --seed 3"
        " --fault-log faults.jsonl",
        "until-signal",
        None,
    ),
    Example(
        "sim-harness --plan fence.plan --speedup 20 --track flown.geojson --duration 120", "process", None
    ),
    Example("sim-harness --reject-uploads DENIED", "until-signal", None),
)


def readme_commands(text: str) -> list[str]:
    """Every `companion ...` and `sim-harness ...` line of the sh blocks, comments cut, spaces single."""
    commands = []
    for block in re.findall(r"```sh\n(.*?)```", text, flags=re.S):
        for line in block.splitlines():
            words = shlex.split(line, comments=True)
            if words and words[0] in ("companion", "sim-harness"):
                commands.append(" ".join(words))
    return commands


def test_the_readme_holds_exactly_these_examples():
    assert sorted(readme_commands(README.read_text(encoding="utf-8"))) == sorted(e.command for e in EXAMPLES)


def _substituted(command: str, ports: dict[str, str]) -> list[str]:
    for real, free in ports.items():
        command = command.replace(real, free)
    command = command.replace("serial:///dev/ttyACM0:921600", f"udpin://127.0.0.1:{ports['14540']}")
    words = shlex.split(command)
    live = words[0] == "companion" and words[1] in ("route", "repair", "run", "fence", "mission")
    if live and "--connect" not in words:
        words += ["--connect", f"udpin://127.0.0.1:{ports['14540']}"]
    if words[0] == "sim-harness":
        if "--out" not in words:
            words += ["--out", f"127.0.0.1:{ports['14540']}", "--out", f"127.0.0.1:{ports['14550']}"]
        if "--duration" in words:
            words[words.index("--duration") + 1] = "3"
    return words


def _process(words: list[str], cwd: Path) -> subprocess.Popen:
    module = {"companion": "companion", "sim-harness": "sim_harness"}[words[0]]
    env = {
        **os.environ,
        "PYTHONUNBUFFERED": "1",
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
    }
    return subprocess.Popen(
        [sys.executable, "-m", module, *words[1:]],
        cwd=cwd, env=env, text=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        preexec_fn=default_sigint,
    )  # fmt: skip


def _until_signal(words: list[str], cwd: Path) -> tuple[int, str]:
    """Start, wait for the line that says it is up, stop it as a supervisor or Ctrl-C would."""
    up = "watching the fence" if words[0] == "companion" else "sim-harness: "
    stop = signal.SIGTERM if words[0] == "companion" else signal.SIGINT
    process = _process(words, cwd)
    lines = []
    try:
        for line in process.stdout:
            lines.append(line)
            if up in line:
                break
        time.sleep(1.5 if words[0] == "companion" else 0.2)  # the service's first round
        process.send_signal(stop)
        rest, _ = process.communicate(timeout=20)
    finally:
        if process.poll() is None:
            process.kill()
    return process.returncode, "".join(lines) + rest


def _files(cwd: Path) -> None:
    """What the README's examples take as given: the package's examples, a no-fly file and a mission."""
    (cwd / "missions").mkdir()
    (cwd / "missions" / "examples").symlink_to(ROOT / "missions" / "examples")
    frame = missions.LocalFrame(*SIM_HOME)
    middle = frame.to_local(*TARGET)
    e, n = middle[0] / 2, middle[1] / 2
    square = tuple(frame.to_global(e + de, n + dn) for de, dn in ((-15, -15), (15, -15), (15, 15), (-15, 15)))
    nofly = missions.PlanDocument(mission=None, fence=missions.Fence(exclusion_polygons=(square,)))
    missions.save_document(str(cwd / "nofly.geojson"), nofly)
    home = missions.Waypoint(*SIM_HOME, frame="amsl")
    (cwd / "plane.yaml").write_text(PLANE)
    survey = missions.path_to_mission(
        [(0, 0), (0, 100), (-50, 100)], frame, cruise_altitude_m=30, takeoff=True, home=home
    )
    missions.save_document(str(cwd / "survey.plan"), missions.PlanDocument(mission=survey))


class Vehicles:
    """The README's sim-harness command that the examples run against, one at a time (both send to
    14550, so two at once would answer the same companion)."""

    def __init__(self, ports: dict[str, str], cwd: Path) -> None:
        self.ports, self.cwd = ports, cwd
        self.command: str | None = None
        self.process: subprocess.Popen | None = None

    def use(self, command: str | None) -> None:
        """Stop the running vehicle unless it is `command`'s (exit 0 asserted)."""
        if command == self.command:
            return
        if self.process is not None:
            self.process.send_signal(signal.SIGINT)
            output, _ = self.process.communicate(timeout=20)
            assert self.process.returncode == 0, f"{self.command}: exit {self.process.returncode}: {output}"
        self.command, self.process = command, None

    def start(self, command: str) -> None:
        self.use(None)
        self.process = _process(_substituted(command, self.ports), self.cwd)
        line = self.process.stdout.readline()
        assert line.startswith("sim-harness: ") and " on udp " in line, line
        self.command = command


def _run(words: list[str], how: str, cwd: Path, capsys) -> tuple[int, str]:
    if how == "until-signal":
        return _until_signal(words, cwd)
    if how == "process":
        process = _process(words, cwd)
        output, _ = process.communicate(timeout=30)
        return process.returncode, output
    code = main(words[1:])
    return code, "\n".join(capsys.readouterr())


@pytest.mark.e2e
@pytest.mark.timeout(240)
def test_the_readme_examples_run(tmp_path, monkeypatch, capsys):
    ports = {"14540": str(free_udp_port()), "14550": str(free_udp_port())}
    _files(tmp_path)
    monkeypatch.chdir(tmp_path)
    vehicles, failures = Vehicles(ports, tmp_path), []
    try:
        for example in EXAMPLES:
            if example.how == "vehicle":
                vehicles.start(example.command)
                continue
            vehicles.use(example.vehicle)
            for command in (*example.setup, example.command):
                words = _substituted(command, ports)
                code, output = _run(
                    words, example.how if command == example.command else "main", tmp_path, capsys
                )
                if code != example.code or "Traceback" in output:
                    failures.append(f"{command}\n  ran {' '.join(words)}\n  exit {code}: {output[-600:]}")
        vehicles.use(None)
    finally:
        if vehicles.process is not None and vehicles.process.poll() is None:
            vehicles.process.kill()
    assert not failures, "\n".join(failures)
    written = ("route.plan", "route.svg", "plane.plan", "fence.plan", "current.waypoints", "repaired.plan")
    for name in (*written, "flown.geojson", "demo-out/demo.plan"):
        assert (tmp_path / name).is_file(), name
