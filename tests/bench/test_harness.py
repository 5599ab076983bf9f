"""The benchmark machinery: leg checks, the skip rule, rendering, and a tiny end-to-end run.

Nothing here asserts a time: timings only have to exist and be rendered. The peers pin numpy < 2, so
they live in the bench venv: the tests marked `peers` run there (`make bench-test`); in the test venv
the tiny run races stand-ins under the peers' names (tests/planner's independent all-pairs oracle),
so everything but the peer adapters runs end to end.
"""

import functools
import gc
import json
import xml.etree.ElementTree as ET

import pytest
from shapely.geometry import Polygon

import bench.paper
import bench.peers
import planner
from bench.check import FieldIndex, same_length
from bench.fields import Field, random_field
from bench.peers import NoPath, Solver, extremitypathfinder_solver, path_length
from bench.report import chart_svg, replace_readme_section, table
from bench.summary import slope
from bench.timing import Group, Growth, alternate
from tests.planner.oracle import naive_path

SQUARE = Field(
    "one square",
    (((0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)),),
    (((-5.0, 5.0), (15.0, 5.0)),),
    (-5.0, 0.0, 15.0, 10.0),
)


def test_leg_through_an_obstacle_is_blocked_but_grazing_is_not():
    index = FieldIndex(SQUARE)
    assert index.blocked_legs([(-5.0, 5.0), (15.0, 5.0)]) == [(0, 0)]
    assert index.blocked_legs([(-5.0, 5.0), (0.0, 10.0), (10.0, 10.0), (15.0, 5.0)]) == []
    assert index.blocked_legs([(-5.0, 0.0), (15.0, 0.0)]) == []
    start, goal = SQUARE.queries[0]
    assert index.feasible([start, (0.0, 10.0), (10.0, 10.0), goal], start, goal)
    assert not index.feasible([start, goal], start, goal)
    assert not index.feasible([start, (0.0, 10.0), (10.0, 10.0)], start, goal)


@pytest.mark.peers
def test_extremitypathfinder_adapter_goes_round_the_square():
    waypoints, length = extremitypathfinder_solver().prepare(SQUARE)(*SQUARE.queries[0])
    expected = 2 * (5.0**2 + 5.0**2) ** 0.5 + 10.0
    assert same_length(length, expected)
    assert same_length(path_length(waypoints), expected)


def test_growth_skips_a_size_predicted_past_the_limit():
    growth = Growth(limit_s=10.0, runs=5, total_s=20.0)
    assert growth.skip_reason("peer", 100) is None
    growth.record("peer", 100, 1.0)
    growth.record("peer", 200, 4.0)
    assert growth.predict("peer", 400) == pytest.approx(16.0)
    assert "one run predicted" in growth.skip_reason("peer", 400)
    assert "5 runs predicted" in growth.skip_reason("peer", 250)
    assert growth.skip_reason("peer", 200) is None
    assert growth.stop_reason(3.0) is None
    assert growth.stop_reason(5.0).startswith("1 run only")
    assert growth.stop_reason(11.0).endswith("not repeated")


@pytest.fixture
def frozen_heap():
    """The objects the test process holds so far, out of the collector's sight while a test runs.

    `bench.timing.timed` collects before every run; in the test process that walks everything the suite
    holds (prepared maps, hypothesis' state) about forty times. Frozen objects are skipped by
    `gc.collect`, so the calls run exactly as written, on the heap a bench process would have.
    """
    gc.collect()
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


@pytest.mark.usefixtures("frozen_heap")
def test_alternate_keeps_expected_errors_as_answers_and_skips_slow_sizes():
    def refuse():
        raise KeyError("no")

    groups = [Group(3, {"ok": lambda: 1, "refuses": refuse}), Group(4, {"ok": lambda: 2})]
    small, other = alternate(groups, runs=3, growth=Growth(), expected=(KeyError,))
    assert small["ok"].result == 1 and len(small["ok"].seconds) >= 3
    assert isinstance(small["refuses"].result, KeyError)
    assert other["ok"].result == 2
    growth = Growth(limit_s=10.0)
    growth.record("ok", 1, 1.0)
    growth.record("ok", 2, 4.0)
    [large] = alternate([Group(100, {"ok": lambda: 3})], runs=3, growth=growth)
    assert large["ok"].seconds == [] and large["ok"].note.startswith("skipped")


