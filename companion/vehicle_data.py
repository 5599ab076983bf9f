"""The boundary where lists the vehicle sends become the companion's values.

Everything downloaded passes here before it is planned with, repaired or written to a file: a fence must
be one `missions.Fence` (vertex counts, radii, positions, simple polygons: `missions.items_to_fence`
checks them), mission items that fly somewhere need an in-range position in a global frame and a finite
altitude, and no list may be longer than an autopilot stores. Anything else is one `BadVehicleData`
(exit 9) naming the list, the item and the reason, never a traceback.
"""

from __future__ import annotations

import asyncio
import math
import re
import time
from collections.abc import Sequence
from typing import Any, Protocol

import missions
from companion.errors import BadVehicleData, InputError
from companion.vehicle_state import VehicleState, lat_lon_ok
from missions.commands import DO_JUMP, MISSION_COMMANDS, leg_end_e7
from missions.convert import FRAME_TO_ALTITUDE_FRAME
from missions.records import MissionItemRecord, MissionResult, MissionType

LIST_NAMES = {MissionType.MISSION: "mission", MissionType.FENCE: "fence", MissionType.RALLY: "rally"}

MAX_ITEMS = {MissionType.MISSION: 5000, MissionType.FENCE: 1000, MissionType.RALLY: 255}
"""The longest list the companion reads from a vehicle: a ceiling several times what stock autopilots
store (`companion.capacity.USUAL_LIMITS`: PX4 500 / 64 / 32, ArduPilot about 718 mission and 84 fence
items), since a board with more storage may hold more than the usual limit and its list is still read.
mavsdk downloads whatever count the vehicle announces (65,535 items take it minutes on a radio link), so
a longer count is refused before the first item is fetched."""

_ITEM = re.compile(r"item (\d+)$")


def check_count(mission_type: MissionType, count: int) -> None:
    """`BadVehicleData` when the vehicle announces more items than `MAX_ITEMS` allows for the list."""
    limit = MAX_ITEMS[MissionType(mission_type)]
    if count > limit:
        name = LIST_NAMES[MissionType(mission_type)]
        raise BadVehicleData(
            name, None, f"it announced {count:,} items, more than an autopilot stores (at most {limit:,})"
        )


def _bad(what: str, exc: missions.MissionValidationError) -> BadVehicleData:
    """A missions validation error about a downloaded list, as the vehicle's bad data."""
    found = _ITEM.search(exc.item or "")
    return BadVehicleData(what, int(found.group(1)) if found else None, exc.reason)


def vehicle_fence(items: Sequence[MissionItemRecord]) -> missions.Fence:
    """The fence of the vehicle's FENCE items, or `BadVehicleData` naming the first bad item."""
    check_count(MissionType.FENCE, len(items))
    try:
        return missions.items_to_fence(items)
    except missions.MissionValidationError as exc:
        raise _bad("fence", exc) from exc


def check_mission_items(items: Sequence[MissionItemRecord]) -> None:
    """Refuse a downloaded mission that cannot be flown as sent: items out of order or of another list,
    and items that fly to a position (`leg_end_e7`) without a global frame, an in-range latitude and
    longitude, or a finite altitude. Commands the companion does not know pass (it keeps them as they are)."""
    check_count(MissionType.MISSION, len(items))
    for index, item in enumerate(items):
        reason = _mission_item_fault(item, index)
        if reason is not None:
            raise BadVehicleData("mission", index, reason)


def _mission_item_fault(item: MissionItemRecord, index: int) -> str | None:
    if item.seq != index:
        return f"seq {item.seq}, expected {index}"
    if item.mission_type != MissionType.MISSION:
        return f"mission_type {item.mission_type}, expected {int(MissionType.MISSION)}"
    if leg_end_e7(item) is None:
        return None
    if item.frame not in FRAME_TO_ALTITUDE_FRAME:
        return f"command {item.command} flies to a position in frame {item.frame}, not a global frame"
    if not lat_lon_ok(item.x, item.y):  # (0, 0) means "here": no leg end
        return f"position {item.x / 1e7:g},{item.y / 1e7:g} is not a latitude,longitude"
    if not math.isfinite(item.z):
        return f"altitude {item.z!r} is not a finite number"
    return None


