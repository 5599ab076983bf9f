"""Answers a vehicle's repeated item requests during an upload for mavsdk, which would count them against
the transfer (behind `raw://`, see `companion.raw_bridge`).

mavsdk 4.1's upload client (`MavlinkMissionTransferClient::UploadWorkItem`) counts every request for an
item it has already sent, and every step timeout, against one budget of 5 retries that only a request for
the next item resets; at the 5th it ends the upload with TIMEOUT. A vehicle re-requests a lost item (or
one whose request was lost): ArduPilot after 1 s, PX4 every 250 ms, also when the round trip is merely
slower than that. So at 20 % loss both ways one item in about 170 takes five tries and a 227-item fence
fails on most attempts, and at 200 ms of delay PX4's early re-requests use up the budget. The whole
transfer then starts again from item 0, with the same odds.

The assist keeps every item frame mavsdk sends during an upload. A request for an item already sent is
answered from that copy and kept from mavsdk, so mavsdk sees each request once and its budget is spent
only by its own step timeouts, i.e. by a silent vehicle (the companion lengthens that step while
assisting: `transfer_types.MAVSDK_ASSISTED_RETRY_S`). A request for the next item, a skip ahead and every
other message reach mavsdk unchanged. The COUNT is sent again (as mavsdk would after its step timeout) if
no request follows it within `COUNT_AGAIN_S`: the vehicle has not started, so a repeat only restarts it.
With `ardupilot`, the latest item is also sent once more, unasked, when the vehicle has not
requested the next one within the measured round trip (`companion.round_trip`): ArduPilot re-requests only
after 1 s, takes the item if it was the one lost, and otherwise answers INVALID_SEQUENCE and goes on (its
`handle_mission_item`), a NACK `companion.mavsdk_watch` keeps from mavsdk. The last item is never sent
unasked: ArduPilot, done with the upload, would log an internal error for it. At 20 % loss each way this
halves the time a lost exchange costs an ArduPilot upload.
The state ends with the vehicle's or mavsdk's MISSION_ACK (except ArduPilot's INVALID_SEQUENCE, which is
not final there: the NACK of a duplicated or unasked item), a new COUNT or a download's request list.
"""

from __future__ import annotations

import struct
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

from companion.link_signing import frames
from companion.round_trip import RoundTrip
from missions.signing import MAGIC_V2

HEADER_BYTES = 10
ITEM_INT = mavlink.MAVLINK_MSG_ID_MISSION_ITEM_INT
REQUEST = mavlink.MAVLINK_MSG_ID_MISSION_REQUEST
REQUEST_INT = mavlink.MAVLINK_MSG_ID_MISSION_REQUEST_INT
REQUEST_LIST = mavlink.MAVLINK_MSG_ID_MISSION_REQUEST_LIST
COUNT = mavlink.MAVLINK_MSG_ID_MISSION_COUNT
ACK = mavlink.MAVLINK_MSG_ID_MISSION_ACK
PAYLOAD_BYTES = {ITEM_INT: 38, REQUEST: 5, REQUEST_INT: 5, REQUEST_LIST: 3, COUNT: 9, ACK: 4}
"""Full MAVLink 2 payload sizes (extensions included) of the messages read here: a sender trims trailing
zero bytes, so each payload is padded back to this size before its fields are read."""
INVALID_SEQUENCE = mavlink.MAV_MISSION_INVALID_SEQUENCE
COUNT_AGAIN_S = 1.0


@dataclass(frozen=True, slots=True)
class Heard:
    """The fields of a mission-protocol frame that the assist needs."""

    msgid: int
    mission_type: int
    seq: int = -1
    """The item's or request's sequence number (the count for MISSION_COUNT); -1 for an ACK."""
    result: int = -1
    """An ACK's MAV_MISSION_RESULT; -1 for the other messages."""


def read(frame: bytes) -> Heard | None:
    """The mission-protocol fields of one MAVLink 2 frame, or None for any other message."""
    if len(frame) < HEADER_BYTES + 2 or frame[0] != MAGIC_V2:
        return None
    msgid = frame[7] | frame[8] << 8 | frame[9] << 16
    size = PAYLOAD_BYTES.get(msgid)
    if size is None:
        return None
    payload = frame[HEADER_BYTES : HEADER_BYTES + frame[1]].ljust(size, b"\0")[:size]
    if msgid == ITEM_INT:
        return Heard(msgid, payload[37], struct.unpack_from("<H", payload, 28)[0])
    if msgid in (REQUEST, REQUEST_INT, COUNT):
        return Heard(msgid, payload[4], struct.unpack_from("<H", payload, 0)[0])
    if msgid == REQUEST_LIST:
        return Heard(msgid, payload[2])
    return Heard(msgid, payload[3], result=payload[2])


