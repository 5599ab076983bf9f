"""The results of the commands that plan a route (plan, route, demo): the route's summary and its shaping,
each `--json` object starting with the keys every result shares (`companion.results.summary_keys`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from companion.planning import RoutePlan
from companion.results import Waypoint3, count_text, summary_keys, transfer_text


def _rounded(value: float, digits: int) -> float | None:
    """`value` rounded, or None when it is infinite or NaN (no such value: null in JSON)."""
    return round(value, digits) if math.isfinite(value) else None


@dataclass(frozen=True, slots=True)
class Shaping:
    """How the planned path became the mission: `optimal_length_m` is the exact optimum (`length_m` is the
    mission as shaped), legs shorter than `min_leg_m` the geometry forces, the flown path's clearance."""

    optimal_length_m: float
    planner_waypoints: int
    min_leg_m: float
    shortest_leg_m: float | None
    short_legs: tuple[dict[str, Any], ...]
    flown_clearance_m: float | None
    flight: dict[str, Any]
    vehicle: dict[str, Any]

    @classmethod
    def of(cls, route: RoutePlan) -> Shaping:
        shaped = route.shaped
        flown = shaped.flown_clearance_m
        return cls(
            optimal_length_m=round(shaped.optimal_length_m, 3),
            planner_waypoints=shaped.input_waypoints,
            min_leg_m=shaped.min_leg_m,
            shortest_leg_m=None if shaped.shortest_leg_m is None else round(shaped.shortest_leg_m, 3),
            short_legs=tuple(leg.to_json() for leg in shaped.short_legs),
            flown_clearance_m=None if flown is None else _rounded(flown, 3),
            flight=shaped.flown.model.to_json() if shaped.flown else {},
            vehicle=route.profile.to_json(),
        )

    def to_json(self) -> dict[str, Any]:
        """The route's shaping keys, in field order."""
        keys = {name: getattr(self, name) for name in self.__dataclass_fields__}
        return {**keys, "short_legs": list(self.short_legs)}

    def lines(self) -> list[str]:
        """One line on the shaping and the flown clearance, one per leg the geometry left short."""
        flown = clearance_text(self.flown_clearance_m, 2)
        radius = self.flight.get("turn_radius_m", self.flight.get("acceptance_radius_m"))
        kind = f"{self.vehicle['vehicle_type']} {self.flight.get('kind', '-')}"
        model = f"{kind} {radius:g} m" if radius else "-"
        shortest = "-" if self.shortest_leg_m is None else f"{self.shortest_leg_m:.1f} m"
        shorts = [f"short leg {g['index']}: {g['length_m']:.2f} m, {g['reason']}" for g in self.short_legs]
        return [
            f"shaped from {self.planner_waypoints} planner waypoints: optimum {self.optimal_length_m:.1f} m, "
            f"shortest leg {shortest} (min {self.min_leg_m:g} m); flown {flown} ({model})",
            *shorts,
        ]


NOTHING_TO_CLEAR = "clearance: no zone or fence to keep clear of"


def clearance_text(clearance_m: float | None, digits: int) -> str:
    """ "clearance 4.20 m", or what a route with no zone and no fence has instead of a number."""
    return NOTHING_TO_CLEAR if clearance_m is None else f"clearance {clearance_m:.{digits}f} m"


