"""Fence geometry for pre-arm checks and breach detection, built from stored fence items with shapely.

Inclusion zones combine like the autopilots: PX4 lets the vehicle be inside any of them (union),
ArduPilot inside all of them (intersection). Circles become 64-segment polygons (chord error < 0.13 %).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from shapely import LineString, Point, Polygon, intersection_all, prepare, union_all
from shapely.geometry.base import BaseGeometry

from missions.records import Command, MissionItemRecord, e7_to_deg
from sim_harness.validation import CIRCLE_COMMANDS, POLYGON_VERTEX_COMMANDS

ToLocal = Callable[[float, float], tuple[float, float]]
CIRCLE_QUAD_SEGMENTS = 16


def _zones(items: Sequence[MissionItemRecord], to_local: ToLocal):
    """Yield (command, shapely polygon) per zone of a valid fence list."""
    index = 0
    while index < len(items):
        item = items[index]
        centre = to_local(e7_to_deg(item.x), e7_to_deg(item.y))
        if item.command in CIRCLE_COMMANDS:
            yield item.command, Point(centre).buffer(item.param1, quad_segs=CIRCLE_QUAD_SEGMENTS)
            index += 1
        elif item.command in POLYGON_VERTEX_COMMANDS:
            count = max(int(item.param1), 1)
            ring = [to_local(e7_to_deg(v.x), e7_to_deg(v.y)) for v in items[index : index + count]]
            yield item.command, Polygon(ring).buffer(0) if len(ring) >= 3 else Polygon()
            index += count
        else:
            index += 1


class FenceGeometry:
    """Where the vehicle may be: `violation(e, n)` and `segment_violation(a, b)` name the zone broken."""

    def __init__(self, items: Sequence[MissionItemRecord], to_local: ToLocal, *, intersect: bool) -> None:
        inclusions: list[BaseGeometry] = []
        self.exclusions: list[tuple[str, BaseGeometry]] = []
        counts = {"polygon": 0, "circle": 0}
        for command, zone in _zones(items, to_local):
            shape = "circle" if command in CIRCLE_COMMANDS else "polygon"
            if command in (Command.NAV_FENCE_POLYGON_VERTEX_INCLUSION, Command.NAV_FENCE_CIRCLE_INCLUSION):
                inclusions.append(zone)
            else:
                counts[shape] += 1
                self.exclusions.append((f"exclusion {shape} {counts[shape]}", zone))
        self.inclusion: BaseGeometry | None = None
        if inclusions:
            self.inclusion = intersection_all(inclusions) if intersect else union_all(inclusions)
            prepare(self.inclusion)
        for _label, zone in self.exclusions:
            prepare(zone)

    @property
    def empty(self) -> bool:
        return self.inclusion is None and not self.exclusions

    def violation(self, east_m: float, north_m: float) -> str | None:
        point = Point(east_m, north_m)
        if self.inclusion is not None and not self.inclusion.covers(point):
            return "outside inclusion fence"
        for label, zone in self.exclusions:
            if zone.contains(point):
                return label
        return None

    def segment_violation(self, start: tuple[float, float], end: tuple[float, float]) -> str | None:
        """The first zone a straight leg breaks (leaving the inclusion or entering an exclusion)."""
        if start == end:
            return self.violation(*end)
        leg = LineString([start, end])
        if self.inclusion is not None and not self.inclusion.covers(leg):
            return "outside inclusion fence"
        for label, zone in self.exclusions:
            if leg.intersects(zone) and not leg.touches(zone):
                return label
        return None


@dataclass(frozen=True, slots=True)
class Breach:
    """One fence breach: when and where the track left an inclusion fence or entered an exclusion zone."""

    t_s: float
    latitude_deg: float
    longitude_deg: float
    altitude_m: float
    zone: str


@dataclass(frozen=True, slots=True, eq=False)
class Breaches:
    """The breach count and each breach; also behaves as the count (int(), ==, len, bool) and iterates."""

    count: int
    details: tuple[Breach, ...]

    def __len__(self) -> int:
        return self.count

    def __int__(self) -> int:
        return self.count

    def __bool__(self) -> bool:
        return self.count > 0

    def __iter__(self):
        return iter(self.details)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, int):
            return self.count == other
        if isinstance(other, Breaches):
            return self.details == other.details
        return NotImplemented

    def __hash__(self) -> int:
        return hash(self.details)


class BreachMonitor:
    """Counts breaches along the flown track: each time a leg leaves the inclusion fence or enters an
    exclusion zone, once until the vehicle is back inside."""

    def __init__(self, geometry: FenceGeometry) -> None:
        self.geometry = geometry
        self.details: list[Breach] = []
        self.in_breach = False
        self._checked = 1

    def set_geometry(self, geometry: FenceGeometry) -> None:
        self.geometry = geometry
        self.in_breach = False

    def check(self, track: Sequence[tuple[float, float, float, float]], to_local: ToLocal) -> list[Breach]:
        """The new breaches along the track points added since the last check."""
        new: list[Breach] = []
        if not self.geometry.empty:
            for index in range(max(self._checked, 1), len(track)):
                start, end = to_local(*track[index - 1][1:3]), to_local(*track[index][1:3])
                zone = self.geometry.segment_violation(start, end)
                if zone is not None and not self.in_breach:
                    new.append(Breach(*track[index], zone=zone))
                self.in_breach = self.geometry.violation(*end) is not None
        self._checked = len(track)
        self.details.extend(new)
        return new
