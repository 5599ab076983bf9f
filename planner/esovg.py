r"""ESOVG's equilateral space and the IESOVG rounds, made exact and complete.

Geometry of the equilateral space S(rho) between the start Sp and the target Tp::

                          C1
                       .-'  '-.
                    .-'        '-.
      rho/2 line .-'              '-. rho/2 line
              .-'                    '-.
           Sp ) rho/2 - - - - - - - - - -( Tp     base line Sp-Tp
              '-.                    .-'
                 '-.              .-'
                    '-.        .-'
                       '-.  .-'
                          C2
                          |
                perpendicular bisector of Sp-Tp

From Sp a pair of lines opens at angle ``rho`` (each at rho/2 from the base line) towards the
perpendicular bisector; the same pair from Tp. The four lines meet the bisector at C1 and C2, at
(|SpTp| / 2) * tan(rho / 2) from the midpoint, and enclose the rhombus S = Sp C1 Tp C2.

ESOVG plans among the obstacles that touch S only. Certificate: a path that is shortest among a
subset of the obstacles and meets none of the others is feasible, hence shortest, among all of them
(the paper's test "the path lies inside S" implies this; "no leg meets an obstacle left out" is
sharper). IESOVG starts at ``rho`` and, while the certificate fails, adds the obstacles the path hit
and widens ``rho`` by ``rho_step``; at rho >= 180 degrees, when a round adds nothing, or when a later
round's subset holds more than half of the obstacles (a pruned search would cost about as much), it
plans on the full map. If a subset has no path, neither has the full map, so "no path" is final at any round.

Small maps (at most SMALL_MAP_ENTITIES blocked regions after merging) go to the full map up front.
There the rhombus can leave out only a few regions, and whenever the straight line is blocked the
first round's path tends to meet one it left out, so the rounds cost a pruned search plus the full
one. On the demo mission (7 zones, 190 corners, the straight line crossing the wall) IESOVG took
1.5x VG's time that way (2 rounds, about 10.8 ms vs 7.2 ms); up front it is VG's search. Slaloms of
a few walls with clutter (12 or more regions) still gain from the rounds (0.2-0.8x VG), so the
threshold stays low.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon

FULL_MAP_RHO = 180.0
FULL_MAP_SHARE = 0.5  # after the first round, a subset holding more than this share goes to the full map
SMALL_MAP_ENTITIES = 8  # IESOVG on a map with at most this many blocked regions plans on the full map at once

Path = list[np.ndarray]


def rhombus(start: np.ndarray, goal: np.ndarray, rho_deg: float) -> Polygon:
    """The equilateral space S(rho) with vertices Sp, C1, Tp, C2 (see the module docstring)."""
    mid = (start + goal) / 2.0
    base = goal - start
    normal = np.array([-base[1], base[0]]) / 2.0
    half = normal * math.tan(math.radians(rho_deg) / 2.0)
    return Polygon([tuple(start), tuple(mid + half), tuple(goal), tuple(mid - half)])


def _near(space: Polygon, reach: float, entities: np.ndarray, tree: shapely.STRtree) -> np.ndarray:
    """Ids of the blocked regions within ``reach`` of ``space`` (that touch it, for reach 0).

    The tree's own distance query measures every region whose box comes within reach of the space's
    box, which for a long thin rhombus is most of the map; the regions that touch the space grown by
    a polygon round the reach (its sides tangent to the circle, so it holds every point within reach)
    are few, and only those are measured.
    """
    if not reach:
        return tree.query(space, predicate="intersects")
    quad_segs = 2
    grown = space.buffer(reach / math.cos(math.pi / (4 * quad_segs)) * (1.0 + 1e-9), quad_segs=quad_segs)
    near = tree.query(grown, predicate="intersects")
    return near[shapely.dwithin(space, entities[near], reach)]


def legs_meeting(path: Sequence[np.ndarray], entities: np.ndarray, tree: shapely.STRtree) -> np.ndarray:
    """Ids of the blocked regions whose interior some leg of ``path`` meets."""
    legs = shapely.linestrings(np.stack([np.asarray(path[:-1]), np.asarray(path[1:])], axis=1))
    leg_ids, ent_ids = tree.query(legs, predicate="intersects")
    if not len(ent_ids):
        return ent_ids
    inside = shapely.relate_pattern(legs[leg_ids], entities[ent_ids], "T********")
    return np.unique(ent_ids[inside])


@dataclass(frozen=True, slots=True)
class Rounds:
    """The outcome of the ESOVG rounds: the path (None if none exists) and what the last round used.

    ``missed`` lists the left-out blocked regions an uncertified path meets.
    """

    path: Any
    mask: np.ndarray
    rho: float
    iterations: int
    certified: bool
    missed: tuple[int, ...] = ()


def iterate(
    start: np.ndarray,
    goal: np.ndarray,
    *,
    rho: float,
    rho_step: float,
    rounds: int | None,
    entities: np.ndarray,
    tree: shapely.STRtree,
    search: Callable[[np.ndarray], Any],
    meeting: Callable[[Any], np.ndarray] | None = None,
    reach: float = 0.0,
    tip: float = 0.0,
) -> Rounds:
    """Run ESOVG rounds (``rounds=1`` is plain ESOVG; ``None`` is IESOVG until certified, on the full
    map at once when the map is small).

    ``search(mask)`` plans among the blocked regions selected by the boolean ``mask``; ``meeting(path)``
    (default: ``legs_meeting``) gives the regions a path meets, and the rhombus takes the regions within
    ``reach`` of it. ``tip`` > 0 blunts the rhombus's tips: the space also holds the band round the base
    line of ``tip`` times the rhombus's half-width, so a detour near start or goal stays inside.
    """
    if meeting is None:

        def meeting(path: Path) -> np.ndarray:
            return legs_meeting(path, entities, tree)

    total = len(entities)
    mask = np.zeros(total, dtype=bool)
    searched: np.ndarray | None = None
    k = 0
    while True:
        k += 1
        if k == 1 and rounds is None and total <= SMALL_MAP_ENTITIES:
            rho = FULL_MAP_RHO
        if rho < FULL_MAP_RHO:
            space = rhombus(start, goal, rho)
            if tip > 0.0:
                half = tip * float(np.hypot(*(goal - start))) / 2.0 * math.tan(math.radians(rho) / 2.0)
                space = space.union(LineString([start, goal]).buffer(half, quad_segs=2))
            mask[_near(space, reach, entities, tree)] = True
        adds_nothing = searched is not None and np.array_equal(mask, searched)
        if rho >= FULL_MAP_RHO or adds_nothing or (k > 1 and mask.sum() > FULL_MAP_SHARE * total):
            mask = np.ones(total, dtype=bool)
            return Rounds(search(mask), mask, FULL_MAP_RHO, k, True)
        path = search(mask)
        if path is None or mask.all():
            return Rounds(path, mask, rho, k, True)
        hits = meeting(path)
        hits = hits[~mask[hits]]
        if not len(hits):
            return Rounds(path, mask, rho, k, True)
        if rounds is not None and k >= rounds:
            return Rounds(path, mask, rho, k, False, tuple(int(h) for h in hits))
        searched = mask.copy()
        mask[hits] = True
        rho = min(rho + rho_step, FULL_MAP_RHO)
