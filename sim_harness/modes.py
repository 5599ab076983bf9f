"""Flight modes: the harness's mode names and their HEARTBEAT / DO_SET_MODE numbers per autopilot flavour.

PX4 packs custom_mode as main mode << 16 | sub mode << 24; ArduPilot numbers its modes per vehicle type.
"""

from __future__ import annotations

from enum import StrEnum

from sim_harness.config import Autopilot, VehicleType


class Mode(StrEnum):
    MANUAL = "MANUAL"
    POSITION = "POSITION"
    HOLD = "HOLD"
    GUIDED = "GUIDED"
    TAKEOFF = "TAKEOFF"
    MISSION = "MISSION"
    RTL = "RTL"
    LAND = "LAND"


MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_AUTO_ENABLED = 4
MAV_MODE_FLAG_GUIDED_ENABLED = 8
MAV_MODE_FLAG_STABILIZE_ENABLED = 16
MAV_MODE_FLAG_SAFETY_ARMED = 128


def _px4(main: int, sub: int = 0) -> int:
    return (main << 16) | (sub << 24)


PX4_MODES: dict[Mode, int] = {
    Mode.MANUAL: _px4(1),
    Mode.POSITION: _px4(3),
    Mode.GUIDED: _px4(6),  # OFFBOARD
    Mode.TAKEOFF: _px4(4, 2),
    Mode.HOLD: _px4(4, 3),
    Mode.MISSION: _px4(4, 4),
    Mode.RTL: _px4(4, 5),
    Mode.LAND: _px4(4, 6),
}

ARDUPILOT_MODES: dict[VehicleType, dict[Mode, int]] = {
    VehicleType.COPTER: {
        Mode.MANUAL: 0, Mode.MISSION: 3, Mode.GUIDED: 4, Mode.HOLD: 5, Mode.RTL: 6, Mode.LAND: 9,
        Mode.POSITION: 16,  # POSHOLD
    },
    VehicleType.ROVER: {Mode.MANUAL: 0, Mode.HOLD: 4, Mode.POSITION: 5, Mode.MISSION: 10, Mode.RTL: 11,
                        Mode.GUIDED: 15},
    VehicleType.PLANE: {Mode.MANUAL: 0, Mode.MISSION: 10, Mode.RTL: 11, Mode.HOLD: 12, Mode.TAKEOFF: 13,
                        Mode.GUIDED: 15, Mode.LAND: 20},  # 20 = QLAND
}  # fmt: skip

AUTO_MODES = frozenset({Mode.TAKEOFF, Mode.MISSION, Mode.RTL, Mode.LAND, Mode.HOLD})


class ModeTable:
    """Encode and decode flight modes for one autopilot flavour and vehicle type."""

    def __init__(self, autopilot: Autopilot, vehicle_type: VehicleType) -> None:
        self.autopilot = autopilot
        self.numbers = PX4_MODES if autopilot == Autopilot.PX4 else ARDUPILOT_MODES[vehicle_type]
        self.by_number = {number: mode for mode, number in self.numbers.items()}

    def custom_mode(self, mode: Mode) -> int:
        return self.numbers.get(mode, self.numbers[Mode.HOLD])

    def base_mode(self, mode: Mode, *, armed: bool) -> int:
        flags = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | MAV_MODE_FLAG_STABILIZE_ENABLED
        if mode in AUTO_MODES:
            flags |= MAV_MODE_FLAG_AUTO_ENABLED | MAV_MODE_FLAG_GUIDED_ENABLED
        elif mode == Mode.GUIDED:
            flags |= MAV_MODE_FLAG_GUIDED_ENABLED
        if armed:
            flags |= MAV_MODE_FLAG_SAFETY_ARMED
        return flags

    def from_custom_mode(self, custom_mode: int) -> Mode | None:
        """A SET_MODE / HEARTBEAT custom_mode -> mode (PX4 AUTO with sub 0 reads as HOLD)."""
        if self.autopilot == Autopilot.PX4 and custom_mode == _px4(4):
            return Mode.HOLD
        return self.by_number.get(int(custom_mode))

    def from_do_set_mode(self, param2: float, param3: float) -> Mode | None:
        """MAV_CMD_DO_SET_MODE params -> mode (PX4: param2 main mode, param3 sub mode)."""
        if self.autopilot == Autopilot.PX4:
            return self.from_custom_mode(_px4(int(param2), int(param3)))
        return self.from_custom_mode(int(param2))
