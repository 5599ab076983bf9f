"""Named scenes for the companion's end-to-end tests, built in local metres and placed on the globe.

Each scene is its own oracle: the zones as shapely geometry in metres (circles as fine polygons), so a
mission read back from the vehicle can be checked leg by leg without the companion's code.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace

import numpy as np
from shapely.geometry import LineString, Point, Polygon

import missions

HOME = (47.397742, 8.545594, 488.0)
FRAME = missions.LocalFrame(*HOME)


def to_global(east: float, north: float) -> tuple[float, float]:
    return FRAME.to_global(east, north)


@dataclass(frozen=True)
class Scene:
    name: str
    inclusion_m: tuple[tuple[float, float], ...]
    polygons_m: tuple[tuple[tuple[float, float], ...], ...]
    circles_m: tuple[tuple[float, float, float], ...]  # east, north, radius

    @property
    def fence(self) -> missions.Fence:
        return missions.Fence(
            inclusion_polygons=(tuple(to_global(*p) for p in self.inclusion_m),),
            exclusion_polygons=tuple(tuple(to_global(*p) for p in poly) for poly in self.polygons_m),
            exclusion_circles=tuple(missions.Circle(*to_global(e, n), r) for e, n, r in self.circles_m),
        )

    @property
    def plan(self) -> missions.PlanDocument:
        return missions.PlanDocument(mission=None, fence=self.fence, rally=())

    def zones(self) -> list[tuple[str, object]]:
        """(label, shapely geometry in metres) for every exclusion zone (true circles to 2 mm)."""
        zones = [(f"polygon {i}", Polygon(p)) for i, p in enumerate(self.polygons_m, 1)]
        zones += [
            (f"circle {i}", Point(e, n).buffer(r, quad_segs=64))
            for i, (e, n, r) in enumerate(self.circles_m, 1)
        ]
        return zones

    def leg_problems(self, points_m, margin_m: float, tolerance_m: float = 0.05) -> list[str]:
        """Every (leg, zone) closer than the margin, and every leg leaving the inclusion fence."""
        problems = []
        inclusion = Polygon(self.inclusion_m)
        for i, (a, b) in enumerate(itertools.pairwise(points_m), 1):
            leg = LineString([a, b]) if a != b else Point(a)
            if not inclusion.covers(leg) or inclusion.boundary.distance(leg) < margin_m - tolerance_m:
                problems.append(f"leg {i} vs inclusion fence")
            for label, zone in self.zones():
                if zone.distance(leg) < margin_m - tolerance_m:
                    problems.append(f"leg {i} vs {label} ({zone.distance(leg):.2f} m)")
        return problems


# A concave (U-shaped) inclusion fence: the goal sits in the right arm, the home in the left one, so the
# route must go down, across the base and up, around a square zone and a no-fly circle on the way.
CONCAVE = Scene(
    name="concave",
    inclusion_m=(
        (-60, -80),
        (420, -80),
        (420, 320),
        (260, 320),
        (260, 110),
        (140, 110),
        (140, 320),
        (-60, 320),
    ),
    polygons_m=(((30, -60), (110, -60), (110, 60), (30, 60)), ((200, 30), (240, 30), (220, 80))),
    circles_m=((330, 40, 30.0), (60, 200, 25.0)),
)
GOAL_M = (340, 260)
BLOCKED_GOAL_M = (330, 40)  # the centre of a no-fly circle


def clean_mission(autopilot: str) -> list:
    """A mission clear of CONCAVE's zones by the margin: takeoff at home, up the left arm, along the base."""
    home = missions.Waypoint(*HOME, frame="amsl")
    mission = missions.path_to_mission(
        [(0, 0), (0, 90), (200, 95)],
        FRAME,
        cruise_altitude_m=30,
        takeoff=True,
        final_action="land",
        home=home,
    )
    return missions.mission_to_items(mission, autopilot=autopilot)


def flown_points(items, autopilot: str) -> list[tuple[float, float]]:
    """The flown points of a mission in scene metres: home first, then every positioned item (RTL: home)."""
    points = [(0.0, 0.0)]
    for item in items:
        if autopilot == "ardupilot" and item.seq == 0:
            continue
        if item.command == missions.Command.NAV_RETURN_TO_LAUNCH:
            points.append((0.0, 0.0))
        elif (item.x, item.y) != (0, 0) and item.command < 100:
            points.append(FRAME.to_local(item.x / 1e7, item.y / 1e7))
    return points


# A circle on the straight line home -> (500, 0): a repair's detour hugs its inflation (the detour points
# end up a few millimetres inside the planner's conservative inflation once rounded to 1e-7 degree).
WIDE = Scene(
    name="wide",
    inclusion_m=((-100, -150), (650, -150), (650, 250), (-100, 250)),
    polygons_m=(),
    circles_m=((250, 0, 38.0),),
)
WIDE_GOAL_M = (500, 0)


def square_on_last_leg(scene: Scene, items, side: float = 20.0, autopilot: str = "px4") -> Scene:
    """`scene` with a square zone dropped on the middle of the last leg of `items` (a fence change)."""
    (ax, ay), (bx, by) = flown_points(items, autopilot)[-2:]
    cx, cy, h = (ax + bx) / 2, (ay + by) / 2, side / 2
    square = ((cx - h, cy - h), (cx + h, cy - h), (cx + h, cy + h), (cx - h, cy + h))
    return replace(scene, name=f"{scene.name}+square", polygons_m=(*scene.polygons_m, square))


def as_stored(fence: missions.Fence) -> missions.Fence:
    """`fence` as a vehicle holds it: 1e-7 degree vertices and float32 radii, as MAVLink carries them."""
    items = missions.fence_to_items(fence)
    return missions.items_to_fence([replace(i, param1=float(np.float32(i.param1))) for i in items])


def straight_mission(autopilot: str) -> list:
    """Takeoff at home, then straight to WIDE's goal: through WIDE's circle."""
    home = missions.Waypoint(*HOME, frame="amsl")
    mission = missions.path_to_mission(
        [(0, 0), WIDE_GOAL_M], FRAME, cruise_altitude_m=30, takeoff=True, home=home
    )
    return missions.mission_to_items(mission, autopilot=autopilot)
