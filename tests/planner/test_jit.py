"""planner.jit: warm_up leaves no kernel to compile in the middle of a first plan."""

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
