"""`python -m bench.link_faults`: the companion's commands over a faulty link, issue 14's table.

Reproduces issue 14's fault table through the real CLI: for every case (a set of `sim-harness` link-fault
flags), command (`companion route`, `companion mission upload` of a 30-item mission, `companion fence
upload` of a 227-item, 61-zone fence to ArduPilot, which keeps it on microSD, and of the 64 items PX4
stores at most to PX4), flavour (PX4, ArduPilot) and seed, `companion` runs as a subprocess and, once it
listens, a vehicle is started in this process from exactly those `sim-harness` flags (so its lists can be
inspected). Seconds count from the vehicle's start to the command's exit. A run is a success only when
the command exits 0 and the vehicle holds what was asked; every run also checks the invariants: the
vehicle holds exactly the old list or exactly the new one, and no success is reported for a list the
vehicle does not hold. The outage row's blackhole is timed from the clean row's upload.

Prints a markdown table (successes PX4 · ArduPilot out of the seeds, median seconds of the successful
runs) and the exit codes of the failures. `--quick` runs one seed with a shorter cap per run; `--jobs N`
runs N cells at once, each in its own process and on its own port. Not part of the test suite (one cell
is, as a smoke test).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import contextlib
import itertools
import json
import multiprocessing
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import missions
from companion.uploader import first_difference
from missions.records import MissionItemRecord, MissionType
from sim_harness.cli import config_from_argv
from sim_harness.runner import VehicleThread

OUTAGE_S = 5.0
OUTAGE_LEAD_S = 0.02
"""The outage row's blackhole starts this long before the clean row's median first MISSION_COUNT. The
vehicle starts only once the companion listens, so the transfer comes at about the same time in every run
(within a few tens of ms); an upload and its read-back take 50-500 ms on loopback, so the outage lands on
them."""
MISSION_ITEMS = 30
FLAVOURS = ("px4", "ardupilot")
COMMANDS = ("route", "mission upload", "fence upload")
POLL_S = 0.02


@dataclass(frozen=True, slots=True)
class Case:
    """One row of the table: a name and the `sim-harness` link-fault flags ("OUTAGE" is timed per cell)."""

    name: str
    flags: tuple[str, ...]


CASES: tuple[Case, ...] = (
    Case("no faults", ()),
    Case("5 % loss both ways", ("--loss", "0.05")),
    Case("20 % loss", ("--loss", "0.2")),
    Case("30 % loss", ("--loss", "0.3")),
    Case("10 % duplicates", ("--duplicate", "0.1")),
    Case("200 ± 100 ms delay", ("--delay-ms", "200", "--jitter-ms", "100")),
    Case("1 % corrupted", ("--corrupt", "0.01")),
    Case(f"{OUTAGE_S:g} s outage mid-transfer", ("OUTAGE",)),
)


SD_FENCE_KB = 4
"""The ArduPilot vehicle keeps its fence on the microSD card (BRD_SD_FENCE 4 kB: 255 items), so the 227-item
fence fits; on the board's own storage ArduPilot holds about 84 fence items (`missions.storage`)."""
PX4_FENCE_ITEMS = 64
"""PX4's dataman stores 64 fence items, fixed at build time: its fence row uses the largest fence that fits,
cut from the same many_zones fence (its inclusion zone and the first exclusion zones)."""


FENCE_TEXT = (
    f"227 items (61 zones) to ArduPilot with the fence on microSD (BRD_SD_FENCE {SD_FENCE_KB} kB), "
    f"{PX4_FENCE_ITEMS} items (the most PX4 stores) to PX4"
)


@dataclass(frozen=True, slots=True)
class Files:
    """The inputs every run shares: the vehicle's preload (demo fence, an old 3-item mission), the 30-item
    mission, the fences (227 items for ArduPilot, 64 for PX4) and the route's target."""

    preload: Path
    mission: Path
    fence: Path
    fence_px4: Path
    target: tuple[float, float]

    def fence_for(self, flavour: str) -> Path:
        return self.fence_px4 if flavour == "px4" else self.fence


@dataclass(frozen=True, slots=True)
class Run:
    case: str
    command: str
    flavour: str
    seed: int
    code: int | None
    seconds: float
    success: bool
    invariant: bool
    note: str = ""
    transfer_s: tuple[float, float] | None = None
    """When the vehicle first heard MISSION_COUNT and when the upload ended (s after vehicle start)."""
    outage_at_s: float | None = None

    def to_json(self) -> dict:
        return {name: getattr(self, name) for name in self.__dataclass_fields__}


