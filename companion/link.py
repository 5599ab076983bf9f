"""The pymavlink side of the link: vehicle state reads and COMMAND_LONG, the ONLY importer of mavutil.

pymavlink picks its MAVLink 1 dialect (no mission_type, so no fences) unless MAVLink 2 is asked for before the
import, and it changes process-wide state, so this module sets MAVLink 2 first, loads the common dialect,
and keeps the blocking reads in a daemon thread. The thread hands every accepted message to the asyncio
loop with `call_soon_threadsafe`, where the pure reducer `companion.vehicle_state.apply_message` folds it
into the state; BAD_DATA, unknown messages, messages from other systems and messages whose fields are out
of range are dropped and counted. A second thread sends our HEARTBEAT at 1 Hz as an onboard controller
(the vehicle's sysid, our own compid).

When the link owns the vehicle connection for mavsdk too (`on_frame`, `write_frames`: see
`companion.raw_bridge`), every frame the reader accepts is also handed to mavsdk, and mavsdk's frames go
out on this connection; the reader calls `on_tick` at least every `tick_s`. With `signing`
(`companion.link_signing`), frames without a valid signature are dropped in the reader thread before
anyone (mavsdk included) sees them, and every frame sent is signed.
A udpout socket is bound to the interface that routes to its destination (loopback for 127.0.0.1), never
to every interface as the OS would on its first send; a udpin socket talks only to the latest senders of
accepted frames (`companion.udp_peers`), not to everyone who ever sent it a datagram.
"""

from __future__ import annotations

import asyncio
import os
import socket
import threading
import time
from collections.abc import Callable
from typing import Any, Protocol

os.environ["MAVLINK20"] = "1"

from pymavlink import mavutil

from companion.errors import ConnectionTimeout
from companion.link_requests import LinkRequests
from companion.link_signing import LinkSigning, frames
from companion.udp_peers import Address, ListeningPeers, VehicleSource
from companion.vehicle_state import Position, VehicleState, apply_message
from missions.signing import Verdict

__all__ = ["COMPANION_COMPID", "MavlinkLink", "Position", "VehicleLink", "VehicleState", "mavlink"]
"""`Position` and `VehicleState` are re-exported: the session imports them from here."""

mavlink = mavutil.mavlink

COMPANION_COMPID = 196
"""MAV_COMP_ID_OBSTACLE_AVOIDANCE: ours on the pymavlink side (mavsdk's companion identity takes 195)."""

_WATCHED = {
    "HEARTBEAT",
    "GLOBAL_POSITION_INT",
    "HOME_POSITION",
    "EXTENDED_SYS_STATE",
    "MISSION_CURRENT",
    "MISSION_ITEM_REACHED",
    "FENCE_STATUS",
    "COMMAND_ACK",
    "MISSION_COUNT",
    "PARAM_VALUE",
}


class VehicleLink(Protocol):
    """The read side of a vehicle connection (pymavlink in production, sim_harness in tests)."""

    @property
    def state(self) -> VehicleState: ...

    async def wait_until(
        self, predicate: Callable[[VehicleState], bool], timeout_s: float, what: str
    ) -> VehicleState: ...

    async def command(self, command: int, *params: float, timeout_s: float = 3.0) -> None: ...

    def close(self) -> None: ...


