"""Named scenes: every method's path is feasible and as long as the oracle's (or the hand-computed) one."""

from __future__ import annotations

import math

import pytest
from shapely.geometry import box

import planner
import planner.esovg
from tests.planner.checks import assert_feasible
from tests.planner.oracle import naive_length
from tests.planner.scenes import NARROW_GAP_CLOSED, NARROW_GAP_OPEN, SCENES, Scene

REL = 1e-9


_ORACLE: dict[str, float | None] = {}


def expected_length(scene: Scene) -> float | None:
    if scene.length is not None:
        return scene.length
    if scene.name not in _ORACLE:
        _ORACLE[scene.name] = naive_length(
            scene.start, scene.goal, scene.obstacles, scene.fence, scene.margin
        )
    return _ORACLE[scene.name]


@pytest.mark.parametrize("scene", SCENES, ids=lambda s: s.name)
@pytest.mark.parametrize("method", ["vg", "iesovg", "iesovg-rounds"])
def test_scene_shortest_and_feasible(scene: Scene, method: str, monkeypatch):
    if method == "iesovg-rounds":  # the rounds themselves, which small maps skip by default
        monkeypatch.setattr(planner.esovg, "SMALL_MAP_ENTITIES", 0)
        method = "iesovg"
    if not scene.feasible:
        with pytest.raises(planner.NoPathError, match="no collision-free path"):
            planner.plan(scene.start, scene.goal, scene.obstacles, fence=scene.fence, margin=scene.margin)
        return
    result = planner.plan(
        scene.start, scene.goal, scene.obstacles, fence=scene.fence, margin=scene.margin, method=method
    )
    assert_feasible(result, scene.start, scene.goal, scene.obstacles, scene.fence, scene.margin)
    assert result.length == pytest.approx(expected_length(scene), rel=REL)
    assert result.optimal
    assert result.method == method
    assert result.obstacles_total == len(scene.obstacles)


@pytest.mark.parametrize("scene", [s for s in SCENES if s.feasible], ids=lambda s: s.name)
def test_esovg_is_exact_or_says_so(scene: Scene):
    kw = dict(fence=scene.fence, margin=scene.margin)
    best = planner.plan(scene.start, scene.goal, scene.obstacles, method="vg", **kw).length
    try:
        result = planner.plan(scene.start, scene.goal, scene.obstacles, method="esovg", **kw)
    except planner.NoPathError as exc:
        assert "left out" in exc.reason
    else:
        assert result.length == pytest.approx(best, rel=REL)
        assert result.iterations == 1 and result.rho == 14.0


def test_narrow_gap_opens_and_closes_with_margin():
    open_ = planner.plan(NARROW_GAP_OPEN.start, NARROW_GAP_OPEN.goal, NARROW_GAP_OPEN.obstacles)
    assert len(open_.waypoints) == 2
    closed = planner.plan(
        NARROW_GAP_CLOSED.start,
        NARROW_GAP_CLOSED.goal,
        NARROW_GAP_CLOSED.obstacles,
        margin=NARROW_GAP_CLOSED.margin,
    )
    assert closed.length > 60.0  # around a 30 m high block, not through the 2 m gap
    just_open = planner.plan(
        NARROW_GAP_OPEN.start, NARROW_GAP_OPEN.goal, NARROW_GAP_OPEN.obstacles, margin=0.95
    )
    assert just_open.length == pytest.approx(40.0, rel=REL)


def test_cup_trap_goes_backwards_first():
    from tests.planner.scenes import CUP_TRAP

    result = planner.plan(CUP_TRAP.start, CUP_TRAP.goal, CUP_TRAP.obstacles)
    assert min(x for x, _ in result.waypoints) <= -10.0
    assert result.optimal and result.iterations >= 1


def test_pinch_point_is_not_a_passage():
    from tests.planner.scenes import PINCH_POINT

    result = planner.plan(PINCH_POINT.start, PINCH_POINT.goal, PINCH_POINT.obstacles)
    assert (1.0, 1.0) not in result.waypoints
    assert result.length == pytest.approx(2 + math.sqrt(2), rel=REL)


def test_large_coordinates_give_the_same_length():
    by_name = {s.name: s for s in SCENES}
    for name in ("concave obstacles", "L-shaped fence with margin", "pinch point"):
        near, far = by_name[name], by_name[f"{name} at (5e5, 4e6)"]
        a = planner.plan(near.start, near.goal, near.obstacles, fence=near.fence, margin=near.margin)
        b = planner.plan(far.start, far.goal, far.obstacles, fence=far.fence, margin=far.margin)
        assert b.length == pytest.approx(a.length, rel=REL)
        assert len(a.waypoints) == len(b.waypoints)


def test_small_map_goes_to_the_full_map_up_front(monkeypatch):
    """At most SMALL_MAP_ENTITIES regions: one full-map search, not a pruned round and then the full map."""
    walls = [box(200, -120, 260, 260), [(380, -220), (470, -60), (340, -40)], box(520, 20, 580, 100)]
    start, goal = (0.0, 0.0), (700.0, 150.0)
    vg = planner.plan(start, goal, walls, margin=5.0, method="vg")
    ies = planner.plan(start, goal, walls, margin=5.0)
    assert ies.iterations == 1 and ies.rho == 180.0 and ies.obstacles_used == 3 and ies.optimal
    assert ies.length == pytest.approx(vg.length, rel=REL) and ies.waypoints == vg.waypoints
    monkeypatch.setattr(planner.esovg, "SMALL_MAP_ENTITIES", 0)
    rounds = planner.plan(start, goal, walls, margin=5.0)
    assert rounds.iterations == 2 and rounds.length == pytest.approx(vg.length, rel=REL)
