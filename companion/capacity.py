"""How many items a vehicle stores per list, checked before anything is sent.

No autopilot publishes its capacity: ArduPilot's MIS_TOTAL / FENCE_TOTAL / RALLY_TOTAL count what is
stored, not what fits, and PX4 has no such parameter. A vehicle tells only by refusing the upload's
MISSION_COUNT with NO_SPACE (mavsdk: TOO_MANY_MISSION_ITEMS). So the companion compares every list with the
autopilot's usual limit first, and names the count and that limit when the vehicle answers NO_SPACE below
it. Usual limits: PX4 (dataman, v1.14+) 500 mission items, 64 fence items, 32 rally points, fixed at build
time; ArduPilot on a 16 KB-storage flight controller about 718 mission items (15 bytes each) and 84 fence
items. An ArduPilot vehicle can keep its mission or fence on the microSD card instead (BRD_SD_MISSION /
BRD_SD_FENCE, `missions.storage`): for a list over the usual limit that setting is read from the vehicle
and its size decides.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

from companion.errors import CapacityExceeded, VehicleRejected
from companion.transfer import NAMES
from missions.records import MissionItemRecord, MissionType
from missions.storage import SD_STORAGE_PARAMS, sd_capacity

USUAL_LIMITS: dict[tuple[str, MissionType], int] = {
    ("px4", MissionType.MISSION): 500,
    ("px4", MissionType.FENCE): 64,
    ("px4", MissionType.RALLY): 32,
    ("ardupilot", MissionType.MISSION): 718,
    ("ardupilot", MissionType.FENCE): 84,
}
"""(autopilot, list) -> the item count a stock flight controller stores."""
NO_SPACE_RESULTS = frozenset({"NO_SPACE", "TOO_MANY_MISSION_ITEMS"})
"""The refusal's name: MAV_MISSION_RESULT, and mavsdk's MissionRawResult for it."""


class Uploads(Protocol):
    """What the capacity check wraps (`VehicleSession`)."""

    @property
    def autopilot(self) -> str: ...

    async def setting(self, name: str) -> float | None: ...

    async def upload(
        self,
        mission_type: MissionType,
        items: Sequence[MissionItemRecord],
        *,
        previous: Sequence[MissionItemRecord] | None = None,
    ) -> list: ...


def usual_limit(autopilot: str, mission_type: MissionType) -> int | None:
    return USUAL_LIMITS.get((autopilot, MissionType(mission_type)))


def capacity(
    autopilot: str, mission_type: MissionType, *, sd_kb: float | None = None
) -> tuple[int | None, str]:
    """The items the vehicle stores in the list (None: no known limit) and a phrase saying why;
    `sd_kb`: an ArduPilot vehicle's microSD size for the list (BRD_SD_MISSION / BRD_SD_FENCE)."""
    kind = MissionType(mission_type)
    on_sd = sd_capacity(kind, sd_kb) if autopilot == "ardupilot" and sd_kb is not None else None
    if on_sd is not None:
        return (
            on_sd,
            f"a ardupilot vehicle with {SD_STORAGE_PARAMS[kind]} {sd_kb:g} kB stores at most {on_sd}",
        )
    limit = usual_limit(autopilot, kind)
    said = f"a {autopilot} vehicle stores at most {limit}"
    if autopilot == "ardupilot" and kind in SD_STORAGE_PARAMS:
        setting = "not answered" if sd_kb is None else f"{sd_kb:g}"
        said += f" on the board ({SD_STORAGE_PARAMS[kind]} {setting}: no microSD storage)"
    return limit, said


def check_capacity(
    autopilot: str, mission_type: MissionType, count: int, *, sd_kb: float | None = None
) -> None:
    """`CapacityExceeded` (exit 5) when `count` items exceed what the vehicle stores in the list."""
    limit, said = capacity(autopilot, mission_type, sd_kb=sd_kb)
    if limit is not None and count > limit:
        raise CapacityExceeded(NAMES[MissionType(mission_type)], count, f"{said}; nothing was sent")


async def vehicle_sd_kb(vehicle: Uploads, mission_type: MissionType, count: int) -> float | None:
    """The microSD size an ArduPilot vehicle keeps the list in, read (once a session) only when `count`
    exceeds the usual limit; None otherwise or when it does not answer."""
    kind = MissionType(mission_type)
    limit = usual_limit(vehicle.autopilot, kind)
    if vehicle.autopilot != "ardupilot" or kind not in SD_STORAGE_PARAMS or limit is None or count <= limit:
        return None
    return await vehicle.setting(SD_STORAGE_PARAMS[kind])


async def check_vehicle_capacity(vehicle: Uploads, mission_type: MissionType, count: int) -> None:
    """`check_capacity` for the connected vehicle, its microSD setting included."""
    sd_kb = await vehicle_sd_kb(vehicle, mission_type, count)
    check_capacity(vehicle.autopilot, mission_type, count, sd_kb=sd_kb)


async def upload_within_capacity(
    vehicle: Uploads,
    mission_type: MissionType,
    items: Sequence[MissionItemRecord],
    *,
    previous: Sequence[MissionItemRecord] | None = None,
) -> list:
    """Check the count, then upload and verify; a NO_SPACE refusal becomes `CapacityExceeded` naming the
    count and the limit known for the vehicle. `previous`: the list the vehicle held, when known."""
    sd_kb = await vehicle_sd_kb(vehicle, mission_type, len(items))
    check_capacity(vehicle.autopilot, mission_type, len(items), sd_kb=sd_kb)
    try:
        return await vehicle.upload(mission_type, items, previous=previous)
    except VehicleRejected as exc:
        if getattr(exc.result, "name", exc.result) not in NO_SPACE_RESULTS:
            raise
        limit, said = capacity(vehicle.autopilot, mission_type, sd_kb=sd_kb)
        known = f"its limit is lower than expected: {said}" if limit else "its limit is unknown"
        reason = f"it answered NO_SPACE ({known}; nothing was stored)"
        raise CapacityExceeded(NAMES[MissionType(mission_type)], len(items), reason) from exc
