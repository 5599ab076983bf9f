"""The vehicle's outgoing state messages (HEARTBEAT, positions, status, mission and fence progress)."""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Sequence

from sim_harness.config import Autopilot, VehicleConfig, VehicleType
from sim_harness.fence import Breach
from sim_harness.flight import Flight
from sim_harness.mavlink_io import mavlink, with_extensions
from sim_harness.modes import Mode, ModeTable

CAPABILITIES = (
    mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
)
MAV_TYPES = {
    VehicleType.COPTER: mavlink.MAV_TYPE_QUADROTOR,
    VehicleType.ROVER: mavlink.MAV_TYPE_GROUND_ROVER,
    VehicleType.PLANE: mavlink.MAV_TYPE_FIXED_WING,
}
MAV_AUTOPILOTS = {
    Autopilot.PX4: mavlink.MAV_AUTOPILOT_PX4,
    Autopilot.ARDUPILOT: mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
}
FIRMWARE_VERSIONS = {Autopilot.PX4: (1, 15, 0), Autopilot.ARDUPILOT: (4, 5, 0)}
SENSORS = 0x2F  # gyro, accel, mag, absolute pressure, GPS


class Telemetry:
    """Builds messages from the flight state; `clock()` is seconds since the vehicle started and `plan_ids()`
    the (mission, fence, rally) ids MISSION_CURRENT carries."""

    def __init__(
        self,
        config: VehicleConfig,
        flight: Flight,
        modes: ModeTable,
        clock: Callable[[], float],
        plan_ids: Callable[[], tuple[int, int, int]],
    ) -> None:
        self.config = config
        self.plan_ids = plan_ids
        self.flight = flight
        self.modes = modes
        self.clock = clock
        self.uid = random.Random(config.seed).getrandbits(64)

    def _time_boot_ms(self) -> int:
        return int(self.clock() * 1000) & 0xFFFFFFFF

    def heartbeat(self) -> mavlink.MAVLink_message:
        flight = self.flight
        status = mavlink.MAV_STATE_ACTIVE if flight.armed else mavlink.MAV_STATE_STANDBY
        return mavlink.MAVLink_heartbeat_message(
            MAV_TYPES[self.config.vehicle_type], MAV_AUTOPILOTS[self.config.autopilot],
            self.modes.base_mode(flight.mode, armed=flight.armed), self.modes.custom_mode(flight.mode),
            status, 3,
        )  # fmt: skip

    def autopilot_version(self) -> mavlink.MAVLink_message:
        major, minor, patch = FIRMWARE_VERSIONS[self.config.autopilot]
        version = (major << 24) | (minor << 16) | (patch << 8) | mavlink.FIRMWARE_VERSION_TYPE_OFFICIAL
        return mavlink.MAVLink_autopilot_version_message(
            CAPABILITIES, version, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, self.uid, [0] * 18
        )

    def home_position(self) -> mavlink.MAVLink_message:
        lat, lon, alt = self.config.home
        return mavlink.MAVLink_home_position_message(
            round(lat * 1e7), round(lon * 1e7), round(alt * 1000), 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0],
            0.0, 0.0, 0.0, int(self.clock() * 1e6),
        )  # fmt: skip

    def global_position(self) -> mavlink.MAVLink_message:
        flight = self.flight
        lat, lon, alt = flight.position
        ve, vn, vu = flight.velocity_m_s
        moving = math.hypot(ve, vn) > 0.1
        heading = round(math.degrees(math.atan2(ve, vn)) * 100) % 36000 if moving else 65535
        return mavlink.MAVLink_global_position_int_message(
            self._time_boot_ms(), round(lat * 1e7), round(lon * 1e7), round(alt * 1000),
            round(flight.up_m * 1000), _cm_s(vn), _cm_s(ve), _cm_s(-vu), heading,
        )  # fmt: skip

    def gps_raw(self) -> mavlink.MAVLink_message:
        lat, lon, alt = self.flight.position
        return mavlink.MAVLink_gps_raw_int_message(
            int(self.clock() * 1e6), mavlink.GPS_FIX_TYPE_3D_FIX, round(lat * 1e7), round(lon * 1e7),
            round(alt * 1000), 80, 120, 0, 65535, 12,
        )  # fmt: skip

    def sys_status(self) -> mavlink.MAVLink_message:
        return mavlink.MAVLink_sys_status_message(
            SENSORS, SENSORS, SENSORS, 150, 12600, -1, 90, 0, 0, 0, 0, 0, 0
        )

    def extended_sys_state(self) -> mavlink.MAVLink_message:
        return mavlink.MAVLink_extended_sys_state_message(
            mavlink.MAV_VTOL_STATE_UNDEFINED, self.flight.landed_state
        )

    def mission_current(self) -> mavlink.MAVLink_message:
        flight = self.flight
        total = len(flight.mission)
        if not total:
            state = mavlink.MISSION_STATE_NO_MISSION
        elif flight.mission_finished:
            state = mavlink.MISSION_STATE_COMPLETE
        elif flight.mode == Mode.MISSION and flight.armed:
            state = mavlink.MISSION_STATE_ACTIVE
        else:
            state = mavlink.MISSION_STATE_NOT_STARTED
        in_mission = 1 if flight.mode == Mode.MISSION else 2
        seq = flight.current_seq if total else 0
        current = mavlink.MAVLink_mission_current_message(seq, total, state, in_mission)
        return with_extensions(current, "III", *self.plan_ids())  # mission_id, fence_id, rally_points_id

    def fence_status(self, breaches: Sequence[Breach], *, in_breach: bool) -> mavlink.MAVLink_message:
        last = breaches[-1] if breaches else None
        return mavlink.MAVLink_fence_status_message(
            1 if in_breach else 0, len(breaches) & 0xFFFF,
            mavlink.FENCE_BREACH_BOUNDARY if last else mavlink.FENCE_BREACH_NONE,
            int(last.t_s * 1000) & 0xFFFFFFFF if last else 0, mavlink.FENCE_MITIGATE_NONE,
        )  # fmt: skip


def _cm_s(value_m_s: float) -> int:
    return max(-32768, min(32767, round(value_m_s * 100)))
