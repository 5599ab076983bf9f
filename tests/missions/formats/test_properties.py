"""Property tests: random fences, missions and scenarios survive every codec exactly."""

import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from missions import (
    AltitudeFrame,
    Circle,
    Command,
    Fence,
    LocalFrame,
    Mission,
    PlanDocument,
    RallyPoint,
    Scenario,
    Waypoint,
    fence_to_items,
    items_to_fence,
)
from missions.formats import geojson, qgc_plan, scenario, waypoints

SETTINGS = settings(
    max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)

latitudes = st.floats(-80.0, 80.0, allow_nan=False).filter(bool)  # (0, 0) is the wire's "no position"
longitudes = st.floats(-179.0, 179.0, allow_nan=False)
offsets = st.floats(-2_000.0, 2_000.0, allow_nan=False)
altitudes = st.floats(-100.0, 5_000.0, allow_nan=False)


@st.composite
def regular_polygons(draw, frame):
    """A random convex polygon: a jittered regular n-gon in metres, then lat/lon (always simple)."""
    sides = draw(st.integers(3, 9))
    east, north = draw(offsets), draw(offsets)
    radius = draw(st.floats(5.0, 300.0))
    phase = draw(st.floats(0.0, 2 * math.pi))
    return tuple(
        frame.to_global(
            east + radius * math.cos(phase + 2 * math.pi * k / sides),
            north + radius * math.sin(phase + 2 * math.pi * k / sides),
        )
        for k in range(sides)
    )


@st.composite
def fences(draw):
    frame = LocalFrame(draw(latitudes), draw(longitudes))
    polygons = st.lists(regular_polygons(frame), max_size=3)
    circles = st.lists(
        st.builds(
            lambda p, r: Circle(*frame.to_global(*p), r), st.tuples(offsets, offsets), st.floats(0.5, 900.0)
        ),
        max_size=3,
    )
    return Fence(
        inclusion_polygons=draw(polygons),
        exclusion_polygons=draw(polygons),
        inclusion_circles=draw(circles),
        exclusion_circles=draw(circles),
        return_point=draw(st.none() | st.builds(frame.to_global, offsets, offsets)),
    )


optional_params = st.none() | st.floats(-1e4, 1e4, allow_nan=False)
waypoint_items = st.builds(
    lambda lat, lon, alt, frame, params, radius: Waypoint(
        lat, lon, alt, frame=frame, params=params, acceptance_radius_m=radius
    ),
    latitudes,
    longitudes,
    altitudes,
    st.sampled_from(list(AltitudeFrame)),
    st.tuples(optional_params, st.just(None), optional_params, optional_params),  # param2: acceptance radius
    st.none() | st.floats(0.1, 50.0),
)
other_items = st.sampled_from(
    [
        Waypoint(None, None, command=Command.NAV_RETURN_TO_LAUNCH, params=(0.0, 0.0, 0.0, 0.0)),
        Waypoint(None, None, command=Command.DO_CHANGE_SPEED, params=(1.0, 12.5, -1.0, 0.0)),
        Waypoint(47.1, 8.2, 15.0, command=Command.NAV_TAKEOFF),
        Waypoint(47.1, 8.2, 0.0, command=Command.NAV_LAND),
    ]
)
missions_ = st.builds(
    Mission,
    st.lists(waypoint_items | other_items, min_size=1, max_size=8).map(tuple),
    st.none()
    | st.builds(
        lambda a, b, c: Waypoint(a, b, c, frame=AltitudeFrame.AMSL), latitudes, longitudes, altitudes
    ),
)
rally = st.lists(st.builds(RallyPoint, latitudes, longitudes, altitudes), max_size=3).map(tuple)


@SETTINGS
@given(missions_, fences(), rally, st.sampled_from(["px4", "ardupilot", None]))
def test_plan_codec(mission, fence, points, autopilot):
    doc = PlanDocument(mission, fence, points, autopilot=autopilot)
    assert qgc_plan.loads(qgc_plan.dumps(doc)) == doc


@SETTINGS
@given(missions_, fences(), rally)
def test_waypoints_codec(mission, fence, points):
    assert waypoints.loads(waypoints.dumps(mission)).mission == mission
    if not fence.is_empty:
        assert waypoints.loads(waypoints.dumps(fence)).fence == fence
    if points:
        assert waypoints.loads(waypoints.dumps(points)).rally == points


@SETTINGS
@given(fences(), rally)
def test_geojson_codec(fence, points):
    doc = PlanDocument(fence=fence, rally=points)
    assert geojson.loads(geojson.dumps(doc)) == doc


@SETTINGS
@given(fences())
def test_fence_records_are_stable(fence):
    items = fence_to_items(fence)
    assert fence_to_items(items_to_fence(items)) == items


@SETTINGS
@given(
    fences(),
    st.floats(0.0, 50.0),
    st.floats(1.0, 500.0),
    st.sampled_from(["copter", "plane", "rover"]),
    st.text(max_size=20),
)
def test_scenario_codecs(fence, margin, cruise, vehicle, name):
    home = Waypoint(47.0, 8.0, 400.0, frame=AltitudeFrame.AMSL)
    sc = Scenario(
        home,
        (47.001, 8.001),
        (47.01, 8.02),
        fence,
        fence.exclusion_polygons,
        margin_m=margin,
        cruise_altitude_m=cruise,
        vehicle_type=vehicle,
        name=name,
    )
    assert scenario.loads(scenario.dumps(sc)) == sc
    assert geojson.loads_scenario(geojson.dumps_scenario(sc)) == sc
