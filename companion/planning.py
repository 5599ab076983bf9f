"""Fence -> local frame -> planner -> mission, with the independent leg check; no I/O.

`plan_route` is what `plan`, `route` and the demo share; `search` and `Explained` are what the mission
repair (`companion.repair`) plans its detours with.
"""

from __future__ import annotations

import functools
import math
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass

import missions
import planner
from companion.checks import check_path, leg_violation
from companion.errors import CompanionError, InputError, InternalError, NoPath, UsageError
from companion.log import notice
from companion.reach import check_fence_reach, check_reach, latlon_text
from companion.shaping import shape_route
from companion.vehicle_profile import VehicleProfile
from missions.path import ROVER_ALTITUDE_M

METHODS = ("vg", "esovg", "iesovg")
SAME_POINT_M = 0.01
"""Closer than this (1 cm, the mission items' resolution), the origin is the start."""
DEFAULT_MARGIN_M = 5.0
"""As ArduPilot's OA_MARGIN_MAX."""

LatLon = tuple[float, float]


@dataclass(frozen=True, slots=True)
class RoutePlan:
    """A planned route: the planner's result, the path in metres and on the globe, and its mission."""

    plan: planner.Plan
    frame: missions.LocalFrame
    local_fence: missions.LocalFence
    path_m: tuple[tuple[float, float], ...]
    """Everything the vehicle flies, as shaped: from home to the start when it is elsewhere (offline), start
    to goal, and with RTL the planned way back home."""
    goal_m: tuple[float, float]
    mission: missions.Mission
    margin_m: float
    cruise_altitude_m: float
    plan_ms: float
    shaped: missions.ShapedPath
    """The shaping: optimal length, input waypoints, short legs, the flown path and its clearance."""
    profile: VehicleProfile
    outbound: tuple[int, int]
    """Where the start and the goal are in `path_m`."""

    @property
    def length_m(self) -> float:
        """What the vehicle flies: the way to the start, the route, and the way back with RTL."""
        return missions.route_length_m(self.path_m)

    @property
    def route_length_m(self) -> float:
        """The outbound part, start to goal, as shaped."""
        first, last = self.outbound
        return missions.route_length_m(self.path_m[first : last + 1])

    @property
    def nearest_zone(self) -> str | None:
        """The zone the path comes closest to, or "the fence" (the inclusion edge); None with neither."""
        found = missions.minimum_clearance_m(self.local_fence, self.path_m)
        return None if found is None else found[1]

    @property
    def waypoints(self) -> list[list[float]]:
        """The route as [lat, lon, alt above home] triples (start included; a rover's at 0)."""
        rover = self.profile.vehicle_type == missions.VehicleType.ROVER
        altitude = ROVER_ALTITUDE_M if rover else self.cruise_altitude_m
        return [[*self.frame.to_global(e, n), altitude] for e, n in self.path_m]

    @property
    def clearance_m(self) -> float:
        """Smallest distance from the route to any zone or the fence boundary (infinite without zones)."""
        found = missions.minimum_clearance_m(self.local_fence, self.path_m)
        return float("inf") if found is None else found[0]


def check_method(method: str) -> str:
    """The method name, lower-cased; `UsageError` listing the choices for a typo."""
    name = method.lower()
    if name not in METHODS:
        raise UsageError(f"unknown method {method!r} (choose from {', '.join(METHODS)})")
    return name


def local_fence(
    fence: missions.Fence, frame: missions.LocalFrame, *, extra_obstacles: Sequence = (), source: str
) -> missions.LocalFence:
    """`missions.fence_to_local`, its geometry errors as `InputError` naming `source`; a zone beyond the
    planning range is `OutOfRange`."""
    check_fence_reach(fence, frame, extra_obstacles=extra_obstacles, source=source)
    try:
        return missions.fence_to_local(fence, frame, extra_obstacles=tuple(extra_obstacles))
    except (missions.MissionsError, ValueError) as exc:
        raise InputError(source, f"unusable fence: {exc}") from exc


LOAD_NOTICE_S = 2.0
"""A load of the planner's kernels that takes longer is compiling them, and says so."""


