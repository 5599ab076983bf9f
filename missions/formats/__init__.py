"""File codecs, one module per format, each with `loads`/`dumps` and thin `load`/`save`:
`qgc_plan` (QGroundControl .plan), `waypoints` ("QGC WPL 110"), `geojson` (RFC 7946) and
`scenario` (YAML scenarios)."""