@dataclass
class _Upload:
    mission_type: int
    count: int
    count_frame: bytes
    count_at: float
    items: dict[int, bytes] = field(default_factory=dict)
    next_seq: int = 0
    requested: bool = False
    latest_at: float = 0.0
    """When the latest item (`next_seq` - 1) was last sent."""
    latest_again: bool = False
    """The latest item has been sent more than once (no round-trip sample from its answer)."""


class Assist:
    """What both transfer assists share: `outgoing(data)` reads mavsdk's frames and hands each
    mission-protocol one to `_outgoing` under the lock; `tick()` sends what `_due` (under the lock) says
    is due; `send` puts frames on the link."""

    def __init__(
        self,
        send: Callable[[bytes], None],
        *,
        round_trip: RoundTrip | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._send = send
        self._clock = clock
        self._lock = threading.Lock()
        self.round_trip = round_trip or RoundTrip()

    def outgoing(self, data: bytes) -> None:
        """mavsdk's frames, before they are sent."""
        for frame in frames(data):
            heard = read(frame)
            if heard is not None:
                with self._lock:
                    self._outgoing(heard, frame)

    def tick(self) -> None:
        """The assist's timed send, if one is due (called often: see `raw_bridge.TICK_S`)."""
        with self._lock:
            frame = self._due()
        if frame is not None:
            self._send(frame)

    def _outgoing(self, heard: Heard, frame: bytes) -> None:
        raise NotImplementedError

    def _due(self) -> bytes | None:
        raise NotImplementedError


class UploadAssist(Assist):
    """`outgoing(data)` for mavsdk's frames, `incoming(frame)` (False: answered here) for the vehicle's,
    `tick()` now and then; `send` puts frames on the link. Thread-safe."""

    def __init__(self, send: Callable[[bytes], None], **options: object) -> None:
        super().__init__(send, **options)
        self._upload: _Upload | None = None
        self.ardupilot = False
        """The vehicle is ArduPilot: the latest item is sent again unasked when the next request is
        overdue, and an INVALID_SEQUENCE NACK (ArduPilot's answer to an item it did not ask for, after
        which it goes on) does not end the upload."""
        self.answered = 0
        """Repeated requests answered from the kept copies (kept from mavsdk)."""
        self.resent = 0
        """Items sent again unasked."""

    def _outgoing(self, heard: Heard, frame: bytes) -> None:
        if heard.msgid == COUNT:
            self._upload = _Upload(heard.mission_type, heard.seq, frame, self._clock())
        elif heard.msgid in (ACK, REQUEST_LIST):
            self._upload = None
        elif heard.msgid == ITEM_INT:
            self._keep(heard, frame)

    def _keep(self, heard: Heard, frame: bytes) -> None:
        """An item frame of the running upload (under the lock)."""
        upload = self._upload
        if upload is not None and heard.mission_type == upload.mission_type:
            upload.items[heard.seq] = frame
            if heard.seq >= upload.next_seq:
                upload.next_seq = heard.seq + 1
                upload.latest_at, upload.latest_again = self._clock(), False

    def incoming(self, frame: bytes) -> bool:
        """One frame from the vehicle: True to hand it to mavsdk, False when answered here."""
        heard = read(frame)
        if heard is None:
            return True
        with self._lock:
            upload = self._upload
            if upload is None or heard.mission_type != upload.mission_type:
                return True
            if heard.msgid == ACK:
                if not (self.ardupilot and heard.result == INVALID_SEQUENCE):
                    self._upload = None  # ArduPilot's INVALID_SEQUENCE NACK is not final (mavsdk_watch)
                return True
            if heard.msgid not in (REQUEST, REQUEST_INT):
                return True
            upload.requested = True
            kept = upload.items.get(heard.seq) if heard.seq < upload.next_seq else None
            if kept is None:
                if heard.seq == upload.next_seq and upload.next_seq > 0 and not upload.latest_again:
                    self.round_trip.sample(self._clock() - upload.latest_at)
                return True
            self.answered += 1
            if heard.seq == upload.next_seq - 1:
                upload.latest_at, upload.latest_again = self._clock(), True
        self._send(kept)
        return False

    def _due(self) -> bytes | None:
        """The COUNT again when no request has followed it for `COUNT_AGAIN_S`; with `ardupilot`, the
        latest item once more when the next request is overdue (under the lock)."""
        upload = self._upload
        if upload is None:
            return None
        now = self._clock()
        if not upload.requested:
            if now - upload.count_at < COUNT_AGAIN_S:
                return None
            upload.count_at = now
            return upload.count_frame
        latest = upload.next_seq - 1
        if not self.ardupilot or upload.latest_again or not 0 <= latest < upload.count - 1:
            return None
        if now - upload.latest_at < self.round_trip.timeout_s:
            return None
        upload.latest_at, upload.latest_again = now, True
        self.resent += 1
        return upload.items[latest]