class MavlinkLink(LinkRequests):
    """A pymavlink connection whose reads run in a thread and whose state is awaited on the asyncio loop.

    `device` is pymavlink's device string (see `companion.urls.Endpoint.pymavlink_device`). Use it as
    `async with MavlinkLink(...) as link:` from a running loop.
    """

    def __init__(
        self,
        device: str,
        *,
        baud: int = 115200,
        url: str | None = None,
        signing: LinkSigning | None = None,
        on_frame: Callable[[bytes], None] | None = None,
        on_tick: Callable[[], None] | None = None,
        tick_s: float = 0.2,
    ) -> None:
        self.url = url or device
        self._device = device
        self._baud = baud
        self._signing = signing
        self._on_frame = on_frame
        self._on_tick = on_tick
        self._tick_s = tick_s
        self.rejected = 0
        """Frames refused for their signature (see `signing.counts` for why); counted by the reader."""
        self._peers: ListeningPeers | None = None
        self._source: VehicleSource | None = None
        self._state = VehicleState()
        self._conn: Any = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._changed: asyncio.Event | None = None
        self._stop = threading.Event()
        self._send_lock = threading.Lock()
        self._threads: list[threading.Thread] = []
        self._error: BaseException | None = None
        self.dropped = 0

    # lifecycle -----------------------------------------------------------------------------------------
    async def __aenter__(self) -> MavlinkLink:
        self.open()
        return self

    async def __aexit__(self, *exc: object) -> None:
        self.close()

    def open(self) -> None:
        """Open the connection and start the reader and heartbeat threads (call from the running loop)."""
        self._loop = asyncio.get_running_loop()
        self._changed = asyncio.Event()
        try:
            self._conn = mavutil.mavlink_connection(
                self._device,
                baud=self._baud,
                source_system=1,
                source_component=COMPANION_COMPID,
                dialect="common",
                autoreconnect=True,
            )
            _bind_udpout(self._conn)
            if isinstance(self._conn, mavutil.mavudp) and self._conn.udp_server:
                self._peers = ListeningPeers(self._conn)
                self._source = VehicleSource()
        except (OSError, ValueError) as exc:
            self._close_connection()
            raise ConnectionTimeout(self.url, f"cannot open the MAVLink link: {exc}") from exc
        for target, name in ((self._read_loop, "mavlink-read"), (self._heartbeat_loop, "mavlink-heartbeat")):
            thread = threading.Thread(target=target, name=name, daemon=True)
            thread.start()
            self._threads.append(thread)

    def close(self) -> None:
        """Stop the threads and close the socket; idempotent."""
        self._stop.set()
        for thread in self._threads:
            thread.join(timeout=2.0)
        self._threads.clear()
        self._close_connection()

    def _close_connection(self) -> None:
        with self._send_lock:  # mavsdk's thread may be writing through write_frames
            conn, self._conn = self._conn, None
        if conn is not None:
            conn.close()

    @property
    def peers(self) -> tuple[Address, ...]:
        """Whom a listening UDP link sends to (empty for other links, which have one destination)."""
        return self._peers.peers if self._peers is not None else ()

    @property
    def foreign(self) -> int:
        """Frames dropped for carrying the vehicle's system id from another address (`VehicleSource`)."""
        return self._source.refused if self._source is not None else 0

    @property
    def local_port(self) -> int:
        """The UDP port this link is bound on (for `udpin:127.0.0.1:0`)."""
        return int(self._conn.port.getsockname()[1])

    # threads -------------------------------------------------------------------------------------------
    def _read_loop(self) -> None:
        try:
            while not self._stop.is_set():
                for msg, sender in self._receive():
                    if self._admit(msg, sender):
                        self._loop.call_soon_threadsafe(self._accept, msg, time.monotonic())
                if self._on_tick is not None:
                    self._on_tick()
        except Exception as exc:  # forwarded to the awaiting task, never printed and dropped
            if not self._stop.is_set():
                self._loop.call_soon_threadsafe(self._fail, exc)

    def _receive(self) -> list[tuple[Any, Address | None]]:
        """The next messages, with their sender on a listening UDP link (None elsewhere)."""
        if self._peers is not None:
            return self._peers.receive(self._tick_s)
        msg = self._conn.recv_match(blocking=True, timeout=self._tick_s)
        return [] if msg is None else [(msg, None)]

    def _admit(self, msg: Any, sender: Address | None) -> bool:
        """Reader thread: drop a frame whose signature fails, hand the others to mavsdk (when bridged);
        the sender of an accepted frame (with signing, of a validly signed one) becomes a peer."""
        if msg.get_type() == "BAD_DATA":
            return True  # counted by _accept
        frame = bytes(msg.get_msgbuf())
        # without signing every frame passes as if validly signed
        verdict = self._signing.verify(frame) if self._signing is not None else Verdict.SIGNED
        if not verdict.accepted:
            self.rejected += 1
            return False
        if sender is not None and not self._source.admit(msg, sender, time.monotonic()):
            return False  # the vehicle's system id from another address: a second vehicle, or an injector
        if sender is not None and verdict == Verdict.SIGNED:
            self._peers.heard(sender)
        if self._on_frame is not None:
            self._on_frame(frame)
        return True

    def _heartbeat_loop(self) -> None:
        while True:
            self.send(
                "heartbeat_send",
                mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
                mavlink.MAV_AUTOPILOT_INVALID,
                0,
                0,
                mavlink.MAV_STATE_ACTIVE,
            )
            if self._stop.wait(1.0):
                return

    # loop side -----------------------------------------------------------------------------------------
    def _fail(self, exc: BaseException) -> None:
        self._error = exc
        self._changed.set()

    def _accept(self, msg: Any, now_s: float) -> None:
        kind = msg.get_type()
        if kind not in _WATCHED:
            if kind == "BAD_DATA" or kind.startswith("UNKNOWN"):
                self.dropped += 1
            return
        target = self._state.system_id
        if target is not None and msg.get_srcSystem() != target:
            return
        if kind != "HEARTBEAT" and target is None:
            return
        if (
            target is not None
            and kind != "COMMAND_ACK"
            and msg.get_srcComponent() != self._state.component_id
        ):
            return
        new = apply_message(self._state, msg, now_s)
        if new is None:
            self.dropped += 1
            return
        if new.system_id != self._state.system_id and self._conn is not None:
            self._conn.mav.srcSystem = new.system_id
        self._state = new
        self._changed.set()

    def send(self, method: str, *args: Any) -> None:
        """Send the message `conn.mav.<method>(*args)` would (e.g. "heartbeat_send") under the send lock,
        from any thread; packed afresh each time, so a signed retry is never the same bytes again."""
        with self._send_lock:
            if self._conn is None:
                return
            mav = self._conn.mav
            frame = getattr(mav, method.removesuffix("_send") + "_encode")(*args).pack(mav)
            mav.seq = (mav.seq + 1) % 256
            self._write(frame)

    def write_frames(self, data: bytes) -> None:
        """Send frames built elsewhere (mavsdk's, from its thread)."""
        with self._send_lock:
            if self._conn is not None:
                self._write(data)

    def _write(self, data: bytes) -> None:
        """Send whole frames (under the send lock): signed when signing is on, to the peers on a listening
        UDP link."""
        if self._signing is not None:
            data = b"".join(signed for signed in map(self._signing.sign, frames(data)) if signed is not None)
            if not data:
                return
        if self._peers is not None:
            self._peers.write(data)
        else:
            self._conn.write(data)

    @property
    def state(self) -> VehicleState:
        """The latest vehicle state (immutable snapshot)."""
        return self._state

    async def wait_until(
        self, predicate: Callable[[VehicleState], bool], timeout_s: float, what: str
    ) -> VehicleState:
        """Wait until `predicate(state)` holds; `ConnectionTimeout` naming the URL and `what` otherwise."""
        deadline = time.monotonic() + timeout_s
        while True:
            if self._error is not None:
                raise ConnectionTimeout(self.url, f"link failed: {self._error}") from self._error
            self._changed.clear()
            if predicate(self._state):
                return self._state
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise ConnectionTimeout(self.url, f"no {what} within {timeout_s:g} s")
            try:
                await asyncio.wait_for(self._changed.wait(), remaining)
            except TimeoutError:
                continue

    async def wait_heartbeat(self, timeout_s: float) -> VehicleState:
        """Wait for the autopilot's first heartbeat."""
        return await self.wait_until(lambda s: s.system_id is not None, timeout_s, "autopilot heartbeat")

    async def wait_alive(self, timeout_s: float, *, fresh_s: float = 3.0) -> VehicleState:
        """Wait for a heartbeat newer than `fresh_s` (the link is up again after a silence)."""

        def alive(s: VehicleState) -> bool:
            return s.last_heartbeat_s is not None and time.monotonic() - s.last_heartbeat_s < fresh_s

        deadline = time.monotonic() + timeout_s
        while True:
            try:
                return await self.wait_until(
                    alive, min(1.0, max(0.0, deadline - time.monotonic())), "heartbeat"
                )
            except ConnectionTimeout:
                if time.monotonic() >= deadline:
                    raise ConnectionTimeout(self.url, f"no heartbeat within {timeout_s:g} s") from None


def _bind_udpout(conn: Any) -> None:
    """Bind a udpout socket to the local address that routes to its destination (127.0.0.1 for a loopback
    vehicle): left unbound, the OS binds it to every interface on the first send, and anyone on the
    network could then talk to the companion through it."""
    if not isinstance(conn, mavutil.mavudp) or conn.udp_server:
        return
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.connect(conn.destination_addr)  # a route lookup only: connecting UDP sends nothing
        local_host = probe.getsockname()[0]
    conn.port.bind((local_host, 0))
