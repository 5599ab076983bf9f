"""Asks again for mavsdk during a download, as soon as the round trip says an answer is lost (behind
`raw://`, see `companion.raw_bridge`).

mavsdk 4.1's download client (`MavlinkMissionTransferClient::DownloadWorkItem`) re-sends a request after
its step timeout and ends the download with TIMEOUT after 5 tries for one item. With its default 0.5 s,
at 20 % loss both ways one item in about 170 takes five tries, so a 227-item fence is read back in one
piece in about one attempt of four; a longer step makes each lost item cost that much more; and on a
link whose round trip is near or above the step, its early re-requests reach PX4 after the next request,
which PX4 answers with ERROR ("Req. WP was unexpected") and ends the download.

The assist watches mavsdk's REQUEST_LIST and REQUEST_INT and the vehicle's answers (MISSION_COUNT, the
requested MISSION_ITEM_INT), measures the round trip of every exchange answered at the first try (RFC 6298:
smoothed time and variation, Karn's rule; and the slowest recent answer) and re-sends an unanswered request
after `RoundTrip.timeout_s`, doubled for each try of the same request up to `BACKOFF_CAP_S` (or the round-trip
wait itself, if longer), so that many tries fit in mavsdk's give-up. mavsdk's own step is lengthened meanwhile
(`transfer_types.MAVSDK_ASSISTED_RETRY_S`), so its 5 tries run out only on a vehicle that stays silent. A
second MISSION_COUNT for a download mavsdk has already begun (the answer to a repeated REQUEST_LIST, or a
duplicated datagram) is kept from mavsdk: mavsdk would start its list again on it without dropping the items
it holds. Every other frame passes unchanged. The state ends with mavsdk's MISSION_ACK (done or cancelled),
the start of an upload, or when mavsdk itself must have given up on the open request (`GIVE_UP_S`). The
vehicle's MISSION_ACK does not end it: mavsdk's download never reads one (PX4's ERROR leaves it waiting), and
a stray late one must not end the assist early.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from companion.transfer_assist import ACK, COUNT, ITEM_INT, REQUEST_INT, REQUEST_LIST, Assist, Heard, read
from companion.transfer_types import MAVSDK_ASSISTED_RETRY_S, MAVSDK_RETRIES

BACKOFF_CAP_S = 1.0
IN_ORDER_MIN_WAIT_S = 0.5
"""The shortest wait before a re-ask to a vehicle that ends a download on a request older than the one
before (PX4): mavsdk's own default, so that a stall on our side (a loaded companion computer) costs no more
than it would without the assist."""
GIVE_UP_S = MAVSDK_ASSISTED_RETRY_S * MAVSDK_RETRIES
"""After this long without an answer to one request mavsdk has ended the download with TIMEOUT."""


@dataclass
class _Ask:
    """mavsdk's request the vehicle has not answered yet."""

    frame: bytes
    msgid: int
    seq: int
    sent_at: float
    first_at: float
    tries: int = 0
    """How often it has been sent again (by the assist or by mavsdk)."""


@dataclass
class _Download:
    mission_type: int
    ask: _Ask | None
    counted: bool = False
    """The vehicle's MISSION_COUNT has reached mavsdk."""


class DownloadAssist(Assist):
    """`outgoing(data)` for mavsdk's frames, `incoming(frame)` (False: kept from mavsdk) for the vehicle's,
    `tick()` often; `send` puts frames on the link. Thread-safe."""

    def __init__(self, send: Callable[[bytes], None], **options: object) -> None:
        super().__init__(send, **options)
        self._download: _Download | None = None
        self.min_wait_s = IN_ORDER_MIN_WAIT_S
        """The shortest wait before a re-ask: `IN_ORDER_MIN_WAIT_S` unless the vehicle serves requests in
        any order (ArduPilot: `round_trip.MIN_WAIT_S`)."""
        self.asked = 0
        """Requests sent again by the assist."""

    def _outgoing(self, heard: Heard, frame: bytes) -> None:
        if heard.msgid in (REQUEST_LIST, REQUEST_INT):
            self._asked(heard.msgid, heard.mission_type, heard.seq, frame)
        elif heard.msgid in (ACK, COUNT):
            self._download = None

    def _asked(self, msgid: int, mission_type: int, seq: int, frame: bytes) -> None:
        """A request of mavsdk's (under the lock): a new one, or mavsdk's own repeat of the open one."""
        now = self._clock()
        download = self._download
        fresh = download is None or download.counted or download.mission_type != mission_type
        if msgid == REQUEST_LIST and fresh:
            self._download = _Download(mission_type, _Ask(frame, msgid, seq, now, now))
            return
        if download is None or download.mission_type != mission_type:
            return
        ask = download.ask
        if ask is not None and (ask.msgid, ask.seq) == (msgid, seq):
            ask.tries += 1
            ask.sent_at = now
        else:
            download.ask = _Ask(frame, msgid, seq, now, now)

    def incoming(self, frame: bytes) -> bool:
        """One frame from the vehicle: True to hand it to mavsdk, False to keep it back."""
        heard = read(frame)
        if heard is None:
            return True
        with self._lock:
            download = self._download
            if download is None or heard.mission_type != download.mission_type:
                return True
            if heard.msgid == COUNT:
                if download.counted:
                    return False
                download.counted = True
                self._answered(download, REQUEST_LIST, -1)
            elif heard.msgid == ITEM_INT:
                self._answered(download, REQUEST_INT, heard.seq)
        return True

    def _answered(self, download: _Download, msgid: int, seq: int) -> None:
        """The vehicle answered the open request (under the lock): a round-trip sample if it went once."""
        ask = download.ask
        if ask is None or (ask.msgid, ask.seq) != (msgid, seq):
            return
        if ask.tries == 0:
            self.round_trip.sample(self._clock() - ask.sent_at)
        download.ask = None

    def silent_s(self) -> float:
        """How long the open request has gone unanswered (0 when none is open)."""
        with self._lock:
            ask = self._download.ask if self._download is not None else None
            return 0.0 if ask is None else self._clock() - ask.first_at

    def _due(self) -> bytes | None:
        """The open request again once its answer is overdue (under the lock)."""
        download = self._download
        ask = download.ask if download is not None else None
        if ask is None:
            return None
        now = self._clock()
        if now - ask.first_at > GIVE_UP_S:
            self._download = None
            return None
        first_s = max(self.min_wait_s, self.round_trip.timeout_s)
        wait_s = min(max(BACKOFF_CAP_S, first_s), first_s * 2.0**ask.tries)
        if now - ask.sent_at < wait_s:
            return None
        ask.tries += 1
        ask.sent_at = now
        self.asked += 1
        return ask.frame
