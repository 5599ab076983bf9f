"""The planner's exceptions: one root, split by who is to blame."""

from __future__ import annotations


class PlannerError(Exception):
    """Root of every error the planner raises."""


class InvalidGeometryError(PlannerError, ValueError):
    """The caller passed geometry or numbers the planner cannot use (NaN, self-intersection, ...)."""


class InvalidOptionError(PlannerError, ValueError):
    """An option is out of range or not one of the valid choices (the message lists them)."""


class NoPathError(PlannerError):
    """No collision-free path exists, or the requested method cannot certify one.

    ``reason`` is a sentence a user can read, e.g.
    ``"goal (512.0, 498.0) is inside obstacle 17 (after 5.0 m margin)"``.
    """

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class PathCheckError(PlannerError):
    """The independent check found a leg that violates an obstacle or the fence: a planner bug."""
