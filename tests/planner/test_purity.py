"""planner/ is pure: importing it must not pull in MAVLink, asyncio or the other packages."""

import subprocess
import sys

FORBIDDEN = ("pymavlink", "mavsdk", "asyncio", "missions", "companion", "sim_harness")


def test_planner_imports_nothing_impure():
    code = (
        "import sys, planner\n"
        f"bad = [m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r}]\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
