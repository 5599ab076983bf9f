"""Exact clearance (``corner_error``): corners are arcs, lengths are exact, waypoints circumscribe the arcs.

Bounds come from outside the arc search: shapely's buffer (vertices on the margin circle, so its chords
cut inside: a lower bound, planned at margin 0) and the polygonal inflation (it circumscribes: an upper
bound, the oracle's naive all-pairs search).
"""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point, Polygon, box

import planner
import planner.arcsearch
from planner.arcs import corner_frame
from planner.clearance import ArcMap
from planner.geometry import cross
from tests.planner.checks import _polygon
from tests.planner.oracle import naive_length
from tests.planner.scenes import random_field, square, star

REL = 1e-9
ERROR = 0.01  # corner_error in metres


def assert_clear(plan, obstacles, margin, fence=None, corner_error=ERROR):
    """Every leg keeps ``margin`` from every obstacle (shapely), and no waypoint strays beyond the
    margin plus ``corner_error``; the waypoints are never shorter than the exact length."""
    pts = np.asarray(plan.waypoints)
    polys = [_polygon(o) for o in obstacles]
    for a, b in pairwise(pts):
        leg = LineString([a, b])
        for k, poly in enumerate(polys):
            assert leg.distance(poly) >= margin * (1 - 1e-9), f"leg {a}->{b} within the margin of {k}"
        if fence is not None:
            outer = _polygon(fence)
            assert outer.covers(leg) and leg.distance(outer.boundary) >= margin * (1 - 1e-9)
    for p in pts[1:-1]:
        nearest = min(Point(p).distance(poly) for poly in polys) if polys else math.inf
        if fence is not None:
            nearest = min(nearest, Point(p).distance(_polygon(fence).boundary))
        assert nearest <= margin + corner_error * (1 + 1e-9)
    polyline = float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
    assert polyline >= plan.length * (1 - 1e-12)


def lower_bound(start, goal, obstacles, margin, fence=None):
    """The shortest path around shapely-buffered obstacles (inscribed corners), planned at margin 0."""
    grown = shapely.union_all([_polygon(o).buffer(margin, quad_segs=64) for o in obstacles])
    parts = list(getattr(grown, "geoms", [grown]))
    inner = _polygon(fence).buffer(-margin, quad_segs=64) if fence is not None else None
    return planner.plan(start, goal, parts, fence=inner, method="vg").length


def test_one_box_matches_the_closed_form():
    """Round a 10 x 10 box: two tangents, two arcs and the offset edge."""
    r = 2.0
    result = planner.plan((0, 0), (30, 0), [box(10, -5, 20, 5)], margin=r, corner_error=ERROR)
    d = math.hypot(10, 5)
    arc = math.atan2(5, 10) + math.asin(r / d)
    assert result.length == pytest.approx(2 * math.sqrt(d * d - r * r) + 10 + 2 * r * arc, rel=1e-12)
    assert result.optimal
    assert_clear(result, [box(10, -5, 20, 5)], r)


@pytest.mark.parametrize("seed", range(6))
def test_random_fields_sit_between_inscribed_and_circumscribed_bounds(seed):
    rng = np.random.default_rng(seed)
    polys = list(random_field(rng, 12, size=150.0))
    start, goal = (-10.0, -10.0), (160.0, 160.0)
    margin = float(rng.uniform(0.5, 3.0))
    exact = planner.plan(start, goal, polys, margin=margin, corner_error=ERROR, method="vg")
    ies = planner.plan(start, goal, polys, margin=margin, corner_error=ERROR)
    assert ies.length == pytest.approx(exact.length, rel=REL) and ies.optimal
    low = lower_bound(start, goal, polys, margin)
    high = naive_length(start, goal, polys, None, margin)
    assert low * (1 - 1e-9) <= exact.length <= high * (1 + 1e-9)
    assert exact.length <= 1.001 * low
    assert_clear(exact, polys, margin)
    assert_clear(ies, polys, margin)