@functools.cache
def load_planner() -> None:
    """Load the planner's compiled kernels, once per process (numba and its disk cache: about half a
    second), before the first map is built, so `plan_ms` times the plan and not the loading.

    The first run after an install or an upgrade compiles them instead (about a minute on two cores,
    cached on disk afterwards); past LOAD_NOTICE_S that is said in one line, not left as a silent wait.
    """
    failed: list[BaseException] = []

    def load() -> None:
        try:
            planner.warm_up()
        except BaseException as exc:  # re-raised in the caller's thread
            failed.append(exc)

    worker = threading.Thread(target=load, name="planner-load", daemon=True)
    worker.start()
    worker.join(LOAD_NOTICE_S)
    if worker.is_alive():
        notice("planner", "compiling the planner (once after an install or upgrade: about a minute)")
        worker.join()
    if failed:
        raise failed[0]


def configuration_space(fence_m: object, margin_m: float, *, source: str) -> planner.ConfigurationSpace:
    """The planner's prepared obstacles for this fence and margin."""
    load_planner()
    try:
        return planner.ConfigurationSpace(fence_m.exclusions, fence=fence_m.inclusion, margin=margin_m)
    except planner.InvalidGeometryError as exc:
        raise InputError(source, f"invalid geometry: {exc}") from exc
    except planner.PlannerError as exc:
        raise planner_error(exc) from exc


def planner_error(exc: planner.PlannerError) -> CompanionError:
    """A planner error the specific handlers did not take, as the companion's (never a traceback)."""
    if isinstance(exc, planner.InvalidOptionError):
        return UsageError(f"planner option: {exc}")
    if isinstance(exc, planner.NoPathError | planner.InvalidGeometryError):
        return NoPath(f"no collision-free path: {getattr(exc, 'reason', exc)}")
    return InternalError(f"the planner's own check failed ({type(exc).__name__}: {exc})")


def search(
    space: planner.ConfigurationSpace, start_m: tuple[float, float], goal_m: tuple[float, float], method: str
) -> tuple[planner.Plan, float]:
    """(plan, milliseconds); `NoPath` when the planner finds none."""
    began = time.perf_counter()
    try:
        result = space.plan(start_m, goal_m, method=method)
    except planner.PlannerError as exc:  # PathCheckError is a planner bug; InvalidOptionError is usage
        raise planner_error(exc) from exc
    return result, (time.perf_counter() - began) * 1000.0


