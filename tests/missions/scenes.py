"""Named test scenes for the missions tests (positions near Zurich, metres from there)."""

from __future__ import annotations

from missions import AltitudeFrame, Circle, Command, Fence, LocalFrame, Mission, RallyPoint, Waypoint

ORIGIN = (47.397742, 8.545594)
FRAME = LocalFrame(*ORIGIN, 488.0)
HOME = Waypoint(*ORIGIN, 488.0, frame=AltitudeFrame.AMSL)


def ll(east_m: float, north_m: float) -> tuple[float, float]:
    return FRAME.to_global(east_m, north_m)


def square(cx: float, cy: float, half: float) -> tuple[tuple[float, float], ...]:
    return tuple(
        ll(cx + dx, cy + dy) for dx, dy in ((-half, -half), (half, -half), (half, half), (-half, half))
    )


FENCE = Fence(
    inclusion_polygons=(
        tuple(ll(e, n) for e, n in ((-400, -300), (500, -300), (500, 400), (0, 100), (-400, 400))),
    ),
    exclusion_polygons=(square(100, 0, 40), square(-150, 150, 30)),
    inclusion_circles=(Circle(*ll(0, 0), 600.0),),
    exclusion_circles=(Circle(*ll(250, 150), 35.5), Circle(*ll(-200, -150), 20.0)),
    return_point=ll(-10, -10),
)

RALLY = (RallyPoint(*ll(30, 40), 25.0), RallyPoint(*ll(-60, 20), 15.5))

MISSION = Mission(
    (
        Waypoint(*ll(0, 0), 20.0, command=Command.NAV_TAKEOFF),
        Waypoint(None, None, command=Command.DO_CHANGE_SPEED, params=(1.0, 7.5, -1.0, 0.0)),
        Waypoint(*ll(100.123456, 200.654321), 30.25, acceptance_radius_m=2.5),
        Waypoint(*ll(300, -50), 41.0, frame=AltitudeFrame.AMSL, params=(3.0, 0.0, 1.5, 90.0)),
        Waypoint(
            *ll(320, -60),
            12.0,
            frame=AltitudeFrame.TERRAIN,
            command=Command.NAV_LOITER_TIME,
            params=(10.0, 0.0, 20.0, None),
        ),
        Waypoint(*ll(330, -70), 40.0, command=Command.NAV_LOITER_TURNS, params=(2.0, 0.0, 25.0, 0.0)),
        Waypoint(None, None, command=Command.DO_SET_SERVO, params=(9.0, 1900.0, 0.0, 0.0)),
        Waypoint(None, None, command=Command.CONDITION_YAW, params=(90.0, 20.0, 1.0, 0.0)),
        Waypoint(*ll(350, -80), 0.0, command=Command.NAV_LAND),
        Waypoint(None, None, command=Command.NAV_RETURN_TO_LAUNCH, params=(0.0, 0.0, 0.0, 0.0)),
    ),
    home=HOME,
)
