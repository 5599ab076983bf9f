"""Seeded obstacle fields shared by every benchmark.

Three families, each fully determined by its arguments and seed:

- `random_field`: the paper's fields. N convex polygons (4-8 vertices on a circle of radius 8-25 m),
  non-overlapping, inside a 1 km square with start and goal in opposite corners kept clear. For N >= 1000
  the square grows so the density stays that of the paper's densest table (200 obstacles per km^2).
  These are easy: the optimum is within a fraction of a percent of the straight line.
- `slalom_field`: long walls with gaps alternating high and low, plus clutter between them. The optimum
  zig-zags through the gaps at about twice the straight line, so every rhombus must widen or fall back.
- `clutter_field`: dense clutter (about a third of the area covered) with random start/goal pairs.

Polygons are open rings, counter-clockwise, in metres. Obstacles never touch: every pair keeps at least
`MIN_GAP_M`, so a collision-free path always exists between free points.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import shapely

Point = tuple[float, float]
Ring = tuple[Point, ...]

PAPER_SIDE_M = 1000.0
PAPER_DENSITY_PER_KM2 = 200.0
RADIUS_M = (8.0, 25.0)
VERTICES = (4, 8)
MIN_GAP_M = 1.0
CLEAR_M = 25.0


@dataclass(frozen=True, slots=True)
class Field:
    """One obstacle map and the queries asked on it (the first query is `start`, `goal`)."""

    name: str
    obstacles: tuple[Ring, ...]
    queries: tuple[tuple[Point, Point], ...]
    bounds: tuple[float, float, float, float]

    @property
    def start(self) -> Point:
        return self.queries[0][0]

    @property
    def goal(self) -> Point:
        return self.queries[0][1]

    @property
    def n(self) -> int:
        return len(self.obstacles)

    @property
    def vertices(self) -> int:
        return sum(len(ring) for ring in self.obstacles)


def paper_side_m(n: int) -> float:
    """Side of the square for N paper obstacles: 1 km below N = 1000, then the N = 200 density."""
    if n < 1000:
        return PAPER_SIDE_M
    return PAPER_SIDE_M * math.sqrt(n / PAPER_DENSITY_PER_KM2)


def convex_polygon(rng: np.random.Generator, centre: Point, radius: float) -> Ring:
    """A convex polygon with 4-8 vertices on a circle: evenly spaced angles, jittered, randomly turned."""
    k = int(rng.integers(VERTICES[0], VERTICES[1] + 1))
    step = 2.0 * math.pi / k
    angles = rng.uniform(0.0, 2.0 * math.pi) + step * (np.arange(k) + rng.uniform(-0.3, 0.3, k))
    cx, cy = centre
    return tuple((cx + radius * math.cos(a), cy + radius * math.sin(a)) for a in angles)


class _Placer:
    """Rejection placement keeping every pair of polygons at least MIN_GAP_M apart (exact test).

    A polygon is filed in every grid cell its bounding box overlaps, so any polygon within MIN_GAP_M of
    a candidate shares a cell with the candidate's grown bounding box.
    """

    def __init__(self, cell_m: float) -> None:
        self.cell = cell_m
        self.grid: dict[tuple[int, int], list[int]] = {}
        self.shapes: list[shapely.Polygon] = []

    def _cells(self, bounds: tuple[float, float, float, float], grow: float) -> Iterator[tuple[int, int]]:
        c = self.cell
        x0, y0, x1, y1 = bounds
        for i in range(math.floor((x0 - grow) / c), math.floor((x1 + grow) / c) + 1):
            for j in range(math.floor((y0 - grow) / c), math.floor((y1 + grow) / c) + 1):
                yield i, j

    def fits(self, shape: shapely.Polygon) -> bool:
        seen: set[int] = set()
        for cell in self._cells(shape.bounds, MIN_GAP_M):
            for k in self.grid.get(cell, ()):
                if k in seen:
                    continue
                seen.add(k)
                if shape.distance(self.shapes[k]) < MIN_GAP_M:
                    return False
        return True

    def add(self, shape: shapely.Polygon) -> None:
        k = len(self.shapes)
        self.shapes.append(shape)
        for cell in self._cells(shape.bounds, 0.0):
            self.grid.setdefault(cell, []).append(k)


def _scatter(
    rng: np.random.Generator,
    n: int,
    box: tuple[float, float, float, float],
    placer: _Placer,
    keep_clear: tuple[Point, ...] = (),
    radius_m: tuple[float, float] = RADIUS_M,
) -> list[Ring]:
    """Place n random convex polygons inside box without overlaps; raise if the box is too full."""
    x0, y0, x1, y1 = box
    rings: list[Ring] = []
    attempts = 0
    while len(rings) < n:
        attempts += 1
        if attempts > 2000 + 400 * n:
            raise ValueError(f"could place only {len(rings)} of {n} obstacles in {box}")
        radius = float(rng.uniform(*radius_m))
        centre = (float(rng.uniform(x0 + radius, x1 - radius)), float(rng.uniform(y0 + radius, y1 - radius)))
        if any(math.dist(centre, p) < radius + CLEAR_M for p in keep_clear):
            continue
        ring = convex_polygon(rng, centre, radius)
        shape = shapely.Polygon(ring)
        if placer.fits(shape):
            placer.add(shape)
            rings.append(ring)
    return rings


def random_field(n: int, seed: int = 0) -> Field:
    """The paper's field: n obstacles in a square, start and goal in opposite corners."""
    side = paper_side_m(n)
    rng = np.random.default_rng([n, seed])
    start, goal = (0.0, 0.0), (side, side)
    rings = _scatter(rng, n, (0.0, 0.0, side, side), _Placer(2.0 * RADIUS_M[1]), keep_clear=(start, goal))
    return Field(f"random N={n} seed={seed}", tuple(rings), ((start, goal),), (0.0, 0.0, side, side))


