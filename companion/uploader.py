"""The mavsdk 4 side of the link: MissionRaw uploads and downloads, read-back verification and recovery.

mavsdk owns the mission protocol (missions, fences, rally) for both autopilots through MissionRawAsync; it
identifies as a companion computer. When only `--connect` is given, mavsdk also forwards everything it hears
to an internal loopback port that the pymavlink side (`companion.link`) listens on.
"""

from __future__ import annotations

import asyncio
import functools
import logging
import math
import struct
import time
from collections.abc import Awaitable, Callable, Sequence
from typing import Protocol

from mavsdk.asyncio import (
    ComponentType,
    Configuration,
    ForwardingOption,
    Mavsdk,
    MavsdkConnectionError,
    System,
)
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
from mavsdk.logging import LogLevel, log_subscribe
from mavsdk.plugins.mission_raw import MissionItem, MissionPlan, MissionRawError, MissionRawResult

from companion import console
from companion.errors import (
    ConnectionTimeout,
    LocalProtocolError,
    UsageError,
    VehicleProtocolError,
    VehicleRejected,
    VerificationFailed,
)
from missions.records import MissionItemRecord, MissionType

_FIELDS = ("frame", "command", "autocontinue", "param1", "param2", "param3", "param4", "x", "y", "z")
_FLOAT_FIELDS = frozenset({"param1", "param2", "param3", "param4", "z"})
_LOCAL = {
    MissionRawResult.INVALID_ARGUMENT,
    MissionRawResult.MISSION_TYPE_NOT_CONSISTENT,
    MissionRawResult.CURRENT_INVALID,
}
_LINK = {MissionRawResult.TIMEOUT, MissionRawResult.NO_SYSTEM}
_RETRY = {MissionRawResult.BUSY, MissionRawResult.INVALID_SEQUENCE, MissionRawResult.PROTOCOL_ERROR}
_MALFORMED = ("CONNECTION_URL_INVALID", "BAUDRATE_UNKNOWN", "NOT_IMPLEMENTED")
"""mavsdk ConnectionResult names that mean the URL is wrong; any other open failure is the link's."""
_NAMES = {MissionType.MISSION: "mission", MissionType.FENCE: "geofence", MissionType.RALLY: "rally points"}

Progress = Callable[[str], None]
_log = logging.getLogger("companion.mavsdk")
_log.addHandler(logging.NullHandler())  # never logging's last-resort stderr: configure logging to see them
_LEVELS = {LogLevel.DEBUG: logging.DEBUG, LogLevel.INFO: logging.INFO, LogLevel.WARN: logging.WARNING}


def _route_mavsdk_log(level: LogLevel, message: str, file: str | None, line: int) -> bool:
    """mavsdk's own log lines ("Timeout: retries exceeded" while a link is down, which the companion
    reports in its own words) go to Python logging: never to stdout, which --json owns, nor raw stderr."""
    _log.log(_LEVELS.get(level, logging.ERROR), "%s", message)
    return True


@functools.cache
def _route_mavsdk_logs_once() -> None:
    """Subscribe once per process: a second `log_subscribe` frees the first ctypes trampoline, which
    mavsdk's threads may be calling at that moment (a use-after-free: segfault)."""
    log_subscribe(_route_mavsdk_log)


def _stderr(line: str) -> None:
    console.err(line)


class TransferLost(VehicleProtocolError):
    """A transfer timed out or the vehicle vanished mid-way (the caller recovers: wait, read back, retry)."""

    def __init__(self, call: str, result: object) -> None:
        super().__init__(call, result)
        name = getattr(result, "name", str(result))
        self.args = (f"{call} failed: the vehicle stopped answering ({name})",)


class MissionUploader(Protocol):
    """The mission-protocol side of a vehicle connection."""

    async def upload(self, mission_type: MissionType, items: Sequence[MissionItemRecord]) -> None: ...

    async def download(self, mission_type: MissionType) -> list[MissionItemRecord]: ...

    async def wait_connected(self, timeout_s: float) -> None: ...


def to_mavsdk(record: MissionItemRecord) -> MissionItem:
    """A shared record as mavsdk's MissionRaw item."""
    return MissionItem(
        record.seq, record.frame, record.command, record.current, record.autocontinue,
        record.param1, record.param2, record.param3, record.param4,
        record.x, record.y, record.z, record.mission_type,
    )  # fmt: skip


def from_mavsdk(item: MissionItem) -> MissionItemRecord:
    """mavsdk's MissionRaw item as a shared record."""
    return MissionItemRecord(
        item.seq, item.frame, item.command, item.current, item.autocontinue,
        item.param1, item.param2, item.param3, item.param4,
        item.x, item.y, item.z, item.mission_type,
    )  # fmt: skip