@dataclass(frozen=True, slots=True)
class RouteSummary:
    """A planned route as the commands report it (plan, route and demo share it)."""

    length_m: float
    """What the vehicle flies: to the first waypoint, the route, and the planned way back with RTL."""
    waypoints: tuple[Waypoint3, ...]
    method: str
    plan_ms: float
    uploaded: bool
    verified: bool
    items: int
    margin_m: float
    clearance_m: float | None
    """None when there is nothing to keep clear of (no zone and no fence)."""
    obstacles_used: int
    obstacles_total: int
    rho: float | None
    iterations: int
    optimal: bool
    route_length_m: float = 0.0
    """The outbound part, start to goal."""
    nearest_zone: str | None = None
    """The zone at `clearance_m` (or "the fence", the inclusion fence's edge), named as messages name it."""
    replaced_items: int | None = None
    """How many items the vehicle's mission held before the upload replaced it (None: no upload)."""
    shaping: Shaping | None = None

    @classmethod
    def of(
        cls,
        route: RoutePlan,
        *,
        items: int,
        uploaded: bool = False,
        verified: bool = False,
        replaced_items: int | None = None,
    ) -> RouteSummary:
        """The summary of a planned route, rounded to millimetres and microseconds."""
        plan = route.plan
        return cls(
            length_m=round(route.length_m, 3),
            waypoints=tuple((lat, lon, alt) for lat, lon, alt in route.waypoints),
            method=plan.method,
            plan_ms=round(route.plan_ms, 3),
            uploaded=uploaded,
            verified=verified,
            items=items,
            margin_m=route.margin_m,
            clearance_m=_rounded(route.clearance_m, 3),
            obstacles_used=plan.obstacles_used,
            obstacles_total=plan.obstacles_total,
            rho=plan.rho,
            iterations=plan.iterations,
            optimal=plan.optimal,
            route_length_m=round(route.route_length_m, 3),
            nearest_zone=route.nearest_zone,
            replaced_items=replaced_items,
            shaping=Shaping.of(route),
        )

    def to_json(self) -> dict[str, Any]:
        """The route's `--json` keys."""
        return {
            **summary_keys(length_m=self.length_m, waypoints=self.waypoints, method=self.method,
                           plan_ms=self.plan_ms, uploaded=self.uploaded, verified=self.verified,
                           replaced_items=self.replaced_items),
            "route_length_m": self.route_length_m,
            "items": self.items,
            "margin_m": self.margin_m,
            "clearance_m": self.clearance_m,
            "nearest_zone": self.nearest_zone,
            "obstacles_used": self.obstacles_used,
            "obstacles_total": self.obstacles_total,
            "rho": self.rho,
            "iterations": self.iterations,
            "optimal": self.optimal,
            **(self.shaping.to_json() if self.shaping else {}),
        }  # fmt: skip

    def lines(self) -> list[str]:
        """The plan, then clearance, items and the transfer, then the shaping."""
        clearance = clearance_text(self.clearance_m, 2)
        return [*self._plan_lines(clearance), *(self.shaping.lines() if self.shaping else [])]

    def _plan_lines(self, clearance: str) -> list[str]:
        nearest = f" from {self.nearest_zone}" if self.nearest_zone else ""
        flown = "" if self.length_m == self.route_length_m else f" ({self.length_m:.1f} m flown)"
        return [
            f"{self.method}: {self.route_length_m:.1f} m{flown}, {len(self.waypoints)} waypoints, "
            f"{self.obstacles_used} of {self.obstacles_total} obstacles used, rho "
            f"{'-' if self.rho is None else format(self.rho, 'g')}, "
            f"{self.iterations} iterations, {self.plan_ms:.1f} ms",
            f"{clearance}{nearest} (margin {self.margin_m:g} m); "
            f"{count_text(self.items, 'item')}, {transfer_text(self.uploaded, self.verified)}",
        ]


@dataclass(frozen=True, slots=True)
class PlanResult:
    """`companion plan`: the route and the files written."""

    route: RouteSummary
    outputs: tuple[str, ...]

    def to_json(self) -> dict[str, Any]:
        return {**self.route.to_json(), "outputs": list(self.outputs)}

    def lines(self) -> list[str]:
        return self.route.lines()


@dataclass(frozen=True, slots=True)
class RouteResult:
    """`companion route`: the route, and whether the mission was started (None: not uploaded, no key)."""

    route: RouteSummary
    started: bool | None = None

    def to_json(self) -> dict[str, Any]:
        started = {} if self.started is None else {"started": self.started}
        return {**self.route.to_json(), **started}

    def lines(self) -> list[str]:
        return self.route.lines()


@dataclass(frozen=True, slots=True)
class DemoResult:
    """`companion demo`: the flown route, VG's for comparison, the breach checks and the files."""

    route: RouteSummary
    vg_length_m: float
    vg_plan_ms: float
    breaches: int
    track_breaches: int
    track_points: int
    files: tuple[str, ...]
    elapsed_s: float

    def to_json(self) -> dict[str, Any]:
        return {
            **self.route.to_json(),
            "vg_length_m": self.vg_length_m,
            "vg_plan_ms": self.vg_plan_ms,
            "breaches": self.breaches,
            "track_breaches": self.track_breaches,
            "track_points": self.track_points,
            "files": list(self.files),
            "elapsed_s": self.elapsed_s,
        }

    def lines(self) -> list[str]:
        route = self.route
        return [
            f"route: {route.length_m:.1f} m, {len(route.waypoints)} waypoints, "
            f"{clearance_text(route.clearance_m, 1)} (margin {route.margin_m:g} m)",
            *(route.shaping.lines() if route.shaping else []),
            f"planning (best of 3): IESOVG {route.plan_ms:.1f} ms vs VG {self.vg_plan_ms:.1f} ms "
            f"(same length {self.vg_length_m:.1f} m), {route.obstacles_used} of "
            f"{route.obstacles_total} obstacles used",
            f"upload: {route.items} items uploaded and verified",
            f"flight: {self.track_points} track points, breaches {self.breaches}",
            f"wrote {', '.join(self.files)} in {self.elapsed_s:.1f} s",
        ]
