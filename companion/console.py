"""Lines for the user on stdout / stderr that survive a reader who has gone away.

`companion plan ... | head -1` closes the pipe early, and a service's stderr may be closed; neither is the
user's error nor a reason to abort an upload. A line that cannot be written is dropped, and the stream is
pointed at os.devnull so the interpreter's final flush stays quiet too (what `yes | head -1` does: exit
without a traceback; the command keeps its own exit code).
"""

from __future__ import annotations

import os
import sys
from typing import TextIO


def silence(stream: TextIO) -> None:
    """Point the stream's file descriptor at os.devnull (later writes and the final flush succeed)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, stream.fileno())
        finally:
            os.close(devnull)
    except (OSError, ValueError):  # no real descriptor (a test's capture): dropping the line is enough
        pass


def write(text: str, stream: TextIO | None) -> bool:
    """Write `text` and a newline, flushed; False (and the stream silenced) when nobody reads it."""
    if stream is None:  # started with the descriptor closed (2>&-): Python has no stream at all
        return False
    try:
        stream.write(text + "\n")
        stream.flush()
        return True
    except (OSError, ValueError):  # EPIPE / a closed descriptor; ValueError: the stream object is closed
        silence(stream)
        return False


def out(text: str) -> bool:
    """A line on stdout (summaries and --json)."""
    return write(text, sys.stdout)


def err(text: str) -> bool:
    """A line on stderr (progress, logs and errors)."""
    return write(text, sys.stderr)
