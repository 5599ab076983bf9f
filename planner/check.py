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
    the configuration space (inflated, merged and sealed). All legs are tested at once (one tree query
    per test); the error names the first failing leg and, for it, the first failing test.
    """
    if len(points) < 2:
        return
    legs = shapely.linestrings(np.stack([np.asarray(points[:-1]), np.asarray(points[1:])], axis=1))
    clearance = margin * (1.0 - RELATIVE_TOL)
    tests = [
        (_crossing(legs, blocked, blocked_tree), "crosses an obstacle of the configuration space"),
        (_outside(legs, region), "leaves the fence of the configuration space"),
    ]
    near, distance = _nearest(legs, obstacles, obstacle_tree, clearance) if margin > 0.0 else (None, None)
    if near is not None:
        tests.append((near >= 0, ""))
    else:
        tests.append((_crossing(legs, obstacles, obstacle_tree), "crosses an obstacle"))
    if fence is not None:
        tests.append((_outside(legs, fence), "leaves the fence"))
        if margin > 0.0:
            close = shapely.distance(legs, fence.boundary) < clearance
            tests.append((close, f"comes closer than {margin} m to the fence"))
    failed = np.logical_or.reduce([bad for bad, _ in tests])
    if not failed.any():
        return
    k = int(np.flatnonzero(failed)[0])
    where = f"leg {k} {tuple(map(tuple, shapely.get_coordinates(legs[k]).round(3)))}"
    what = next(what for bad, what in tests if bad[k])
    if not what:  # the margin test: its message names the obstacle and the distance
        assert near is not None and distance is not None
        what = f"comes {distance[k]:.6f} m from obstacle {int(near[k])} (margin {margin} m)"
    raise PathCheckError(f"internal error: {where} {what}")


def _crossing(legs: np.ndarray, regions: np.ndarray, tree: shapely.STRtree) -> np.ndarray:
    """Per leg: whether it meets the interior of one of ``regions``."""
    out = np.zeros(len(legs), dtype=bool)
    leg_ids, region_ids = tree.query(legs, predicate="intersects")
    if len(leg_ids):
        inside = shapely.relate_pattern(legs[leg_ids], regions[region_ids], "T********")
        out[leg_ids[inside]] = True
    return out


def _outside(legs: np.ndarray, region: BaseGeometry | None) -> np.ndarray:
    """Per leg: whether it leaves ``region`` (never, without one)."""
    if region is None:
        return np.zeros(len(legs), dtype=bool)
    return ~shapely.covers(region, legs)


def _nearest(
    legs: np.ndarray, obstacles: np.ndarray, tree: shapely.STRtree, clearance: float
) -> tuple[np.ndarray, np.ndarray]:
    """Per leg: the nearest obstacle closer than ``clearance`` (-1 for none) and its distance."""
    near = np.full(len(legs), -1)
    distance = np.full(len(legs), np.inf)
    leg_ids, obstacle_ids = tree.query(legs, predicate="dwithin", distance=clearance)
    if len(leg_ids):
        d = shapely.distance(legs[leg_ids], obstacles[obstacle_ids])
        close = d < clearance
        # the nearest per leg: the pairs in decreasing distance, so the last write is the least
        order = np.argsort(-d[close], kind="stable")
        ids, obs, dist = leg_ids[close][order], obstacle_ids[close][order], d[close][order]
        near[ids], distance[ids] = obs, dist
    return near, distance