def test_concave_obstacles_and_a_fence():
    obstacles = [star(15, 3, 9, 3), star(35, 8, 10, 4, n=6, phase=0.3), square(50, 0, 4)]
    fence = [(-10, -20), (70, -20), (70, 30), (-10, 30)]
    start, goal, margin = (0.0, 0.0), (62.0, 10.0), 1.5
    result = planner.plan(start, goal, obstacles, fence=fence, margin=margin, corner_error=ERROR)
    low = lower_bound(start, goal, obstacles, margin, fence)
    high = naive_length(start, goal, obstacles, fence, margin)
    assert low * (1 - 1e-9) <= result.length <= high * (1 + 1e-9)
    assert result.length <= 1.001 * low
    assert_clear(result, obstacles, margin, fence)


def _corners_apart(gap: float, size: float = 10.0):
    """Two squares, nearest corners ``gap`` apart on the diagonal; start and goal across the gap."""
    s = gap / math.sqrt(2)
    a = box(10 - size, 10 - size, 10, 10)
    b = box(10 + s, 10 + s, 10 + s + size, 10 + s + size)
    c = 10 + s / 2
    return [a, b], (c + 10, c - 10), (c - 10, c + 10)


@pytest.mark.parametrize("margin", [0.5, 2.0])
def test_tangent_arcs_touch_and_close_the_passage(margin):
    """Corners exactly 2r apart: their arcs touch, and the touching point is no passage."""
    fence = box(-40, -40, 60, 60)
    obstacles, start, goal = _corners_apart(2 * margin * (1 + 1e-6), size=60.0)
    through = planner.plan(start, goal, obstacles, fence=fence, margin=margin, corner_error=ERROR)
    assert through.length == pytest.approx(20 * math.sqrt(2), rel=REL) and len(through.waypoints) == 2
    obstacles, start, goal = _corners_apart(2 * margin, size=60.0)
    around = planner.plan(start, goal, obstacles, margin=margin, corner_error=ERROR)
    assert around.length > through.length + 10.0 and around.optimal
    assert_clear(around, obstacles, margin)
    assert around.length >= lower_bound(start, goal, obstacles, margin) * (1 - 1e-9)
    with pytest.raises(planner.NoPathError, match="no collision-free path"):
        planner.plan(start, goal, obstacles, fence=fence, margin=margin, corner_error=ERROR)
    small, start, goal = _corners_apart(2 * margin)
    hugged = planner.plan(start, goal, small, margin=margin, corner_error=ERROR)
    assert hugged.length > 20 * math.sqrt(2) + 10.0
    assert_clear(hugged, small, margin)


def test_overlapping_arcs_are_hugged_from_outside():
    """Corners 1.5 r apart: the grown squares overlap, the path goes round both outside."""
    margin = 2.0
    obstacles, start, goal = _corners_apart(1.5 * margin)
    result = planner.plan(start, goal, obstacles, margin=margin, corner_error=ERROR)
    low = lower_bound(start, goal, obstacles, margin)
    assert low * (1 - 1e-9) <= result.length <= 1.001 * low
    assert result.length <= naive_length(start, goal, obstacles, None, margin) * (1 + 1e-9)
    assert_clear(result, obstacles, margin)


@pytest.mark.parametrize("margin", [0.1, 1.0, 3.0])
def test_corridor_exactly_twice_the_margin_is_closed(margin):
    a, b = box(0, 0, 10, 10), box(10 + 2 * margin * (1 + 1e-6), 0, 30, 10)
    start, goal = (10 + margin, -5.0), (10 + margin, 15.0)
    fence = box(0, -10, 30, 20)
    straight = planner.plan(start, goal, [a, b], margin=margin, corner_error=ERROR, fence=fence)
    assert straight.length == pytest.approx(20.0, rel=REL) and len(straight.waypoints) == 2
    for width in (2 * margin, 2 * margin * (1 - 1e-6)):
        b = box(10 + width, 0, 30, 10)
        start, goal = (10 + width / 2, -5.0), (10 + width / 2, 15.0)
        detour = planner.plan(start, goal, [a, b], margin=margin, corner_error=ERROR)
        assert detour.length > 20.0 + 2 * margin and detour.optimal
        assert_clear(detour, [a, b], margin)
        with pytest.raises(planner.NoPathError, match="no collision-free path"):
            planner.plan(start, goal, [a, b], margin=margin, corner_error=ERROR, fence=fence)


