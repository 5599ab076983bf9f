"""Exact shortest paths among polygonal obstacles: VG, ESOVG and IESOVG.

Pure geometry: numbers and shapely geometry in, a frozen result out. Nothing here
imports pymavlink, mavsdk, asyncio, file I/O or the other packages of this project.
"""