@dataclass
class Profile:
    seeds: int
    cap_s: float
    cases: Sequence[Case] = CASES
    commands: Sequence[str] = COMMANDS
    flavours: Sequence[str] = FLAVOURS
    timeout_s: float = 10.0
    """The companion's --timeout (its default)."""
    jobs: int = 1
    """Runs at once (each its own companion, vehicle and port)."""


@dataclass
class Table:
    runs: list[Run] = field(default_factory=list)

    def cell(self, case: str, command: str, flavour: str) -> list[Run]:
        return [r for r in self.runs if (r.case, r.command, r.flavour) == (case, command, flavour)]


# ----- inputs ---------------------------------------------------------------------------------------------


def make_files(directory: Path) -> Files:
    """Write the shared inputs: everything is derived from the shipped demo and many_zones scenarios."""
    demo = missions.load_scenario(str(missions.example_path("demo.yaml")))
    frame = missions.LocalFrame(demo.home.latitude_deg, demo.home.longitude_deg, demo.home.altitude_m)
    old = missions.path_to_mission(
        [(0.0, 0.0), (-50.0, -50.0), (-100.0, 0.0)], frame, cruise_altitude_m=30.0, takeoff=True,
        home=demo.home, final_action="land",
    )  # fmt: skip
    preload = directory / "preload.plan"
    missions.save_document(str(preload), missions.PlanDocument(mission=old, fence=demo.fence, rally=()))
    mission = directory / "mission30.plan"
    missions.save_document(
        str(mission), missions.PlanDocument(mission=_mission30(demo, frame), fence=missions.Fence(), rally=())
    )
    zones = missions.load_scenario(str(missions.example_path("many_zones.yaml")))
    fence = directory / "fence227.plan"
    missions.save_document(str(fence), missions.PlanDocument(mission=None, fence=zones.fence, rally=()))
    fence_px4 = directory / f"fence{PX4_FENCE_ITEMS}.plan"
    small = missions.PlanDocument(mission=None, fence=_cut_fence(zones.fence, PX4_FENCE_ITEMS), rally=())
    missions.save_document(str(fence_px4), small)
    return Files(preload, mission, fence, fence_px4, demo.goal)


def _cut_fence(fence: missions.Fence, items: int) -> missions.Fence:
    """The inclusion zones and the first exclusion polygons that fit, then circles to make exactly `items`."""
    kept = replace(fence, exclusion_polygons=(), exclusion_circles=())
    for polygon in fence.exclusion_polygons:
        grown = replace(kept, exclusion_polygons=(*kept.exclusion_polygons, polygon))
        if len(missions.fence_to_items(grown)) > items:
            break
        kept = grown
    circles = items - len(missions.fence_to_items(kept))
    kept = replace(kept, exclusion_circles=fence.exclusion_circles[:circles])
    if len(missions.fence_to_items(kept)) != items:
        raise AssertionError(f"cut the fence to {len(missions.fence_to_items(kept))} items, not {items}")
    return kept


def _mission30(demo: missions.Scenario, frame: missions.LocalFrame) -> missions.Mission:
    """A 30-item mission clear of the demo fence: a lawnmower in the open square south-west of home
    (x -180..-20 m, y -230..-20 m), far from every zone, takeoff first and land last."""
    rows = (MISSION_ITEMS - 2) // 2
    path: list[tuple[float, float]] = [(-100.0, -20.0)]
    for row in range(rows):
        north = -30.0 - row * (190.0 / max(rows - 1, 1))
        west, east = (-180.0, -30.0) if row % 2 == 0 else (-30.0, -180.0)
        path += [(west, north), (east, north)]
    mission = missions.path_to_mission(
        path, frame, cruise_altitude_m=30.0, takeoff=True, home=demo.home, final_action="land"
    )
    if len(mission.items) != MISSION_ITEMS:
        raise AssertionError(f"built {len(mission.items)} mission items, not {MISSION_ITEMS}")
    return mission


# ----- one run --------------------------------------------------------------------------------------------


QUIET_S = 0.3
"""How long a port must stay silent before a run uses it."""


