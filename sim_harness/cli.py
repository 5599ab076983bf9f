"""The `sim-harness` command line: a simulated MAVLink 2 vehicle on loopback UDP."""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import math
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from missions.argv import attach_negative_values
from missions.records import MissionResult
from missions.signing import parse_key
from sim_harness.config import (
    DEFAULT_HOME,
    DEFAULT_MAX_ITEMS,
    DEFAULT_OUTS,
    SD_FENCE_KB_MAX,
    Autopilot,
    Faults,
    VehicleConfig,
    VehicleType,
)
from sim_harness.netem import LinkFaults, NetemConfig
from sim_harness.track import dumps_track
from sim_harness.vehicle import SimVehicle

EXIT_OK = 0
EXIT_USAGE = 2
EXIT_BAD_INPUT = 7
EXIT_TRACK = 8

EPILOG = f"""\
defaults: home {DEFAULT_HOME[0]},{DEFAULT_HOME[1]},{DEFAULT_HOME[2]} (PX4 SITL's Zurich airfield), or
  the --plan file's planned home; outs {" and ".join(f"{h}:{p}" for h, p in DEFAULT_OUTS)} (PX4 SITL's API
  and GCS ports); bound on 127.0.0.1 with an ephemeral port (printed on start). The vehicle sends its
  streams to every --out and answers whoever talks to it. Stop with Ctrl-C or SIGTERM.

exit codes: 0 ok (stopped or --duration elapsed), 2 usage error (a bad --signing-key too), 7 bad --plan file,
  8 the --track file cannot be written (checked on start, before the vehicle runs).
"""


