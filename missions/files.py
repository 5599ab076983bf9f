"""Reading and writing plan files and scenarios, choosing the format by extension or content."""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

from .errors import MissionFormatError
from .formats import geojson, qgc_plan, scenario, waypoints
from .formats._common import PathLike, located, read_text, write_text
from .model import Fence, PlanDocument, Scenario, document_scenario

DOCUMENT_EXTENSIONS = {".plan": "plan", ".waypoints": "waypoints", ".txt": "waypoints", ".geojson": "geojson"}
SCENARIO_EXTENSIONS = (".yaml", ".yml")
EXAMPLES = ("demo.yaml", "many_zones.yaml", "cup_trap.yaml")


def _sniff(text: str, path: PathLike) -> str:
    """The format of a file's text: by its first line or its JSON root, else by extension."""
    stripped = text.lstrip()
    if stripped.startswith(waypoints.HEADER):
        return "waypoints"
    if stripped.startswith("{"):
        try:
            root = json.loads(stripped)
        except json.JSONDecodeError:
            root = None
        if isinstance(root, dict):
            if root.get("fileType") == "Plan":
                return "plan"
            if root.get("type") in ("FeatureCollection", "Feature"):
                return "geojson"
    suffix = Path(path).suffix.lower()
    if suffix in SCENARIO_EXTENSIONS:
        return "scenario"
    if suffix in DOCUMENT_EXTENSIONS:
        return DOCUMENT_EXTENSIONS[suffix]
    raise MissionFormatError(
        str(path),
        "",
        "unknown format: expected a QGC .plan, a 'QGC WPL 110' waypoint file, GeoJSON or a YAML scenario",
    )


def _scenario_document(sc: Scenario) -> PlanDocument:
    fence = sc.fence
    if sc.obstacles:
        fence = Fence(
            fence.inclusion_polygons,
            fence.exclusion_polygons + sc.obstacles,
            fence.inclusion_circles,
            fence.exclusion_circles,
            fence.return_point,
        )
    return PlanDocument(fence=fence, vehicle_type=sc.vehicle_type)


def load_document(path: PathLike) -> PlanDocument:
    """A .plan, .waypoints, GeoJSON file (or a YAML scenario's fence, obstacles as exclusions)."""
    text = read_text(path)
    kind = _sniff(text, path)
    file = str(path)
    if kind == "plan":
        return qgc_plan.loads(text, file=file)
    if kind == "waypoints":
        return waypoints.loads(text, file=file)
    if kind == "geojson":
        return geojson.loads(text, file=file)
    return _scenario_document(scenario.loads(text, file=file, name=Path(path).stem))


def _waypoint_files(path: PathLike, doc: PlanDocument) -> list[tuple[Path, PlanDocument]]:
    """Where each list of a document goes as waypoint files: the first list present (mission, fence,
    rally) at `path`, the others beside it as STEM.fence.waypoints / STEM.rally.waypoints."""
    main = Path(path)
    lists = [
        ("mission", PlanDocument(mission=doc.mission) if doc.mission is not None else None),
        ("fence", PlanDocument(fence=doc.fence) if not doc.fence.is_empty else None),
        ("rally", PlanDocument(rally=doc.rally) if doc.rally else None),
    ]
    present = [(name, part) for name, part in lists if part is not None] or [("fence", PlanDocument())]
    files = [(main, present[0][1])]
    files += [(main.with_name(f"{main.stem}.{name}{main.suffix}"), part) for name, part in present[1:]]
    return files


def save_document(path: PathLike, doc: PlanDocument, *, scenario: Scenario | None = None) -> list[Path]:
    """Write `doc` in the format of the extension (.plan, .waypoints, .geojson); returns the files written.

    GeoJSON also carries what `load_scenario` needs (home, start and goal Points, the scenario's
    properties): from `scenario` when given (the scenario the mission was planned for, with its extra
    obstacles), else from the mission itself (see `document_scenario`). Other formats ignore `scenario`.

    A waypoint file holds one list, so a document with a mission and a fence (or rally points) is written
    as PATH (the mission) plus STEM.fence.waypoints and STEM.rally.waypoints beside it: nothing is dropped.
    """
    suffix = Path(path).suffix.lower()
    if suffix == ".plan":
        qgc_plan.save(path, doc)
    elif suffix in (".geojson", ".json"):
        geojson.save(path, doc, scenario=scenario)
    elif suffix in (".waypoints", ".txt"):
        files = _waypoint_files(path, doc)
        texts = [(target, waypoints.dumps(part)) for target, part in files]  # all checked before any write
        for target, text in texts:
            write_text(target, text)
        return [target for target, _ in texts]
    else:
        raise MissionFormatError(
            str(path), "", f"unknown extension {suffix!r}: use .plan, .waypoints or .geojson"
        )
    return [Path(path)]


def _document_scenario(doc: PlanDocument, file: str, name: str) -> Scenario:
    """A scenario from a plan file: its fence, home, and its mission's first and last positions."""
    with located(file, "mission"):
        return document_scenario(doc, name=name)


def load_scenario(path: PathLike) -> Scenario:
    """A scenario from YAML, GeoJSON (home/start/goal Points) or a plan file (mission start and end)."""
    text = read_text(path)
    kind = _sniff(text, path)
    file, name = str(path), Path(path).stem
    if kind == "scenario":
        return scenario.loads(text, file=file, name=name)
    if kind == "geojson":
        return geojson.loads_scenario(text, file=file)
    doc = qgc_plan.loads(text, file=file) if kind == "plan" else waypoints.loads(text, file=file)
    return _document_scenario(doc, file, name)


def save_scenario(path: PathLike, sc: Scenario) -> None:
    """Write a scenario as YAML (.yaml, .yml) or GeoJSON (.geojson)."""
    suffix = Path(path).suffix.lower()
    if suffix in SCENARIO_EXTENSIONS:
        write_text(path, scenario.dumps(sc))
    elif suffix in (".geojson", ".json"):
        write_text(path, geojson.dumps_scenario(sc))
    else:
        raise MissionFormatError(str(path), "", f"unknown extension {suffix!r}: use .yaml or .geojson")


def example_path(name: str) -> Path:
    """The path of a shipped example scenario ("demo", "demo.yaml", "many_zones", "cup_trap")."""
    filename = name if Path(name).suffix else f"{name}.yaml"
    resource = resources.files("missions") / "examples" / filename
    if not resource.is_file():
        raise MissionFormatError(filename, "", f"no such example (available: {', '.join(EXAMPLES)})")
    return Path(str(resource))