def _rectangle(x0: float, y0: float, x1: float, y1: float) -> Ring:
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def slalom_field(walls: int = 8, clutter: int = 100, seed: int = 0, side_m: float = 1000.0) -> Field:
    """Walls across the square with one gap each, alternately high and low, plus clutter between them.

    Each wall reaches far beyond the square (going round its end costs more than the slalom), so the
    path must thread the gaps; the gap offset is chosen so the optimum is about twice the straight line.
    """
    rng = np.random.default_rng([walls, clutter, seed, 7])
    mid = side_m / 2.0
    dx = side_m / (walls + 1)
    half_offset = min(1.1 * dx, 0.45 * side_m - 40.0)
    thickness, gap, reach = 4.0, 30.0, 3.0 * side_m
    placer = _Placer(2.0 * RADIUS_M[1])
    rings: list[Ring] = []
    for i in range(walls):
        x = dx * (i + 1)
        centre_y = mid + half_offset if i % 2 == 0 else mid - half_offset
        pieces = (
            _rectangle(x - thickness / 2, -reach, x + thickness / 2, centre_y - gap / 2),
            _rectangle(x - thickness / 2, centre_y + gap / 2, x + thickness / 2, side_m + reach),
        )
        for ring in pieces:
            placer.add(shapely.Polygon(ring))
            rings.append(ring)
    start, goal = (0.0, mid), (side_m, mid)
    rings += _scatter(
        rng, clutter, (0.0, 0.0, side_m, side_m), placer, keep_clear=(start, goal), radius_m=(5.0, 15.0)
    )
    name = f"slalom walls={walls} clutter={clutter} seed={seed}"
    return Field(name, tuple(rings), ((start, goal),), (0.0, -reach, side_m, side_m + reach))


def clutter_field(n: int = 200, pairs: int = 10, seed: int = 0, coverage: float = 0.33) -> Field:
    """Dense clutter (about `coverage` of the square) and `pairs` random free start/goal pairs."""
    mean_area = 2.4 * (RADIUS_M[1] ** 3 - RADIUS_M[0] ** 3) / (3.0 * (RADIUS_M[1] - RADIUS_M[0]))
    side = math.sqrt(n * mean_area / coverage)
    rng = np.random.default_rng([n, pairs, seed, 11])
    placer = _Placer(2.0 * RADIUS_M[1])
    rings = _scatter(rng, n, (0.0, 0.0, side, side), placer)
    tree = shapely.STRtree(placer.shapes)
    queries: list[tuple[Point, Point]] = []
    while len(queries) < pairs:
        a, b = (tuple(float(v) for v in rng.uniform(0.0, side, 2)) for _ in range(2))
        if math.dist(a, b) < side / 2.0:
            continue
        near = tree.query(shapely.points([a, b]), predicate="dwithin", distance=2.0 * MIN_GAP_M)
        if near.size == 0:
            queries.append((a, b))
    return Field(f"clutter N={n} seed={seed}", tuple(rings), tuple(queries), (0.0, 0.0, side, side))
