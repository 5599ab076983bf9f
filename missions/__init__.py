"""Mission, fence and scenario model, lat/lon <-> metres, MAVLink-shaped records and file codecs.

Pure code: no sockets, no clocks.
"""