def _f32(value: float) -> float:
    return struct.unpack("f", struct.pack("f", value))[0]


def _same(field: str, expected: float, actual: float) -> bool:
    if field not in _FLOAT_FIELDS:
        return expected == actual
    if math.isnan(expected) or math.isnan(actual):
        return math.isnan(expected) and math.isnan(actual)
    return _f32(expected) == _f32(actual) or abs(expected - actual) <= 1e-6 * max(1.0, abs(expected))


def first_difference(
    expected: Sequence[MissionItemRecord], actual: Sequence[MissionItemRecord], *, autopilot: str
) -> tuple[int, str, object, object] | None:
    """(seq, field, uploaded, read back) of the first difference, or None when the lists agree.

    `current` is not compared (vehicles set it to their active item), floats are compared as the float32
    the wire carries, and ArduPilot's seq-0 home item only by command (the autopilot rewrites home).
    """
    if len(expected) != len(actual):
        return (min(len(expected), len(actual)), "count", len(expected), len(actual))
    for want, got in zip(expected, actual, strict=True):
        home = autopilot == "ardupilot" and want.seq == 0 and want.mission_type == MissionType.MISSION
        for name in ("command",) if home else _FIELDS:
            if not _same(name, getattr(want, name), getattr(got, name)):
                return (want.seq, name, getattr(want, name), getattr(got, name))
    return None


def _classify(call: str, exc: MissionRawError) -> Exception:
    result = exc.result
    if result in _LOCAL:
        return LocalProtocolError(call, result)
    if result in _LINK:
        return TransferLost(call, result)
    return VehicleRejected(call, result)


async def _poll_autopilot(mavsdk: Mavsdk, timeout_s: float) -> System | None:
    """The first system with an autopilot, polled: mavsdk 4.1's `first_autopilot()` can run its result
    callback while `destroy()` removes the connections (a segfault when no vehicle answered in time)."""
    deadline = time.monotonic() + timeout_s
    while True:
        for system in await mavsdk.get_systems():
            if await system.has_autopilot():
                return system
        if time.monotonic() >= deadline:
            return None
        await asyncio.sleep(0.05)


