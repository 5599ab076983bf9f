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
The state ends with the vehicle's or mavsdk's MISSION_ACK, a new COUNT or a download's request list.
"""

from __future__ import annotations

import struct
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

from companion.link_signing import frames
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
COUNT_AGAIN_S = 1.0


@dataclass(frozen=True, slots=True)
class Heard:
    """The fields of a mission-protocol frame that the assist needs."""

    msgid: int
    mission_type: int
    seq: int = -1
    """The item's or request's sequence number (the count for MISSION_COUNT); -1 for an ACK."""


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
    return Heard(msgid, payload[3])


@dataclass
class _Upload:
    mission_type: int
    count_frame: bytes
    count_at: float
    items: dict[int, bytes] = field(default_factory=dict)
    next_seq: int = 0
    requested: bool = False


class UploadAssist:
    """`outgoing(data)` for mavsdk's frames, `incoming(frame)` (False: answered here) for the vehicle's,
    `tick()` now and then; `send` puts frames on the link. Thread-safe."""

    def __init__(self, send: Callable[[bytes], None], *, clock: Callable[[], float] = time.monotonic) -> None:
        self._send = send
        self._clock = clock
        self._lock = threading.Lock()
        self._upload: _Upload | None = None
        self.answered = 0
        """Repeated requests answered from the kept copies (kept from mavsdk)."""

    def outgoing(self, data: bytes) -> None:
        """mavsdk's frames, before they are sent."""
        for frame in frames(data):
            heard = read(frame)
            if heard is None:
                continue
            with self._lock:
                if heard.msgid == COUNT:
                    self._upload = _Upload(heard.mission_type, frame, self._clock())
                elif heard.msgid in (ACK, REQUEST_LIST):
                    self._upload = None
                elif heard.msgid == ITEM_INT:
                    self._keep(heard, frame)

    def _keep(self, heard: Heard, frame: bytes) -> None:
        """An item frame of the running upload (under the lock)."""
        upload = self._upload
        if upload is not None and heard.mission_type == upload.mission_type:
            upload.items[heard.seq] = frame
            upload.next_seq = max(upload.next_seq, heard.seq + 1)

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
                self._upload = None
                return True
            if heard.msgid not in (REQUEST, REQUEST_INT):
                return True
            upload.requested = True
            kept = upload.items.get(heard.seq) if heard.seq < upload.next_seq else None
            if kept is None:
                return True
            self.answered += 1
        self._send(kept)
        return False

    def tick(self) -> None:
        """Send the COUNT again when no request has followed it for `COUNT_AGAIN_S`."""
        with self._lock:
            upload = self._upload
            if upload is None or upload.requested or self._clock() - upload.count_at < COUNT_AGAIN_S:
                return
            upload.count_at = self._clock()
            frame = upload.count_frame
        self._send(frame)
