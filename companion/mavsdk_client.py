"""The mavsdk 4 side of the link: connect, find the autopilot, move MissionRaw lists; every wait bounded.

mavsdk owns the mission protocol (missions, fences, rally) for both autopilots through MissionRawAsync; it
identifies as a companion computer. When only `--connect` is given, mavsdk sits behind a `raw://` connection
and the pymavlink side (`companion.link`) owns the vehicle link (`companion.raw_bridge`); with `--mavlink`
too, mavsdk opens `--connect` itself. mavsdk's failures are translated here into the companion's errors;
what to do about them is `companion.transfer`'s business.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import time
from collections.abc import Awaitable, Callable, Sequence
from typing import TypeVar

from mavsdk.asyncio import (
    ComponentType,
    Configuration,
    Mavsdk,
    MavsdkConnectionError,
    System,
)
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
from mavsdk.plugins.mission_raw import MissionItem, MissionPlan, MissionRawError, MissionRawResult

from companion import console
from companion.download_pacing import DownloadPacing
from companion.errors import (
    ConnectionTimeout,
    LinkOpenFailed,
    TransferLost,
    UsageError,
)
from companion.mavsdk_support import (
    classify,
    from_mavsdk,
    route_mavsdk_logs_once,
    set_mavsdk_timeout,
    to_mavsdk,
)
from companion.mavsdk_watch import Heard, MissionWatch
from companion.raw_bridge import RAW_URL, RawBridge
from companion.transfer import (
    DOWNLOAD_ITEMS,
    MAVSDK_ASSISTED_RETRY_S,
    MAVSDK_RETRY_S,
    NAMES,
    wait_bound_s,
)
from missions.records import MissionItemRecord, MissionResult, MissionType

_MALFORMED = ("CONNECTION_URL_INVALID", "BAUDRATE_UNKNOWN", "NOT_IMPLEMENTED")
"""mavsdk ConnectionResult names that mean the URL is wrong; any other open failure is the link's."""

Progress = Callable[[str], None]
CLOSE_WAIT_S = 3.0
"""How long closing waits for calls still inside mavsdk (cancelled ones return at once) before leaving
mavsdk to be destroyed when they do."""
_UNDESTROYED: list[object] = []
"""Closed mavsdk resources whose calls were still running: held here, so that the garbage collector never
destroys one under a thread still inside it (plugin and instance in the wrong order); an instance left by
a call whose task was cancelled at loop shutdown is destroyed by mavsdk's own exit hook."""
WATCH_S = 0.2
"""How often a fence or rally upload looks at the vehicle's latest request for its progress lines."""
T = TypeVar("T")
_log = logging.getLogger("companion.mavsdk")  # its NullHandler: companion.mavsdk_support


def stderr_line(line: str) -> None:
    """One progress line on stderr (dropped when nobody reads it)."""
    console.err(line)


def _call_name(verb: str, mission_type: MissionType) -> str:
    return f"{verb}_{NAMES[MissionType(mission_type)].replace(' ', '_')}"


