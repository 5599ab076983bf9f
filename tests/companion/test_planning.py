"""The planning core without a vehicle: plan_route's checks."""

from __future__ import annotations

import json
import time

import pytest

import missions
import planner
from companion import planning
from companion.errors import UsageError
from companion.log import configured
from companion.planning import configuration_space, local_fence, plan_route
from missions.records import Command
from tests.companion.scenes import CONCAVE, FRAME, GOAL_M, HOME, to_global

MARGIN = 5.0
HOME_LL = HOME[:2]
FENCE_M = local_fence(CONCAVE.fence, FRAME, source="test")
SPACE = configuration_space(FENCE_M, MARGIN, source="test")


def test_plan_route_rtl_flies_home_around_the_zones():
    home = missions.Waypoint(*HOME, frame="amsl")
    route = plan_route(CONCAVE.fence, FRAME, HOME_LL, to_global(*GOAL_M), home=home, final_action="rtl",
                       space=SPACE, fence_m=FENCE_M)  # fmt: skip
    assert route.path_m[-1] == pytest.approx((0.0, 0.0), abs=1e-6)
    assert route.goal_m == pytest.approx(GOAL_M, abs=1e-6)
    assert CONCAVE.leg_problems(route.path_m, MARGIN) == []
    assert route.mission.items[-1].command == Command.NAV_RETURN_TO_LAUNCH


def test_plan_route_refuses_a_negative_margin_and_an_unknown_method():
    home = missions.Waypoint(*HOME, frame="amsl")
    with pytest.raises(UsageError, match="margin"):
        plan_route(CONCAVE.fence, FRAME, HOME_LL, to_global(*GOAL_M), home=home, margin_m=-1)
    with pytest.raises(UsageError, match="vg, esovg, iesovg"):
        plan_route(CONCAVE.fence, FRAME, HOME_LL, to_global(*GOAL_M), home=home, method="dijkstra")


def test_the_planner_loads_its_compiled_kernels_once_before_the_first_map(monkeypatch):
    """The one-off loading (numba and its disk cache) happens before a map is built, so `plan_ms`
    times the plan; later maps in the process do not load again."""
    calls = []
    monkeypatch.setattr(planner, "warm_up", lambda: calls.append(1))
    planning.load_planner.cache_clear()
    try:
        configuration_space(FENCE_M, MARGIN, source="test")
        configuration_space(FENCE_M, 0.0, source="test")
    finally:
        planning.load_planner.cache_clear()
    assert calls == [1]


@pytest.fixture
def fresh_load(monkeypatch):
    """`load_planner` as in a new process, with a warm-up that takes `delay` seconds (or raises)."""
    behaviour = {"delay": 0.0, "error": None}

    def warm_up() -> None:
        time.sleep(behaviour["delay"])
        if behaviour["error"] is not None:
            raise behaviour["error"]

    monkeypatch.setattr(planner, "warm_up", warm_up)
    monkeypatch.setattr(planning, "LOAD_NOTICE_S", 0.05)
    planning.load_planner.cache_clear()
    yield behaviour
    planning.load_planner.cache_clear()


def test_a_slow_planner_load_says_it_is_compiling(fresh_load, capsys):
    fresh_load["delay"] = 0.3
    planning.load_planner()
    assert (
        capsys.readouterr().err
        == "compiling the planner (once after an install or upgrade: about a minute)\n"
    )
    planning.load_planner()  # once per process
    assert capsys.readouterr().err == ""


def test_a_quick_planner_load_says_nothing(fresh_load, capsys):
    planning.load_planner()
    assert capsys.readouterr().err == ""


def test_the_service_log_takes_the_compiling_line(fresh_load, capsys):
    fresh_load["delay"] = 0.3
    with configured("json"):
        planning.load_planner()
    line = json.loads(capsys.readouterr().err)
    assert line["event"] == "planner" and line["message"].startswith("compiling the planner")


def test_a_planner_load_that_fails_raises_in_the_caller(fresh_load):
    fresh_load["error"] = RuntimeError("no cache")
    with pytest.raises(RuntimeError, match="no cache"):
        planning.load_planner()
