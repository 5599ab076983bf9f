"""Input validation, normalisation to shapely polygons, and shared array helpers."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

from planner.errors import InvalidGeometryError, InvalidOptionError

Point = tuple[float, float]


def as_point(value: Any, what: str) -> Point:
    """A finite (x, y) pair, or InvalidGeometryError naming ``what``."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidGeometryError(f"{what} must be an (x, y) pair of numbers, got {value!r}") from exc
    if arr.shape != (2,):
        raise InvalidGeometryError(f"{what} must be an (x, y) pair of numbers, got {value!r}")
    if not np.all(np.isfinite(arr)):
        raise InvalidGeometryError(f"{what} has a non-finite coordinate: {value!r}")
    return float(arr[0]), float(arr[1])


def as_margin(value: Any) -> float:
    """A finite margin >= 0 in metres."""
    try:
        margin = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidGeometryError(f"margin must be a number of metres, got {value!r}") from exc
    if not math.isfinite(margin) or margin < 0.0:
        raise InvalidGeometryError(f"margin must be finite and >= 0, got {value!r}")
    return margin


def as_corner_error(value: Any) -> float | None:
    """None, or a finite distance > 0 in metres."""
    if value is None:
        return None
    try:
        error = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidOptionError(f"corner_error must be a number of metres or None, got {value!r}") from exc
    if not math.isfinite(error) or error <= 0.0:
        raise InvalidOptionError(f"corner_error must be finite and > 0 metres, got {value!r}")
    return error


def as_angle(value: Any, what: str, *, upper: float) -> float:
    """A finite angle in degrees in (0, upper]."""
    try:
        angle = float(value)
    except (TypeError, ValueError) as exc:
        raise InvalidOptionError(f"{what} must be a number of degrees, got {value!r}") from exc
    if not math.isfinite(angle) or not 0.0 < angle <= upper:
        raise InvalidOptionError(f"{what} must be in (0, {upper:g}] degrees, got {value!r}")
    return angle