class MavsdkUploader:
    """mavsdk 4 (`mavsdk.asyncio`) as companion computer: connect, find the autopilot, move MissionRaw lists.

    `bridge`: connect through `raw://` to the link that owns `url` (`url` then only names it in messages).
    `timeout_s` (`--timeout`) bounds
    every wait on mavsdk (see `companion.transfer.wait_bound_s`); a call that outlives its bound is
    reported as `TransferLost` while its thread finishes in the background.
    """

    def __init__(
        self,
        url: str,
        *,
        bridge: RawBridge | None = None,
        progress: Progress = stderr_line,
        timeout_s: float = 10.0,
    ) -> None:
        self.url = url
        self.ardupilot = False
        """Set once the autopilot is known: ArduPilot's mid-upload INVALID_SEQUENCE NACK is kept from
        mavsdk (see `companion.mavsdk_watch`)."""
        self._watch: MissionWatch | None = None
        self.timeout_s = timeout_s
        self._bridge = bridge
        self._pacing = DownloadPacing(bridge.downloads if bridge is not None else None)
        self._progress = progress
        self._mavsdk: Mavsdk | None = None
        self._system: System | None = None
        self._mission: MissionRawAsync | None = None
        self._inflight: set[asyncio.Future] = set()
        self._closed: list[MissionRawAsync | Mavsdk] = []
        """Closed while a call was still inside mavsdk: destroyed when the last call returns (held in
        `_UNDESTROYED` meanwhile)."""

    async def __aenter__(self) -> MavsdkUploader:
        await self.open()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()

    async def aclose(self) -> None:
        """`close()`, once the calls still inside mavsdk have returned (at most `CLOSE_WAIT_S`), so that
        mavsdk is destroyed here, plugin first."""
        if self._inflight:
            await asyncio.wait(list(self._inflight), timeout=CLOSE_WAIT_S)
        self.close()

    async def _bounded(self, bound_s: float | None, call: Awaitable[T]) -> T:
        """Await `call` for at most `bound_s` (TimeoutError after). mavsdk's blocking calls run in executor
        threads that a cancel cannot stop, so the call is shielded and tracked until it really ends:
        `close()` must not destroy mavsdk under a thread that is still inside it."""
        task = asyncio.ensure_future(call)
        self._inflight.add(task)
        task.add_done_callback(self._settled)
        async with asyncio.timeout(bound_s):
            return await asyncio.shield(task)

    def _settled(self, task: asyncio.Future) -> None:
        self._inflight.discard(task)
        if task.cancelled():
            return  # its thread may still be inside mavsdk: never destroy under it
        task.exception()  # retrieved: a call abandoned at its bound fails quietly
        if not self._inflight:
            self._destroy_closed()

    async def open(self) -> None:
        """Create the mavsdk instance and its connections (does not wait for the vehicle)."""
        route_mavsdk_logs_once()
        self._mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER))
        self._watch = MissionWatch.attach(self._mavsdk)
        if self._bridge is not None:
            self._bridge.subscribe(self._mavsdk)
        url = RAW_URL if self._bridge is not None else self.url
        try:
            await self._bounded(self.timeout_s, self._mavsdk.add_any_connection(url))
            if self._bridge is not None:
                self._bridge.feed(self._mavsdk)
        except TimeoutError as exc:
            self.close()
            raise LinkOpenFailed(self.url, f"mavsdk took over {self.timeout_s:g} s to open it") from exc
        except (MavsdkConnectionError, ConnectionError) as exc:
            self.close()
            if any(name in str(exc) for name in _MALFORMED):  # the URL itself: the operator's typo
                raise UsageError(f"mavsdk cannot open {self.url}: {exc}") from exc
            raise LinkOpenFailed(self.url, str(exc)) from exc  # busy port, no device

    def close(self) -> None:
        """Destroy the plugin, then the mavsdk instance; idempotent. While an abandoned call is still inside
        mavsdk, that waits until the call returns (destroying now would free memory the call is using)."""
        if self._bridge is not None:
            self._bridge.detach_mavsdk()  # no frame reaches mavsdk once it may be destroyed
        self._closed.extend(r for r in (self._mission, self._mavsdk) if r is not None)
        if self._inflight:
            _log.warning("a mavsdk call is still running; destroying mavsdk once it returns")
            _UNDESTROYED.extend(r for r in self._closed if r not in _UNDESTROYED)
        else:
            self._destroy_closed()
        self._mission = None
        self._mavsdk = None
        self._system = None

    def _retry_every(self, timeout_s: float) -> None:
        if self._mavsdk is not None:
            set_mavsdk_timeout(self._mavsdk, timeout_s)

    def _destroy_closed(self) -> None:
        closed, self._closed = self._closed, []
        for resource in closed:
            resource.destroy()
            if resource in _UNDESTROYED:
                _UNDESTROYED.remove(resource)

    async def _poll_autopilot(self, timeout_s: float) -> System | None:
        """The first system with an autopilot, polled: mavsdk 4.1's `first_autopilot()` can run its result
        callback while `destroy()` removes the connections (a segfault when no vehicle answered in time)."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout_s
        while True:
            for system in await self._bounded(timeout_s, self._mavsdk.get_systems()):
                if await system.has_autopilot():
                    return system
            if loop.time() >= deadline:
                return None
            await asyncio.sleep(0.05)

    async def wait_connected(self, timeout_s: float) -> None:
        """Wait for the first autopilot (and, after a loss, for it to be connected again)."""
        if self._system is None:
            try:
                system = await self._poll_autopilot(timeout_s)
            except TimeoutError:
                system = None
            if system is None:
                raise ConnectionTimeout(self.url, f"no autopilot heartbeat within {timeout_s:g} s")
            self._system = system
            self._mission = MissionRawAsync(system)
        try:
            async with asyncio.timeout(timeout_s):
                while not await self._system.is_connected():
                    await asyncio.sleep(0.1)
        except TimeoutError:
            raise ConnectionTimeout(
                self.url, f"the autopilot did not come back within {timeout_s:g} s"
            ) from None

    @property
    def mission_raw(self) -> MissionRawAsync:
        """The MissionRaw plugin (after `wait_connected`)."""
        if self._mission is None:
            raise RuntimeError("wait_connected() first")
        return self._mission

    async def upload(
        self, mission_type: MissionType, items: Sequence[MissionItemRecord], *, bound_s: float | None = None
    ) -> None:
        """One MissionRaw upload, ended as `TransferLost` after `bound_s` (default: mavsdk's own give-up
        per item plus `--timeout`); progress lines on stderr; errors classified into the companion's.
        An upload abandoned at its bound is cancelled in mavsdk, so that nothing of it (a late ACK from
        the vehicle) can end the next attempt, which mavsdk would otherwise queue behind it."""
        mission_type = MissionType(mission_type)
        converted = [to_mavsdk(item) for item in items]
        call = "upload_mission" if mission_type == MissionType.MISSION else _call_name("upload", mission_type)
        bound_s = wait_bound_s(self.timeout_s, len(converted)) if bound_s is None else bound_s
        self._retry_every(MAVSDK_RETRY_S if self._bridge is None else MAVSDK_ASSISTED_RETRY_S)
        since = time.monotonic()
        if self._watch is not None:
            self._watch.uploading(mission_type, ardupilot=self.ardupilot)
        try:
            async with asyncio.timeout(bound_s):
                await self._upload(mission_type, converted)
        except MissionRawError as exc:
            raise classify(call, exc, self._nack(mission_type, len(converted), since)) from exc
        except TimeoutError as exc:
            await self._cancel(self.mission_raw.cancel_mission_upload)
            raise TransferLost(call, f"no answer within {bound_s:g} s") from exc
        except (TransferLost, asyncio.CancelledError):
            await self._cancel(self.mission_raw.cancel_mission_upload)
            raise
        finally:
            if self._watch is not None:
                self._watch.uploading(None)

    async def _upload(self, mission_type: MissionType, converted: list[MissionItem]) -> None:
        if mission_type == MissionType.MISSION and converted:
            await self._upload_with_progress(converted)
            return
        if mission_type == MissionType.MISSION:
            await self._shielded(self.mission_raw.clear_mission())
            return
        what = NAMES[mission_type]
        self._progress(f"uploading {what}: {len(converted)} items")
        upload = self.mission_raw.upload_geofence if mission_type == MissionType.FENCE else (
            self.mission_raw.upload_rally_points
        )  # fmt: skip
        watch = asyncio.ensure_future(self._report_progress(mission_type, len(converted), time.monotonic()))
        try:
            await self._shielded(upload(converted))
        finally:
            watch.cancel()
        self._progress(f"uploading {what}: accepted by the vehicle")

    def _heard(self, kind: str, mission_type: MissionType, since: float) -> Heard | None:
        """The vehicle's latest request or ACK (`kind`) for this list since `since`, if any."""
        heard = getattr(self._watch, kind, None)
        if heard is None or heard.mission_type != mission_type or heard.at_s < since:
            return None
        return heard

    async def _report_progress(self, mission_type: MissionType, count: int, since: float) -> None:
        """Progress lines for a fence or rally upload, which mavsdk reports no progress for: each quarter
        of the items the vehicle has asked for, as `companion.mavsdk_watch` hears its requests."""
        next_mark = 25
        while True:
            await asyncio.sleep(WATCH_S)
            request = self._heard("request", mission_type, since)
            percent = 0 if request is None else int(100 * request.value / count)
            if percent >= next_mark:
                self._progress(f"uploading {NAMES[mission_type]}: {percent}% of {count} items")
                next_mark = (percent // 25 + 1) * 25

    def _nack(self, mission_type: MissionType, count: int, since: float) -> str:
        """Which result the vehicle answered, after which item (mavsdk reports neither): "" if no
        MISSION_ACK of this upload was heard."""
        ack = self._heard("ack", mission_type, since)
        if ack is None:
            return ""
        request = self._heard("request", mission_type, since)
        name = MissionResult(ack.value).name  # 0..15, range-checked as it was heard
        if request is None:
            return f"the vehicle answered MAV_MISSION_{name}"
        return f"the vehicle answered item {request.value} of {count} with MAV_MISSION_{name}"

    async def _shielded(self, call: Awaitable[T]) -> T:
        """`_bounded` without a bound of its own (the caller's `asyncio.timeout` ends the wait)."""
        return await self._bounded(None, call)

    async def _cancel(self, cancel: Callable[[], Awaitable[object]]) -> None:
        """Ask mavsdk to drop the running transfer (it tells the vehicle OPERATION_CANCELLED); quietly, as
        there may be nothing left to cancel."""
        with contextlib.suppress(MissionRawError, TimeoutError, RuntimeError):
            await self._bounded(self.timeout_s, cancel())

    async def _upload_with_progress(self, converted: list[MissionItem]) -> None:
        """A mission upload reporting each quarter; each step is bounded too, since mavsdk reports
        progress per item. The generator is callback-fed: no thread is left behind on a timeout."""
        next_mark = 0
        transfer = self.mission_raw.upload_mission_with_progress(MissionPlan(converted))
        step_s = wait_bound_s(self.timeout_s)
        try:
            while True:
                try:
                    async with asyncio.timeout(step_s):
                        result, data = await anext(transfer)
                except StopAsyncIteration:
                    return
                except TimeoutError as exc:
                    raise TransferLost("upload_mission", f"no progress within {step_s:g} s") from exc
                fraction = data.progress if data.progress is not None else math.nan
                if result != MissionRawResult.NEXT or not math.isfinite(fraction):
                    continue
                percent = int(fraction * 100)
                if percent >= next_mark:
                    self._progress(f"uploading mission: {percent}% of {len(converted)} items")
                    next_mark = (percent // 25 + 1) * 25
        finally:
            await transfer.aclose()

    async def download(
        self, mission_type: MissionType, *, bound_s: float | None = None
    ) -> list[MissionItemRecord]:
        """Download one list; an empty list when the vehicle has none. Ended as `TransferLost` after
        `bound_s` (default: the count is not known before the vehicle sends it, so the bound allows
        `DOWNLOAD_ITEMS` items) and then cancelled in mavsdk."""
        mission_type = MissionType(mission_type)
        fetch = {
            MissionType.MISSION: self.mission_raw.download_mission,
            MissionType.FENCE: self.mission_raw.download_geofence,
            MissionType.RALLY: self.mission_raw.download_rallypoints,
        }[mission_type]
        call = _call_name("download", mission_type)
        bound_s = wait_bound_s(self.timeout_s, DOWNLOAD_ITEMS) if bound_s is None else bound_s
        self._retry_every(self._pacing.step_s)
        fetching = self._pacing.unless_silent(self._bounded(bound_s, fetch()), self.timeout_s)
        try:
            items = [from_mavsdk(item) for item in await fetching]
        except MissionRawError as exc:
            if exc.result != MissionRawResult.NO_MISSION_AVAILABLE:
                error = classify(call, exc)
                if isinstance(error, TransferLost):
                    self._pacing.ended(lost=True)
                raise error from exc
            items = []
        except TimeoutError as exc:
            await self._cancel(self.mission_raw.cancel_mission_download)
            self._pacing.ended(lost=True)
            waited_s = self.timeout_s if self._pacing.silent(self.timeout_s) else bound_s
            raise TransferLost(call, f"no answer within {waited_s:g} s") from exc
        self._pacing.ended(lost=False)
        return items