@pytest.mark.parametrize("factor", [1 - 1e-3, 1 - 1e-7])
def test_start_or_goal_closer_than_the_margin_to_a_corner_is_refused(factor):
    margin = 2.0
    corner = np.array([10.0, 10.0])
    near = tuple(corner + margin * factor * np.array([math.cos(0.7), math.sin(0.7)]))
    obstacles = [box(0, 0, 10, 10)]
    with pytest.raises(planner.NoPathError, match=r"^start .* is inside obstacle 0 \(after 2.0 m margin\)$"):
        planner.plan(near, (30, 30), obstacles, margin=margin, corner_error=ERROR)
    with pytest.raises(planner.NoPathError, match=r"^goal .* is inside obstacle 0 \(after 2.0 m margin\)$"):
        planner.plan((30, 30), near, obstacles, margin=margin, corner_error=ERROR)
    away = tuple(corner + margin * (2 - factor) * np.array([math.cos(0.7), math.sin(0.7)]))
    assert planner.plan(away, (30, 30), obstacles, margin=margin, corner_error=ERROR).optimal


def test_corner_error_sets_the_number_of_waypoints():
    """Each arc takes ceil(turn / step) vertices, step = 2 acos(r / (r + corner_error))."""
    r, obstacle = 2.0, box(10, -5, 20, 5)
    d = math.hypot(10, 5)
    turn = math.atan2(5, 10) + math.asin(r / d)
    counts = []
    for corner_error in (0.001, 0.01, 0.1, 1.0):
        result = planner.plan((0, 0), (30, 0), [obstacle], margin=r, corner_error=corner_error)
        assert_clear(result, [obstacle], r, corner_error=corner_error)
        step = min(math.pi / 2, 2 * math.acos(r / (r + corner_error)))
        assert len(result.waypoints) == 2 + 2 * math.ceil(turn / step)
        counts.append(len(result.waypoints))
    assert counts == sorted(counts, reverse=True) and counts[0] > counts[-1] == 4


@pytest.mark.parametrize("corner_error", [0.1, 0.5])
def test_chains_are_refined_where_another_obstacle_is_just_beyond_the_arc(corner_error):
    """A spike's tip sits corner_error / 100 beyond the arc's margin: the chain must not bulge into it."""
    r = 2.0
    tip = np.array([10.0, 10.0]) + (2 * r + corner_error / 100) * np.array([1, 1]) / math.sqrt(2)
    spike = Polygon([tip, tip + np.array([3.0, 1.0]), tip + np.array([1.0, 3.0])])
    obstacles = [box(0, 0, 10, 10), spike]
    result = planner.plan((18, 2), (2, 18), obstacles, margin=r, corner_error=corner_error)
    assert_clear(result, obstacles, r, corner_error=corner_error)
    plain = planner.plan((18, 2), (2, 18), obstacles[:1], margin=r, corner_error=corner_error)
    assert result.length == pytest.approx(plain.length, rel=REL)
    assert len(result.waypoints) > len(plain.waypoints)


def test_margin_zero_ignores_corner_error():
    polys = list(random_field(np.random.default_rng(3), 10, size=100.0))
    a = planner.plan((-5, -5), (105, 105), polys)
    b = planner.plan((-5, -5), (105, 105), polys, corner_error=0.1)
    assert a == b


def test_prepared_map_answers_repeated_queries_alike():
    rng = np.random.default_rng(11)
    polys = list(random_field(rng, 25, size=200.0))
    space = planner.ConfigurationSpace(polys, margin=2.0, corner_error=ERROR)
    queries = [
        ((-10.0, -10.0), (210.0, 210.0)),
        ((-10.0, 210.0), (210.0, -10.0)),
        ((100.0, -15.0), (100.0, 215.0)),
    ]
    first = [space.plan(s, g) for s, g in queries]
    again = [space.plan(s, g) for s, g in reversed(queries)][::-1]
    assert first == again
    fresh = [planner.plan(s, g, polys, margin=2.0, corner_error=ERROR) for s, g in queries]
    assert [p.length for p in fresh] == pytest.approx([p.length for p in first], rel=REL)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, "x"])
def test_bad_corner_error_is_refused(bad):
    with pytest.raises(planner.InvalidOptionError, match="corner_error"):
        planner.plan((0, 0), (1, 1), [], margin=1.0, corner_error=bad)


