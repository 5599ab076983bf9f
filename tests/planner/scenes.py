"""Named scenes for the planner tests (in the manner of shapely's tests/common.py).

Each scene has a start, a goal, obstacles, an optional fence and margin, and either a hand-computed
``length`` (scenes the oracles cannot judge, such as pinch points) or ``None`` (use the oracles).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from shapely.geometry import MultiPolygon, Polygon, box


@dataclass(frozen=True)
class Scene:
    name: str
    start: tuple[float, float]
    goal: tuple[float, float]
    obstacles: tuple = ()
    fence: object = None
    margin: float = 0.0
    length: float | None = None
    feasible: bool = True
    tags: tuple[str, ...] = field(default=())


def square(cx, cy, half):
    return [(cx - half, cy - half), (cx + half, cy - half), (cx + half, cy + half), (cx - half, cy + half)]


def star(cx, cy, r_out, r_in, n=5, phase=0.0):
    pts = []
    for k in range(2 * n):
        r = r_out if k % 2 == 0 else r_in
        a = phase + math.pi * k / n
        pts.append((cx + r * math.cos(a), cy + r * math.sin(a)))
    return pts


def shifted(scene: Scene, dx: float, dy: float, name: str) -> Scene:
    def move(obj):
        if obj is None:
            return None
        if isinstance(obj, Polygon | MultiPolygon):
            from shapely import affinity

            return affinity.translate(obj, dx, dy)
        return [(x + dx, y + dy) for x, y in obj]

    return Scene(
        name=name,
        start=(scene.start[0] + dx, scene.start[1] + dy),
        goal=(scene.goal[0] + dx, scene.goal[1] + dy),
        obstacles=tuple(move(o) for o in scene.obstacles),
        fence=move(scene.fence),
        margin=scene.margin,
        length=scene.length,
        feasible=scene.feasible,
    )


CORRIDOR = Scene(
    "corridor",
    start=(0.0, 0.0),
    goal=(100.0, 3.0),
    obstacles=(box(10, 4, 90, 10), box(10, -10, 90, -2), box(40, -2, 42, 1.5)),
)

# two squares touching at one corner: the straight line through the touching point is not a path
PINCH_POINT = Scene(
    "pinch point",
    start=(0.5, 1.5),
    goal=(1.5, 0.5),
    obstacles=(box(0, 0, 1, 1), box(1, 1, 2, 2)),
    length=2.0 + math.sqrt(2.0),
)

# a triangle whose tip touches the middle of a square's edge (vertex-to-edge touch)
T_TOUCH = Scene(
    "tip touches an edge",
    start=(-1.0, 1.5),
    goal=(1.0, 1.5),
    obstacles=(box(-2, 0, 2, 1), [(0, 1), (0.5, 3), (-0.5, 3)]),
    length=2 * math.hypot(0.5, 1.5) + 1.0,
)

SHARED_EDGE = Scene(
    "shared edge",
    start=(-5.0, 0.5),
    goal=(5.0, 0.7),
    obstacles=(box(-2, -3, 0, 3), box(0, -2, 2, 4)),
)

# start inside a cup that opens away from the goal: the path must first go backwards
CUP_TRAP = Scene(
    "cup trap",
    start=(0.0, 0.0),
    goal=(50.0, 0.0),
    obstacles=(
        [(-10, -10), (10, -10), (10, 10), (-10, 10), (-10, 8), (8, 8), (8, -8), (-10, -8)],
        square(30, 5, 3),
        square(30, -6, 3),
    ),
)

L_FENCE = Scene(
    "L-shaped fence",
    start=(5.0, 45.0),
    goal=(45.0, 5.0),
    fence=[(0, 0), (50, 0), (50, 10), (10, 10), (10, 50), (0, 50)],
    length=math.hypot(5, 35) + math.hypot(35, 5),
)

L_FENCE_MARGIN = Scene(
    "L-shaped fence with margin",
    start=(5.0, 45.0),
    goal=(45.0, 5.0),
    fence=[(0, 0), (50, 0), (50, 10), (10, 10), (10, 50), (0, 50)],
    margin=2.0,
    obstacles=(square(4, 25, 0.5),),
)

CONCAVE = Scene(
    "concave obstacles",
    start=(0.0, 0.0),
    goal=(60.0, 10.0),
    obstacles=(
        star(15, 3, 9, 3),
        star(35, 8, 10, 4, n=6, phase=0.3),
        [(45, -5), (55, -5), (55, 15), (52, 15), (52, -2), (48, -2), (48, 15), (45, 15)],
    ),
)

OVERLAPPING = Scene(
    "overlapping obstacles",
    start=(0.0, 0.0),
    goal=(40.0, 2.0),
    obstacles=(square(15, 0, 4), square(19, 3, 4), square(22, -2, 3), star(28, 1, 6, 2.5)),
)

NARROW_GAP_OPEN = Scene(
    "narrow gap, margin 0",
    start=(0.0, 0.0),
    goal=(40.0, 0.0),
    obstacles=(box(18, 1, 22, 30), box(18, -30, 22, -1)),
    length=40.0,
)

NARROW_GAP_CLOSED = Scene(
    "narrow gap, margin above half the gap",
    start=(0.0, 0.0),
    goal=(40.0, 0.0),
    obstacles=(box(18, 1, 22, 30), box(18, -30, 22, -1)),
    margin=1.2,
)

GRAZE = Scene(
    "path along an edge and through a vertex",
    start=(0.0, 0.0),
    goal=(20.0, 0.0),
    obstacles=(box(4, 0, 6, 1), [(10, 0), (12, -2), (14, -2)]),
    length=20.0,
)

MARGIN_FIELD = Scene(
    "margin around polygons",
    start=(0.0, 0.0),
    goal=(60.0, 5.0),
    obstacles=(square(15, 1, 4), star(30, 4, 7, 3), [(40, -3), (48, 2), (44, 9)]),
    margin=1.5,
)

WALLED_IN = Scene(
    "goal walled in",
    start=(0.0, 0.0),
    goal=(30.0, 0.0),
    obstacles=(Polygon(box(25, -5, 35, 5).exterior.coords, [box(26, -4, 34, 4).exterior.coords]),),
    feasible=False,
)

GRID = tuple(box(x, y, x + 4, y + 4) for x in range(0, 40, 8) for y in range(0, 40, 8))

ALIGNED_GRID = Scene("aligned grid, diagonal", start=(-2.0, 6.0), goal=(42.0, 30.0), obstacles=GRID)

ALIGNED_GRID_MARGIN = Scene(
    "aligned grid with margin",
    start=(-3.0, -3.0),
    goal=(27.0, 27.0),
    obstacles=tuple(g for g in GRID if g.bounds[2] < 25 and g.bounds[3] < 25),
    margin=1.0,
)

START_AT_VERTEX = Scene(
    "start at a vertex, goal on an edge", start=(4.0, 4.0), goal=(30.0, 36.0), obstacles=GRID
)

POCKET = Scene(
    "inside a ring-shaped obstacle",
    start=(7.0, 7.0),
    goal=(23.0, 20.0),
    obstacles=(
        Polygon(box(0, 0, 30, 30).exterior.coords, [box(5, 5, 25, 25).exterior.coords]),
        box(12, 8, 14, 22),
    ),
)

FENCE_WITH_HOLE = Scene(
    "fence with a hole",
    start=(0.0, 0.0),
    goal=(40.0, 40.0),
    obstacles=(box(35, 20, 37, 50),),
    fence=Polygon(box(-10, -10, 60, 60).exterior.coords, [box(10, 10, 30, 30).exterior.coords]),
    margin=2.0,
)

CROSSING_FENCE = Scene(
    "obstacle across the fence edge",
    start=(0.0, 0.0),
    goal=(40.0, 0.0),
    obstacles=(box(15, -20, 20, 5),),
    fence=box(-5, -10, 45, 10),
    margin=1.0,
)

# an obstacle whose tip touches the fence: the touching point is no passage
FENCE_PINCH = Scene(
    "tip touching the fence",
    start=(5.0, 5.0),
    goal=(35.0, 5.0),
    obstacles=([(18, -5), (22, -5), (20, 10)],),
    fence=box(0, 0, 40, 10),
    feasible=False,
)

DIAMOND_WALL = Scene(
    "wall of diamonds touching tip to tip",
    start=(5.0, 5.0),
    goal=(35.0, 5.0),
    obstacles=tuple(Polygon([(20, y), (22, y + 2), (20, y + 4), (18, y + 2)]) for y in range(0, 12, 4)),
    fence=box(0, 0, 40, 12),
    feasible=False,
)

DIAMOND_WALL_GAP = replace(
    DIAMOND_WALL,
    name="wall of diamonds with a gap at the fence",
    fence=box(0, 0, 40, 12.5),
    feasible=True,
    length=2 * math.hypot(15.0, 7.0),
)

MULTI_PINCH = Scene(
    "one multipolygon whose parts touch",
    start=(0.5, 1.5),
    goal=(1.5, 0.5),
    obstacles=(MultiPolygon([box(0, 0, 1, 1), box(1, 1, 2, 2)]),),
    length=2.0 + math.sqrt(2.0),
)

FENCE_PARTS_TOUCH = Scene(
    "fence of two squares touching at a corner",
    start=(0.5, 1.5),
    goal=(1.5, 0.5),
    fence=MultiPolygon([box(0, 1, 1, 2), box(1, 0, 2, 1)]),
    feasible=False,
)

HOLE_TOUCHES_SHELL = Scene(
    "start in a hole that touches its shell",
    start=(5.0, 1.5),
    goal=(5.0, -5.0),
    obstacles=(Polygon(box(0, 0, 10, 10).exterior.coords, [[(5, 0), (6, 2), (4, 2)]]),),
    feasible=False,
)

SCENES = (
    CORRIDOR,
    PINCH_POINT,
    T_TOUCH,
    SHARED_EDGE,
    CUP_TRAP,
    L_FENCE,
    L_FENCE_MARGIN,
    CONCAVE,
    OVERLAPPING,
    NARROW_GAP_OPEN,
    NARROW_GAP_CLOSED,
    GRAZE,
    MARGIN_FIELD,
    WALLED_IN,
    ALIGNED_GRID,
    ALIGNED_GRID_MARGIN,
    START_AT_VERTEX,
    POCKET,
    FENCE_WITH_HOLE,
    CROSSING_FENCE,
    FENCE_PINCH,
    DIAMOND_WALL,
    DIAMOND_WALL_GAP,
    MULTI_PINCH,
    FENCE_PARTS_TOUCH,
    HOLE_TOUCHES_SHELL,
    shifted(CONCAVE, 5e5, 4e6, "concave obstacles at (5e5, 4e6)"),
    shifted(L_FENCE_MARGIN, 5e5, 4e6, "L-shaped fence with margin at (5e5, 4e6)"),
    shifted(PINCH_POINT, 5e5, 4e6, "pinch point at (5e5, 4e6)"),
)


def random_field(rng: np.random.Generator, n: int, *, size: float = 1000.0, r=(8.0, 25.0), overlap=False):
    """n convex polygons with 4-8 vertices and radius in ``r``, non-overlapping unless ``overlap``."""
    polys: list[Polygon] = []
    tries = 0
    while len(polys) < n and tries < 50 * n:
        tries += 1
        radius = rng.uniform(*r)
        c = rng.uniform(radius, size - radius, 2)
        k = int(rng.integers(4, 9))
        ang = np.sort(rng.uniform(0, 2 * np.pi, k))
        poly = Polygon(np.c_[c[0] + radius * np.cos(ang), c[1] + radius * np.sin(ang)]).convex_hull
        if not isinstance(poly, Polygon) or poly.area < 1.0:
            continue
        if not overlap and any(poly.distance(p) < 1.0 for p in polys):
            continue
        polys.append(poly)
    return polys
