"""Shadow envelopes hide only ends that a segment cannot reach, and exactly what the shadow test hides."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

import planner
from planner.visibility import SHADOW_CHUNKS, activate, in_envelope, pseudo_angle
from tests.planner.scenes import random_field


@pytest.mark.parametrize("seed", range(3))
def test_the_envelope_hides_only_ends_behind_an_obstacle(seed):
    rng = np.random.default_rng(300 + seed)
    polys = list(random_field(rng, 80, size=500.0, r=(5.0, 25.0)))
    space = planner.ConfigurationSpace(polys)
    scene = space._scene
    active = activate(scene, np.ones(len(scene.entities) + 1, dtype=bool), 1e-9 * 500.0)
    ends = scene.vertex[active.nodes]
    hidden_total = 0
    for v in rng.choice(active.nodes, 12, replace=False):
        a = scene.vertex[v]
        own = int(scene.vertex_entity[v])
        order, _ = active.chunks_by_distance(a)
        dist = np.hypot(*(ends - a).T)
        keep = dist > 0.0
        hidden = in_envelope(active.envelope(a, own, order, 96), a, ends[keep], dist[keep])
        segments = shapely.linestrings(np.stack([np.broadcast_to(a, ends[keep].shape), ends[keep]], axis=1))
        crosses = np.array(
            [
                bool(np.any(shapely.relate_pattern(seg, scene.entities, "T********")))
                for seg in segments[hidden]
            ]
        )
        assert crosses.all()  # every hidden end is truly out of sight
        hidden_total += int(hidden.sum())
        # over the same nearby obstacles the envelope hides what the pairwise shadow test hides
        same = in_envelope(active.envelope(a, own, order, SHADOW_CHUNKS), a, ends[keep], dist[keep])
        assert np.array_equal(same, active.shadowed(a, own, order, ends[keep], dist[keep]))
    assert hidden_total > 100


def test_an_envelope_without_obstacles_hides_nothing():
    space = planner.ConfigurationSpace([[(0, 0), (10, 0), (10, 10), (0, 10)]])
    scene = space._scene
    active = activate(scene, np.ones(len(scene.entities) + 1, dtype=bool), 1e-9)
    a = scene.vertex[active.nodes[0]]
    order, _ = active.chunks_by_distance(a)
    envelope = active.envelope(a, int(scene.vertex_entity[active.nodes[0]]), order, 96)
    ends = np.array([[50.0, 50.0], [-50.0, 3.0]])
    assert not in_envelope(envelope, a, ends, np.hypot(*(ends - a).T)).any()


def test_the_pseudo_angle_orders_directions_as_atan2_does():
    rng = np.random.default_rng(7)
    v = np.concatenate(
        [rng.normal(size=(5000, 2)), [[1, 0], [0, 1], [-1, 0], [0, -1], [-1, 1e-12], [-1, -1e-12]]]
    )
    pseudo = np.array([pseudo_angle(float(x), float(y)) for x, y in v])
    angle = np.arctan2(v[:, 1], v[:, 0])
    assert np.all((pseudo >= -2.0) & (pseudo <= 2.0))
    order = np.argsort(angle)
    assert np.all(np.diff(pseudo[order]) >= 0.0)
