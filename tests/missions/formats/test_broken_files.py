"""A table of broken files: each gives a MissionFormatError that says where and why."""

import json

import pytest

from missions import MissionFormatError, PlanDocument
from missions.formats import geojson, qgc_plan, scenario, waypoints

from ..scenes import FENCE, MISSION, RALLY

GOOD_PLAN = json.loads(qgc_plan.dumps(PlanDocument(MISSION, FENCE, RALLY, autopilot="px4")))
GOOD_WPL = waypoints.dumps(MISSION).splitlines()


def plan(edit) -> str:
    data = json.loads(json.dumps(GOOD_PLAN))
    edit(data)
    return json.dumps(data)


def wpl(index: int, line: str | None) -> str:
    lines = list(GOOD_WPL)
    if line is None:
        del lines[index]
    else:
        lines[index] = line
    return "\n".join(lines) + "\n"


def _set(path, value):
    def edit(data):
        target = data
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = value

    return edit


def _delete(path):
    def edit(data):
        target = data
        for key in path[:-1]:
            target = target[key]
        del target[path[-1]]

    return edit


PLAN_CASES = [
    ("{", "line 1 column 2", "Expecting property name"),
    ("[]", "", "expected an object"),
    (plan(_set(["fileType"], "Mission")), "fileType", 'expected "Plan"'),
    (plan(_set(["version"], 2)), "version", "unsupported version 2"),
    (plan(_delete(["mission"])), "mission", "missing"),
    (plan(_set(["mission", "version"], 1)), "mission.version", "unsupported version 1"),
    (plan(_delete(["mission", "plannedHomePosition"])), "mission.plannedHomePosition", "missing"),
    (
        plan(_set(["mission", "plannedHomePosition"], [47.0, 8.0])),
        "mission.plannedHomePosition",
        "expected 3 values",
    ),
    (
        plan(_set(["mission", "items", 2, "params"], [0, 0, 0, None, 47.0, 8.0])),
        "mission.items[2].params",
        "expected 7",
    ),
    (
        plan(_set(["mission", "items", 2, "params", 4], "47")),
        "mission.items[2].params[4]",
        "expected a number",
    ),
    (
        plan(_set(["mission", "items", 2, "params", 4], 95.0)),
        "mission.items[2]",
        "latitude 95.0 out of range",
    ),
    (plan(_set(["mission", "items", 2, "command"], 31337)), "mission.items[2]", "unknown command 31337"),
    (plan(_set(["mission", "items", 2, "frame"], 8)), "mission.items[2]", "unknown or unsupported frame 8"),
    (plan(_set(["mission", "items", 1, "type"], "ComplexItem")), "mission.items[1].type", "not supported"),
    (plan(_set(["geoFence", "version"], 1)), "geoFence.version", "unsupported version 1"),
    (plan(_delete(["geoFence", "polygons", 0, "inclusion"])), "geoFence.polygons[0].inclusion", "missing"),
    (
        plan(_set(["geoFence", "polygons", 1, "polygon"], [[47.0, 8.0], [47.1, 8.0]])),
        "geoFence.polygons[1]",
        "2 vertices",
    ),
    (
        plan(
            _set(["geoFence", "polygons", 1, "polygon"], [[47.0, 8.0], [47.1, 8.1], [47.1, 8.0], [47.0, 8.1]])
        ),
        "geoFence.polygons[1]",
        "intersects itself",
    ),
    (
        plan(_set(["geoFence", "polygons", 0, "polygon", 2], [47.0, 181.0])),
        "geoFence.polygons[0] vertex 3",
        "longitude",
    ),
    (plan(_set(["geoFence", "circles", 1, "circle", "radius"], 0)), "geoFence.circles[1]", "radius 0"),
    (
        plan(_set(["geoFence", "circles", 0, "inclusion"], "yes")),
        "geoFence.circles[0].inclusion",
        "true or false",
    ),
    (plan(_set(["rallyPoints", "points", 1], [47.0, 8.0])), "rallyPoints.points[1]", "expected 3 values"),
]


@pytest.mark.parametrize(("text", "where", "reason"), PLAN_CASES)
def test_broken_plan_files(text, where, reason):
    with pytest.raises(MissionFormatError) as caught:
        qgc_plan.loads(text, file="broken.plan")
    assert caught.value.file == "broken.plan"
    assert caught.value.where == where
    assert reason in caught.value.reason
    assert str(caught.value).startswith("broken.plan: ")


