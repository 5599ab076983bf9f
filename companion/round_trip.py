"""How long an answer from the vehicle may take before the transfer assists count it as lost: RFC 6298's
estimator over the exchanges answered at the first try (Karn's rule), with a floor at the slowest recent
answer for jittery links."""

from __future__ import annotations

from collections import deque

FIRST_WAIT_S = 1.0
"""The wait before the first re-ask while no round trip has been measured (RFC 6298's initial RTO)."""
MIN_WAIT_S = 0.2
MAX_WAIT_S = 2.0
"""Bounds of the wait before a re-ask; the upper one also caps the doubling, and stays at or below
mavsdk's assisted step, so that the assist, not mavsdk, is the one asking again."""
RECENT = 32
SLOWEST_FACTOR = 1.5


class RoundTrip:
    """Smoothed round-trip time and variation of answered requests (RFC 6298's estimator), and the
    slowest of the last `RECENT` answers: the wait is at least `SLOWEST_FACTOR` times that, so that on a
    jittery link a re-ask is not sent while the answer is merely slow (PX4 would take the re-ask, arriving
    after the next request, as out of order and end the download)."""

    def __init__(self) -> None:
        self.smoothed_s: float | None = None
        self.variation_s = 0.0
        self._recent: deque[float] = deque(maxlen=RECENT)

    def sample(self, rtt_s: float) -> None:
        self._recent.append(rtt_s)
        if self.smoothed_s is None:
            self.smoothed_s, self.variation_s = rtt_s, rtt_s / 2.0
            return
        self.variation_s = 0.75 * self.variation_s + 0.25 * abs(self.smoothed_s - rtt_s)
        self.smoothed_s = 0.875 * self.smoothed_s + 0.125 * rtt_s

    @property
    def timeout_s(self) -> float:
        """How long an answer may take before it counts as lost."""
        if self.smoothed_s is None:
            return FIRST_WAIT_S
        wait_s = max(self.smoothed_s + 4.0 * self.variation_s, SLOWEST_FACTOR * max(self._recent))
        return min(MAX_WAIT_S, max(MIN_WAIT_S, wait_s))