def plan_route(
    fence: missions.Fence,
    frame: missions.LocalFrame,
    start: LatLon,
    goal: LatLon,
    *,
    home: missions.Waypoint,
    margin_m: float = DEFAULT_MARGIN_M,
    method: str = "iesovg",
    extra_obstacles: Sequence = (),
    cruise_altitude_m: float = 30.0,
    takeoff: bool = True,
    final_action: str | None = None,
    speed_m_s: float | None = None,
    source: str = "vehicle fence",
    space: planner.ConfigurationSpace | None = None,
    fence_m: missions.LocalFence | None = None,
    origin: LatLon | None = None,
    profile: VehicleProfile | None = None,
    min_leg_m: float | None = None,
) -> RoutePlan:
    """Plan start -> goal around the fence and zones, shape it for the vehicle, build the mission, and
    check every leg.

    With `final_action="rtl"` the way back is planned too and flown as waypoints before the RTL item,
    since the autopilot would fly RTL in a straight line. Pass `space` and `fence_m` to plan several
    times on one prepared configuration space. `origin` is where the vehicle is when the mission starts
    (offline: home): when that is not `start`, the way from there to `start` is planned and flown first,
    checked and counted like every other leg (QGC draws it, and a vehicle at home flies it). The corners
    are shaped for `profile` (default: a copter with the offline defaults) with legs of at least
    `min_leg_m` (default its acceptance radius).
    """
    profile = profile or VehicleProfile(missions.VehicleType.COPTER)
    if margin_m < 0:
        raise UsageError(f"--margin must be >= 0, not {margin_m:g}")
    check_reach(frame, "start", start)
    check_reach(frame, "goal", goal)
    fence_m = fence_m or local_fence(fence, frame, extra_obstacles=extra_obstacles, source=source)
    space = space or configuration_space(fence_m, margin_m, source=source)
    start_m, goal_m = frame.to_local(*start), frame.to_local(*goal)
    method = check_method(method)
    explained = Explained(frame, fence_m, margin_m)
    result, plan_ms = explained.search(space, ("start", start_m), ("goal", goal_m), method)
    path_m = tuple((float(e), float(n)) for e, n in result.waypoints)
    optimal_m, keep = float(result.length), ()
    origin_m = None if origin is None else frame.to_local(*origin)
    if origin_m is not None and math.dist(origin_m, start_m) < SAME_POINT_M:
        origin_m = None  # the vehicle starts where the route does
    if origin_m is not None:  # the vehicle flies from origin to start first
        lead, _ms = explained.search(space, ("home", origin_m), ("start", start_m), method)
        path_m = tuple((float(e), float(n)) for e, n in lead.waypoints[:-1]) + path_m
        optimal_m += float(lead.length)
        keep = (len(lead.waypoints) - 1,)  # the start stays a waypoint
    if final_action == "rtl":  # the autopilot flies RTL straight home: plan that leg too and fly it first
        home_m = frame.to_local(home.latitude_deg, home.longitude_deg)
        back, _ms = explained.search(space, ("goal", goal_m), ("home", home_m), method)
        keep = (*keep, len(path_m) - 1)  # the goal stays a waypoint
        path_m = path_m + tuple((float(e), float(n)) for e, n in back.waypoints[1:])
        optimal_m += float(back.length)
    check_path(path_m, fence_m, margin_m, frame=frame)
    min_leg_m = profile.acceptance_radius_m if min_leg_m is None else min_leg_m
    shaped = shape_route(
        path_m, fence_m, margin_m=margin_m, min_leg_m=min_leg_m, optimal_length_m=optimal_m,
        flight=profile.flight_model(), frame=frame, keep=keep,
    )  # fmt: skip
    try:
        mission = missions.path_to_mission(
            shaped.waypoints_m, frame, cruise_altitude_m=cruise_altitude_m, takeoff=takeoff,
            final_action=final_action, speed_m_s=speed_m_s, home=home, vehicle_type=profile.vehicle_type,
        )  # fmt: skip
    except missions.MissionValidationError as exc:
        raise UsageError(f"cannot build a {profile.vehicle_type} mission: {exc}") from exc
    lead, back = origin_m is not None, final_action == "rtl"
    kept = shaped.kept
    outbound = (kept[0] if lead else 0, kept[-1] if back else len(shaped.waypoints_m) - 1)
    return RoutePlan(
        result, frame, fence_m, shaped.waypoints_m, goal_m, mission, margin_m, cruise_altitude_m, plan_ms,
        shaped, profile, outbound,
    )  # fmt: skip


@dataclass(frozen=True, slots=True)
class Explained:
    """Says why there is no path in the operator's terms: positions in lat/lon, zones by their labels
    (the planner's own messages give local metres and its 0-based obstacle index)."""

    frame: missions.LocalFrame
    fence_m: missions.LocalFence
    margin_m: float

    def search(
        self,
        space: planner.ConfigurationSpace,
        a: tuple[str, tuple[float, float]],
        b: tuple[str, tuple[float, float]],
        method: str,
    ) -> tuple[planner.Plan, float]:
        """`search` from the named point `a` to `b`; its `NoPath` explained by `explain`."""
        try:
            return search(space, a[1], b[1], method)
        except NoPath as exc:
            raise self.explain(a, b, method) from exc

    def explain(
        self, a: tuple[str, tuple[float, float]], b: tuple[str, tuple[float, float]], method: str
    ) -> NoPath:
        """Why no path leads from `a` to `b`: an end inside a zone, outside the fence or within the margin
        (by the independent check), else no way through."""
        for name, point in (a, b):
            found = leg_violation(point, point, self.fence_m, self.margin_m)
            if found is not None:
                zone, detail = found
                detail = {"leaves": "is outside", "crosses": "is inside"}.get(detail, detail)
                return NoPath(f"{name} {self.latlon(point)} {detail} {zone}")
        margin = f" with a {self.margin_m:g} m margin" if self.margin_m > 0 else ""
        text = f"no collision-free path from {a[0]} {self.latlon(a[1])} to {b[0]} {self.latlon(b[1])}{margin}"
        if method == "esovg":
            text += " (esovg cannot certify a path that meets zones it left out: use --method iesovg)"
        return NoPath(text)

    def latlon(self, point_m: tuple[float, float]) -> str:
        return latlon_text(self.frame.to_global(*point_m))