FENCE_LINES = waypoints.dumps(FENCE).splitlines()

WPL_CASES = [
    ("QGC WPL 100\n", "line 1", "expected the header"),
    ("", "line 1", "expected the header"),
    (wpl(3, "2\t0\t2\t178\t1.0\t7.5"), "line 4", "expected 12 fields"),
    (wpl(3, "2\t0\tx\t178\t1.0\t7.5\t-1.0\t0.0\t0\t0\t0\t1"), "line 4", "must be integers"),
    (wpl(3, "2\t0\t2\t178\t1.0\tfast\t-1.0\t0.0\t0\t0\t0\t1"), "line 4", "must be numbers"),
    (wpl(3, None), "line 4", "index 3, expected 2"),
    (wpl(4, "3\t0\t3\t16\t0\t0\t0\t0\t47.39\t8.54\tnan\t1"), "line 5", "must be finite"),
    (wpl(4, "3\t0\t3\t4242\t0\t0\t0\t0\t47.39\t8.54\t30\t1"), "line 5", "unknown command 4242"),
    (wpl(4, "3\t0\t3\t16\t0\t0\t0\t0\t-91\t8.54\t30\t1"), "line 5", "latitude -91.0"),
    (wpl(4, "3\t2\t3\t16\t0\t0\t0\t0\t47.39\t8.54\t30\t1"), "line 5", "must be 0 or 1"),
    (
        "\n".join([*FENCE_LINES[:2], FENCE_LINES[2].replace("\t5.0\t", "\t4.0\t", 1), *FENCE_LINES[3:]]),
        "line 3",
        "vertex count",
    ),
    ("QGC WPL 110\n0\t0\t0\t5004\t-1.0\t0.0\t0.0\t0.0\t47.39\t8.54\t0.0\t0\n", "line 2", "radius -1.0"),
]


@pytest.mark.parametrize(("text", "where", "reason"), WPL_CASES)
def test_broken_waypoint_files(text, where, reason):
    with pytest.raises(MissionFormatError) as caught:
        waypoints.loads(text, file="broken.waypoints")
    assert (caught.value.file, caught.value.where) == ("broken.waypoints", where)
    assert reason in caught.value.reason


def _fc(*features, **extra) -> str:
    return json.dumps({"type": "FeatureCollection", "features": list(features), **extra})


def _f(geometry, **properties):
    return {"type": "Feature", "geometry": geometry, "properties": properties}


SQUARE = [[8.54, 47.39], [8.55, 47.39], [8.55, 47.40], [8.54, 47.40], [8.54, 47.39]]

GEOJSON_CASES = [
    (
        _fc(_f({"type": "GeometryCollection", "geometries": []})),
        "features[0].geometry.type",
        "GeometryCollection is not supported",
    ),
    ("not json", "line 1 column 1", "Expecting value"),
    (json.dumps({"type": "Polygon", "coordinates": [SQUARE]}), "type", "expected a FeatureCollection"),
    (
        _fc(_f({"type": "Polygon", "coordinates": [SQUARE]}, role="forbidden")),
        "features[0].properties.role",
        "unknown role",
    ),
    (
        _fc(_f({"type": "Polygon", "coordinates": [SQUARE[:3]]})),
        "features[0].geometry.coordinates[0]",
        "4 or more",
    ),
    (
        _fc(_f({"type": "Polygon", "coordinates": [[*SQUARE[:-1], SQUARE[1]]]})),
        "features[0].geometry.coordinates[0]",
        "4 or more",
    ),
    (
        _fc(_f({"type": "Polygon", "coordinates": [[[47.39, 95.0], *SQUARE[1:]]]})),
        "features[0].geometry.coordinates[0][0]",
        "on the globe",
    ),
    (
        _fc(_f({"type": "Polygon", "coordinates": [SQUARE, SQUARE]}, role="exclusion")),
        "features[0].geometry.coordinates",
        "holes",
    ),
    (_fc(_f({"type": "Point", "coordinates": [8.54, 47.39]})), "features[0].properties", "radius_m"),
    (_fc(_f({"type": "Point", "coordinates": [8.54, 47.39]}, radius_m=-3)), "features[0]", "radius"),
    (
        _fc(_f({"type": "Point", "coordinates": [8.54]}, radius_m=3)),
        "features[0].geometry.coordinates",
        "expected 2 or 3",
    ),
    (
        _fc(_f({"type": "LineString", "coordinates": [[8.54, 47.39], [8.55, 47.39, 30]]})),
        "features[0].geometry.coordinates[0]",
        "altitude",
    ),
    (
        _fc(_f({"type": "LineString", "coordinates": [[8.54, 47.39, 1]]}, role="inclusion")),
        "features[0].geometry",
        "cannot have the role",
    ),
    (
        _fc(
            _f({"type": "Point", "coordinates": [8.54, 47.39]}, role="return"),
            _f({"type": "Point", "coordinates": [8.54, 47.39]}, role="return"),
        ),
        "features",
        "at most one",
    ),
]


