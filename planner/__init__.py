"""Exact shortest paths among polygonal obstacles: VG, ESOVG and IESOVG.

Pure geometry: numbers and shapely geometry in, a frozen result out. Nothing here
imports pymavlink, mavsdk, asyncio, file I/O or the other packages of this project.

``plan(start, goal, obstacles, *, fence=None, margin=0.0, method="iesovg", rho=14.0, rho_step=8.0,
corner_error=None)`` plans one query; ``ConfigurationSpace(obstacles, *, fence=None, margin=0.0,
corner_error=None).plan(start, goal, ...)`` prepares a map once for many queries. Both return a frozen
``Plan``. ``corner_error`` (metres) turns on exact clearance: corners are arcs of the margin, one node
each, and the waypoints circumscribe each arc within ``corner_error``. The innermost loops are
compiled (numba) on first use and cached on disk; ``warm_up()`` compiles them ahead of a first plan.
"""

from planner.errors import (
    InvalidGeometryError,
    InvalidOptionError,
    NoPathError,
    PathCheckError,
    PlannerError,
)
from planner.result import Plan
from planner.space import METHODS, ConfigurationSpace, plan, warm_up

__all__ = [
    "METHODS",
    "ConfigurationSpace",
    "InvalidGeometryError",
    "InvalidOptionError",
    "NoPathError",
    "PathCheckError",
    "Plan",
    "PlannerError",
    "plan",
    "warm_up",
]
