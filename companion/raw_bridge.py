"""mavsdk behind a `raw://` connection, fed by the pymavlink side that owns the real vehicle link.

mavsdk 4 cannot sign, and its `udpout://` sockets bind every interface; behind `raw://` it opens no socket
at all. The pymavlink reader hands each frame it accepted (after the signature check, when signing) to
`to_mavsdk`, and every frame mavsdk wants to send reaches `MavlinkLink.write_frames`, which signs it. So
with signing on, mavsdk never sees a frame without a valid signature and nothing leaves unsigned.

mavsdk 4.1's asyncio wrapper does not expose the raw-bytes calls; they are methods of the wrapped
`mavsdk.mavsdk.Mavsdk` (`pass_received_raw_bytes`, `subscribe_raw_bytes_to_be_sent`), reached here.
Between the two sides sit the transfer assists: during an upload `companion.transfer_assist` answers the
vehicle's repeated item requests itself, which mavsdk would count against the transfer; during a download
`companion.download_assist` asks again as soon as the measured round trip says an answer is lost. The
link's reader calls `tick()` every `TICK_S` or so.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from companion.download_assist import IN_ORDER_MIN_WAIT_S, DownloadAssist
from companion.round_trip import MIN_WAIT_S, RoundTrip
from companion.transfer_assist import UploadAssist

RAW_URL = "raw://"
TICK_S = 0.05
"""How often the link's reader lets the assists look at their clocks when nothing arrives."""


class RawBridge:
    """Carries frames between the link's reader thread and mavsdk; detached before mavsdk is destroyed."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._mavsdk: Any = None
        self._write: Callable[[bytes], None] | None = None
        round_trip = RoundTrip()
        self.uploads = UploadAssist(self._send, round_trip=round_trip)
        self.downloads = DownloadAssist(self._send, round_trip=round_trip)

    def flavour(self, *, ardupilot: bool) -> None:
        """Tune the assists to the autopilot: ArduPilot takes an unasked item and serves download requests
        in any order; PX4 ends a download on a stale request."""
        self.uploads.ardupilot = ardupilot
        self.downloads.min_wait_s = MIN_WAIT_S if ardupilot else IN_ORDER_MIN_WAIT_S

    def attach_link(self, write: Callable[[bytes], None]) -> None:
        """Where mavsdk's outgoing frames go (`MavlinkLink.write_frames`)."""
        self._write = write

    def subscribe(self, mavsdk: Any) -> None:
        """Take the frames the asyncio `Mavsdk` sends (call before adding its raw connection, so that not
        even its first heartbeat is lost)."""
        _core(mavsdk).subscribe_raw_bytes_to_be_sent(self._from_mavsdk)

    def feed(self, mavsdk: Any) -> None:
        """Start handing received frames to `mavsdk` (once its raw connection exists)."""
        with self._lock:
            self._mavsdk = _core(mavsdk)

    def detach_mavsdk(self) -> None:
        """Stop feeding mavsdk; returns once no frame is being handed to it any more."""
        with self._lock:
            self._mavsdk = None

    def tick(self) -> None:
        """Reader thread, every `TICK_S` or sooner: the assists' timed sends."""
        self.uploads.tick()
        self.downloads.tick()

    def to_mavsdk(self, frame: bytes) -> None:
        """Reader thread: one accepted frame for mavsdk (unless an assist answered it or kept it back)."""
        if not (self.uploads.incoming(frame) and self.downloads.incoming(frame)):
            return
        with self._lock:
            if self._mavsdk is not None:
                self._mavsdk.pass_received_raw_bytes(frame)

    def _from_mavsdk(self, data: bytes) -> None:
        self.uploads.outgoing(data)
        self.downloads.outgoing(data)
        self._send(data)

    def _send(self, data: bytes) -> None:
        write = self._write
        if write is not None:
            write(data)


def _core(mavsdk: Any) -> Any:
    """The ctypes-level instance inside the asyncio `Mavsdk`: the wrapper lacks the raw-bytes calls."""
    return mavsdk._mavsdk
