"""Every codec round-trips at full float precision."""

import itertools
import json
import math

import pytest

from missions import LocalFrame, Mission, PlanDocument, Scenario, Waypoint
from missions.formats import geojson, qgc_plan, scenario, waypoints

from ..scenes import FENCE, HOME, MISSION, RALLY, ll, square

# positions with every bit of a double in use: %f formatting (6 decimals, ~0.1 m) would lose them
FINE = (47.39774212345678, 8.545594987654321)
FINE_MISSION = Mission((Waypoint(*FINE, 30.123456789012), *MISSION.items), home=HOME)
HOME_FRAME = LocalFrame(47.397742, 8.545594)
SCENARIO = Scenario(
    HOME,
    ll(5.5, -3.25),
    ll(420.0, 310.0),
    FENCE,
    (square(-100, -100, 10), square(150, -200, 12.5)),
    margin_m=4.5,
    cruise_altitude_m=25.0,
    vehicle_type="rover",
    name="round trip",
)


def _ring_area(ring) -> float:
    return sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in itertools.pairwise(ring)) / 2


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot", None])
def test_plan_round_trip(autopilot):
    doc = PlanDocument(FINE_MISSION, FENCE, RALLY, autopilot=autopilot, vehicle_type="copter")
    assert qgc_plan.loads(qgc_plan.dumps(doc)) == doc


def test_plan_always_has_every_section_and_version():
    plan = json.loads(qgc_plan.dumps(PlanDocument()))
    assert (plan["fileType"], plan["version"]) == ("Plan", 1)
    assert plan["mission"]["version"] == 2 and plan["geoFence"]["version"] == 2
    assert plan["rallyPoints"]["version"] == 2
    assert {"firmwareType", "vehicleType", "plannedHomePosition", "items"} <= plan["mission"].keys()
    full = json.loads(qgc_plan.dumps(PlanDocument(MISSION, FENCE, RALLY)))
    assert all(p["version"] == 1 and isinstance(p["inclusion"], bool) for p in full["geoFence"]["polygons"])
    assert all(c["version"] == 1 and isinstance(c["inclusion"], bool) for c in full["geoFence"]["circles"])
    assert all(len(item["params"]) == 7 for item in full["mission"]["items"])
    assert qgc_plan.loads(qgc_plan.dumps(PlanDocument())) == PlanDocument()


def test_waypoints_round_trip_each_kind():
    for doc in (PlanDocument(mission=FINE_MISSION), PlanDocument(fence=FENCE), PlanDocument(rally=RALLY)):
        assert waypoints.loads(waypoints.dumps(doc)) == doc
    text = waypoints.dumps(FINE_MISSION)
    assert text.splitlines()[0] == "QGC WPL 110"
    assert all(len(line.split("\t")) == 12 for line in text.splitlines()[1:])
    assert repr(FINE[0]) in text


def test_waypoints_home_line_and_no_home():
    lines = waypoints.dumps(FINE_MISSION).splitlines()
    assert lines[1].split("\t")[:4] == ["0", "1", "0", "16"]
    no_home = Mission(FINE_MISSION.items)
    assert waypoints.loads(waypoints.dumps(no_home)).mission == no_home


def test_geojson_round_trip():
    plain = Mission(
        tuple(Waypoint(*ll(e, n), 30.0 + e / 7) for e, n in ((0, 0), (123.456, 78.9), (300, -20))), home=HOME
    )
    doc = PlanDocument(plain, FENCE, RALLY)
    assert geojson.loads(geojson.dumps(doc)) == doc
    assert geojson.loads_scenario(geojson.dumps_scenario(SCENARIO)) == SCENARIO


def test_geojson_is_rfc7946():
    data = json.loads(geojson.dumps(PlanDocument(fence=FENCE)))
    polygons = [f for f in data["features"] if f["geometry"]["type"] == "Polygon"]
    for feature in polygons:
        ring = feature["geometry"]["coordinates"][0]
        assert ring[0] == ring[-1]
        assert _ring_area(ring) > 0  # counter-clockwise exterior
        lon, lat = ring[0]
        assert math.isclose(lat, 47.4, abs_tol=0.1) and math.isclose(lon, 8.5, abs_tol=0.1)
    circles = [
        f for f in data["features"] if f["geometry"]["type"] == "Point" and "radius_m" in f["properties"]
    ]
    assert len(circles) == 3


def test_geojson_reorients_clockwise_input_and_reads_holes():
    outer = [[8.54, 47.39], [8.54, 47.40], [8.56, 47.40], [8.56, 47.39], [8.54, 47.39]]  # clockwise
    hole = [[8.545, 47.392], [8.55, 47.392], [8.55, 47.395], [8.545, 47.392]]
    text = json.dumps(
        {
            "type": "FeatureCollection",
            "features": [
                {
                    "type": "Feature",
                    "properties": {"role": "inclusion"},
                    "geometry": {"type": "Polygon", "coordinates": [outer, hole]},
                },
                {
                    "type": "Feature",
                    "properties": {},
                    "geometry": {"type": "Polygon", "coordinates": [outer[::-1]]},
                },
            ],
        }
    )
    doc = geojson.loads(text)
    assert len(doc.fence.inclusion_polygons) == 1 and len(doc.fence.exclusion_polygons) == 2
    again = json.loads(geojson.dumps(doc))
    rings = [f["geometry"]["coordinates"][0] for f in again["features"]]
    assert all(_ring_area(ring) > 0 for ring in rings)  # every exterior comes out counter-clockwise
    assert set(map(tuple, rings[0])) == set(map(tuple, rings[2]))


def test_yaml_round_trip_and_metre_forms():
    assert scenario.loads(scenario.dumps(SCENARIO)) == SCENARIO
    text = """
home: [47.397742, 8.545594, 488]
goal_m: [400, 300]
fence:
  exclusion:
    - polygon_m: [[0, 100], [50, 100], [50, 150]]
    - circle: {center_m: [200, 0], radius_m: 20}
"""
    sc = scenario.loads(text)
    frame_goal = sc.goal
    assert math.dist(HOME_FRAME.to_local(*frame_goal), (400, 300)) < 1e-6
    assert sc.margin_m == 5.0 and sc.cruise_altitude_m == 30.0 and sc.start is None
    assert math.dist(HOME_FRAME.to_local(*sc.fence.exclusion_polygons[0][2]), (50, 150)) < 1e-6