def _free_udp_port() -> int:
    """A loopback port nobody sends to: the ephemeral ports other programs' vehicles stream to are chosen
    the same way, and a stray vehicle on the port (another test's, at another home) would be heard too."""
    while True:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            sock.bind(("127.0.0.1", 0))
            sock.settimeout(QUIET_S)
            try:
                sock.recvfrom(1)
            except TimeoutError:
                return sock.getsockname()[1]


def _companion_argv(command: str, files: Files, port: int, timeout_s: float, flavour: str) -> list[str]:
    link = ["--connect", f"udpin://127.0.0.1:{port}", "--timeout", f"{timeout_s:g}", "--json"]
    if command == "route":
        lat, lon = files.target
        return ["route", f"--to={lat!r},{lon!r}", *link]
    what = command.split()[0]
    return [what, "upload", str(files.mission if what == "mission" else files.fence_for(flavour)), *link]


def _vehicle_argv(flavour: str, files: Files, port: int, seed: int) -> list[str]:
    """The `sim-harness` flags of every run's vehicle (the case's link faults come after)."""
    argv = [
        "--autopilot",
        flavour,
        "--plan",
        str(files.preload),
        "--out",
        f"127.0.0.1:{port}",
        "--seed",
        str(seed),
    ]
    return argv + (["--sd-fence-kb", str(SD_FENCE_KB)] if flavour == "ardupilot" else [])


def _expected(command: str, files: Files, flavour: str) -> tuple[MissionType, list[MissionItemRecord] | None]:
    if command == "fence upload":
        doc = missions.load_document(str(files.fence_for(flavour)))
        return MissionType.FENCE, list(missions.fence_to_items(doc.fence))
    if command == "mission upload":
        doc = missions.load_document(str(files.mission))
        return MissionType.MISSION, list(missions.mission_to_items(doc.mission, autopilot=flavour))
    return MissionType.MISSION, None  # route: the companion plans it; its --json says how many items


def _stored(vehicle: VehicleThread, kind: MissionType) -> list[MissionItemRecord]:
    lists = {MissionType.MISSION: "mission", MissionType.FENCE: "fence"}
    return list(vehicle.call(lambda: getattr(vehicle.vehicle, lists[kind])))


