"""The vehicle side of the MAVLink mission-transfer protocol, sans I/O.

One `MissionTransfer` holds the stored mission, fence and rally lists and speaks COUNT / REQUEST(_INT) /
ITEM(_INT) / ACK / REQUEST_LIST / CLEAR_ALL for all three. `receive(message, now_s, peer=...)` and
`poll(now_s)` return an `Output` of messages to send (each addressed to a peer) and events; every timeout
comes from `now_s`, the machine never reads a clock. A new list replaces the stored one only once it is
complete and valid (atomic replace), and only one upload runs at a time: a second uploader gets DENIED.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field
from typing import TypeAlias

from missions.records import Command, Frame, MissionItemRecord, MissionResult, MissionType
from sim_harness.faults import Faults
from sim_harness.validation import item_result, list_result

Peer: TypeAlias = tuple[int, int]
"""A MAVLink endpoint as (system id, component id)."""

LISTS = (MissionType.MISSION, MissionType.FENCE, MissionType.RALLY)


@dataclass(frozen=True, slots=True)
class MissionCount:
    count: int
    mission_type: int = MissionType.MISSION
    opaque_id: int = 0
    """The list's id (MAVLink 2023 extension), sent with a download's count; 0 = unknown."""


@dataclass(frozen=True, slots=True)
class MissionRequest:
    """MISSION_REQUEST_INT, or the legacy MISSION_REQUEST when `int_message` is False."""

    seq: int
    mission_type: int = MissionType.MISSION
    int_message: bool = True


@dataclass(frozen=True, slots=True)
class MissionItem:
    """MISSION_ITEM_INT, or the legacy float MISSION_ITEM when `int_message` is False."""

    item: MissionItemRecord
    int_message: bool = True


@dataclass(frozen=True, slots=True)
class MissionAck:
    result: int
    mission_type: int = MissionType.MISSION
    opaque_id: int = 0
    """The id of the list now stored, on an upload's ACCEPTED (MAVLink 2023 extension)."""


@dataclass(frozen=True, slots=True)
class MissionRequestList:
    mission_type: int = MissionType.MISSION


@dataclass(frozen=True, slots=True)
class MissionClearAll:
    mission_type: int = MissionType.MISSION


Message: TypeAlias = (
    MissionCount | MissionRequest | MissionItem | MissionAck | MissionRequestList | MissionClearAll
)


@dataclass(frozen=True, slots=True)
class Send:
    peer: Peer
    message: Message


@dataclass(frozen=True, slots=True)
class PlanChanged:
    """A list was replaced (uploaded, cleared or set)."""

    mission_type: MissionType
    items: tuple[MissionItemRecord, ...]


@dataclass(frozen=True, slots=True)
class ItemReceived:
    """An upload accepted its `received`-th item."""

    mission_type: MissionType
    seq: int
    received: int


@dataclass(frozen=True, slots=True)
class UploadFailed:
    """An upload ended without replacing the stored list."""

    mission_type: MissionType
    result: MissionResult
    peer: Peer


@dataclass(frozen=True, slots=True)
class Denied:
    """A request was refused because another peer's upload is running."""

    peer: Peer
    mission_type: int


Event: TypeAlias = PlanChanged | ItemReceived | UploadFailed | Denied


@dataclass(slots=True)
class Output:
    sends: list[Send] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)

    def extend(self, other: Output) -> None:
        self.sends.extend(other.sends)
        self.events.extend(other.events)