def _ring_array(ring: Any, what: str) -> np.ndarray:
    try:
        arr = np.asarray(ring, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidGeometryError(f"{what}: expected a sequence of (x, y) vertices") from exc
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise InvalidGeometryError(f"{what}: expected a sequence of (x, y) vertices, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidGeometryError(f"{what} has a NaN or infinite coordinate")
    if len(np.unique(arr, axis=0)) < 3:
        raise InvalidGeometryError(f"{what} has fewer than 3 distinct vertices")
    return arr


def as_polygonal(obj: Any, what: str) -> Polygon | MultiPolygon:
    """One obstacle or fence as a valid shapely (Multi)Polygon, or InvalidGeometryError saying why.

    Accepts a sequence of (x, y) vertices (open or closed, either winding) or a shapely Polygon /
    MultiPolygon. Never repairs: a self-intersection is reported with its location.
    """
    if isinstance(obj, BaseGeometry):
        if not isinstance(obj, Polygon | MultiPolygon):
            raise InvalidGeometryError(f"{what}: expected a polygon, got a {obj.geom_type}")
        if obj.is_empty:
            raise InvalidGeometryError(f"{what} is empty")
        coords = shapely.get_coordinates(obj)
        if not np.all(np.isfinite(coords)):
            raise InvalidGeometryError(f"{what} has a NaN or infinite coordinate")
        geom: Polygon | MultiPolygon = obj
        for k, part in enumerate(getattr(obj, "geoms", [obj])):
            label = what if isinstance(obj, Polygon) else f"{what} part {k}"
            if len(np.unique(shapely.get_coordinates(part.exterior), axis=0)) < 3:
                raise InvalidGeometryError(f"{label} has fewer than 3 distinct vertices")
    else:
        geom = Polygon(_ring_array(obj, what))
    if not geom.convex_hull.area > 0.0:
        raise InvalidGeometryError(f"{what} has zero area")
    if not geom.is_valid:
        raise InvalidGeometryError(f"{what} is invalid: {shapely.is_valid_reason(geom)}")
    if not geom.area > 0.0:
        raise InvalidGeometryError(f"{what} has zero area")
    return shapely.remove_repeated_points(geom)


def as_obstacles(obstacles: Iterable[Any]) -> list[Polygon | MultiPolygon]:
    """Every obstacle validated; errors name the obstacle by its 0-based index.

    Vertex lists are converted and validated in one vectorised batch; anything unusual (shapely
    input, or a batch that fails) goes through ``as_polygonal`` one by one for a precise message.
    """
    if isinstance(obstacles, BaseGeometry):
        obstacles = list(getattr(obstacles, "geoms", [obstacles]))
    try:
        items: Sequence[Any] = list(obstacles)
    except TypeError as exc:
        raise InvalidGeometryError("obstacles must be an iterable of polygons") from exc
    result: list[Any] = [None] * len(items)
    batch, arrays = [], []
    for i, obj in enumerate(items):
        if isinstance(obj, BaseGeometry):
            result[i] = as_polygonal(obj, f"obstacle {i}")
            continue
        try:
            arr = np.asarray(obj, dtype=float)
        except (TypeError, ValueError):
            arr = None
        if arr is None or arr.ndim != 2 or arr.shape[1] != 2 or len(arr) < 3:
            result[i] = as_polygonal(obj, f"obstacle {i}")
            continue
        batch.append(i)
        arrays.append(arr)
    if batch:
        for i, poly in zip(batch, _batch_polygons(arrays), strict=True):
            result[i] = poly if poly is not None else as_polygonal(items[i], f"obstacle {i}")
    return result


def _batch_polygons(arrays: list[np.ndarray]) -> list[Polygon | None]:
    """Valid polygons from vertex arrays, with None where one needs the careful path."""
    sizes = np.array([len(a) for a in arrays])
    coords = np.concatenate(arrays)
    finite = np.logical_and.reduceat(np.isfinite(coords).all(axis=1), np.cumsum(sizes) - sizes)
    if not finite.all():
        return [None] * len(arrays)
    try:
        owner = np.repeat(np.arange(len(arrays)), sizes)
        polys = shapely.polygons(shapely.linearrings(coords, indices=owner))
    except (shapely.errors.GEOSException, ValueError):
        return [None] * len(arrays)
    good = shapely.is_valid(polys) & (shapely.area(polys) > 0)
    polys = shapely.remove_repeated_points(polys)
    return [p if ok else None for p, ok in zip(polys, good, strict=True)]


def object_array(items: Iterable[Any]) -> np.ndarray:
    """A 1-D numpy object array of geometries (what shapely's vectorised functions take)."""
    items = list(items)
    return np.fromiter(items, dtype=object, count=len(items))


def cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The z component of the cross product of 2-D vectors (last axis), vectorised."""
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


NORM_ROW = 256  # rows at least this long take the square root (on shorter ones np.hypot is faster)


def norm(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """The lengths of vectors (dx, dy), elementwise, within an ulp or two of ``np.hypot``: a long row
    takes the square root of the sum of squares, several times faster (hypot guards against an overflow
    that metre coordinates never reach)."""
    if np.size(dx) < NORM_ROW:
        return np.hypot(dx, dy)
    return np.sqrt(dx * dx + dy * dy)


def translate(geoms: Any, offset: np.ndarray) -> Any:
    """Geometry (or an array of it) shifted by ``-offset``: to the local frame."""
    return shapely.transform(geoms, lambda coords: coords - offset)


def ring_arrays(geoms: np.ndarray, *, free_inside: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Open ring coordinates of all ``geoms`` (free space on the left), their ring and geometry ids.

    ``free_inside=False`` is for obstacles (shells clockwise), ``True`` for the fence region.
    """
    parts, part_geom = shapely.get_parts(geoms, return_index=True)
    parts = shapely.orient_polygons(parts, exterior_cw=not free_inside)
    rings, ring_part = shapely.get_rings(parts, return_index=True)
    coords, coord_ring = shapely.get_coordinates(rings, return_index=True)
    closing = np.append(coord_ring[1:] != coord_ring[:-1], True) if len(coord_ring) else np.zeros(0, bool)
    return coords[~closing], coord_ring[~closing], part_geom[ring_part]
