"""The round-trip estimator behind the transfer assists' waits."""

from __future__ import annotations

import pytest

from companion.round_trip import FIRST_WAIT_S, MAX_WAIT_S, MIN_WAIT_S, RoundTrip


def test_the_round_trip_sets_the_wait_within_its_bounds():
    trip = RoundTrip()
    assert trip.timeout_s == FIRST_WAIT_S
    trip.sample(0.01)
    assert trip.timeout_s == MIN_WAIT_S
    for _ in range(40):
        trip.sample(0.4)
    assert trip.timeout_s == pytest.approx(0.6)  # 1.5 x the slowest recent answer: steady, no variation
    for _ in range(40):
        trip.sample(0.3)
        trip.sample(0.5)
    assert trip.timeout_s == pytest.approx(trip.smoothed_s + 4.0 * trip.variation_s)  # the variation rules
    assert trip.timeout_s > 0.75
    trip.sample(30.0)
    assert trip.timeout_s == MAX_WAIT_S