@dataclass(frozen=True, slots=True)
class Flavour:
    """How an autopilot runs the protocol, as its source does under loss and duplicates.

    ArduPilot: `MissionItemProtocol` (libraries/GCS_MAVLink/MissionItemProtocol.cpp: `handle_mission_item`,
    `handle_mission_count`, `update`, `handle_mission_request_list` / `_int`) and
    `GCS_MAVLINK::handle_mission_item` (GCS_Common.cpp). PX4: `MavlinkMissionManager`
    (src/modules/mavlink/mavlink_mission.cpp: `handle_mission_item_both`, `handle_mission_count`, `send`,
    `handle_mission_request_list`, `handle_mission_request_both`).
    """

    request_int: bool = True
    """Request items with MISSION_REQUEST_INT (PX4) or the legacy MISSION_REQUEST (ArduPilot)."""
    nack_out_of_sequence: bool = False
    """An item whose seq is not the one requested, a duplicate included: ArduPilot NACKs it with
    INVALID_SEQUENCE and keeps receiving (no re-request until its timer); PX4 drops it silently."""
    home_at_seq0: bool = False
    """Mission seq 0 is home, and downloads report the vehicle's home there (ArduPilot)."""
    retry_s: float = 0.25
    """Re-request the awaited item this long after the last request (PX4 250 ms, ArduPilot 1 s + the
    link's stream slowdown), again and again."""
    give_up_s: float = 5.0
    """Abandon the upload after this long without progress (PX4 5 s, ArduPilot 8 s)."""
    any_item_keeps_alive: bool = True
    """Progress is any item from the uploader, even out of sequence (PX4's `_time_last_recv`), or only an
    accepted item (ArduPilot's `timelast_receive_ms`)."""
    cancel_on_give_up: bool = False
    """On giving up, ArduPilot sends MISSION_ACK OPERATION_CANCELLED; PX4 only goes idle."""
    restart_on_count: bool = False
    """A new MISSION_COUNT from the uploader mid-upload: ArduPilot restarts from seq 0; PX4 re-requests
    seq 0 if no item has arrived yet, else answers ERROR and carries on with the upload it has."""
    deny_busy_downloads: bool = False
    """A download request while an upload runs: ArduPilot answers DENIED to anyone asking for the list
    being uploaded (one protocol object per list); PX4 ignores the uploader's requests for any list (one
    state machine per link; another peer counts as another link, as SITL's GCS and API ports are)."""
    sequential_download: bool = True
    """PX4 serves download requests in order only: the next seq or the last one again; any other seq ends
    the download with ERROR. ArduPilot serves any seq."""
    late_item_reacks: bool = True
    """An item after the upload ended: PX4 answers the uploader's repeat of the last item with ACCEPTED
    again (its ACK was lost) and other items with ERROR; ArduPilot answers every one with ERROR."""


PX4_FLAVOUR = Flavour()
ARDUPILOT_FLAVOUR = Flavour(
    request_int=False, nack_out_of_sequence=True, home_at_seq0=True, retry_s=1.0, give_up_s=8.0,
    any_item_keeps_alive=False, cancel_on_give_up=True, restart_on_count=True, deny_busy_downloads=True,
    sequential_download=False, late_item_reacks=False,
)  # fmt: skip


_ABORTED = -2
"""A download's served count once PX4 has ended it for an unexpected request."""


@dataclass(frozen=True, slots=True)
class _Finished:
    """The last upload that ended, for a late repeat of its last item."""

    peer: Peer
    mission_type: MissionType
    count: int
    result: int
    opaque_id: int


@dataclass(slots=True)
class _Upload:
    peer: Peer
    mission_type: MissionType
    count: int
    items: list[MissionItemRecord]
    next_request_s: float
    give_up_s: float


def plan_id(items: tuple[MissionItemRecord, ...]) -> int:
    """An opaque id of a list's content, as PX4 computes one (CRC32); 0 for an empty list ("no plan")."""
    if not items:
        return 0
    data = b"".join(
        struct.pack("<HHHBBffffiif", it.seq, it.frame, it.command, it.current, it.autocontinue,
                    it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z)
        for it in items
    )  # fmt: skip
    return zlib.crc32(data) or 1