def _home(text: str) -> tuple[float, float, float]:
    try:
        lat, lon, alt = (float(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected LAT,LON,ALT in degrees and metres, got {text!r}"
        ) from None
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise argparse.ArgumentTypeError(f"{text!r} is not a valid latitude, longitude")
    return lat, lon, alt


def _sd_kb(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value <= SD_FENCE_KB_MAX:
        raise argparse.ArgumentTypeError(f"expected a whole number of kB, 0..{SD_FENCE_KB_MAX}, got {text!r}")
    return value


def _endpoint(text: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise argparse.ArgumentTypeError(f"expected HOST:PORT, got {text!r}")
    return host, int(port)


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def _probability(text: str) -> float:
    """P in [0, 1], or a percentage such as `5%`."""
    try:
        value = float(text[:-1]) / 100.0 if text.endswith("%") else float(text)
    except ValueError:
        value = math.nan
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"expected a probability in [0, 1] (or N%), got {text!r}")
    return value


def _milliseconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 0.0):
        raise argparse.ArgumentTypeError(f"expected milliseconds >= 0, got {text!r}")
    return value


def _blackhole(text: str) -> tuple[float, float]:
    start, sep, duration = text.partition(":")
    try:
        window = (float(start), float(duration)) if sep else None
        LinkFaults(blackhole=window)
    except ValueError:
        window = None
    if window is None:
        raise argparse.ArgumentTypeError(f"expected T:S (start s >= 0, duration s > 0), got {text!r}")
    return window


def _result(text: str) -> MissionResult:
    try:
        return MissionResult[text.upper()]
    except KeyError:
        choices = ", ".join(r.name for r in MissionResult if r)
        raise argparse.ArgumentTypeError(
            f"unknown MISSION_ACK result {text!r}; choose one of: {choices}"
        ) from None


class _Parser(argparse.ArgumentParser):
    """argparse whose usage error is one line on stderr (exit 2), without the usage block before it."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="sim-harness",
        description="A simulated MAVLink 2 vehicle (PX4 or ArduPilot flavour) on loopback UDP.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--home", type=_home, metavar="LAT,LON,ALT", help="home position (altitude m AMSL)")
    parser.add_argument(
        "--out", type=_endpoint, action="append", metavar="HOST:PORT", help="send streams here (repeatable)"
    )
    parser.add_argument(
        "--bind", type=_endpoint, default=("127.0.0.1", 0), metavar="HOST:PORT", help="local UDP address"
    )
    parser.add_argument("--autopilot", choices=[a.value for a in Autopilot], help="protocol flavour (px4)")
    parser.add_argument("--vehicle-type", choices=[v.value for v in VehicleType], help="airframe (copter)")
    parser.add_argument("--plan", type=Path, metavar="FILE", help="preload mission, fence and rally points")
    parser.add_argument("--speedup", type=_positive, default=1.0, metavar="X", help="simulated time factor")
    parser.add_argument(
        "--seed", type=int, default=0, metavar="N", help="seed of the vehicle's UID and of the link faults"
    )
    parser.add_argument("--track", type=Path, metavar="FILE", help="write the flown track as GeoJSON on exit")
    parser.add_argument("--duration", type=_positive, metavar="S", help="exit after S seconds")
    parser.add_argument(
        "--max-items", type=int, default=DEFAULT_MAX_ITEMS, metavar="N", help="storage limit per list"
    )
    parser.add_argument(
        "--sd-fence-kb", type=_sd_kb, default=0, metavar="KB",
        help="ArduPilot BRD_SD_FENCE: keep the fence in a KB-kilobyte microSD file (0-64; 4 holds 255 items)",
    )  # fmt: skip
    parser.add_argument("--ground-speed", type=_positive, default=10.0, metavar="M_S", help="cruise speed")
    parser.add_argument("--climb-rate", type=_positive, default=3.0, metavar="M_S", help="climb/descent rate")
    parser.add_argument(
        "--signing-key",
        type=parse_key,
        metavar="HEX|FILE",
        help="MAVLink 2 signing key (64 hex digits, or a file holding them or 32 raw bytes): sign all frames "
        "sent, ignore every frame received without a valid signature except RADIO_STATUS",
    )
    faults = parser.add_argument_group("faults (for testing a ground station's error paths)")
    faults.add_argument("--reject-uploads", type=_result, metavar="RESULT", help="end every upload with it")
    faults.add_argument("--tamper-readback", action="store_true", help="downloads differ in one item")
    faults.add_argument("--drop-link-after-items", type=int, metavar="N", help="go silent mid-upload, once")
    faults.add_argument("--silence", type=_positive, default=6.0, metavar="S", help="how long to stay silent")
    link = parser.add_argument_group(
        "link faults (each direction of every link, seeded by --seed: the same seed replays the same faults)"
    )
    link.add_argument("--loss", type=_probability, default=0.0, metavar="P", help="drop a datagram")
    link.add_argument("--duplicate", type=_probability, default=0.0, metavar="P", help="send one twice")
    link.add_argument("--delay-ms", type=_milliseconds, default=0.0, metavar="N", help="delay every datagram")
    link.add_argument(
        "--jitter-ms", type=_milliseconds, default=0.0, metavar="N", help="plus uniform -N..+N (reorders)"
    )
    link.add_argument("--corrupt", type=_probability, default=0.0, metavar="P", help="flip one byte")
    link.add_argument(
        "--blackhole-at", type=_blackhole, metavar="T:S", help="drop everything from T s after start for S s"
    )
    link.add_argument(
        "--fault-log", type=Path, metavar="FILE", help="write what was done to each datagram (JSON lines)"
    )
    return parser


def _config(args: argparse.Namespace) -> VehicleConfig:
    """The vehicle configuration from the flags; --plan fills what the flags leave unset."""
    plan = None
    home, autopilot, vehicle_type = args.home, args.autopilot, args.vehicle_type
    if args.plan is not None:
        import missions

        plan = missions.load_document(str(args.plan))
        mission_home = plan.mission.home if plan.mission is not None else None
        if home is None and mission_home is not None and mission_home.latitude_deg is not None:
            home = (mission_home.latitude_deg, mission_home.longitude_deg, mission_home.altitude_m or 0.0)
        autopilot = autopilot or getattr(plan, "autopilot", None)
        vehicle_type = vehicle_type or getattr(plan, "vehicle_type", None)
    return VehicleConfig(
        home=home or DEFAULT_HOME,
        outs=tuple(args.out) if args.out else DEFAULT_OUTS,
        bind=args.bind,
        autopilot=autopilot or Autopilot.PX4,
        vehicle_type=vehicle_type or VehicleType.COPTER,
        plan=plan,
        speedup=args.speedup,
        seed=args.seed,
        max_items=args.max_items,
        sd_fence_kb=args.sd_fence_kb,
        ground_speed_m_s=args.ground_speed,
        climb_rate_m_s=args.climb_rate,
        signing_key=args.signing_key,
        faults=Faults(
            reject_uploads=args.reject_uploads,
            tamper_readback=args.tamper_readback,
            drop_link_after_items=args.drop_link_after_items,
            silence_s=args.silence,
        ),
        netem=_netem(args),
    )


def _netem(args: argparse.Namespace) -> NetemConfig | None:
    """The link faults from the flags, the same both ways; None when there are none."""
    faults = LinkFaults(
        loss=args.loss, duplicate=args.duplicate, delay_ms=args.delay_ms, jitter_ms=args.jitter_ms,
        corrupt=args.corrupt, blackhole=args.blackhole_at,
    )  # fmt: skip
    if not faults.active:
        return None
    return NetemConfig.both_ways(faults, seed=args.seed, log_path=args.fault_log)


class TrackFileError(OSError):
    """The --track file cannot be written; str() is the one line to show."""


def _os_reason(exc: OSError) -> str:
    return exc.strerror or str(exc)


def check_track_path(path: Path) -> None:
    """Fail now, not after the whole session, when `path` cannot be written (TrackFileError).

    Opens it for appending (so an existing file is untouched) and removes it again if it did not exist.
    """
    existed = path.exists()
    try:
        with path.open("a", encoding="utf-8"):
            pass
    except OSError as exc:
        raise TrackFileError(f"--track {path}: cannot write: {_os_reason(exc)}") from None
    if not existed:
        with contextlib.suppress(OSError):
            path.unlink()


def write_track(path: Path, text: str) -> None:
    """Write the track file; a failure is a TrackFileError with one line that names the file."""
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise TrackFileError(f"--track {path}: cannot write the track: {_os_reason(exc)}") from None


async def serve(
    config: VehicleConfig, *, duration_s: float | None = None, track_path: Path | None = None
) -> int:
    """Run the vehicle until SIGINT / SIGTERM or duration_s; then write the track if asked."""
    loop = asyncio.get_running_loop()
    stop = asyncio.Event()
    signals = (signal.SIGINT, signal.SIGTERM)
    for signum in signals:
        loop.add_signal_handler(signum, stop.set)
    try:
        async with SimVehicle(config) as vehicle:
            host, port = vehicle.address
            outs = ", ".join(f"{h}:{p}" for h, p in config.outs) or "nobody (answers whoever talks to it)"
            kind = f"{config.autopilot} {config.vehicle_type}"
            signed = ", MAVLink 2 signing on" if config.signing_key is not None else ""
            print(f"sim-harness: {kind} on udp {host}:{port}, sending to {outs}{signed}", flush=True)
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(stop.wait(), duration_s)
            track, breaches = vehicle.track, vehicle.breaches
    finally:
        for signum in signals:
            loop.remove_signal_handler(signum)
    print(f"sim-harness: stopped; {len(track)} track points, {breaches.count} fence breaches", flush=True)
    if track_path is not None:
        properties = {"autopilot": str(config.autopilot), "vehicle_type": str(config.vehicle_type)}
        write_track(track_path, dumps_track(track, breaches=breaches.details, properties=properties))
    return EXIT_OK


LAT_LON_OPTIONS = ("--home",)
"""Options whose value starts with a latitude, which may be negative (see `attach_negative_values`)."""


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    """The flags, with a negative --home accepted as `--home -35.3,...` and as `--home=-35.3,...`."""
    return build_parser().parse_args(attach_negative_values(argv, LAT_LON_OPTIONS))


def config_from_argv(argv: Sequence[str]) -> VehicleConfig:
    """The configuration `sim-harness argv...` runs with (for benchmarks that start the vehicle in-process
    from the same flags); argparse's SystemExit on bad flags, ValueError / OSError on a bad --plan."""
    return _config(parse_args(argv))


def main(argv: Sequence[str] | None = None) -> int:
    try:
        args = parse_args(sys.argv[1:] if argv is None else argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    try:
        config = _config(args)
    except OSError as exc:
        print(f"sim-harness: {args.plan}: {exc.strerror or exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ValueError as exc:  # MissionsError subclasses are ValueErrors too
        print(f"sim-harness: {exc}".splitlines()[0], file=sys.stderr)
        return EXIT_BAD_INPUT if args.plan is not None else EXIT_USAGE
    try:
        if args.track is not None:
            check_track_path(args.track)
        return asyncio.run(serve(config, duration_s=args.duration, track_path=args.track))
    except TrackFileError as exc:
        print(f"sim-harness: {exc}", file=sys.stderr)
        return EXIT_TRACK
    except OSError as exc:
        print(f"sim-harness: {exc}", file=sys.stderr)
        return EXIT_USAGE
