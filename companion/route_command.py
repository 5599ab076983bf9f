"""`companion route`: the vehicle's position and fence -> route -> upload -> verify (-> start if asked)."""

from __future__ import annotations

import missions
from companion.capacity import check_vehicle_capacity
from companion.context import read_context, vehicle_flavour
from companion.files import check_outputs, write_outputs
from companion.inflight import upload_route
from companion.options import PlanOptions
from companion.planning import plan_route
from companion.replace import Ask, confirm_replace
from companion.route_results import RouteResult, RouteSummary
from companion.session import VehicleSession
from missions.records import MissionType


async def route_live(
    vehicle: VehicleSession,
    goal: tuple[float, float],
    *,
    options: PlanOptions,
    dry_run: bool = False,
    start: bool = False,
    ask: Ask | None = None,
) -> RouteResult:
    """Plan from the vehicle's position to `goal` around its fence; say what the upload replaces (ask
    with `ask` before replacing a mission); upload and verify unless `dry_run`."""
    check_outputs(options.outputs)
    ctx = await read_context(vehicle, options)
    route = plan_route(
        ctx.fence,
        ctx.frame,
        (ctx.position.latitude_deg, ctx.position.longitude_deg),
        goal,
        home=ctx.home_waypoint,
        margin_m=options.margin_or(),
        method=options.method,
        cruise_altitude_m=options.altitude_m,
        takeoff=vehicle.state.on_ground and ctx.profile.vehicle_type != missions.VehicleType.ROVER,
        final_action=options.final_action,
        fence_m=ctx.fence_m,
        profile=ctx.profile,
        min_leg_m=options.min_leg_m,
    )
    items = missions.mission_to_items(route.mission, autopilot=vehicle.autopilot)
    flavour = vehicle_flavour(vehicle.state)
    write_outputs(
        options.outputs, route, ctx.fence, title="companion route", log=vehicle.log, flavour=flavour
    )
    await check_vehicle_capacity(vehicle, MissionType.MISSION, len(items))
    current = await vehicle.download(MissionType.MISSION)
    replaced = await confirm_replace(
        MissionType.MISSION, current, items, autopilot=vehicle.autopilot, log=vehicle.log, ask=ask,
        dry_run=dry_run,
    )  # fmt: skip
    if dry_run:
        vehicle.log("--dry-run: not uploading")
        return RouteResult(RouteSummary.of(route, items=len(items)))
    await upload_route(vehicle, items)
    if start:
        await vehicle.start_mission()
    summary = RouteSummary.of(route, items=len(items), uploaded=True, verified=True, replaced_items=replaced)
    return RouteResult(summary, started=start)
