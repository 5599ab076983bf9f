"""Compiled kernels: the planner's innermost loops, compiled by numba when first called.

A settled node's work is a few fused loops over its candidates (tangency, shadows, clearance); in numpy
each is a dozen or more array calls whose fixed cost, not their arithmetic, dominates on the hundreds of
corners a search meets. numba compiles such a loop as written, in the same IEEE double arithmetic.
numba is imported on a kernel's first call, not with ``planner``, so a process that never plans does
not pay its import; compiled code is cached on disk (``cache=True``), so later processes load it.
"""

from __future__ import annotations

import functools
import hashlib
import types
from collections.abc import Callable
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

_KERNELS: dict[str, Callable[[], bool]] = {}  # qualified name -> whether it is compiled yet


def compiled(fn: F) -> F:
    """``fn`` compiled with numba (nopython, cached) on its first call.

    A kernel may call other kernels (they are compiled with it and inlined where numba likes). numba's
    cache is checked against the caller's source file only, so a caller's cache name carries a digest of
    its callees' code and constants: a change to a callee in another file compiles its callers afresh.
    """
    kernel: Callable[..., Any] | None = None

    def compile_now() -> Callable[..., Any]:
        nonlocal kernel
        if kernel is None:
            import numba

            callees = _callees(fn)
            scope = dict(fn.__globals__) | {name: callee.compile_now() for name, callee in callees.items()}
            body = types.FunctionType(fn.__code__, scope, fn.__name__, fn.__defaults__, fn.__closure__)
            body.__qualname__ = fn.__qualname__ + (f"_{_digest(callees)}" if callees else "")
            body.__doc__ = fn.__doc__
            kernel = numba.njit(cache=True, nogil=True)(body)
        return kernel

    @functools.wraps(fn)
    def call(*args: Any) -> Any:
        return (kernel or compile_now())(*args)

    call.compile_now = compile_now  # type: ignore[attr-defined]
    _KERNELS[f"{fn.__module__}.{fn.__qualname__}"] = lambda: kernel is not None
    return call  # type: ignore[return-value]


def _callees(fn: Callable[..., Any]) -> dict[str, Any]:
    """The kernels (``compiled`` wrappers) that ``fn`` names."""
    found = {name: fn.__globals__.get(name) for name in fn.__code__.co_names}
    return {name: callee for name, callee in found.items() if hasattr(callee, "compile_now")}


def _digest(callees: dict[str, Any]) -> str:
    """A short digest of the callees' bytecode, constants and the plain values they read, their own
    callees included."""
    hasher = hashlib.sha256()
    for name in sorted(callees):
        fn = callees[name].__wrapped__
        hasher.update(name.encode())
        hasher.update(_code_digest(fn.__code__).encode())
        for used in fn.__code__.co_names:
            value = fn.__globals__.get(used)
            if isinstance(value, (bool, int, float, str)):
                hasher.update(f"{used}={value!r}".encode())
        inner = _callees(fn)
        hasher.update(_digest(inner).encode() if inner else b"")
    return hasher.hexdigest()[:12]


def _code_digest(code: types.CodeType) -> str:
    """A digest of a code object's bytecode and constants (nested code objects by their own digest)."""
    parts = [code.co_code.hex()]
    for const in code.co_consts:
        parts.append(_code_digest(const) if isinstance(const, types.CodeType) else repr(const))
    return hashlib.sha256("|".join(parts).encode()).hexdigest()


def pending() -> list[str]:
    """The kernels of the imported modules not compiled (or loaded from the cache) yet."""
    return sorted(name for name, done in _KERNELS.items() if not done())