@pytest.mark.parametrize(("text", "where", "reason"), GEOJSON_CASES)
def test_broken_geojson_files(text, where, reason):
    with pytest.raises(MissionFormatError) as caught:
        geojson.loads(text, file="zones.geojson")
    assert (caught.value.file, caught.value.where) == ("zones.geojson", where)
    assert reason in caught.value.reason


GOOD_YAML = """\
name: t
home: [47.397742, 8.545594, 488]
goal_m: [400, 300]
fence:
  inclusion:
    - polygon_m: [[-500, -500], [500, -500], [500, 500], [-500, 500]]
  exclusion:
    - polygon_m: [[0, 100], [50, 100], [50, 150]]
    - circle: {center_m: [200, 0], radius_m: 20}
"""

YAML_CASES = [
    ("home: [47.3, 8.5\ngoal: [1, 2]\n", "line 2 column 5", "not valid YAML"),
    ("- 1\n- 2\n", "line 1", "expected a mapping"),
    (GOOD_YAML.replace("home", "hom"), "hom (line 2)", "unknown key 'hom'"),
    (GOOD_YAML.replace("goal_m: [400, 300]\n", ""), "goal", "missing"),
    (GOOD_YAML.replace("goal_m: [400, 300]", "goal_m: [400]"), "goal_m (line 3)", "expected a list of 2"),
    (GOOD_YAML.replace("[47.397742, 8.545594, 488]", "[97.0, 8.5, 488]"), "home (line 2)", "latitude 97.0"),
    (
        GOOD_YAML.replace("radius_m: 20", "radius_m: 0"),
        "fence.exclusion[1].circle.radius_m (line 9)",
        "must be > 0",
    ),
    (
        GOOD_YAML.replace("radius_m: 20", "radius: 20"),
        "fence.exclusion[1].circle.radius (line 9)",
        "unknown key",
    ),
    (
        GOOD_YAML.replace("[[0, 100], [50, 100], [50, 150]]", "[[0, 100], [50, 100]]"),
        "fence.exclusion[0].polygon_m (line 8)",
        "2 vertices",
    ),
    (
        GOOD_YAML.replace("[50, 150]]", "[50, x]]"),
        "fence.exclusion[0].polygon_m[2][1] (line 8)",
        "expected a number",
    ),
    (GOOD_YAML.replace("  exclusion:", "  exclusions:"), "fence.exclusions (line 7)", "unknown key"),
    (GOOD_YAML + "margin_m: -2\n", "margin_m (line 10)", "must be >= 0"),
    (GOOD_YAML + "vehicle_type: boat\n", "vehicle_type (line 10)", "'copter', 'plane', 'rover'"),
    (
        GOOD_YAML.replace("goal_m: [400, 300]", "goal_m: [400, 300]\ngoal: [47.4, 8.5]"),
        "goal (line 4)",
        "not both",
    ),
]


@pytest.mark.parametrize(("text", "where", "reason"), YAML_CASES)
def test_broken_scenario_files(text, where, reason):
    assert scenario.loads(GOOD_YAML).name == "t"
    with pytest.raises(MissionFormatError) as caught:
        scenario.loads(text, file="s.yaml")
    assert (caught.value.file, caught.value.where) == ("s.yaml", where)
    assert reason in caught.value.reason