class MavsdkUploader:
    """mavsdk 4 (`mavsdk.asyncio`) as companion computer: connect, find the autopilot, move MissionRaw lists.

    `forward_port`: also open `udpout://127.0.0.1:<port>` with forwarding on both connections, so that a
    pymavlink `udpin:127.0.0.1:<port>` sees the vehicle through mavsdk.
    """

    def __init__(self, url: str, *, forward_port: int | None = None, progress: Progress = _stderr) -> None:
        self.url = url
        self._forward_port = forward_port
        self._progress = progress
        self._mavsdk: Mavsdk | None = None
        self._system: System | None = None
        self._mission: MissionRawAsync | None = None

    async def __aenter__(self) -> MavsdkUploader:
        await self.open()
        return self

    async def __aexit__(self, *exc: object) -> None:
        self.close()

    async def open(self) -> None:
        """Create the mavsdk instance and its connections (does not wait for the vehicle)."""
        _route_mavsdk_logs_once()
        self._mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER))
        forwarding = ForwardingOption.ON if self._forward_port is not None else ForwardingOption.OFF
        try:
            await self._mavsdk.add_any_connection(self.url, forwarding)
            if self._forward_port is not None:
                await self._mavsdk.add_any_connection(f"udpout://127.0.0.1:{self._forward_port}", forwarding)
        except (MavsdkConnectionError, ConnectionError) as exc:
            self.close()
            if any(name in str(exc) for name in _MALFORMED):  # the URL itself: the operator's typo
                raise UsageError(f"mavsdk cannot open {self.url}: {exc}") from exc
            raise ConnectionTimeout(self.url, f"cannot open the link: {exc}") from exc  # busy port, no device

    def close(self) -> None:
        """Destroy the plugin and the mavsdk instance; idempotent."""
        if self._mission is not None:
            self._mission.destroy()
            self._mission = None
        if self._mavsdk is not None:
            self._mavsdk.destroy()
            self._mavsdk = None
        self._system = None

    async def wait_connected(self, timeout_s: float) -> None:
        """Wait for the first autopilot (and, after a loss, for it to be connected again)."""
        if self._system is None:
            system = await _poll_autopilot(self._mavsdk, timeout_s)
            if system is None:
                raise ConnectionTimeout(self.url, f"no autopilot heartbeat within {timeout_s:g} s")
            self._system = system
            self._mission = MissionRawAsync(system)
        deadline = time.monotonic() + timeout_s
        while not await self._system.is_connected():
            if time.monotonic() >= deadline:
                raise ConnectionTimeout(self.url, f"the autopilot did not come back within {timeout_s:g} s")
            await asyncio.sleep(0.1)

    @property
    def mission_raw(self) -> MissionRawAsync:
        """The MissionRaw plugin (after `wait_connected`)."""
        if self._mission is None:
            raise RuntimeError("wait_connected() first")
        return self._mission

    async def upload(self, mission_type: MissionType, items: Sequence[MissionItemRecord]) -> None:
        """One MissionRaw upload; progress lines on stderr; errors classified into the companion's."""
        what = _NAMES[MissionType(mission_type)]
        converted = [to_mavsdk(item) for item in items]
        call = f"upload_{'mission' if mission_type == MissionType.MISSION else what.replace(' ', '_')}"
        try:
            if mission_type == MissionType.MISSION and converted:
                next_mark = 0
                transfer = self.mission_raw.upload_mission_with_progress(MissionPlan(converted))
                async for result, data in transfer:
                    fraction = data.progress if data.progress is not None else math.nan
                    if result != MissionRawResult.NEXT or not math.isfinite(fraction):
                        continue
                    percent = int(fraction * 100)
                    if percent >= next_mark:
                        self._progress(f"uploading {what}: {percent}% of {len(converted)} items")
                        next_mark = (percent // 25 + 1) * 25
            elif mission_type == MissionType.MISSION:
                await self.mission_raw.clear_mission()
            elif mission_type == MissionType.FENCE:
                await self.mission_raw.upload_geofence(converted)
            else:
                await self.mission_raw.upload_rally_points(converted)
        except MissionRawError as exc:
            raise _classify(call, exc) from exc

    async def download(self, mission_type: MissionType) -> list[MissionItemRecord]:
        """Download one list; an empty list when the vehicle has none."""
        fetch = {
            MissionType.MISSION: self.mission_raw.download_mission,
            MissionType.FENCE: self.mission_raw.download_geofence,
            MissionType.RALLY: self.mission_raw.download_rallypoints,
        }[MissionType(mission_type)]
        try:
            return [from_mavsdk(item) for item in await fetch()]
        except MissionRawError as exc:
            if exc.result == MissionRawResult.NO_MISSION_AVAILABLE:
                return []
            raise _classify(f"download_{_NAMES[MissionType(mission_type)].replace(' ', '_')}", exc) from exc


async def upload_verified(
    uploader: MissionUploader,
    mission_type: MissionType,
    items: Sequence[MissionItemRecord],
    *,
    autopilot: str,
    timeout_s: float = 15.0,
    attempts: int = 3,
    log: Progress = _stderr,
    wait_link: Callable[[], Awaitable[None]] | None = None,
) -> list[MissionItemRecord]:
    """Upload, read back and compare item by item; return the read-back.

    After a lost transfer (timeout or disconnect) wait for the link, read back, and upload again only if
    the vehicle's list differs, so an interrupted transfer never leaves a duplicate or a half list unnoticed.
    Raises `VerificationFailed` naming the first differing item, `VehicleRejected`, or `ConnectionTimeout`.
    """
    what = _NAMES[MissionType(mission_type)]
    items = list(items)
    wait_link = wait_link or (lambda: uploader.wait_connected(timeout_s))
    for attempt in range(1, attempts + 1):
        try:
            await uploader.upload(mission_type, items)
            break
        except (TransferLost, VehicleProtocolError) as exc:
            retry = isinstance(exc, TransferLost) or getattr(exc, "result", None) in _RETRY
            if not retry or attempt == attempts:
                if isinstance(exc, TransferLost):
                    hint = f"{exc}; the vehicle's {what} is unknown: download it before flying"
                    raise ConnectionTimeout(getattr(uploader, "url", "vehicle"), hint) from exc
                raise
            log(f"{what} upload interrupted ({exc}); waiting for the link to read back")
            await wait_link()
            try:
                current = await uploader.download(mission_type)
            except TransferLost:
                continue
            if first_difference(items, current, autopilot=autopilot) is None:
                log(f"{what} upload had completed on the vehicle; not uploading again")
                break
            log(f"the vehicle's {what} differs from ours; uploading again (attempt {attempt + 1})")
    readback = await _download_retrying(uploader, mission_type, wait_link)
    diff = first_difference(items, readback, autopilot=autopilot)
    if diff is not None:
        raise VerificationFailed(what, *diff)
    log(f"{what}: {len(items)} items uploaded and verified")
    return readback


async def _download_retrying(
    uploader: MissionUploader, mission_type: MissionType, wait_link: Callable[[], Awaitable[None]]
) -> list[MissionItemRecord]:
    for attempt in range(3):
        try:
            return await uploader.download(mission_type)
        except TransferLost as exc:
            if attempt == 2:
                raise ConnectionTimeout(getattr(uploader, "url", "vehicle"), str(exc)) from exc
            await wait_link()
    raise AssertionError("unreachable")
