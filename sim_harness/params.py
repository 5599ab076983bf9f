"""A small parameter set, per autopilot flavour and vehicle type, served over the MAVLink parameter protocol.

Enough for ground stations that load parameters on connect (QGroundControl, MAVProxy) and for the
ones that tune the vehicle: the speed, climb-rate, takeoff and RTL altitude parameters drive the flight.
The waypoint acceptance radius and a plane's cruise airspeed and roll limit are served with each
autopilot's documented default and units, for a companion that shapes its missions to them: ArduCopter
WPNAV_RADIUS 200 cm, ArduRover WP_RADIUS 2 m, ArduPlane WP_RADIUS 90 m, AIRSPEED_CRUISE 12 m/s and
ROLL_LIMIT_DEG 45; PX4 NAV_ACC_RAD 10 m, and for fixed-wing FW_AIRSPD_TRIM 15 m/s and FW_R_LIM 50 deg.
Integers travel as PX4 does (bytewise in the float) or as ArduPilot does (cast to float).
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from sim_harness.config import Autopilot, VehicleType

MAV_PARAM_TYPE_INT32 = 6
MAV_PARAM_TYPE_REAL32 = 9


@dataclass(frozen=True, slots=True)
class ParamSpec:
    name: str
    integer: bool
    scale: float = 1.0
    """Wire value = role value * scale (ArduPilot keeps speeds in cm/s and altitudes in cm)."""
    role: str | None = None
    """Which flight setting the parameter drives: ground_speed, climb_rate, takeoff_alt, rtl_alt."""


PX4_PARAMS = (
    ParamSpec("MPC_XY_CRUISE", False, role="ground_speed"),
    ParamSpec("MPC_Z_VEL_MAX_UP", False, role="climb_rate"),
    ParamSpec("MIS_TAKEOFF_ALT", False, role="takeoff_alt"),
    ParamSpec("RTL_RETURN_ALT", False, role="rtl_alt"),
    ParamSpec("GF_ACTION", True),
    ParamSpec("MAV_SYS_ID", True),
    ParamSpec("MAV_COMP_ID", True),
)
ARDUPILOT_PARAMS = (
    ParamSpec("WPNAV_SPEED", False, 100.0, role="ground_speed"),
    ParamSpec("WPNAV_SPEED_UP", False, 100.0, role="climb_rate"),
    ParamSpec("PILOT_TKOFF_ALT", False, 100.0, role="takeoff_alt"),
    ParamSpec("RTL_ALT", False, 100.0, role="rtl_alt"),
    ParamSpec("FENCE_ENABLE", True),
    ParamSpec("FENCE_ACTION", True),
    ParamSpec("SYSID_THISMAV", True),
    ParamSpec("BRD_SD_FENCE", True),
)
NAVIGATION_PARAMS = {
    (Autopilot.PX4, VehicleType.COPTER): (ParamSpec("NAV_ACC_RAD", False),),
    (Autopilot.PX4, VehicleType.ROVER): (ParamSpec("NAV_ACC_RAD", False),),
    (Autopilot.PX4, VehicleType.PLANE): (
        ParamSpec("NAV_ACC_RAD", False), ParamSpec("FW_AIRSPD_TRIM", False), ParamSpec("FW_R_LIM", False),
    ),
    (Autopilot.ARDUPILOT, VehicleType.COPTER): (ParamSpec("WPNAV_RADIUS", False),),
    (Autopilot.ARDUPILOT, VehicleType.ROVER): (ParamSpec("WP_RADIUS", False),),
    (Autopilot.ARDUPILOT, VehicleType.PLANE): (
        ParamSpec("WP_RADIUS", True), ParamSpec("AIRSPEED_CRUISE", False), ParamSpec("ROLL_LIMIT_DEG", False),
    ),
}  # fmt: skip
"""How each vehicle navigates its missions (values in `NAVIGATION_DEFAULTS`); they drive nothing here."""
NAVIGATION_DEFAULTS = {
    (Autopilot.PX4, "NAV_ACC_RAD"): 10.0,  # m (navigator_params.c)
    (Autopilot.PX4, "FW_AIRSPD_TRIM"): 15.0,  # m/s
    (Autopilot.PX4, "FW_R_LIM"): 50.0,  # deg
    (Autopilot.ARDUPILOT, "WPNAV_RADIUS"): 200.0,  # cm (AC_WPNav WPNAV_WP_RADIUS_CM)
    (Autopilot.ARDUPILOT, "AIRSPEED_CRUISE"): 12.0,  # m/s (ArduPlane config.h)
    (Autopilot.ARDUPILOT, "ROLL_LIMIT_DEG"): 45.0,  # deg
}
"""Each autopilot's documented default, in its units; ArduPilot's WP_RADIUS is per vehicle below."""
WP_RADIUS_DEFAULTS = {VehicleType.ROVER: 2.0, VehicleType.PLANE: 90.0}
"""ArduRover WP_RADIUS 2 m, ArduPlane WP_RADIUS 90 m (ArduPlane config.h WP_RADIUS_DEFAULT)."""
FIXED_VALUES = {"GF_ACTION": 0, "MAV_SYS_ID": 1, "MAV_COMP_ID": 1, "FENCE_ENABLE": 1, "FENCE_ACTION": 0,
                "SYSID_THISMAV": 1, "BRD_SD_FENCE": 0}  # fmt: skip
"""The parameters that drive nothing: fence action 0 = report only, which is what the harness does;
BRD_SD_FENCE (kB of microSD fence storage, `VehicleConfig.sd_fence_kb`) sizes the fence, fixed at start."""


def _default(autopilot: Autopilot, vehicle_type: VehicleType, name: str) -> float:
    if name == "WP_RADIUS":
        return WP_RADIUS_DEFAULTS[vehicle_type]
    return NAVIGATION_DEFAULTS.get((autopilot, name), FIXED_VALUES.get(name, 0))


class Parameters:
    """Parameter values by name, with the flavour's wire encoding."""

    def __init__(
        self,
        autopilot: Autopilot,
        roles: dict[str, float],
        vehicle_type: VehicleType = VehicleType.COPTER,
        *,
        fixed: dict[str, float] | None = None,
    ) -> None:
        """`fixed`: values of the flavour's parameters that the configuration sets (others: defaults)."""
        autopilot, vehicle_type = Autopilot(autopilot), VehicleType(vehicle_type)
        self.bytewise = autopilot == Autopilot.PX4
        self.specs = (PX4_PARAMS if self.bytewise else ARDUPILOT_PARAMS) + NAVIGATION_PARAMS[
            (autopilot, vehicle_type)
        ]
        self.index = {spec.name: i for i, spec in enumerate(self.specs)}
        self.values: dict[str, float] = {}
        for spec in self.specs:
            role_value = roles.get(spec.role) if spec.role else None
            value = (
                role_value * spec.scale
                if role_value is not None
                else (fixed or {}).get(spec.name, _default(autopilot, vehicle_type, spec.name))
            )
            self.values[spec.name] = round(value) if spec.integer else float(value)

    def __len__(self) -> int:
        return len(self.specs)

    def name_of(self, index: int) -> str | None:
        return self.specs[index].name if 0 <= index < len(self.specs) else None

    def wire(self, name: str) -> tuple[bytes, float, int, int, int]:
        """PARAM_VALUE fields: (param_id, param_value, param_type, param_count, param_index)."""
        spec = self.specs[self.index[name]]
        value = self.values[name]
        if spec.integer:
            number = struct.unpack("<f", struct.pack("<i", int(value)))[0] if self.bytewise else float(value)
            kind = MAV_PARAM_TYPE_INT32
        else:
            number, kind = float(value), MAV_PARAM_TYPE_REAL32
        return name.encode(), number, kind, len(self.specs), self.index[name]

    def set(self, name: str, wire_value: float, wire_type: int) -> tuple[str, float] | None:
        """Store a PARAM_SET; returns (role, role value) when it drives the flight, else None.

        Unknown names and out-of-range values are ignored, as the autopilots do (they answer with the
        value they kept)."""
        if name not in self.index:
            return None
        spec = self.specs[self.index[name]]
        if spec.integer:
            if self.bytewise and wire_type == MAV_PARAM_TYPE_INT32:
                value = struct.unpack("<i", struct.pack("<f", wire_value))[0]
            elif math.isfinite(wire_value):
                value = round(wire_value)
            else:
                return None
        else:
            value = float(wire_value)
        if spec.role is not None and not (math.isfinite(value) and value > 0):
            return None
        self.values[name] = value
        return (spec.role, value / spec.scale) if spec.role else None
