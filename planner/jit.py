"""Compiled kernels: the planner's innermost loops, compiled by numba when first called.

A settled node's work is a few fused loops over its candidates (tangency, shadows, clearance); in numpy
each is a dozen or more array calls whose fixed cost, not their arithmetic, dominates on the hundreds of
corners a search meets. numba compiles such a loop as written, in the same IEEE double arithmetic.
numba is imported on a kernel's first call, not with ``planner``, so a process that never plans does
not pay its import; compiled code is cached on disk (``cache=True``), so later processes load it.
"""

from __future__ import annotations

import functools
import types
from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

_KERNELS: dict[str, Callable[[], bool]] = {}  # qualified name -> whether it is compiled yet


def compiled(fn: F) -> F:
    """``fn`` compiled with numba (nopython, cached) on its first call.

    A kernel may call another kernel of its own module (compiled with it, inlined where numba likes):
    the cache is invalidated by a change to the module's file, so no stale callee can hide in it.
    """
    kernel: Callable[..., Any] | None = None

    def compile_now() -> Callable[..., Any]:
        nonlocal kernel
        if kernel is None:
            import numba

            scope = dict(fn.__globals__)
            for name in fn.__code__.co_names:
                callee = scope.get(name)
                if getattr(callee, "__module__", None) == fn.__module__ and hasattr(callee, "compile_now"):
                    scope[name] = callee.compile_now()
            body = types.FunctionType(fn.__code__, scope, fn.__name__, fn.__defaults__, fn.__closure__)
            body.__qualname__, body.__doc__ = fn.__qualname__, fn.__doc__
            kernel = numba.njit(cache=True, nogil=True)(body)
        return kernel

    @functools.wraps(fn)
    def call(*args: Any) -> Any:
        return (kernel or compile_now())(*args)

    call.compile_now = compile_now  # type: ignore[attr-defined]
    _KERNELS[f"{fn.__module__}.{fn.__qualname__}"] = lambda: kernel is not None
    return call  # type: ignore[return-value]


def pending() -> list[str]:
    """The kernels of the imported modules not compiled (or loaded from the cache) yet."""
    return sorted(name for name, done in _KERNELS.items() if not done())
