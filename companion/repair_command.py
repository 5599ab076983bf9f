"""`companion repair` (and each round of `companion run`): re-route the legs of the vehicle's mission that
are not clear of its fence and zones, keeping the operator's items; upload and verify the repaired list."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import missions
from companion.capacity import check_vehicle_capacity
from companion.context import LiveContext, mission_track, read_context, vehicle_flavour
from companion.files import DOCUMENT_SUFFIXES, check_outputs, save
from companion.inflight import upload_repair
from companion.options import PlanOptions
from companion.planning import configuration_space
from companion.repair import DetourShaping, Repair, repair_items
from companion.replace import Ask, confirm_replace
from companion.results import RepairResult
from companion.resume import flying_seq
from companion.session import VehicleSession
from companion.vehicle_data import check_mission_items, check_writable, vehicle_mission
from missions.records import MissionItemRecord, MissionType


def repair_mission(
    vehicle: VehicleSession,
    ctx: LiveContext,
    items: Sequence[MissionItemRecord],
    options: PlanOptions,
    *,
    resume_seq: int = 0,
) -> Repair:
    """Re-route the legs of `items` that are not clear of the vehicle's fence and zones (no upload); from
    `resume_seq` on, the first leg from the vehicle's position (see `repair_items`)."""
    margin = options.margin_or()
    return repair_items(
        items,
        frame=ctx.frame,
        fence_m=ctx.fence_m,
        space=configuration_space(ctx.fence_m, margin, source="vehicle fence"),
        start=(ctx.position.latitude_deg, ctx.position.longitude_deg),
        home=(ctx.home.latitude_deg, ctx.home.longitude_deg),
        margin_m=margin,
        method=options.method,
        autopilot=vehicle.autopilot,
        shaping=DetourShaping(
            ctx.profile.acceptance_radius_m if options.min_leg_m is None else options.min_leg_m,
            ctx.profile.flight_model(),
            ctx.frame,
        ),
        resume_seq=resume_seq,
    )


async def repair_and_upload(
    vehicle: VehicleSession,
    ctx: LiveContext,
    current: Sequence[MissionItemRecord],
    options: PlanOptions,
    *,
    dry_run: bool = False,
    ask: Ask | None = None,
) -> tuple[Repair | None, bool]:
    """Repair `current` and, when a leg changed, say what replaces it (asking with `ask`), upload and
    verify it; (repair, uploaded), logged.

    A vehicle flying the mission keeps the legs it has flown, has its active leg re-planned from where it
    is, and goes on at the item that continues its flight (`companion.inflight`).
    """
    if not current:
        vehicle.log("the vehicle has no mission: nothing to repair")
        return None, False
    state = vehicle.state
    flying = flying_seq(state)
    if flying is not None and state.position is not None:
        ctx = replace(ctx, position=state.position)  # where it is as it flies to that item
    repair = repair_mission(vehicle, ctx, current, options, resume_seq=flying or 0)
    if not repair.repaired_before:
        vehicle.log(
            f"all {len(current)} mission items clear the fence and zones by {options.margin_or():g} m"
        )
        return repair, False
    vehicle.log(
        f"re-routed the legs into items {list(repair.repaired_before)}: {repair.inserted} waypoints added"
    )
    await check_vehicle_capacity(vehicle, MissionType.MISSION, len(repair.items))
    await confirm_replace(
        MissionType.MISSION, current, repair.items, autopilot=vehicle.autopilot, log=vehicle.log, ask=ask,
        dry_run=dry_run,
    )  # fmt: skip
    if dry_run:
        return repair, False
    await upload_repair(vehicle, current, flying, repair.items, repair.detours)
    return repair, True


async def repair_live(
    vehicle: VehicleSession, *, options: PlanOptions, dry_run: bool = False, ask: Ask | None = None
) -> RepairResult:
    """`companion repair`: re-route the legs of the vehicle's mission that are not clear; upload; verify."""
    check_outputs(options.outputs, DOCUMENT_SUFFIXES)
    ctx = await read_context(vehicle, options)
    current = await vehicle.download(MissionType.MISSION)
    check_mission_items(current)
    for path in options.outputs:  # before anything is uploaded: the repair keeps every item's command
        check_writable(current, path)
    repair, uploaded = await repair_and_upload(vehicle, ctx, current, options, dry_run=dry_run, ask=ask)
    if repair is None:
        return RepairResult(items=len(current), repaired_legs=(), inserted=0, uploaded=uploaded,
                            verified=uploaded, method=options.method)  # fmt: skip
    if options.outputs:
        mission = vehicle_mission(repair.items, autopilot=vehicle.autopilot)
        mission = replace(
            mission, home=ctx.home_waypoint
        )  # HOME_POSITION, also for PX4 (no home in its list)
        for path in options.outputs:
            save(path, vehicle_flavour(vehicle.state).document(mission, ctx.fence))
    length_m, waypoints = mission_track(repair.items, ctx.frame, ctx.position, autopilot=vehicle.autopilot)
    return RepairResult(
        items=len(repair.items),
        repaired_legs=repair.repaired_before,
        inserted=repair.inserted,
        uploaded=uploaded,
        verified=uploaded or not repair.repaired_before,
        method=options.method,
        plan_ms=round(repair.plan_ms, 3),
        length_m=length_m,
        waypoints=waypoints,
        replaced_items=len(current) if uploaded else None,
        flown_clearance_m=flown_clearance_m(waypoints, ctx),
    )


def flown_clearance_m(waypoints: Sequence[tuple[float, float, float]], ctx: LiveContext) -> float | None:
    """How close the repaired mission comes to a zone or the fence as the vehicle flies it (rounded)."""
    points = [ctx.frame.to_local(lat, lon) for lat, lon, _alt in waypoints]
    found = missions.flown_clearance(points, ctx.fence_m, ctx.profile.flight_model()).clearance_m
    return None if found is None else round(found, 3)
