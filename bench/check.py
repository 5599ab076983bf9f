"""Independent feasibility check of a returned path against a field, with shapely only.

A leg may graze an obstacle (run through a vertex or along an edge) but not enter it: each obstacle is
shrunk by `TOLERANCE_M` and no leg may intersect the shrunk polygon.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
import shapely

from bench.fields import Field, Point

TOLERANCE_M = 1e-6
LENGTH_RTOL = 1e-6


class FieldIndex:
    """The field's obstacles shrunk by the tolerance, in an STRtree, for repeated leg checks."""

    def __init__(self, field: Field) -> None:
        shapes = [shapely.Polygon(ring) for ring in field.obstacles]
        self.cores = shapely.buffer(shapes, -TOLERANCE_M, join_style="mitre")
        self.tree = shapely.STRtree(self.cores)

    def blocked_legs(self, waypoints: Sequence[Point]) -> list[tuple[int, int]]:
        """(leg index, obstacle index) for every leg that enters an obstacle."""
        if len(waypoints) < 2:
            return []
        legs = shapely.linestrings([[a, b] for a, b in itertools.pairwise(waypoints)])
        pairs = self.tree.query(legs, predicate="intersects")
        return [(int(i), int(j)) for i, j in np.asarray(pairs).T]

    def feasible(self, waypoints: Sequence[Point], start: Point, goal: Point) -> bool:
        """The path runs from start to goal and no leg enters an obstacle."""
        return endpoints_match(waypoints, start, goal) and not self.blocked_legs(waypoints)


def same_length(a: float, b: float, rtol: float = LENGTH_RTOL) -> bool:
    return math.isclose(a, b, rel_tol=rtol, abs_tol=rtol)


def endpoints_match(waypoints: Sequence[Point], start: Point, goal: Point) -> bool:
    return (
        len(waypoints) >= 1
        and math.dist(waypoints[0], start) <= TOLERANCE_M
        and math.dist(waypoints[-1], goal) <= TOLERANCE_M
    )
