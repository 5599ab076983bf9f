"""The service's log: one line per event on stderr, timestamped (ISO 8601 UTC), as text or as JSON.

Any module calls `event(name, message, **fields)`; the line is written only where `configured(format)` is
in force (`companion run` sets it from `--log-format`), so this is the one place the log's shape is
decided. Text lines read `2026-12-15T08:46:00.123Z INFO round: fence changed: ...`; a JSON line is one
strict JSON object `{"time", "level", "event", "message", "fields"}` (non-finite numbers become null).
Events go through the stdlib logger "companion.events" (thread-safe; tests read them with pytest's `caplog`),
and a line that cannot be written (stderr closed) is dropped, as `console.err` drops it.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from datetime import UTC, datetime
from typing import Any

from companion import console

LOGGER = logging.getLogger("companion.events")
"""Not "companion": mavsdk's own lines go to "companion.mavsdk" and stay out of the service log."""
FORMATS = ("text", "json")
LEVELS = {"debug": logging.DEBUG, "info": logging.INFO, "warning": logging.WARNING, "error": logging.ERROR}


def event(name: str, message: str, *, level: str = "info", **fields: Any) -> None:
    """Log one event: `name` is a stable machine-readable word (e.g. "round", "repaired", "link_lost"),
    `message` the whole story for a person, `fields` the values a machine wants (JSON only)."""
    LOGGER.log(LEVELS[level], message, extra={"event": name, "fields": fields})


def notice(name: str, message: str) -> None:
    """`event` when the service log is being written (`configured`), else `message` as a plain line on
    stderr, as a command's progress lines are: for code that serves both."""
    if any(isinstance(handler, _ConsoleHandler) for handler in LOGGER.handlers):
        event(name, message)
    else:
        console.err(message)


def progress(line: str) -> None:
    """A progress line of the session or an upload (the commands' `log` callable) as an event."""
    event("progress", line)


def timestamp(created_s: float) -> str:
    """ISO 8601 UTC with milliseconds and a Z, e.g. 2026-12-15T08:46:00.123Z."""
    return datetime.fromtimestamp(created_s, tz=UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


def _plain(value: Any) -> Any:
    """A value strict JSON can hold: non-finite floats as None, tuples as lists, anything else as str."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple | set | frozenset):
        return [_plain(v) for v in value]
    return str(value)


def as_json(record: logging.LogRecord) -> str:
    """One strict JSON object for a log record."""
    return json.dumps(
        {
            "time": timestamp(record.created),
            "level": record.levelname.lower(),
            "event": getattr(record, "event", "log"),
            "message": record.getMessage(),
            "fields": _plain(getattr(record, "fields", {})),
        },
        allow_nan=False,
    )


def as_text(record: logging.LogRecord) -> str:
    """`TIME LEVEL event: message`."""
    name = getattr(record, "event", "log")
    return f"{timestamp(record.created)} {record.levelname} {name}: {record.getMessage()}"


class _ConsoleHandler(logging.Handler):
    """Writes each record as one line on stderr through `console.err` (a closed stderr drops it)."""

    def __init__(self, log_format: str) -> None:
        super().__init__(logging.DEBUG)
        self.render = as_json if log_format == "json" else as_text

    def emit(self, record: logging.LogRecord) -> None:
        console.err(self.render(record))


@contextmanager
def configured(log_format: str = "text", *, level: str = "info") -> Iterator[None]:
    """Within the block, events at `level` and above are written to stderr in `log_format`."""
    if log_format not in FORMATS:
        raise ValueError(f"log format {log_format!r} is not one of {', '.join(FORMATS)}")
    handler, previous = _ConsoleHandler(log_format), LOGGER.level
    LOGGER.addHandler(handler)
    LOGGER.setLevel(LEVELS[level])
    try:
        yield
    finally:
        LOGGER.removeHandler(handler)
        LOGGER.setLevel(previous)
