"""The prepared configuration space and the public query functions."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
import shapely
from shapely.geometry import Point as ShapelyPoint

from planner.arcs import max_step
from planner.arcsearch import arc_keys, shortest_arc_path
from planner.check import check_path
from planner.clearance import REL, ArcMap, waypoints
from planner.errors import InvalidOptionError, NoPathError
from planner.esovg import iterate
from planner.geometry import (
    Point,
    as_angle,
    as_corner_error,
    as_margin,
    as_obstacles,
    as_point,
    as_polygonal,
    object_array,
    translate,
)
from planner.inflation import deflate, inflate
from planner.memo import VisibilityMemo
from planner.merge import merge
from planner.result import Plan
from planner.search import shortest_path
from planner.visibility import activate, build_scene

METHODS = ("vg", "esovg", "iesovg")
TOLERANCE = 1e-9  # relative to the extent of the local frame
# exact clearance: the rhombus's tips blunted to this share of its half-width. With a margin, detours
# round the obstacles near start or goal leave the thin tips (N = 5000: one round instead of two)
ARC_TIP = 0.25


def _local_origin(geoms: np.ndarray) -> np.ndarray:
    """Per axis, the rounded centre of the map when every coordinate lies within [c/2, 2c] of it, else 0.

    Inside that range x - c is exact (Sterbenz), so the local frame loses no bits and input vertices
    come back bit for bit; a map far from the origin, e.g. at (5e5, 4e6), is then planned in
    coordinates near zero, while a map near the origin stays where it is.
    """
    if not len(geoms):
        return np.zeros(2)
    lo, hi = np.split(shapely.total_bounds(geoms), 2)
    centre = np.round((lo + hi) / 2.0)
    exact = (np.abs(lo) >= np.abs(centre) / 2) & (np.abs(hi) <= 2 * np.abs(centre)) & (lo * hi > 0)
    return np.where(exact, centre, 0.0)


def _metres(value: float) -> str:
    return f"{value:.1f}" if round(value, 1) == value else f"{value:g}"


def _method(method: Any) -> str:
    name = str(getattr(method, "value", method)).lower()
    if name not in METHODS:
        raise InvalidOptionError(f"method must be one of {', '.join(map(repr, METHODS))}, got {method!r}")
    return name


class ConfigurationSpace:
    """Obstacles and fence inflated by the margin, merged, sealed and indexed once, for many queries.

    With a ``corner_error`` (see ``planner.plan``) the obstacles are merged as given and the margin is
    kept exactly, corners as arcs; the free parts of each corner's arc are cached as queries meet them.

    Work happens in a local frame centred on the map, so large coordinates such as (5e5, 4e6) plan
    exactly like coordinates near the origin. Queries never change the prepared object.
    """

    def __init__(
        self,
        obstacles: Iterable[Any],
        *,
        fence: Any = None,
        margin: float = 0.0,
        corner_error: float | None = None,
    ) -> None:
        self._margin = as_margin(margin)
        self._corner_error = as_corner_error(corner_error)
        polys = as_obstacles(obstacles)
        fence_poly = as_polygonal(fence, "fence") if fence is not None else None
        everything = polys + ([fence_poly] if fence_poly is not None else [])
        self._origin = _local_origin(object_array(everything))
        self._obstacles = translate(object_array(polys), self._origin)
        self._obstacle_tree = shapely.STRtree(self._obstacles)
        self._fence = translate(fence_poly, self._origin) if fence_poly is not None else None
        self._arcs: ArcMap | None = None
        if self._margin > 0.0 and self._corner_error is not None:
            self._inflated = self._obstacles
            self._inflated_tree = self._obstacle_tree
            self._fence_free = self._fence
            local = (
                shapely.get_coordinates(object_array(everything)) - self._origin
                if everything
                else np.zeros((0, 2))
            )
            tol = TOLERANCE * max(1.0, float(np.max(np.abs(local), initial=0.0)) + self._margin)
            self._arcs = ArcMap(self._obstacles, self._fence, self._margin, tol)
            self._members, self._region_members = self._arcs.members, self._arcs.region_members
            self._scene = self._arcs.scene
        else:
            self._inflated = inflate(self._obstacles, self._margin)
            self._inflated_tree = shapely.STRtree(self._inflated)
            self._fence_free = deflate(self._fence, self._margin) if self._fence is not None else None
            blocked = merge(self._inflated, self._fence_free)
            self._members = blocked.members
            self._region_members = blocked.region_members
            self._scene = build_scene(blocked)
        nodes = self._scene.nodes
        self._memo = VisibilityMemo(arc_keys(nodes) if self._arcs is not None else nodes)
        coords = self._scene.vertex
        self._extent = float(np.max(np.abs(coords))) if len(coords) else 0.0

    @property
    def margin(self) -> float:
        """Clearance in metres kept from every obstacle and the fence edge."""
        return self._margin

    @property
    def corner_error(self) -> float | None:
        """How far (metres) waypoints may lie beyond the margin round a corner; None: polygonal corners."""
        return self._corner_error

    @property
    def obstacles_total(self) -> int:
        """Number of input obstacles."""
        return len(self._obstacles)

    def _require_free(self, local: np.ndarray, given: Point, what: str) -> None:
        point = ShapelyPoint(local)
        where = f"{what} ({given[0]:.1f}, {given[1]:.1f})"
        after = f" (after {_metres(self._margin)} m margin)" if self._margin > 0 else ""
        if self._arcs is not None:
            inside = self._obstacle_tree.query(
                point, predicate="dwithin", distance=self._margin * (1.0 - REL)
            )
        else:
            inside = self._inflated_tree.query(point, predicate="within")
        if len(inside):
            raise NoPathError(f"{where} is inside obstacle {int(np.min(inside))}{after}")
        if self._arcs is not None:
            self._require_clear(point, where, after)
            return
        if self._fence is not None and not self._fence.covers(point):
            raise NoPathError(f"{where} is outside the fence")
        if self._fence_free is not None and not self._fence_free.covers(point):
            raise NoPathError(f"{where} is outside the fence{after}")
        sealed = self._scene.tree.query(point, predicate="within")
        region = self._scene.region
        if len(sealed) or (region is not None and not region.covers(point)):
            raise NoPathError(f"{where} is at a point where obstacles touch{after}")

    def _require_clear(self, point: ShapelyPoint, where: str, after: str) -> None:
        """The exact-clearance checks of ``_require_free``: the fence's margin and the seals."""
        assert self._arcs is not None
        if self._fence is not None:
            if not self._fence.covers(point):
                raise NoPathError(f"{where} is outside the fence")
            if self._fence.boundary.distance(point) < self._margin * (1.0 - REL):
                raise NoPathError(f"{where} is outside the fence{after}")
        if self._arcs.blocked_at(np.asarray(point.coords[0])):
            raise NoPathError(f"{where} is at a point where obstacles touch{after}")

    def _legs_clear(self, points: np.ndarray) -> np.ndarray:
        """For each leg of ``points``: True when it keeps the margin from every obstacle and the fence."""
        legs = shapely.linestrings(np.stack([points[:-1], points[1:]], axis=1))
        ok = np.ones(len(legs), dtype=bool)
        reach = self._margin * (1.0 - REL)
        leg_ids, obstacle_ids = self._obstacle_tree.query(legs, predicate="dwithin", distance=reach)
        if len(leg_ids):
            close = shapely.distance(legs[leg_ids], self._obstacles[obstacle_ids]) < reach
            ok[leg_ids[close]] = False
        if self._fence is not None:
            ok &= shapely.distance(legs, self._fence.boundary) >= reach
        return ok

    def _used(self, mask: np.ndarray) -> int:
        used = set(self._region_members)
        for k in np.flatnonzero(mask):
            used.update(self._members[k])
        return len(used)

    def plan(
        self,
        start: Any,
        goal: Any,
        *,
        method: str = "iesovg",
        rho: float = 14.0,
        rho_step: float = 8.0,
    ) -> Plan:
        """The shortest collision-free path from ``start`` to ``goal``; see ``planner.plan``."""
        method = _method(method)
        start_xy = as_point(start, "start")
        goal_xy = as_point(goal, "goal")
        rho = as_angle(rho, "rho", upper=180.0)
        rho_step = as_angle(rho_step, "rho_step", upper=180.0)
        s = np.asarray(start_xy) - self._origin
        g = np.asarray(goal_xy) - self._origin
        self._require_free(s, start_xy, "start")
        self._require_free(g, goal_xy, "goal")
        total = self.obstacles_total
        if start_xy == goal_xy:
            return Plan((start_xy,), 0.0, method, 1, None if method == "vg" else rho, 0, total, True)
        extent = max(1.0, self._extent, float(np.max(np.abs(s))), float(np.max(np.abs(g))))
        tol = TOLERANCE * extent
        scene = self._scene
        n_entities = len(scene.entities)

        arcs = self._arcs

        def search(mask: np.ndarray) -> Any:
            # exact clearance tests with the map's own tolerance, so what the memo keeps holds for every query
            active = activate(scene, np.append(mask, True), arcs.tol if arcs is not None else tol)
            if arcs is not None:
                return shortest_arc_path(
                    active, arcs.seals, self._margin, s, g, arcs.intervals(active.entity_mask),
                    memo=self._memo.view(active.entity_mask), whole=arcs.whole(active.nodes),
                    frames=arcs.frames(active.nodes),
                )  # fmt: skip
            return shortest_path(active, s, g, memo=self._memo.view(active.entity_mask))

        if method == "vg":
            mask = np.ones(n_entities, dtype=bool)
            path, rounds_rho, iterations, certified = search(mask), None, 1, True
        else:
            rounds = iterate(
                s,
                g,
                rho=rho,
                rho_step=rho_step,
                rounds=1 if method == "esovg" else None,
                entities=scene.entities,
                tree=scene.tree,
                search=search,
                meeting=arcs.meeting if arcs is not None else None,
                reach=self._margin if arcs is not None else 0.0,
                tip=ARC_TIP if arcs is not None else 0.0,
            )
            path, mask, rounds_rho = rounds.path, rounds.mask, rounds.rho
            iterations, certified = rounds.iterations, rounds.certified
        if path is None:
            after = f" with a {_metres(self._margin)} m margin" if self._margin > 0 else ""
            raise NoPathError(
                f"no collision-free path from start ({start_xy[0]:.1f}, {start_xy[1]:.1f}) "
                f"to goal ({goal_xy[0]:.1f}, {goal_xy[1]:.1f}){after}"
            )
        if not certified:
            missed = sorted({m for k in rounds.missed for m in self._members[k]})
            names = ", ".join(map(str, missed))
            raise NoPathError(
                f"esovg with rho={rho:g} degrees found a path that meets obstacle{'s' * (len(missed) > 1)} "
                f"{names}, which it left out; use method='iesovg' for the certified shortest path"
            )
        if arcs is not None:
            assert self._corner_error is not None
            local = waypoints(
                path, self._margin, max_step(self._margin, self._corner_error), self._legs_clear
            )
            blocked, blocked_tree, region = arcs.seal_lines, arcs.seal_tree, None
            length = path.length
        else:
            local = np.asarray(path)
            blocked, blocked_tree, region = scene.entities, scene.tree, scene.region
            length = float(np.sum(np.hypot(*np.diff(local, axis=0).T)))
        check_path(
            list(local),
            obstacles=self._obstacles,
            obstacle_tree=self._obstacle_tree,
            fence=self._fence,
            margin=self._margin,
            blocked=blocked,
            blocked_tree=blocked_tree,
            region=region,
        )
        inner = [(float(x), float(y)) for x, y in local[1:-1] + self._origin]
        return Plan(
            waypoints=(start_xy, *inner, goal_xy),
            length=length,
            method=method,
            iterations=iterations,
            rho=rounds_rho,
            obstacles_used=self._used(mask),
            obstacles_total=total,
            optimal=certified,
        )