@pytest.mark.usefixtures("frozen_heap")
def test_sizes_predict_only_within_their_series():
    """A slow denser field (its own series) does not get the next size at the usual density skipped."""
    growth = Growth(limit_s=10.0)
    growth.record("ok (dense)", 1, 1.0)
    growth.record("ok (dense)", 2, 8.0)
    [usual] = alternate([Group(100, {"ok": lambda: 3}, series="usual")], runs=1, growth=growth)
    assert usual["ok"].note is None and usual["ok"].result == 3
    [dense] = alternate([Group(100, {"ok": lambda: 3}, series="dense")], runs=1, growth=growth)
    assert dense["ok"].seconds == [] and dense["ok"].note.startswith("skipped")


def test_paper_sizes_at_one_density_share_a_series():
    """The slope rows take N = 200, 1000 and 5000: one density, so their times predict each other."""
    density = bench.paper._density
    assert density(200) == density(1000) == density(5000)
    assert density(500) != density(200)


def test_rendering():
    assert table(("a", "b"), [(1, 2)]).splitlines() == ["| a | b |", "|---|---|", "| 1 | 2 |"]
    svg = chart_svg({"VG": [(15, 0.001), (200, 0.01)], "peer": [(15, 0.1), (200, 20.0)]}, title="t")
    assert ET.fromstring(svg).tag.endswith("svg")
    readme = "# x\n\n## Performance\n\nold\n\n## Safety\n\nkeep\n"
    assert replace_readme_section(readme, "new") == "# x\n\n## Performance\n\nnew\n\n## Safety\n\nkeep\n"
    assert slope([(100, 1.0), (1000, 10.0)]) == pytest.approx(1.0)


def oracle_solver(name: str) -> Solver:
    """A stand-in peer called `name`: the naive all-pairs visibility oracle at margin 0."""

    def prepare(field: Field):
        obstacles = [Polygon(ring) for ring in field.obstacles]

        def query(start, goal):
            found = naive_path(start, goal, obstacles)
            if found is None:
                raise NoPath("the oracle found no path")
            return tuple(found[0]), found[1]

        return query

    return Solver(name, prepare)


def test_the_oracle_stand_in_goes_round_the_square():
    waypoints, length = oracle_solver("oracle").prepare(SQUARE)(*SQUARE.queries[0])
    expected = 2 * (5.0**2 + 5.0**2) ** 0.5 + 10.0
    assert same_length(length, expected)
    assert same_length(path_length(waypoints), expected)


@pytest.mark.e2e  # the whole bench program, seconds
@pytest.mark.skipif(not hasattr(planner, "plan"), reason="the planner has not landed yet")
@pytest.mark.parametrize("contenders", ["stand-ins", pytest.param("peers", marks=pytest.mark.peers)])
def test_the_tiny_set_runs_end_to_end(tmp_path, monkeypatch, contenders):
    from bench.__main__ import main

    if contenders == "stand-ins":
        monkeypatch.setattr(bench.peers, "pyvisgraph_solver", lambda: oracle_solver("pyvisgraph"))
        stand_in = functools.partial(oracle_solver, "extremitypathfinder")
        for module in (bench.peers, bench.paper):  # bench.paper uses extremitypathfinder as its oracle
            monkeypatch.setattr(module, "extremitypathfinder_solver", stand_in)

    assert main(["--set", "tiny", "--out", str(tmp_path)]) == 0
    figures = json.loads((tmp_path / "summary.json").read_text())
    assert figures["paper"]["10"]["feasible"]
    assert all(not entry["mismatches"] for entry in figures["random_race"].values())
    assert figures["completeness"]["problems"] == []
    for name in ("paper.md", "peers.md", "machine.md", "summary.md"):
        assert (tmp_path / name).read_text().startswith("# ")
    ET.fromstring((tmp_path / "chart.svg").read_text())
    assert random_field(10) == random_field(10)
