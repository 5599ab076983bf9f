"""planner.jit: warm_up leaves no kernel to compile in the middle of a first plan."""

import importlib
import subprocess
import sys

from planner import jit


def test_warm_up_compiles_every_kernel() -> None:
    # a fresh process: kernels this test session compiled already would hide one warm_up misses
    script = "import planner, planner.jit as jit; planner.warm_up(); print(jit.pending())"
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_pending_names_an_uncompiled_kernel() -> None:
    @jit.compiled
    def double(x):
        return 2 * x

    name = f"{__name__}.test_pending_names_an_uncompiled_kernel.<locals>.double"
    assert name in jit.pending()
    assert double(2) == 4
    assert name not in jit.pending()


def _module(source: str) -> dict:
    scope = {"compiled": jit.compiled, "__name__": "scratch"}
    exec(source, scope)
    return scope


def test_a_callers_cache_name_follows_its_callees_code_and_constants() -> None:
    """numba checks a cache against the caller's file only: the digest in its name must change when a
    callee (maybe in another file) changes, and only then."""
    kernel = "LIMIT = {limit}\n\n@compiled\ndef inner(x):\n    return x + {step} + LIMIT\n"

    def digest(step: int, limit: int) -> str:
        return jit._digest({"inner": _module(kernel.format(step=step, limit=limit))["inner"]})

    assert digest(1, 0) == digest(1, 0)
    assert digest(1, 0) != digest(2, 0)
    assert digest(1, 0) != digest(1, 3)


def test_a_kernel_calls_a_kernel_of_another_module(tmp_path, monkeypatch) -> None:
    (tmp_path / "scratch_inner.py").write_text(
        "from planner.jit import compiled\n\n@compiled\ndef inner(x):\n    return 3 * x\n"
    )
    (tmp_path / "scratch_outer.py").write_text(
        "from planner.jit import compiled\nfrom scratch_inner import inner\n\n"
        "@compiled\ndef outer(x):\n    return inner(x) + 1\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    outer = importlib.import_module("scratch_outer")
    assert outer.outer(2) == 7
