"""missions/ is pure: no sockets, no MAVLink library, no other project package."""

import subprocess
import sys

FORBIDDEN = ("pymavlink", "mavsdk", "asyncio", "socket", "companion", "sim_harness")


def test_missions_imports_nothing_impure():
    code = (
        "import sys, missions\n"
        f"bad = [m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r}]\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