def test_fence_corridor_closes_at_twice_the_margin():
    margin = 1.0

    def rooms(width):
        half = width / 2
        return [(0, -20), (20, -20), (20, -half), (40, -half), (40, -20), (60, -20),
                (60, 20), (40, 20), (40, half), (20, half), (20, 20), (0, 20)]  # fmt: skip

    result = planner.plan(
        (10, 0), (50, 0), [], fence=rooms(2 * margin * (1 + 1e-6)), margin=margin, corner_error=ERROR
    )
    assert result.length == pytest.approx(40.0, rel=REL)
    with pytest.raises(planner.NoPathError):
        planner.plan(
            (10, 0), (50, 0), [], fence=rooms(2 * margin * (1 - 1e-6)), margin=margin, corner_error=ERROR
        )


def test_no_obstacles_is_the_straight_line():
    result = planner.plan((0, 0), (30, 40), [], margin=2.0, corner_error=ERROR)
    assert result.waypoints == ((0.0, 0.0), (30.0, 40.0)) and result.length == 50.0 and result.optimal
    fenced = planner.plan((5, 5), (25, 35), [], fence=box(0, 0, 30, 40), margin=2.0, corner_error=ERROR)
    assert fenced.length == pytest.approx(math.hypot(20, 30), rel=REL)


@pytest.mark.parametrize("seed", range(2))
def test_free_parts_of_every_arc_keep_the_margin(seed):
    """Every point of a corner's free arc parts (whole arcs of lone corners, cut arcs of crowded
    ones) lies at least the margin from every obstacle, measured by shapely."""
    rng = np.random.default_rng(seed)
    polys = list(random_field(rng, 40, size=200.0))
    margin = 4.0
    arcs = ArcMap(np.asarray(polys, dtype=object), None, margin, 1e-9)
    scene = arcs.scene
    free = arcs.intervals(np.ones(len(scene.entities) + 1, dtype=bool))
    n_in, _, phi = corner_frame(scene.vertex, scene.prev, scene.next)
    union = shapely.union_all([_polygon(p) for p in polys])
    whole = 0
    for v in scene.nodes:
        parts = free(int(v))
        whole += parts.shape == (1, 2) and parts[0, 0] == 0.0 and parts[0, 1] == phi[v]
        theta_in = math.atan2(n_in[v, 1], n_in[v, 0])
        for lo, hi in parts:
            theta = theta_in - np.linspace(lo, hi, 9)
            pts = scene.vertex[v] + margin * np.column_stack([np.cos(theta), np.sin(theta)])
            assert np.all(shapely.distance(shapely.points(pts), union) >= margin * (1 - 1e-9) - 1e-9)
    assert 0 < whole < len(scene.nodes)


@pytest.mark.parametrize("seed", range(4))
def test_sorting_targets_by_sense_before_the_tangents_changes_no_plan(seed, monkeypatch):
    """The corners a tangent cannot meet in a sense are dropped before any tangent is computed (for
    states facing more than ARRIVING_AFTER corners); doing so for every state or for none gives the
    same plan."""
    rng = np.random.default_rng(40 + seed)
    polys = list(random_field(rng, 24, size=150.0))
    start, goal, margin = (-10.0, -10.0), (160.0, 160.0), float(rng.uniform(1.0, 6.0))
    plans = []
    for after in (0, 10**9):
        monkeypatch.setattr(planner.arcsearch, "ARRIVING_AFTER", after)
        plans.append(planner.plan(start, goal, polys, margin=margin, corner_error=ERROR, method="vg"))
    assert plans[0] == plans[1]


@pytest.mark.parametrize("seed", range(3))
def test_the_search_sorts_chunks_and_takes_whole_arcs_as_intervals_would(seed, monkeypatch):
    """The search sorts a corner's chunks itself on small maps (numpy does beyond SORT_UPTO) and takes
    a lone corner's arc as free whole without asking ``intervals``: either way, the same plan."""
    rng = np.random.default_rng(60 + seed)
    polys = list(random_field(rng, 30, size=200.0))
    start, goal, margin = (-10.0, -10.0), (210.0, 210.0), float(rng.uniform(1.0, 6.0))
    arcs = ArcMap(np.asarray(polys, dtype=object), None, margin, 1e-9)
    nodes = arcs.scene.nodes
    free = arcs.intervals(np.ones(len(arcs.scene.entities) + 1, dtype=bool))
    _, _, phi = corner_frame(arcs.scene.vertex, arcs.scene.prev, arcs.scene.next)
    whole = arcs.whole(nodes)
    assert whole.any() and not whole.all()
    for v in nodes[whole]:
        assert free(int(v)).tolist() == [[0.0, phi[v]]]
    plans = []
    for upto, asked in ((10**9, False), (0, True)):
        monkeypatch.setattr(planner.arcsearch, "SORT_UPTO", upto)
        if asked:
            monkeypatch.setattr(ArcMap, "whole", lambda self, vertices: np.zeros(len(vertices), dtype=bool))
        plans.append(planner.plan(start, goal, polys, margin=margin, corner_error=ERROR, method="vg"))
    assert plans[0] == plans[1]