def run_once(
    case: Case, command: str, flavour: str, seed: int, files: Files, *, cap_s: float, timeout_s: float = 10.0,
    outage_at_s: float | None = None,
) -> Run:  # fmt: skip
    """One cell, one seed: the vehicle from the case's flags, the companion command against it."""
    port = _free_udp_port()
    flags = list(case.flags)
    if flags == ["OUTAGE"]:
        flags = ["--blackhole-at", f"{outage_at_s if outage_at_s is not None else 1.5:.3f}:{OUTAGE_S:g}"]
    argv = [*_vehicle_argv(flavour, files, port, seed), *flags]
    kind, expected = _expected(command, files, flavour)
    config = config_from_argv(argv)
    process = subprocess.Popen(
        [sys.executable, "-m", "companion", *_companion_argv(command, files, port, timeout_s, flavour)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    stderr = _Lines(process.stderr)
    try:
        if not stderr.waiting.wait(cap_s):
            raise TimeoutError(f"companion did not start listening within {cap_s:g} s")
        # The companion listens: from here every run has the same timeline, so the blackhole lands alike.
        vehicle = VehicleThread(config).start()
        t0 = time.monotonic()  # the vehicle's clock (and its blackhole's) started just before
        try:
            old = _stored(vehicle, kind)
            transfer = _watch(vehicle, process, cap_s, t0)
            try:
                out = process.communicate(timeout=max(0.1, cap_s - (time.monotonic() - t0)))[0]
            except subprocess.TimeoutExpired:
                process.kill()
                out = process.communicate()[0]
            seconds = time.monotonic() - t0
            held = _stored(vehicle, kind)
        finally:
            vehicle.stop()
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
        stderr.thread.join(5.0)
    err = "".join(stderr.lines)
    run = _judge(
        case, command, flavour, seed, process.returncode, seconds, out, err, old, held, expected, transfer
    )
    return replace(run, outage_at_s=outage_at_s if case.flags == ("OUTAGE",) else None)


class _Lines:
    """A process's stderr read in a thread; `waiting` is set once the companion listens for the vehicle."""

    MARKER = "waiting for the autopilot"

    def __init__(self, stream) -> None:
        self.lines: list[str] = []
        self.waiting = threading.Event()
        self.thread = threading.Thread(target=self._read, args=(stream,), daemon=True)
        self.thread.start()

    def _read(self, stream) -> None:
        for line in stream:
            self.lines.append(line)
            if self.MARKER in line:
                self.waiting.set()
        self.waiting.set()  # the process ended before it listened: let the caller go on


def _watch(
    vehicle: VehicleThread, process: subprocess.Popen, cap_s: float, t0: float
) -> tuple[float, float] | None:
    """Poll the vehicle's counters while the command runs: when the first MISSION_COUNT came in and when
    the first upload ended (accepted or failed), in seconds since the vehicle started (`t0`)."""
    start, end = None, None
    deadline = time.monotonic() + cap_s
    while process.poll() is None and time.monotonic() < deadline:
        counters = vehicle.call(lambda: vehicle.vehicle.counters)
        now = time.monotonic() - t0
        if start is None and counters.get("rx_MISSION_COUNT", 0):
            start = now
        ended = counters.get("uploads_accepted", 0) + counters.get("uploads_failed", 0)
        if start is not None and end is None and ended:
            end = now
        time.sleep(POLL_S)
    return (start, end) if start is not None and end is not None else None


def _judge(case, command, flavour, seed, code, seconds, out, err, old, held, expected, transfer) -> Run:
    """Success and the invariants from what the vehicle holds, before and after."""
    summary = _json(out)
    if expected is None:  # route: the new mission is whatever the companion planned and reported
        is_new = held != old and bool(held) and (summary is None or summary.get("items") == len(held))
    else:
        is_new = first_difference(expected, held, autopilot=flavour) is None
    is_old = first_difference(old, held, autopilot=flavour) is None
    success = code == 0 and is_new
    invariant = (is_old or is_new) and not (code == 0 and not is_new)
    last = err.strip().splitlines()[-1] if err.strip() else ""
    note = "" if success else f"exit {code}: {last[:160]}" + ("; the new list landed" if is_new else "")
    return Run(case.name, command, flavour, seed, code, round(seconds, 3), success, invariant, note, transfer)


def _json(out: str) -> dict | None:
    try:
        value = json.loads(out.strip().splitlines()[-1]) if out.strip() else None
    except json.JSONDecodeError:
        return None
    return value if isinstance(value, dict) else None


# ----- the table ------------------------------------------------------------------------------------------


def run_table(profile: Profile, *, progress=print) -> Table:
    """Every cell and seed, the no-fault row first (it times the outage row's blackhole); with
    `profile.jobs` > 1 that many runs at once, each in its own process (and on its own port)."""
    table = Table()
    starts: dict[tuple[str, str], list[float]] = {}
    clean = [case for case in profile.cases if not case.flags]
    faulty = [case for case in profile.cases if case.flags]
    with tempfile.TemporaryDirectory(prefix="link-faults-") as tmp:
        files = make_files(Path(tmp))
        with _runner(profile.jobs) as run_all:
            for cases in (clean, faulty):
                cells = itertools.product(cases, profile.commands, profile.flavours, range(profile.seeds))
                jobs = [
                    (case, command, flavour, seed, files, profile.cap_s, profile.timeout_s,
                     _outage_at(starts.get((command, flavour))))
                    for case, command, flavour, seed in cells
                ]  # fmt: skip
                for run in run_all(jobs):
                    if cases is clean and run.transfer_s is not None:
                        starts.setdefault((run.command, run.flavour), []).append(run.transfer_s[0])
                    table.runs.append(run)
                    verdict = "ok" if run.success else run.note
                    progress(
                        f"{run.case} | {run.command} | {run.flavour} | seed {run.seed}: "
                        f"{run.seconds:.1f} s {verdict}"
                    )
    order = {(c.name, m, f): i for i, (c, m, f) in enumerate(itertools.product(
        profile.cases, profile.commands, profile.flavours))}  # fmt: skip
    table.runs.sort(key=lambda r: (order[(r.case, r.command, r.flavour)], r.seed))
    return table


def _outage_at(starts: list[float] | None) -> float | None:
    """When the outage row's blackhole starts: just before the clean row's median first MISSION_COUNT."""
    return None if not starts else max(0.0, statistics.median(starts) - OUTAGE_LEAD_S)


def _run_job(job: tuple) -> Run:
    case, command, flavour, seed, files, cap_s, timeout_s, outage_at_s = job
    return run_once(
        case, command, flavour, seed, files, cap_s=cap_s, timeout_s=timeout_s, outage_at_s=outage_at_s
    )


@contextlib.contextmanager
def _runner(jobs: int):
    """A function from a list of jobs to their runs as they finish: in this process one after the other,
    or in `jobs` worker processes (spawned: the vehicle threads never cross a fork)."""
    if jobs <= 1:
        yield lambda batch: map(_run_job, batch)
        return
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:

        def run_all(batch):
            futures = [pool.submit(_run_job, job) for job in batch]
            return (future.result() for future in concurrent.futures.as_completed(futures))

        yield run_all


def _cell_text(runs_by_flavour: dict[str, list[Run]]) -> str:
    counts = "·".join(str(sum(r.success for r in runs)) for runs in runs_by_flavour.values())
    medians = [
        f"{statistics.median(r.seconds for r in runs if r.success):.1f}"
        for runs in runs_by_flavour.values()
        if any(r.success for r in runs)
    ]
    if not medians:
        return counts
    same = len(set(medians)) == 1
    return f"{counts}, {medians[0] if same else ' / '.join(medians)} s"


def render(table: Table, profile: Profile) -> str:
    """The markdown table, the failures' exit codes and the invariant count."""
    flavours = " · ".join({"px4": "PX4", "ardupilot": "ArduPilot"}[f] for f in profile.flavours)
    lines = [
        f"Successes ({flavours}) out of {profile.seeds} seed(s), median seconds of the successful runs.",
        f"`fence upload`: {FENCE_TEXT}.",
        "",
        "| case | " + " | ".join(f"`{c}`" for c in profile.commands) + " |",
        "|---|" + "---|" * len(profile.commands),
    ]
    for case in profile.cases:
        cells = [
            _cell_text({f: table.cell(case.name, command, f) for f in profile.flavours})
            for command in profile.commands
        ]
        lines.append(f"| {case.name} | " + " | ".join(cells) + " |")
    failures = [r for r in table.runs if not r.success]
    broken = [r for r in table.runs if not r.invariant]
    lines += ["", f"Runs: {len(table.runs)}; failures: {len(failures)}; invariant violations: {len(broken)}."]
    for run in failures:
        lines.append(f"- {run.case} / {run.command} / {run.flavour} / seed {run.seed}: {run.note}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.link_faults", description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one seed, a 60 s cap per run")
    parser.add_argument("--seeds", type=int, metavar="N", help="seeds per cell (default 5; --quick: 1)")
    parser.add_argument("--json", type=Path, metavar="FILE", help="also write every run as JSON lines")
    parser.add_argument(
        "--cap", type=float, metavar="S", help="seconds before a run is killed (240; --quick 60)"
    )
    parser.add_argument(
        "--jobs", type=int, default=1, metavar="N", help="runs at once, each in its own process"
    )
    parser.add_argument("--case", action="append", metavar="TEXT", help="only the rows whose name holds TEXT")
    args = parser.parse_args(argv)
    seeds = args.seeds if args.seeds is not None else (1 if args.quick else 5)
    if seeds < 1 or args.jobs < 1:
        parser.error("--seeds and --jobs must be >= 1")
    cap_s = args.cap if args.cap is not None else (60.0 if args.quick else 240.0)
    cases = [c for c in CASES if not args.case or any(text in c.name for text in args.case)]
    if not cases:
        parser.error(f"no case matches {args.case}; the cases: {', '.join(c.name for c in CASES)}")
    profile = Profile(seeds=seeds, cap_s=cap_s, jobs=args.jobs, cases=cases)
    started = time.monotonic()
    table = run_table(profile, progress=lambda line: print(line, file=sys.stderr, flush=True))
    if args.json is not None:
        args.json.write_text("".join(json.dumps(r.to_json()) + "\n" for r in table.runs), encoding="utf-8")
    print(render(table, profile))
    elapsed = time.monotonic() - started
    print(f"\n{len(table.runs)} runs in {elapsed:.0f} s, {profile.jobs} at a time, {cap_s:g} s cap per run.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
