"""The flown track as GeoJSON (RFC 7946: positions are [longitude, latitude, altitude])."""

from __future__ import annotations

import json
from collections.abc import Sequence

from sim_harness.fence import Breach

Fix = tuple[float, float, float, float]


def track_geojson(
    track: Sequence[Fix], *, breaches: Sequence[Breach] = (), properties: dict | None = None
) -> dict:
    """A FeatureCollection: the track as one LineString (times in its properties), one Point per breach."""
    line = {
        "type": "Feature",
        "geometry": {"type": "LineString", "coordinates": [[lon, lat, alt] for _t, lat, lon, alt in track]},
        "properties": {**(properties or {}), "times_s": [t for t, *_ in track], "breaches": len(breaches)},
    }
    if len(track) < 2:
        # A LineString needs two positions: a vehicle that never moved is a Point.
        line["geometry"] = (
            {"type": "Point", "coordinates": line["geometry"]["coordinates"][0]} if track else None
        )
    points = [
        {
            "type": "Feature",
            "geometry": {"type": "Point", "coordinates": [b.longitude_deg, b.latitude_deg, b.altitude_m]},
            "properties": {"breach": b.zone, "t_s": b.t_s},
        }
        for b in breaches
    ]
    return {"type": "FeatureCollection", "features": [line, *points]}


def dumps_track(track: Sequence[Fix], **kwargs) -> str:
    return json.dumps(track_geojson(track, **kwargs), indent=1) + "\n"