def plan(
    start: Any,
    goal: Any,
    obstacles: Iterable[Any],
    *,
    fence: Any = None,
    margin: float = 0.0,
    method: str = "iesovg",
    rho: float = 14.0,
    rho_step: float = 8.0,
    corner_error: float | None = None,
) -> Plan:
    """Shortest collision-free path from ``start`` to ``goal`` among ``obstacles`` inside ``fence``.

    ``method`` is ``"vg"`` (full visibility graph), ``"esovg"`` (one pass over the obstacles touching
    the equilateral space of opening angle ``rho`` degrees; raises NoPathError if its path would meet
    an obstacle it left out) or ``"iesovg"`` (widening ``rho`` by ``rho_step`` until certified, with a
    full-map fallback). ``margin`` is the clearance in metres from obstacles and the fence edge:
    edges are offset by exactly ``margin``, round corners by tangent chains that stay within 1 % of it
    (``planner.inflation``), so a corridor closes when it is at most 2 x ``margin`` wide.
    ``corner_error`` (metres > 0, or None) asks for exact clearance instead (``planner.clearance``):
    each corner is an arc of radius ``margin`` and one search node, ``Plan.length`` is the exact
    shortest length keeping the margin, and the waypoints circumscribe each arc with as few vertices
    as keep them within ``corner_error`` beyond the margin (at most 90 degrees per vertex). None keeps
    the polygonal corners; at margin 0 there are no arcs and ``corner_error`` changes nothing.
    Raises InvalidGeometryError (a ValueError) for bad input, InvalidOptionError (a ValueError) for
    a bad method or angle, and NoPathError when no path exists; messages number obstacles from 0 in
    the order given.
    """
    space = ConfigurationSpace(obstacles, fence=fence, margin=margin, corner_error=corner_error)
    return space.plan(start, goal, method=method, rho=rho, rho_step=rho_step)


def warm_up() -> None:
    """Compile the planner's kernels now (``planner.jit``; cached on disk, so only a fresh install pays
    the compilation, some seconds): plans across a grid of squares at margin 0 and with exact
    clearance, one square close enough to its neighbour to cut its arcs, so every kernel runs."""
    grid = [(x, y) for x in range(0, 35, 7) for y in range(0, 35, 7)]
    squares = [[(x, y), (x + 4, y), (x + 4, y + 4), (x, y + 4)] for x, y in grid]
    squares.append([(4.5, 0), (6, 0), (6, 4), (4.5, 4)])
    for options in ({}, {"margin": 1.0, "corner_error": 0.05}):
        ConfigurationSpace(squares, **options).plan((-3.0, -2.0), (40.0, 37.0))
