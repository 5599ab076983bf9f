"""How mavsdk's downloads are paced and bounded, with or without the download assist.

Behind `raw://` (`companion.download_assist` watching): mavsdk's step is the long assisted one, the assist
asks again at the pace of the round trip, and a download whose open request has gone unanswered for
`--timeout` is ended here (mavsdk's own give-up is then longer). With `--mavlink`: mavsdk's re-request
interval is its default for a first download and doubles after each lost one (`MAVSDK_DOWNLOAD_RETRY_S`).
"""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable
from typing import TypeVar

from companion.download_assist import DownloadAssist
from companion.transfer_types import (
    MAVSDK_ASSISTED_RETRY_S,
    MAVSDK_DOWNLOAD_RETRY_MAX_S,
    MAVSDK_DOWNLOAD_RETRY_S,
)

SILENCE_POLL_S = 0.1
"""How often a download behind `raw://` looks at how long the vehicle has been silent."""
T = TypeVar("T")


class DownloadPacing:
    """mavsdk's step for the next download (`step_s`), how it ended (`ended(lost=...)`), and the
    `--timeout` bound on silence (`unless_silent`, `silent`) when an assist watches."""

    def __init__(self, assist: DownloadAssist | None) -> None:
        self._assist = assist
        self._retry_s = MAVSDK_DOWNLOAD_RETRY_S

    @property
    def step_s(self) -> float:
        return MAVSDK_ASSISTED_RETRY_S if self._assist is not None else self._retry_s

    def ended(self, *, lost: bool) -> None:
        """Without the assist: doubled (up to the maximum) after a lost download, so that a slow round trip
        stops drawing stale re-requests; the default after an answered one."""
        slower = min(MAVSDK_DOWNLOAD_RETRY_MAX_S, 2.0 * self._retry_s)
        self._retry_s = slower if lost else MAVSDK_DOWNLOAD_RETRY_S

    def silent(self, timeout_s: float) -> bool:
        """The assist's open request has gone unanswered for longer than `timeout_s`."""
        return self._assist is not None and self._assist.silent_s() > timeout_s

    async def unless_silent(self, call: Awaitable[T], timeout_s: float) -> T:
        """`call`, ended by TimeoutError once `silent(timeout_s)` (as is, without an assist)."""
        if self._assist is None:
            return await call
        task = asyncio.ensure_future(call)
        try:
            while True:
                done, _ = await asyncio.wait([task], timeout=SILENCE_POLL_S)
                if done:
                    return task.result()
                if self.silent(timeout_s):
                    raise TimeoutError
        finally:
            task.cancel()
