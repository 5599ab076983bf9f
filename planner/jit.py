"""Compiled kernels: the planner's innermost loops, compiled by numba when first called.

A settled node's work is a few fused loops over its candidates (tangency, shadows, clearance); in numpy
each is a dozen or more array calls whose fixed cost, not their arithmetic, dominates on the hundreds of
corners a search meets. numba compiles such a loop as written, in the same IEEE double arithmetic.
numba is imported on a kernel's first call, not with ``planner``, so a process that never plans does
not pay its import; compiled code is cached on disk (``cache=True``), so later processes load it.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

_KERNELS: dict[str, Callable[[], bool]] = {}  # qualified name -> whether it is compiled yet


def compiled(fn: F) -> F:
    """``fn`` compiled with numba (nopython, cached) on its first call."""
    kernel: Callable[..., Any] | None = None

    @functools.wraps(fn)
    def call(*args: Any) -> Any:
        nonlocal kernel
        if kernel is None:
            import numba

            kernel = numba.njit(cache=True, nogil=True)(fn)
        return kernel(*args)

    _KERNELS[f"{fn.__module__}.{fn.__qualname__}"] = lambda: kernel is not None
    return call  # type: ignore[return-value]


def pending() -> list[str]:
    """The kernels of the imported modules not compiled (or loaded from the cache) yet."""
    return sorted(name for name, done in _KERNELS.items() if not done())
