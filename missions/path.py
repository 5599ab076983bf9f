"""Planner path (metres) -> a mission an autopilot accepts."""

from __future__ import annotations

from collections.abc import Sequence

from .errors import MissionValidationError
from .frame import LocalFrame
from .model import AltitudeFrame, FinalAction, Mission, Waypoint, as_choice
from .records import Command

SPEED_TYPE_GROUND = 1.0
"""DO_CHANGE_SPEED param1: ground speed (0 would be airspeed)."""


def path_to_mission(
    path_m: Sequence[tuple[float, float]],
    frame: LocalFrame,
    *,
    cruise_altitude_m: float,
    takeoff: bool,
    final_action: FinalAction | str | None = None,
    speed_m_s: float | None = None,
    home: Waypoint,
    altitude_frame: AltitudeFrame | str = AltitudeFrame.RELATIVE,
    acceptance_radius_m: float | None = None,
) -> Mission:
    """A mission flying `path_m` (east, north metres in `frame`) at `cruise_altitude_m`.

    Items: NAV_TAKEOFF at the first point (when `takeoff`, for multicopters and VTOL) or a waypoint
    there; DO_CHANGE_SPEED (ground speed) when `speed_m_s` is given; one NAV_WAYPOINT per further
    point; then NAV_LAND at the last point, NAV_RETURN_TO_LAUNCH or NAV_LOITER_UNLIM at the last point.
    Altitudes are relative to home by default; with `altitude_frame="amsl"` they are home's AMSL
    altitude + `cruise_altitude_m`. `home` becomes the mission's planned home.
    """
    points = [tuple(map(float, p)) for p in path_m]
    if not points:
        raise MissionValidationError("the path has no points")
    if not cruise_altitude_m > 0:
        raise MissionValidationError(f"cruise altitude {cruise_altitude_m!r} m must be > 0")
    if speed_m_s is not None and not speed_m_s > 0:
        raise MissionValidationError(f"speed {speed_m_s!r} m/s must be > 0")
    action = None if final_action is None else as_choice(FinalAction, final_action, "final_action")
    altitude_frame = as_choice(AltitudeFrame, altitude_frame, "altitude_frame")
    altitude = cruise_altitude_m
    if altitude_frame == AltitudeFrame.AMSL:
        if home.altitude_m is None:
            raise MissionValidationError("AMSL altitudes need the home altitude")
        altitude = home.altitude_m + cruise_altitude_m
    elif altitude_frame == AltitudeFrame.TERRAIN:
        raise MissionValidationError(
            "terrain-relative cruise altitudes are not supported; use relative or amsl"
        )
    positions = [frame.to_global(east, north) for east, north in points]

    def waypoint(position: tuple[float, float], command: Command = Command.NAV_WAYPOINT) -> Waypoint:
        return Waypoint(
            *position,
            altitude,
            frame=altitude_frame,
            command=command,
            acceptance_radius_m=acceptance_radius_m if command == Command.NAV_WAYPOINT else None,
        )

    items = [waypoint(positions[0], Command.NAV_TAKEOFF if takeoff else Command.NAV_WAYPOINT)]
    if speed_m_s is not None:
        items.append(
            Waypoint(
                None, None, command=Command.DO_CHANGE_SPEED, params=(SPEED_TYPE_GROUND, speed_m_s, -1.0, 0.0)
            )
        )
    items += [waypoint(p) for p in positions[1:]]
    if action == FinalAction.LAND:
        items.append(Waypoint(*positions[-1], 0.0, frame=altitude_frame, command=Command.NAV_LAND))
    elif action == FinalAction.RTL:
        items.append(Waypoint(None, None, command=Command.NAV_RETURN_TO_LAUNCH, params=(0.0, 0.0, 0.0, 0.0)))
    elif action == FinalAction.LOITER:
        items.append(waypoint(positions[-1], Command.NAV_LOITER_UNLIM))
    return Mission(tuple(items), home=home)
