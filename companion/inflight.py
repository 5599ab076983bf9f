"""Replacing the mission of a vehicle that is flying it: upload with the continuing item flagged current,
then, unless MISSION_CURRENT shows the vehicle took the flag, set that item explicitly (MISSION_SET_CURRENT),
confirmed by MISSION_CURRENT.

PX4 makes the flagged item current as it accepts the upload, so it never falls back to seq 0, and is not
sent a set: by the time one arrives it may have reached that item and gone on, and the set would send it
back. ArduPilot ignores the flag and keeps its index (and flies the command it had loaded until that is
restarted), so the explicit set right after the upload is what moves it. Which item continues is
`companion.resume`'s call.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

from companion.capacity import upload_within_capacity
from companion.errors import ConnectionTimeout, VehicleProtocolError
from companion.resume import continuing_seq, flying_seq, with_current
from companion.session import VehicleSession
from companion.vehicle_state import VehicleState
from missions.records import MissionItemRecord, MissionType

FLAG_WAIT_S = 2.0
"""How long a replacement waits for PX4's MISSION_CURRENT (about 1 Hz) to show it took the upload's
current flag before it sets the item itself."""

RESEND_S = 0.5
"""MISSION_SET_CURRENT is re-sent this often until MISSION_CURRENT confirms it (the spec's message has no
acknowledgement of its own)."""


async def set_current(vehicle: VehicleSession, seq: int, *, timeout_s: float) -> None:
    """Make item `seq` current: MISSION_SET_CURRENT until a MISSION_CURRENT heard after it names `seq` (or
    the vehicle reports it reached); `ConnectionTimeout` after `timeout_s`."""
    link = vehicle.link
    sent_s = time.monotonic()
    deadline = sent_s + timeout_s

    def confirmed(state: VehicleState) -> bool:
        return _current_since(state, sent_s) == seq or state.reached_seq == seq

    while True:
        state = link.state
        link.send("mission_set_current_send", state.system_id or 1, state.component_id or 1, seq)
        try:
            await link.wait_until(confirmed, max(0.01, min(RESEND_S, deadline - time.monotonic())), "")
            return
        except ConnectionTimeout:
            if time.monotonic() >= deadline:
                raise ConnectionTimeout(
                    link.url, f"MISSION_CURRENT did not confirm item {seq} within {timeout_s:g} s"
                ) from None


async def replace_in_flight(vehicle: VehicleSession, items: Sequence[MissionItemRecord], seq: int) -> None:
    """Upload `items` (verified) with item `seq` flagged current, then set it current explicitly unless
    the vehicle reports it took the flag (PX4): a set sent after the vehicle reached `seq` would send it
    back to an item it has flown."""
    vehicle.log(f"the vehicle is flying its mission: uploading with item {seq} current")
    await upload_within_capacity(vehicle, MissionType.MISSION, list(with_current(items, seq)))
    if vehicle.autopilot == "px4" and await _took_the_flag(vehicle, seq, len(items)):
        vehicle.log(f"item {seq} is current (the upload's flag, confirmed by MISSION_CURRENT)")
        return
    await set_current(vehicle, seq, timeout_s=vehicle.options.timeout_s)
    vehicle.log(f"item {seq} is current (MISSION_CURRENT)")


async def _took_the_flag(vehicle: VehicleSession, seq: int, total: int) -> bool:
    """Whether a MISSION_CURRENT heard after the (verified) upload names item `seq` of the new mission or
    a later one, within FLAG_WAIT_S: the vehicle made the flagged item current, and may have flown on."""
    link = vehicle.link
    after_s = time.monotonic()

    def took(state: VehicleState) -> bool:
        current = _current_since(state, after_s)
        return current is not None and current >= seq and state.mission_total == total

    try:
        await link.wait_until(took, FLAG_WAIT_S, "")
    except ConnectionTimeout:
        return False
    return True


def _current_since(state: VehicleState, since_s: float) -> int | None:
    """The current item of the last MISSION_CURRENT, if it was heard at `since_s` or later."""
    heard = state.mission_current_s is not None and state.mission_current_s >= since_s
    return state.mission_seq if heard else None


async def upload_repair(
    vehicle: VehicleSession,
    old: Sequence[MissionItemRecord],
    flying: int | None,
    new: Sequence[MissionItemRecord],
    detours: Sequence[int],
) -> None:
    """Upload a repaired mission; a vehicle that was flying item `flying` of `old` goes on at the item of
    `new` that continues its flight (the first detour point of its re-planned leg, or the same target)."""
    if flying is None:
        await upload_within_capacity(vehicle, MissionType.MISSION, list(new), previous=old)
        return
    try:
        seq = continuing_seq(old, flying, new, detours)
    except ValueError as exc:
        raise VehicleProtocolError("MISSION_CURRENT", flying, str(exc)) from exc
    await replace_in_flight(vehicle, new, seq)


async def upload_route(vehicle: VehicleSession, items: Sequence[MissionItemRecord]) -> None:
    """Upload a new route; a vehicle flying a mission goes on at the route's first leg, not at whatever
    its old index points to in the new list (the item after the waypoint at its own position)."""
    if flying_seq(vehicle.state) is None:
        await upload_within_capacity(vehicle, MissionType.MISSION, list(items))
        return
    first = 1 if vehicle.autopilot == "ardupilot" else 0  # ArduPilot's seq 0 is home
    await replace_in_flight(vehicle, items, min(first + 1, len(items) - 1))