def check_writable(items: Sequence[MissionItemRecord], path: str) -> None:
    """`InputError` (exit 7) when the mission holds a command the mission files do not carry: DO_JUMP, whose
    target seq a conversion between the autopilots' numberings would get wrong, or a command unknown here.
    Such an item is legal on the vehicle (`check_mission_items` lets it pass, a repair keeps it), so this is
    no bad data (exit 9): the file is just not written."""
    for item in items:
        if item.command not in MISSION_COMMANDS:
            name = "DO_JUMP" if item.command == DO_JUMP else "a command the mission files do not carry"
            raise InputError(
                path,
                f"not written: the vehicle's mission item {item.seq} is command {item.command} ({name}); "
                "its mission stays as it is on the vehicle",
            )


def vehicle_mission(items: Sequence[MissionItemRecord], *, autopilot: str) -> missions.Mission:
    """The mission of the vehicle's MISSION items (checked as `check_mission_items`), for a file."""
    check_mission_items(items)
    try:
        return missions.items_to_mission(items, autopilot=autopilot)
    except missions.MissionValidationError as exc:
        raise _bad("mission", exc) from exc


class Downloader(Protocol):
    """What `download_bounded` needs of the mission-protocol side (`MavsdkUploader`)."""

    async def download(self, mission_type: MissionType) -> list[MissionItemRecord]: ...


class Reader(Protocol):
    """What `announced_count` needs of the reader (`MavlinkLink`)."""

    @property
    def state(self) -> VehicleState: ...

    def send(self, method: str, *args: Any) -> None: ...


COUNT_WAIT_S = 0.5
"""How long `announced_count` waits for the vehicle's MISSION_COUNT (one request, never repeated: a second
MISSION_REQUEST_LIST arriving late would open another download on the vehicle) before the download goes
ahead without it, as after a lost answer, a round trip longer than this, or a `--mavlink` endpoint the
vehicle answers no transfers on; the list's length is then checked once it is in."""
WATCH_S = 0.02
"""How often the reader's last MISSION_COUNT is looked at while waiting for it."""


async def announced_count(
    reader: Reader, mission_type: MissionType, wait_s: float = COUNT_WAIT_S
) -> int | None:
    """How many items the vehicle says the list holds, asked on the reader (MISSION_REQUEST_LIST, answered
    with MISSION_COUNT, then ended with a MISSION_ACK as the protocol allows), or None when no answer came
    within `wait_s`. mavsdk downloads whatever count the vehicle announces, so this is asked first."""
    kind = int(mission_type)
    system, component = reader.state.system_id or 1, reader.state.component_id or 1
    since_s = time.monotonic()
    reader.send("mission_request_list_send", system, component, kind)
    while True:
        count, at_s = reader.state.mission_counts.get(kind, (0, -math.inf))
        if at_s >= since_s:
            ended = MissionResult.ACCEPTED if count == 0 else MissionResult.OPERATION_CANCELLED
            reader.send("mission_ack_send", system, component, int(ended), kind)  # the vehicle's side ends
            return count
        if time.monotonic() - since_s >= wait_s:
            return None
        await asyncio.sleep(WATCH_S)


async def download_bounded(
    reader: Reader, uploader: Downloader, mission_type: MissionType, **options: Any
) -> list[MissionItemRecord]:
    """`uploader.download(mission_type, **options)`, refused with `BadVehicleData` before any item is
    fetched when the vehicle announces more items than `MAX_ITEMS` (`announced_count`), and checked again
    once the list is in."""
    count = await announced_count(reader, mission_type)
    if count is not None:
        check_count(mission_type, count)
    items = await uploader.download(mission_type, **options)
    check_count(mission_type, len(items))
    return items


class BoundedDownloads:
    """The mission-protocol side (`MavsdkUploader`) with every download bounded as `download_bounded`,
    the read-backs of an upload's verification included: a vehicle that answers an upload and then
    announces 65,535 items is refused (exit 9) before its first item, not downloaded for minutes."""

    def __init__(self, reader: Reader, uploader: Any) -> None:
        self._reader = reader
        self._uploader = uploader
        self.url = getattr(uploader, "url", "vehicle")

    async def upload(
        self, mission_type: MissionType, items: Sequence[MissionItemRecord], **options: Any
    ) -> None:
        await self._uploader.upload(mission_type, items, **options)

    async def download(self, mission_type: MissionType, **options: Any) -> list[MissionItemRecord]:
        return await download_bounded(self._reader, self._uploader, mission_type, **options)

    async def wait_connected(self, timeout_s: float) -> None:
        await self._uploader.wait_connected(timeout_s)
