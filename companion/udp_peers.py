"""Whom a listening UDP link (`udpin://`) talks to: the latest few senders of frames we accepted.

pymavlink 2.4.50's `udpin` socket sends every frame to every address that ever sent it a datagram, garbage
included and without limit, so anyone who can reach the port receives the companion's traffic (mavsdk's
commands included) and can grow that set for ever. Here the link reads whole datagrams itself, so each
frame is known with the address it came from, and only senders of accepted frames (with signing: of
validly signed frames) become peers, at most `MAX_PEERS` of them, the least recently heard dropped first.
Each datagram is parsed on its own: a frame cut short at the end of one (UDP frames never continue in the
next) cannot swallow the first frame of the next, as pymavlink's parse state carried across would.

The vehicle is one address (`VehicleSource`): frames in its system id from any other address are dropped,
so a second vehicle with the same id, or an unsigned injector, reaching the port is not mixed into the
vehicle's state or its mission transfers (the link-fault bench once planned at a stray simulated
vehicle's home, 16,489 km from its own, while its own HOME_POSITION was delayed 200 ms).
"""

from __future__ import annotations

import contextlib
import errno
import math
import select
from collections import OrderedDict
from typing import Any

from pymavlink.dialects.v20.common import MAVError, MAVLink

from companion.vehicle_state import is_vehicle_heartbeat

Address = tuple[str, int]
MAX_PEERS = 8
HOLD_S = 3.0
"""How long the vehicle's address keeps it after its last frame: as long as mavsdk takes to declare a
vehicle lost (3 s without a heartbeat); after that a vehicle heartbeat from another address (a restarted
autopilot or router with a new source port) becomes the vehicle."""
DATAGRAM_BYTES = 65535
_QUIET = (errno.EAGAIN, errno.EWOULDBLOCK, errno.ECONNREFUSED, errno.EINTR)


class ListeningPeers:
    """The receive and send side of a pymavlink `mavudp` server connection (`conn.udp_server`)."""

    def __init__(self, conn: Any) -> None:
        self._conn = conn
        self._peers: OrderedDict[Address, None] = OrderedDict()

    @property
    def peers(self) -> tuple[Address, ...]:
        return tuple(self._peers)

    def receive(self, timeout_s: float) -> list[tuple[Any, Address]]:
        """The messages of the next datagram with its sender (empty after `timeout_s` of silence)."""
        port = self._conn.port
        readable, _, _ = select.select([port], [], [], timeout_s)
        if not readable:
            return []
        try:
            data, sender = port.recvfrom(DATAGRAM_BYTES)
        except OSError as exc:
            if exc.errno in _QUIET:
                return []
            raise
        parser = MAVLink(None)
        parser.robust_parsing = True
        try:
            messages = parser.parse_buffer(data) or []
        except MAVError:
            return []
        return [(message, (sender[0], sender[1])) for message in messages]

    def heard(self, address: Address) -> None:
        """`address` sent a frame we accepted: talk to it (it becomes the most recent peer)."""
        self._peers[address] = None
        self._peers.move_to_end(address)
        while len(self._peers) > MAX_PEERS:
            self._peers.popitem(last=False)

    def write(self, data: bytes) -> None:
        for address in tuple(self._peers):
            with contextlib.suppress(OSError):  # a peer gone (ICMP unreachable) is not the link failing
                self._conn.port.sendto(data, address)


class VehicleSource:
    """Which address speaks for the vehicle on a listening link: the sender of the first autopilot
    HEARTBEAT, held while it keeps sending (`hold_s`). `admit` is False for a frame in the vehicle's
    system id from another address; other systems (a ground station) pass, as before. Pure: the caller
    gives the clock."""

    def __init__(self, hold_s: float = HOLD_S) -> None:
        self.hold_s = hold_s
        self.address: Address | None = None
        self.system_id: int | None = None
        self._last_s = -math.inf
        self.refused = 0
        """Frames dropped for coming from another address than the vehicle's."""

    def admit(self, msg: Any, sender: Address, now_s: float) -> bool:
        held = self.address is not None and now_s - self._last_s <= self.hold_s
        if not held and is_vehicle_heartbeat(msg):
            self.address, self.system_id = sender, msg.get_srcSystem()
        if self.address is None or msg.get_srcSystem() != self.system_id:
            return True
        if sender == self.address:
            self._last_s = now_s
            return True
        self.refused += 1
        return False
