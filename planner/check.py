"""The independent final check of a path: every leg against every obstacle and the fence, with shapely.

It uses only the validated input geometry, the configuration space's shapely regions and shapely's
predicates — none of the search code's arrays or orientation tests — so a search bug surfaces here as
an exception instead of an unsafe mission.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from planner.errors import PathCheckError

RELATIVE_TOL = 1e-9


def check_path(
    points: Sequence[np.ndarray],
    *,
    obstacles: np.ndarray,
    obstacle_tree: shapely.STRtree,
    fence: BaseGeometry | None,
    margin: float,
    blocked: np.ndarray,
    blocked_tree: shapely.STRtree,
    region: BaseGeometry | None,
) -> None:
    """Raise PathCheckError when a leg cuts an obstacle, comes closer than ``margin`` or leaves the fence.

    ``obstacles`` and ``fence`` are the caller's geometry in the local frame; ``blocked`` and ``region``
    the configuration space (inflated, merged and sealed).
    """
    if len(points) < 2:
        return
    legs = shapely.linestrings(np.stack([np.asarray(points[:-1]), np.asarray(points[1:])], axis=1))
    clearance = margin * (1.0 - RELATIVE_TOL)
    for k, leg in enumerate(legs):
        where = f"leg {k} {tuple(map(tuple, shapely.get_coordinates(leg).round(3)))}"
        near = blocked_tree.query(leg, predicate="intersects")
        if len(near) and np.any(shapely.relate_pattern(leg, blocked[near], "T********")):
            raise PathCheckError(f"internal error: {where} crosses an obstacle of the configuration space")
        if region is not None and not region.covers(leg):
            raise PathCheckError(f"internal error: {where} leaves the fence of the configuration space")
        if margin > 0.0:
            near = obstacle_tree.query(leg, predicate="dwithin", distance=clearance)
            if len(near):
                worst = float(np.min(shapely.distance(leg, obstacles[near])))
                if worst < clearance:
                    i = int(near[np.argmin(shapely.distance(leg, obstacles[near]))])
                    raise PathCheckError(
                        f"internal error: {where} comes {worst:.6f} m from obstacle {i} (margin {margin} m)"
                    )
        else:
            near = obstacle_tree.query(leg, predicate="intersects")
            if len(near) and np.any(shapely.relate_pattern(leg, obstacles[near], "T********")):
                raise PathCheckError(f"internal error: {where} crosses an obstacle")
        if fence is not None:
            if not fence.covers(leg):
                raise PathCheckError(f"internal error: {where} leaves the fence")
            if margin > 0.0 and float(leg.distance(fence.boundary)) < clearance:
                raise PathCheckError(f"internal error: {where} comes closer than {margin} m to the fence")
