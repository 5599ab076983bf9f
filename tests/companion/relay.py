"""A scripted man in the middle on loopback UDP: the companion talks to `Relay.port`, the relay to the
simulated vehicle, and a `Script` sees every MAVLink message on the way and decides what goes on.

It plays the vehicle's misbehaviour that sim_harness does not model, message by message (a request lost,
duplicated, rewritten or never repeated, an ACK too early, stray messages, a truncated datagram, a slow
or lossy link, an outage), while the harness keeps the vehicle's lists and its protocol. It runs its own
event loop in a thread, like `sim_harness.run_in_thread`.
"""

from __future__ import annotations

import asyncio
import os
import threading
from collections.abc import Callable
from dataclasses import dataclass, field

os.environ["MAVLINK20"] = "1"

from pymavlink.dialects.v20 import common as mavlink

UP = "up"
"""companion -> vehicle"""
DOWN = "down"
"""vehicle -> companion"""

Send = tuple[float, bytes]
"""(delay s, datagram)"""


@dataclass
class Script:
    """The default script forwards everything; subclasses (or `rule`) change what they need.

    `rule(relay, direction, message, data)` returns the datagrams to send on, each with a delay, or
    None to forward `data` as it came. `message` is None for a datagram that does not parse as one frame.
    """

    rule: Callable[[Relay, str, object, bytes], list[Send] | None] | None = None
    seen: list[tuple[str, str]] = field(default_factory=list)
    """(direction, message type) of every mission-protocol message, in order."""

    def __call__(self, relay: Relay, direction: str, message: object, data: bytes) -> list[Send]:
        if message is not None and message.get_type().startswith("MISSION_"):
            self.seen.append((direction, message.get_type()))
        out = self.rule(relay, direction, message, data) if self.rule is not None else None
        return [(0.0, data)] if out is None else out


class _Endpoint(asyncio.DatagramProtocol):
    def __init__(self, relay: Relay) -> None:
        self.relay = relay

    def datagram_received(self, data: bytes, addr: tuple) -> None:
        self.relay._received(data, (addr[0], addr[1]))


class Relay:
    """`Relay(vehicle_address, script)`: `.port` for the companion; `.inject(direction, message)`;
    `.stop()`. Packs injected messages as the vehicle (1, 1) going down, as the companion going up."""

    def __init__(self, vehicle: tuple[str, int], script: Script | None = None) -> None:
        self.vehicle = vehicle
        self.script = script or Script()
        self.companion: tuple[str, int] | None = None
        self.as_vehicle = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        self.as_companion = mavlink.MAVLink(None, srcSystem=1, srcComponent=195)
        self._parsers = {UP: self._parser(), DOWN: self._parser()}
        self._loop: asyncio.AbstractEventLoop | None = None
        self._transport: asyncio.DatagramTransport | None = None
        self._ready = threading.Event()
        self._stopping: asyncio.Event | None = None
        self._thread = threading.Thread(target=lambda: asyncio.run(self._serve()), daemon=True)
        self._thread.start()
        if not self._ready.wait(10.0):
            raise TimeoutError("the relay did not start")

    @staticmethod
    def _parser() -> mavlink.MAVLink:
        parser = mavlink.MAVLink(None)
        parser.robust_parsing = True
        return parser

    @property
    def port(self) -> int:
        return self._transport.get_extra_info("sockname")[1]

    async def _serve(self) -> None:
        self._loop = asyncio.get_running_loop()
        self._stopping = asyncio.Event()
        self._transport, _ = await self._loop.create_datagram_endpoint(
            lambda: _Endpoint(self), local_addr=("127.0.0.1", 0)
        )
        self._ready.set()
        await self._stopping.wait()
        self._transport.close()

    def stop(self) -> None:
        if self._loop is not None and self._thread.is_alive():
            self._loop.call_soon_threadsafe(self._stopping.set)
        self._thread.join(5.0)

    def _received(self, data: bytes, addr: tuple[str, int]) -> None:
        direction = DOWN if addr == self.vehicle else UP
        if direction == UP:
            self.companion = addr
        parser = self._parsers[direction]
        try:
            messages = [m for m in parser.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]
        except mavlink.MAVError:
            messages = []
        message = messages[0] if len(messages) == 1 else None
        for delay, out in self.script(self, direction, message, data):
            self._send_later(direction, delay, out)

    def _send_later(self, direction: str, delay_s: float, data: bytes) -> None:
        target = self.vehicle if direction == UP else self.companion
        if target is None:
            return
        if delay_s <= 0:
            self._transport.sendto(data, target)
        else:
            self._loop.call_later(delay_s, self._transport.sendto, data, target)

    def pack(self, direction: str, message: object) -> bytes:
        """A message as the vehicle sends it (DOWN) or as the companion does (UP)."""
        return message.pack(self.as_vehicle if direction == DOWN else self.as_companion)

    def inject(self, direction: str, message: object) -> None:
        """Send one extra message now (from any thread)."""
        data = self.pack(direction, message)
        self._loop.call_soon_threadsafe(self._send_later, direction, 0.0, data)
