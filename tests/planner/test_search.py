"""The search core: A* with the straight-line heuristic and Dijkstra agree on every length."""

from __future__ import annotations

import numpy as np
import pytest

import planner
from planner.search import shortest_path
from planner.visibility import activate
from tests.planner.scenes import random_field


def _length(path):
    return float(np.sum(np.hypot(*np.diff(np.asarray(path), axis=0).T)))


@pytest.mark.parametrize("seed", range(4))
def test_astar_equals_dijkstra(seed):
    rng = np.random.default_rng(200 + seed)
    space = planner.ConfigurationSpace(random_field(rng, 25, size=300.0, overlap=seed % 2 == 1))
    scene = space._scene
    active = activate(scene, np.ones(len(scene.entities) + 1, dtype=bool), 1e-9 * 300.0)
    for _ in range(3):
        start, goal = rng.uniform(0, 300, 2), rng.uniform(0, 300, 2)
        try:
            space.plan(tuple(start), tuple(goal))
        except planner.NoPathError:
            continue
        s, g = start - space._origin, goal - space._origin
        astar = shortest_path(active, s, g)
        dijkstra = shortest_path(active, s, g, heuristic=None)
        assert _length(astar) == pytest.approx(_length(dijkstra), rel=1e-12)


def test_unknown_heuristic_is_refused():
    space = planner.ConfigurationSpace([])
    active = activate(space._scene, np.ones(1, dtype=bool), 1e-9)
    with pytest.raises(ValueError, match="heuristic"):
        shortest_path(active, np.zeros(2), np.ones(2), heuristic="manhattan")
