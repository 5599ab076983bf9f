"""Prepared maps keep settled visibility across queries, and it never changes an answer."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import planner
import planner.arcsearch
import planner.esovg
import planner.memo
from tests.planner.scenes import random_field


def _queries(rng, count, size):
    return [tuple(map(tuple, rng.uniform(-0.05 * size, 1.05 * size, (2, 2)))) for _ in range(count)]


@pytest.mark.parametrize("clearance", [{}, {"margin": 2.0, "corner_error": 0.05}], ids=["polygons", "arcs"])
@pytest.mark.parametrize("rounds", [True, False])
def test_a_prepared_map_answers_as_fresh_maps_do(rounds, clearance, monkeypatch):
    if rounds:  # the ESOVG rounds search subsets: the memo must keep subset answers apart
        monkeypatch.setattr(planner.esovg, "SMALL_MAP_ENTITIES", 0)
    rng = np.random.default_rng(5)
    polys = list(random_field(rng, 40, size=300.0, r=(5.0, 20.0)))
    space = planner.ConfigurationSpace(polys, **clearance)
    for start, goal in _queries(rng, 12, 300.0) * 2:
        try:
            fresh = planner.plan(start, goal, polys, **clearance)
        except planner.NoPathError as exc:
            with pytest.raises(planner.NoPathError, match="inside obstacle"):
                space.plan(start, goal)
            assert "inside obstacle" in exc.reason
            continue
        assert space.plan(start, goal) == fresh
        assert space.plan(start, goal, method="vg").length == pytest.approx(fresh.length, rel=1e-9)
    assert space._memo._rows  # it did keep something


def test_knows_rows_is_knows_for_each_row():
    polys = list(random_field(np.random.default_rng(3), 20, size=200.0))
    space = planner.ConfigurationSpace(polys, margin=2.0, corner_error=0.05)
    rows = planner.arcsearch.arc_keys(space._scene.nodes)
    mask = np.ones(len(space._scene.entities) + 1, dtype=bool)
    assert not space._memo.view(mask).knows_rows(rows).any()
    space.plan((-5.0, -5.0), (205.0, 205.0))
    view = space._memo.view(mask)
    known = view.knows_rows(rows)
    assert known.tolist() == [view.knows(int(r)) for r in rows] and known.any() and not known.all()


def test_the_memo_pickles_empty():
    polys = list(random_field(np.random.default_rng(2), 10, size=100.0))
    space = planner.ConfigurationSpace(polys)
    space.plan((-5.0, -5.0), (105.0, 105.0))
    assert space._memo._rows
    copy = pickle.loads(pickle.dumps(space._memo))
    assert not copy._rows and np.array_equal(copy._nodes, space._memo._nodes)


def _kept_rows(space):
    return [row for row in space._memo._neighbours.values() if row is not None]


@pytest.mark.parametrize("overlap", [False, True], ids=["apart", "merged"])
def test_kept_neighbours_answer_as_fresh_maps_do(overlap, monkeypatch):
    # a corner settled a second time is learned fully; the third and later searches settle it from that list
    monkeypatch.setattr(planner.esovg, "SMALL_MAP_ENTITIES", 0)
    rng = np.random.default_rng(11 + overlap)
    polys = list(random_field(rng, 60, size=400.0, r=(5.0, 25.0), overlap=overlap))
    space = planner.ConfigurationSpace(polys)
    queries = _queries(rng, 12, 400.0)
    fresh = {}
    for start, goal in queries:
        try:
            fresh[start, goal] = planner.plan(start, goal, polys)
        except planner.NoPathError:
            continue
    assert len(fresh) >= 4
    for _ in range(3):
        for (start, goal), expected in fresh.items():
            assert space.plan(start, goal) == expected
            assert space.plan(start, goal, method="vg").length == pytest.approx(expected.length, rel=1e-9)
    rows = _kept_rows(space)
    assert rows and sum(len(row.ids) for row in rows) > 0


def test_kept_neighbours_stay_within_their_bound(monkeypatch):
    monkeypatch.setattr(planner.memo, "MAX_NEIGHBOURS", 150)  # unbounded, this map keeps 279
    rng = np.random.default_rng(3)
    polys = list(random_field(rng, 40, size=300.0))
    space = planner.ConfigurationSpace(polys)
    start, goal = (-5.0, -5.0), (305.0, 305.0)
    expected = planner.plan(start, goal, polys)
    for _ in range(4):
        assert space.plan(start, goal) == expected
    memo = space._memo
    kept = len(memo._neighbours) + sum(len(row.ids) for row in _kept_rows(space))
    assert kept <= memo._neighbour_entries == 150  # the count reaches the bound once a list does not fit
    assert _kept_rows(space)  # some were kept before the bound was reached
