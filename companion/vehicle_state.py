"""The vehicle's state as the link has heard it, and the pure reducer that folds one message into it.

`apply_message(state, msg, now_s)` returns the next frozen state, or None when the message is dropped
because a field is out of range, so the range checks are testable without sockets. The constants come from
pymavlink's MAVLink 2 common dialect table (a plain module of numbers and message classes); mavutil, whose
import depends on the MAVLink 2 environment switch, stays in `companion.link`.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field, replace
from typing import Any

from pymavlink.dialects.v20 import common as mavlink

_AUTOPILOTS = {mavlink.MAV_AUTOPILOT_PX4: "px4", mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA: "ardupilot"}
_NOT_VEHICLES = {
    mavlink.MAV_TYPE_GCS,
    mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
    mavlink.MAV_TYPE_GIMBAL,
    mavlink.MAV_TYPE_ADSB,
    mavlink.MAV_TYPE_CAMERA,
}


@dataclass(frozen=True, slots=True)
class Position:
    """A global position: WGS84 degrees, altitude above home and above mean sea level in metres."""

    latitude_deg: float
    longitude_deg: float
    relative_altitude_m: float
    amsl_altitude_m: float


@dataclass(frozen=True, slots=True)
class VehicleState:
    """What the link has heard from the autopilot so far; None = not heard yet."""

    system_id: int | None = None
    component_id: int | None = None
    autopilot: str | None = None
    vehicle_type: int | None = None
    armed: bool = False
    custom_mode: int = 0
    last_heartbeat_s: float | None = None
    position: Position | None = None
    home: Position | None = None
    landed_state: int | None = None
    mission_seq: int | None = None
    mission_total: int | None = None
    mission_current_s: float | None = None
    """When the last MISSION_CURRENT arrived (the link's monotonic clock)."""
    reached_seq: int | None = None
    fence_breach_count: int | None = None
    command_acks: dict[int, int] = field(default_factory=dict)
    mission_counts: dict[int, tuple[int, float]] = field(default_factory=dict)
    """The last MISSION_COUNT per mission type the vehicle sent: (count, when), to bound a download."""
    params: dict[str, float] = field(default_factory=dict)
    """PARAM_VALUE answers by name (PX4's integers decoded from their bytes)."""

    @property
    def is_ground_vehicle(self) -> bool:
        """A rover or boat: its missions start without a takeoff."""
        return self.vehicle_type in (mavlink.MAV_TYPE_GROUND_ROVER, mavlink.MAV_TYPE_SURFACE_BOAT)

    @property
    def on_ground(self) -> bool:
        """Landed (EXTENDED_SYS_STATE), or below 1 m above home when the vehicle sends no landed state."""
        if self.landed_state not in (None, mavlink.MAV_LANDED_STATE_UNDEFINED):
            return self.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND
        return not self.armed or (self.position is not None and self.position.relative_altitude_m < 1.0)


def is_vehicle_heartbeat(msg: Any) -> bool:
    """A HEARTBEAT from an autopilot (not a ground station, companion, gimbal, camera or ADS-B receiver)."""
    return msg.get_type() == "HEARTBEAT" and not (
        msg.autopilot == mavlink.MAV_AUTOPILOT_INVALID or msg.type in _NOT_VEHICLES
    )


def lat_lon_ok(lat_e7: int, lon_e7: int) -> bool:
    """A MAVLink latitude/longitude (degrees * 1e7) in range and not 0, 0 (which means "unknown")."""
    return abs(lat_e7) <= 900_000_000 and abs(lon_e7) <= 1_800_000_000 and (lat_e7, lon_e7) != (0, 0)


def _position(lat_e7: int, lon_e7: int, rel_mm: float, amsl_mm: float) -> Position | None:
    """A range-checked position from MAVLink integers, or None when the fields are implausible."""
    if not lat_lon_ok(lat_e7, lon_e7):
        return None
    if not all(math.isfinite(v) and abs(v) < 1e8 for v in (rel_mm, amsl_mm)):
        return None
    return Position(lat_e7 / 1e7, lon_e7 / 1e7, rel_mm / 1000.0, amsl_mm / 1000.0)


_INTEGER_PARAM_TYPES = {
    mavlink.MAV_PARAM_TYPE_UINT8, mavlink.MAV_PARAM_TYPE_INT8, mavlink.MAV_PARAM_TYPE_UINT16,
    mavlink.MAV_PARAM_TYPE_INT16, mavlink.MAV_PARAM_TYPE_UINT32, mavlink.MAV_PARAM_TYPE_INT32,
}  # fmt: skip


def _param_value(msg: Any, *, bytewise: bool) -> float | None:
    """A PARAM_VALUE's number: PX4 sends integers as their bytes in the float, ArduPilot casts them."""
    value = float(msg.param_value)
    if bytewise and msg.param_type in _INTEGER_PARAM_TYPES:
        value = float(struct.unpack("<i", struct.pack("<f", value))[0])
    return value if math.isfinite(value) else None


def apply_message(state: VehicleState, msg: Any, now_s: float) -> VehicleState | None:
    """The state after one message from the autopilot, or None when the message is dropped (out of range).

    Pure, so the range checks are testable without sockets.
    """
    kind = msg.get_type()
    if kind == "HEARTBEAT":
        if not is_vehicle_heartbeat(msg):
            return None
        return replace(
            state,
            system_id=msg.get_srcSystem(),
            component_id=msg.get_srcComponent(),
            autopilot=_AUTOPILOTS.get(msg.autopilot, "generic"),
            vehicle_type=msg.type,
            armed=bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED),
            custom_mode=msg.custom_mode,
            last_heartbeat_s=now_s,
        )
    if kind == "GLOBAL_POSITION_INT":
        pos = _position(msg.lat, msg.lon, msg.relative_alt, msg.alt)
        return None if pos is None else replace(state, position=pos)
    if kind == "HOME_POSITION":
        home = _position(msg.latitude, msg.longitude, 0.0, msg.altitude)
        return None if home is None else replace(state, home=home)
    if kind == "EXTENDED_SYS_STATE":
        if not 0 <= msg.landed_state <= mavlink.MAV_LANDED_STATE_LANDING:
            return None
        return replace(state, landed_state=msg.landed_state)
    if kind == "MISSION_CURRENT":
        if msg.total != 65535 and msg.seq > msg.total:
            return None
        total = None if msg.total == 65535 else msg.total
        return replace(state, mission_seq=msg.seq, mission_total=total, mission_current_s=now_s)
    if kind == "MISSION_ITEM_REACHED":
        return replace(state, reached_seq=msg.seq)
    if kind == "FENCE_STATUS":
        return replace(state, fence_breach_count=msg.breach_count)
    if kind == "MISSION_COUNT":
        if msg.mission_type not in (0, 1, 2):
            return None
        return replace(state, mission_counts={**state.mission_counts, msg.mission_type: (msg.count, now_s)})
    if kind == "PARAM_VALUE":
        value = _param_value(msg, bytewise=state.autopilot == "px4")
        if value is None:
            return None
        return replace(state, params={**state.params, str(msg.param_id): value})
    if kind == "COMMAND_ACK":
        return replace(state, command_acks={**state.command_acks, msg.command: msg.result})
    return None