def tangents(
    cu: np.ndarray, ru: float, cv: np.ndarray, rv: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Directed common tangents from the circle (cu, ru) to each circle (cv[k], rv[k]): the test's own
    formula, in numpy, beside the arc search's compiled one.

    Radii are signed: +r for travel with the ring (clockwise), -r against it, 0 for a point. The
    tangent point on a circle is ``c + radius * left(d)``. Returns ``ok`` (the tangent exists), the
    unit direction ``d``, the length and both tangent points.
    """
    dx, dy = cv[:, 0] - cu[0], cv[:, 1] - cu[1]
    w = rv - ru
    dd = dx * dx + dy * dy
    l2 = dd - w * w
    ok = (l2 > 0.0) & (dd > 0.0)
    length = np.sqrt(np.where(ok, l2, 0.0))
    safe = np.where(ok, dd, 1.0)
    ux = (length * dx - w * dy) / safe
    uy = (length * dy + w * dx) / safe
    left = np.column_stack([-uy, ux])
    tu = cu + ru * left if np.ndim(ru) == 0 else cu + ru[:, None] * left
    tv = cv + rv[:, None] * left
    return ok, np.column_stack([ux, uy]), length, tu, tv


def progress(normal: np.ndarray, n_in: np.ndarray, n_out: np.ndarray, sense: np.ndarray) -> np.ndarray:
    """The progress (radians, see ``planner.arcs``) of each unit ``normal`` on its arc: the test's own."""
    cw = np.arctan2(cross(normal, n_in), np.einsum("ij,ij->i", normal, n_in))
    ccw = np.arctan2(cross(n_out, normal), np.einsum("ij,ij->i", n_out, normal))
    return np.where(sense > 0, cw, ccw)


@pytest.mark.parametrize("seed", range(3))
def test_arriving_keeps_every_corner_a_tangent_meets_on_its_arc(seed):
    """``arriving`` only drops (corner, sense) pairs whose every common tangent from the source misses
    the corner's arc: checked against the tangents themselves, from a point and from arcs either way."""
    rng = np.random.default_rng(seed)
    polys = list(random_field(rng, 30, size=100.0))
    ring = np.concatenate([np.asarray(p.exterior.coords)[:-1] for p in polys])
    prev = np.concatenate([np.roll(np.asarray(p.exterior.coords)[:-1], 1, axis=0) for p in polys])
    nxt = np.concatenate([np.roll(np.asarray(p.exterior.coords)[:-1], -1, axis=0) for p in polys])
    n_in, n_out, phi = corner_frame(ring, prev, nxt)
    theta_in, theta_out = np.arctan2(n_in[:, 1], n_in[:, 0]), np.arctan2(n_out[:, 1], n_out[:, 0])
    r = float(rng.uniform(0.5, 6.0))
    dropped = 0
    for centre in rng.uniform(-10.0, 110.0, (6, 2)):
        masks = planner.arcsearch.arriving(centre, ring, theta_in, theta_out, phi, r)
        for source in (0.0, r, -r):
            for sv, mask in zip((1.0, -1.0), masks, strict=True):
                ok, d, _, _, _ = tangents(centre, source, ring, np.full(len(ring), sv * r))
                nv = sv * np.column_stack([-d[:, 1], d[:, 0]])
                pv = progress(nv, n_in, n_out, np.full(len(ring), sv))
                meets = ok & (pv >= -1e-9) & (pv <= phi + 1e-9)
                assert not np.any(meets & ~mask)
                dropped += int(np.sum(~mask))
    assert dropped > 0
