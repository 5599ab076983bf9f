"""Wall-clock timing with the garbage collector held off, medians, and the skip rule for slow sizes."""

from __future__ import annotations

import gc
import math
import statistics
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import TypeVar

T = TypeVar("T")

LIMIT_S = 120.0
EXTRA_ROUNDS = 4
SHORT_TOTAL_S = 0.5  # a group of calls of tens of ms (N = 200 with a margin) still gets a dozen rounds


def timed(fn: Callable[[], T]) -> tuple[float, T]:
    """Run fn once; return (seconds, result). GC is collected before and paused during the run."""
    gc.collect()
    gc.disable()
    try:
        began = time.perf_counter()
        result = fn()
        return time.perf_counter() - began, result
    finally:
        gc.enable()


def median(values: list[float]) -> float | None:
    return statistics.median(values) if values else None


@dataclass(slots=True)
class Growth:
    """Per contender, the median one-run time seen at each size; predicts the next size to decide skips.

    The prediction extends the last two sizes' log-log slope (at least linear, at most cubic). A
    contender is skipped at a size where one run is predicted to pass `limit_s`, or where its `runs`
    repeats together would pass `total_s` (the budget that keeps a whole set within its time).
    """

    limit_s: float = LIMIT_S
    runs: int = 5
    total_s: float | None = None
    seen: dict[str, list[tuple[float, float]]] = field(default_factory=dict)

    def record(self, name: str, size: float, seconds: float) -> None:
        self.seen.setdefault(name, []).append((size, seconds))

    def predict(self, name: str, size: float) -> float | None:
        points = sorted(self.seen.get(name, ()))
        if not points:
            return None
        n1, t1 = points[-1]
        slope = 2.0
        if len(points) >= 2:
            n0, t0 = points[-2]
            if n1 > n0 and t0 > 0 and t1 > 0:
                slope = math.log(t1 / t0) / math.log(n1 / n0)
        slope = min(max(slope, 1.0), 3.0)
        return t1 * (size / n1) ** slope if size > n1 else t1

    def skip_reason(self, name: str, size: float) -> str | None:
        """Why `name` should not run at `size`, or None."""
        guess = self.predict(name, size)
        if guess is None:
            return None
        if guess > self.limit_s:
            return f"skipped: one run predicted at {guess:.0f} s (> {self.limit_s:.0f} s)"
        if self.total_s is not None and guess * self.runs > self.total_s:
            return (
                f"skipped: {self.runs} runs predicted at {guess * self.runs:.0f} s (> {self.total_s:.0f} s)"
            )
        return None

    def stop_reason(self, seconds: float) -> str | None:
        """After a first run of `seconds`: why not to repeat it, or None."""
        if seconds > self.limit_s:
            return f"one run took {seconds:.0f} s: not repeated"
        if self.total_s is not None and seconds * self.runs > self.total_s:
            total = seconds * self.runs
            return f"1 run only: {self.runs} runs would take {total:.0f} s (> {self.total_s:.0f} s)"
        return None


@dataclass(slots=True)
class Outcome:
    """Times of one call over the runs, its first result (or expected exception), and why it stopped
    or was skipped."""

    seconds: list[float] = field(default_factory=list)
    result: object = None
    note: str | None = None

    @property
    def median_s(self) -> float | None:
        return median(self.seconds)


@dataclass(frozen=True, slots=True)
class Group:
    """The calls to compare at one size (a field), named; `size` feeds the skip predictions.

    Sizes of one `series` (e.g. one obstacle density) predict each other only: a denser field's time
    says little about the next size at the usual density.
    """

    size: float
    calls: dict[str, Callable[[], object]]
    series: str = ""


def alternate(
    groups: Sequence[Group],
    *,
    runs: int,
    growth: Growth,
    expected: tuple[type[BaseException], ...] = (),
) -> list[dict[str, Outcome]]:
    """Run every call of every group at least `runs` times; an `expected` exception is kept as the call's
    answer (e.g. "no path") and timed like a result.

    Each round visits every group once and rotates the order of its calls, so a burst of load from other
    work on the machine lands on one round of every size rather than on all runs of one size. Groups
    whose calls all finish in milliseconds get extra rounds (up to EXTRA_ROUNDS x runs, while every
    call's total stays under SHORT_TOTAL_S). A call is skipped or not repeated as `growth` says.
    """
    table = [{name: Outcome() for name in group.calls} for group in groups]
    r = 0
    while r < EXTRA_ROUNDS * runs:
        active = [k for k, outcomes in enumerate(table) if r < runs or _all_short(outcomes.values())]
        if not active:
            break
        for k in active:
            group, outcomes = groups[k], table[k]
            names = list(group.calls)
            turn = r % len(names)
            for name in names[turn:] + names[:turn]:
                outcome = outcomes[name]
                seen_as = f"{name} ({group.series})" if group.series else name
                if r == 0:
                    outcome.note = growth.skip_reason(seen_as, group.size)
                if outcome.note is not None:
                    continue
                seconds, result = timed(lambda call=group.calls[name]: _answer(call, expected))
                outcome.seconds.append(seconds)
                if r == 0:
                    outcome.result = result
                    outcome.note = growth.stop_reason(seconds)
                    growth.record(seen_as, group.size, seconds)
        r += 1
    return table


def _all_short(outcomes: Iterable[Outcome]) -> bool:
    return all(sum(o.seconds) < SHORT_TOTAL_S for o in outcomes)


def _answer(call: Callable[[], object], expected: tuple[type[BaseException], ...]) -> object:
    try:
        return call()
    except expected as exc:
        return exc
