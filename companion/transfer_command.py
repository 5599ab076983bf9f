"""`companion fence|mission download|upload FILE`: move a list between a file and the vehicle; a mission
file is checked leg by leg against the vehicle's fence before it is uploaded."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import replace
from pathlib import Path

import missions
from companion.capacity import check_vehicle_capacity, upload_within_capacity
from companion.checks import LEG_TOLERANCE_M, check_path
from companion.context import (
    LiveContext,
    mission_targets,
    mission_track,
    read_context,
    vehicle_flavour,
    written_home,
)
from companion.errors import InputError
from companion.files import DOCUMENT_SUFFIXES, check_outputs, load_document, save
from companion.options import PlanOptions
from companion.planning import DEFAULT_MARGIN_M
from companion.reach import check_reach, latlon_text
from companion.replace import Ask, confirm_replace
from companion.results import TransferResult
from companion.session import VehicleSession
from companion.vehicle_data import check_mission_items, check_writable, vehicle_mission
from missions.records import MissionItemRecord, MissionType


async def download_live(vehicle: VehicleSession, what: str, path: str) -> TransferResult:
    """`companion fence|mission download FILE` (`what` is "fence" or "mission")."""
    check_outputs([path], DOCUMENT_SUFFIXES)
    length_m, waypoints = None, None
    flavour = vehicle_flavour(vehicle.state)
    if what == "fence":
        items, fence = await vehicle.fence()
        # a .plan and a .geojson record the vehicle's home beside the fence (`plan fence.plan --to`
        # starts there); a fence .waypoints file has no place for one
        no_home = Path(path).suffix.lower() == ".waypoints"
        home = None if no_home else await written_home(vehicle, path)
        doc = flavour.document(None if home is None else missions.Mission((), home=home), fence)
    else:
        items = await vehicle.download(MissionType.MISSION)
        check_mission_items(items)
        check_writable(items, path)
        home = await written_home(vehicle, path)  # HOME_POSITION: PX4's list has no home, ArduPilot's seq 0
        mission = replace(vehicle_mission(items, autopilot=vehicle.autopilot), home=home)
        doc = flavour.document(mission, missions.Fence())
        position = await vehicle.position()
        frame = missions.LocalFrame(home.latitude_deg, home.longitude_deg, home.altitude_m)
        length_m, waypoints = mission_track(items, frame, position, autopilot=vehicle.autopilot)
    save(path, doc)
    vehicle.log(f"wrote {len(items)} {what} items to {path}")
    return TransferResult(
        len(items), path, uploaded=False, verified=None, length_m=length_m, waypoints=waypoints
    )


async def upload_live(
    vehicle: VehicleSession, what: str, path: str, *, margin_m: float | None, ask: Ask | None = None
) -> TransferResult:
    """`companion fence|mission upload FILE`; a mission is first checked against the vehicle's fence; what
    the vehicle holds is said (and with `ask`, asked) before it is replaced."""
    doc = load_document(path)
    length_m, waypoints = None, None
    if what == "fence":
        records = _records(lambda: missions.fence_to_items(doc.fence), path)
        if not records:
            raise InputError(path, "holds no fence (no inclusion or exclusion zones)")
        kind = MissionType.FENCE
    else:
        if doc.mission is None or not doc.mission.items:
            raise InputError(path, "holds no mission items")
        records = _records(lambda: missions.mission_to_items(doc.mission, autopilot=vehicle.autopilot), path)
        kind = MissionType.MISSION
        ctx = await _check_mission(vehicle, records, DEFAULT_MARGIN_M if margin_m is None else margin_m)
        length_m, waypoints = mission_track(records, ctx.frame, ctx.position, autopilot=vehicle.autopilot)
    await check_vehicle_capacity(vehicle, kind, len(records))
    current = await vehicle.download(kind)
    replaced = await confirm_replace(
        kind, current, records, autopilot=vehicle.autopilot, log=vehicle.log, ask=ask
    )
    await upload_within_capacity(vehicle, kind, records)
    return TransferResult(
        len(records), path, uploaded=True, verified=True, length_m=length_m, waypoints=waypoints,
        replaced_items=replaced,
    )  # fmt: skip


def _records(build: Callable[[], Iterable[MissionItemRecord]], path: str) -> list[MissionItemRecord]:
    """The records a missions converter builds from a file, its errors as `InputError` naming the file."""
    try:
        return list(build())
    except (missions.MissionsError, ValueError) as exc:
        raise InputError(path, str(exc)) from exc


async def _check_mission(
    vehicle: VehicleSession, records: list[MissionItemRecord], margin_m: float
) -> LiveContext:
    """Refuse a mission file whose legs are not clear of the vehicle's fence (naming leg and zone)."""
    ctx = await read_context(vehicle, PlanOptions())
    home = (ctx.home.latitude_deg, ctx.home.longitude_deg)
    points = [(ctx.position.latitude_deg, ctx.position.longitude_deg)]
    names = ["the vehicle's position"]
    for item, target in mission_targets(records, home=home, autopilot=vehicle.autopilot):
        check_reach(ctx.frame, f"mission item {item.seq}", target)
        points.append(target)
        names.append(f"mission item {item.seq}")
    points_m = [ctx.frame.to_local(*p) for p in points]
    check_path(points_m, ctx.fence_m, margin_m, frame=ctx.frame)
    warning = _flown_warning(points_m, names, ctx, margin_m)
    if warning is not None:
        vehicle.log(warning)
    return ctx


def _flown_warning(
    points_m: list[tuple[float, float]], names: list[str], ctx: LiveContext, margin_m: float
) -> str | None:
    """A warning when the legs are clear but the path as this vehicle flies it is not: a file shaped for
    another acceptance radius or turn radius cuts its corners into a zone (None when it keeps the margin).

    A warning, not a refusal: `mission upload` promises the leg-by-leg check only (README)."""
    found = missions.flown_clearance(points_m, ctx.fence_m, ctx.profile.flight_model())
    if found.clearance_m is None or found.clearance_m >= margin_m - LEG_TOLERANCE_M:
        return None
    corner = found.corner if found.corner is not None else 0
    where = latlon_text(ctx.frame.to_global(*points_m[corner]))
    return (
        f"warning: flown as a {ctx.profile.label()}, the path comes within {found.clearance_m:.2f} m of "
        f"{found.zone} at {names[corner]} ({where}), closer than the {margin_m:g} m margin; plan the "
        "mission for this vehicle (companion route, or companion plan with its --min-leg / --turn-radius)"
    )