class MissionTransfer:
    """The stored lists and the protocol around them (see the module docstring)."""

    def __init__(
        self,
        *,
        max_items: int,
        capacity: dict[MissionType, int] | None = None,
        flavour: Flavour = PX4_FLAVOUR,
        reject_uploads: MissionResult | None = None,
        tamper_readback: bool = False,
        home: tuple[float, float, float] = (0.0, 0.0, 0.0),
    ) -> None:
        self.max_items = max_items
        self.capacity = dict(capacity or {})
        """Per list, when it differs from `max_items` (ArduPilot's fence on the microSD card)."""
        self.flavour = flavour
        self.faults = Faults(reject_uploads=reject_uploads, tamper_readback=tamper_readback)
        self.home = home
        self._lists: dict[MissionType, tuple[MissionItemRecord, ...]] = {kind: () for kind in LISTS}
        self._upload: _Upload | None = None
        self._finished: _Finished | None = None
        self._snapshots: dict[tuple[Peer, int], tuple[MissionItemRecord, ...]] = {}
        self._served: dict[tuple[Peer, int], int] = {}

    # ----- stored lists -------------------------------------------------------------------------------

    def stored(self, mission_type: MissionType) -> tuple[MissionItemRecord, ...]:
        """The list as stored (as uploaded)."""
        return self._lists[MissionType(mission_type)]

    def replace(self, mission_type: MissionType, items: tuple[MissionItemRecord, ...]) -> Output:
        """Store a list as if a ground station had uploaded it (no validation)."""
        kind = MissionType(mission_type)
        self._lists[kind] = tuple(items)
        return Output(events=[PlanChanged(kind, self._lists[kind])])

    @property
    def busy(self) -> bool:
        return self._upload is not None

    def home_item(self) -> MissionItemRecord:
        """ArduPilot's seq-0 item: the vehicle's home, altitude AMSL."""
        lat, lon, alt = self.home
        return MissionItemRecord(
            seq=0, frame=Frame.GLOBAL, command=Command.NAV_WAYPOINT, current=0, autocontinue=1,
            param1=0.0, param2=0.0, param3=0.0, param4=0.0,
            x=round(lat * 1e7), y=round(lon * 1e7), z=float(alt), mission_type=MissionType.MISSION,
        )  # fmt: skip

    def readback(self, mission_type: MissionType) -> tuple[MissionItemRecord, ...]:
        """What a download returns: the stored list, home at seq 0 for ArduPilot, tampered if asked."""
        kind = MissionType(mission_type)
        items = self._lists[kind]
        if kind == MissionType.MISSION and self.flavour.home_at_seq0:
            items = (self.home_item(), *items[1:])
        return self.faults.readback(items)

    # ----- protocol -----------------------------------------------------------------------------------

    def receive(self, message: Message, now_s: float, *, peer: Peer) -> Output:
        """Handle one message from `peer`; returns what to send and what happened."""
        match message:
            case MissionCount():
                return self._on_count(message, now_s, peer)
            case MissionItem():
                return self._on_item(message, now_s, peer)
            case MissionRequestList():
                return self._on_request_list(message, peer)
            case MissionRequest():
                return self._on_request(message, peer)
            case MissionAck():
                self._snapshots.pop((peer, message.mission_type), None)
                self._served.pop((peer, message.mission_type), None)
                return Output()
            case MissionClearAll():
                return self._on_clear(message, peer)
        return Output()

    def poll(self, now_s: float) -> Output:
        """Re-request a missing item, or give up on a stalled upload."""
        upload = self._upload
        if upload is None:
            return Output()
        if now_s >= upload.give_up_s:
            self._upload = None
            result = MissionResult.OPERATION_CANCELLED
            ack = Send(upload.peer, MissionAck(result, upload.mission_type))
            return Output(
                sends=[ack] if self.flavour.cancel_on_give_up else [],
                events=[UploadFailed(upload.mission_type, result, upload.peer)],
            )
        if now_s >= upload.next_request_s:
            upload.next_request_s = now_s + self.flavour.retry_s
            return Output(sends=[self._request(upload)])
        return Output()

    def next_deadline_s(self) -> float | None:
        """When `poll` next has something to do, if anything."""
        if self._upload is None:
            return None
        return min(self._upload.next_request_s, self._upload.give_up_s)

    # ----- handlers -----------------------------------------------------------------------------------

    def _denied(self, peer: Peer, mission_type: int) -> Output:
        return Output(
            sends=[Send(peer, MissionAck(MissionResult.DENIED, mission_type))],
            events=[Denied(peer, mission_type)],
        )

    def _request(self, upload: _Upload) -> Send:
        seq = len(upload.items)
        return Send(upload.peer, MissionRequest(seq, upload.mission_type, self.flavour.request_int))

    def _on_count(self, message: MissionCount, now_s: float, peer: Peer) -> Output:
        upload = self._upload
        if upload is not None and (upload.peer != peer or upload.mission_type != message.mission_type):
            # One transfer at a time, like PX4: a second uploader, or the same one for another list, waits.
            return self._denied(peer, message.mission_type)
        if message.mission_type not in LISTS:
            return Output(sends=[Send(peer, MissionAck(MissionResult.UNSUPPORTED, message.mission_type))])
        kind = MissionType(message.mission_type)
        restart = (
            self.flavour.restart_on_count
            and upload is not None
            and (upload.items or upload.count != message.count)
        )
        if upload is not None and not restart:
            # The uploader re-sent its COUNT (our request was lost, or the COUNT was duplicated).
            upload.give_up_s = now_s + self.flavour.give_up_s
            if upload.items:  # PX4: busy with this upload, which carries on
                return Output(sends=[Send(peer, MissionAck(MissionResult.ERROR, kind))])
            upload.next_request_s = now_s + self.flavour.retry_s
            return Output(sends=[self._request(upload)])
        self._upload = None
        if message.count > self.capacity.get(kind, self.max_items):
            return Output(
                sends=[Send(peer, MissionAck(MissionResult.NO_SPACE, kind))],
                events=[UploadFailed(kind, MissionResult.NO_SPACE, peer)],
            )
        if message.count <= 0:
            return self._finish(peer, kind, ())
        self._upload = _Upload(
            peer=peer, mission_type=kind, count=message.count, items=[],
            next_request_s=now_s + self.flavour.retry_s, give_up_s=now_s + self.flavour.give_up_s,
        )  # fmt: skip
        return Output(sends=[self._request(self._upload)])

    def _on_item(self, message: MissionItem, now_s: float, peer: Peer) -> Output:
        upload = self._upload
        item = message.item
        if upload is None:
            return self._late_item(item, peer)
        if upload.peer != peer or item.mission_type != upload.mission_type:
            return Output()
        if self.flavour.any_item_keeps_alive:
            upload.give_up_s = now_s + self.flavour.give_up_s
        if item.seq != len(upload.items):
            if self.flavour.nack_out_of_sequence:
                ack = MissionAck(MissionResult.INVALID_SEQUENCE, upload.mission_type)
                return Output(sends=[Send(peer, ack)])
            return Output()  # PX4: dropped; its retry timer asks again
        result = item_result(item, upload.mission_type)
        if result != MissionResult.ACCEPTED:
            self._upload = None
            return Output(
                sends=[Send(peer, MissionAck(result, upload.mission_type))],
                events=[UploadFailed(upload.mission_type, result, peer)],
            )
        upload.items.append(item)
        received = ItemReceived(upload.mission_type, item.seq, len(upload.items))
        if len(upload.items) < upload.count:
            upload.next_request_s = now_s + self.flavour.retry_s
            upload.give_up_s = now_s + self.flavour.give_up_s
            return Output(sends=[self._request(upload)], events=[received])
        self._upload = None
        out = self._finish(peer, upload.mission_type, tuple(upload.items))
        out.events.insert(0, received)
        return out

    def _late_item(self, item: MissionItemRecord, peer: Peer) -> Output:
        """An item with no upload running: a repeat whose ACK was lost, or a stray."""
        finished = self._finished
        if not self.flavour.late_item_reacks:
            return Output(sends=[Send(peer, MissionAck(MissionResult.ERROR, item.mission_type))])
        if finished is None or finished.peer != peer:
            return Output()  # PX4: "partner id mismatch", no answer
        if (
            finished.result == MissionResult.ACCEPTED
            and item.mission_type == finished.mission_type
            and item.seq == finished.count - 1
        ):
            ack = MissionAck(MissionResult.ACCEPTED, finished.mission_type, finished.opaque_id)
            return Output(sends=[Send(peer, ack)])
        return Output(sends=[Send(peer, MissionAck(MissionResult.ERROR, item.mission_type))])

    def _finish(self, peer: Peer, kind: MissionType, items: tuple[MissionItemRecord, ...]) -> Output:
        """End an upload: validate the whole list, then replace the stored one or keep it."""
        result = self.faults.upload_result(list_result(items, kind))
        opaque_id = plan_id(items) if result == MissionResult.ACCEPTED else 0
        self._finished = _Finished(peer, kind, len(items), result, opaque_id)
        out = Output(sends=[Send(peer, MissionAck(result, kind, opaque_id))])
        if result == MissionResult.ACCEPTED:
            out.extend(self.replace(kind, items))
        else:
            out.events.append(UploadFailed(kind, MissionResult(result), peer))
        return out

    def _busy_for_download(self, peer: Peer, mission_type: int) -> Output | None:
        """What a download request gets while an upload runs (see `Flavour.deny_busy_downloads`), or None."""
        upload = self._upload
        if upload is None:
            return None
        if self.flavour.deny_busy_downloads:
            return self._denied(peer, mission_type) if upload.mission_type == mission_type else None
        return Output() if upload.peer == peer else None

    def _on_request_list(self, message: MissionRequestList, peer: Peer) -> Output:
        if message.mission_type not in LISTS:
            return Output(sends=[Send(peer, MissionAck(MissionResult.UNSUPPORTED, message.mission_type))])
        busy = self._busy_for_download(peer, message.mission_type)
        if busy is not None:
            return busy
        items = self.readback(MissionType(message.mission_type))
        self._served[(peer, message.mission_type)] = 0
        if items:
            self._snapshots[(peer, message.mission_type)] = items
        count = MissionCount(
            len(items), message.mission_type, plan_id(self._lists[MissionType(message.mission_type)])
        )
        return Output(sends=[Send(peer, count)])

    def _on_request(self, message: MissionRequest, peer: Peer) -> Output:
        if message.mission_type not in LISTS:
            return Output(sends=[Send(peer, MissionAck(MissionResult.UNSUPPORTED, message.mission_type))])
        busy = self._busy_for_download(peer, message.mission_type)
        if busy is not None:
            return busy
        key = (peer, message.mission_type)
        items = self._snapshots.get(key)
        if items is None:
            items = self.readback(MissionType(message.mission_type))
        served = self._served.get(key)
        if self.flavour.sequential_download and served is not None:
            if served == _ABORTED:
                return Output()  # PX4 is idle again: a request without a transfer is ignored
            if message.seq == served:
                self._served[key] = served + 1
            elif message.seq != served - 1:  # PX4: "Req. WP was unexpected", the download ends
                self._served[key] = _ABORTED
                self._snapshots.pop(key, None)
                return Output(sends=[Send(peer, MissionAck(MissionResult.ERROR, message.mission_type))])
        if not 0 <= message.seq < len(items):
            ack = MissionAck(MissionResult.INVALID_SEQUENCE, message.mission_type)
            return Output(sends=[Send(peer, ack)])
        return Output(sends=[Send(peer, MissionItem(items[message.seq], message.int_message))])

    def _on_clear(self, message: MissionClearAll, peer: Peer) -> Output:
        if self._upload is not None and self._upload.peer != peer:
            return self._denied(peer, message.mission_type)
        if message.mission_type == MissionType.ALL:
            kinds: tuple[MissionType, ...] = LISTS
        elif message.mission_type in LISTS:
            kinds = (MissionType(message.mission_type),)
        else:
            return Output(sends=[Send(peer, MissionAck(MissionResult.UNSUPPORTED, message.mission_type))])
        self._upload = None
        out = Output(sends=[Send(peer, MissionAck(MissionResult.ACCEPTED, message.mission_type))])
        for kind in kinds:
            out.extend(self.replace(kind, ()))
        return out
