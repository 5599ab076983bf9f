"""The transfer decisions' vocabulary: the job, its policy and state, the outcomes the driver reports and
the actions it carries out (frozen values, no I/O); `companion.transfer` decides between them."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import TypeAlias

from companion.errors import (
    CompanionError,
    TransferLost,
    VehicleProtocolError,
)
from missions.records import MissionItemRecord, MissionType

NAMES = {MissionType.MISSION: "mission", MissionType.FENCE: "geofence", MissionType.RALLY: "rally points"}
"""How the log lines and errors name each list."""
RETRY_RESULTS = frozenset(
    {"BUSY", "DENIED", "INVALID_SEQUENCE", "PROTOCOL_ERROR", "TRANSFER_CANCELLED", "ERROR", "UNKNOWN"}
)
"""mavsdk MissionRawResult names after which a transfer is retried, not reported: the protocol's retry
cases (an out-of-order item's NACK, an early ACK, a late OPERATION_CANCELLED from an abandoned attempt, a
vehicle busy with another ground station's transfer)."""
MAVSDK_RETRY_S = 1.2
"""mavsdk's per-step timeout as the companion sets it for uploads (mavsdk 4.1's default 0.5 s gives up on
ArduPilot, which re-requests a lost item only every ~1 s, after two losses in a row): above ArduPilot's
re-request period, so that while the vehicle keeps re-requesting, only its re-requests count against
mavsdk's retries."""
MAVSDK_ASSISTED_RETRY_S = 2.0
"""mavsdk's per-step timeout behind `raw://`. Uploads: `companion.transfer_assist` answers the
vehicle's repeated requests; mavsdk's 5 retries are then spent only on steps without any new request, so
they may be longer (10 s of silence ends the attempt: at 20 % loss each way and ArduPilot's 1 s re-request,
ten failed exchanges in a row for one item, about 4e-5). Downloads: `companion.download_assist` asks
again once the measured round trip says an answer is lost, so mavsdk's own re-requests come only from a
vehicle silent for this long."""
MAVSDK_DOWNLOAD_RETRY_S = 0.5
"""mavsdk's default, kept for a first download with `--mavlink` (behind `raw://` the download assist asks
again and mavsdk's step is `MAVSDK_ASSISTED_RETRY_S`): there mavsdk itself re-requests a lost item after this
long. Each download that ends lost doubles it for the next (up to `MAVSDK_DOWNLOAD_RETRY_MAX_S`): on a link
whose round trip is longer, mavsdk's early re-request reaches PX4 after its next request, and PX4 ends the
download with ERROR ("Req. WP was unexpected")."""
MAVSDK_DOWNLOAD_RETRY_MAX_S = 2.0
MAVSDK_RETRIES = 5
MAVSDK_STEP_S = max(MAVSDK_RETRY_S, MAVSDK_ASSISTED_RETRY_S) * MAVSDK_RETRIES
"""How long mavsdk itself waits for one protocol step before it reports TIMEOUT."""
DOWNLOAD_ITEMS = 255
"""The list length a download's bound allows for when the count is not known before the vehicle sends it
(ArduPilot's largest polygon; a longer list fits too unless mavsdk nears its own give-up on every item)."""
READBACK_GRACE_S = 1.0
"""A read-back after a failure is bounded by at least `timeout_s` times this, even past the deadline, so
that the report can say whether the list landed."""


def wait_bound_s(timeout_s: float, items: int = 1) -> float:
    """The bound on one mavsdk call that moves `items` items: `--timeout` plus mavsdk's own give-up per
    item, so mavsdk's TIMEOUT (with its own words) comes first and the bound only ends a call that hangs."""
    return timeout_s + MAVSDK_STEP_S * max(1, items)


class Phase(Enum):
    UPLOAD = "upload"
    """An upload attempt is running."""
    RECOVER_WAIT = "recover-wait"
    """An upload attempt failed: waiting for the link before reading the vehicle's list."""
    RECOVER_READ = "recover-read"
    """Reading back after a failed attempt: did it land, upload again, or report?"""
    VERIFY_WAIT = "verify-wait"
    """The verifying read-back was lost: waiting for the link before reading again."""
    VERIFY_READ = "verify-read"
    """The verifying read-back after an accepted upload is running."""
    BACKOFF = "backoff"
    """Pausing before the next attempt."""
    FETCH_WAIT = "fetch-wait"
    """A download failed: waiting for the link before the next try."""
    FETCH = "fetch"
    """A download (a job without items) is running."""
    DONE = "done"
    FAILED = "failed"


@dataclass(frozen=True, slots=True)
class TransferPolicy:
    """How often and how patiently to try: whole-transfer attempts, verifying read-backs after lost ones,
    and the pause before attempt n+1 (`backoff_s` * `backoff_factor` ** (n - 1), at most `max_backoff_s`)."""

    upload_attempts: int = 4
    readback_attempts: int = 3
    backoff_s: float = 0.5
    backoff_factor: float = 2.0
    max_backoff_s: float = 4.0
    busy_wait_s: float = 5.5
    """After a PROTOCOL_ERROR (an ACK before all items, or PX4's ERROR while it still runs an earlier
    upload of ours: `handle_mission_count` answers "busy" and restarts its 5 s timer on every COUNT), the
    next PX4 attempt starts no sooner than this after the failure, so that the stale upload has expired.
    ArduPilot restarts on a new COUNT and needs no wait."""

    def backoff(self, attempt: int) -> float:
        """The pause after failed attempt `attempt` (1-based)."""
        return min(self.max_backoff_s, self.backoff_s * self.backoff_factor ** max(0, attempt - 1))


@dataclass(frozen=True, slots=True)
class TransferJob:
    """What to put on (or, with `items` None, fetch from) the vehicle, and how long to keep trying.

    `timeout_s` (`--timeout`) bounds each wait; `deadline_s` (`--deadline`, None: no limit but the
    attempts) bounds the whole transfer from `start`. `previous`, when known, is the list the vehicle held
    before, so that a failure can say whether the vehicle still holds it.
    """

    mission_type: MissionType
    items: tuple[MissionItemRecord, ...] | None
    autopilot: str
    url: str = "vehicle"
    policy: TransferPolicy = field(default_factory=TransferPolicy)
    timeout_s: float = 10.0
    deadline_s: float | None = None
    previous: tuple[MissionItemRecord, ...] | None = None

    @property
    def what(self) -> str:
        return NAMES[MissionType(self.mission_type)]

    @property
    def count(self) -> int:
        """Items a call moves: the upload's, or an unknown download's allowance."""
        return DOWNLOAD_ITEMS if self.items is None else len(self.items)


@dataclass(frozen=True, slots=True)
class TransferState:
    job: TransferJob
    phase: Phase
    uploads: int = 0
    """Attempts started (uploads, or downloads for a fetch job)."""
    readbacks: int = 0
    """Verifying read-backs started after the latest accepted upload."""
    ends_s: float = math.inf
    """The deadline on the driver's clock."""
    failure: CompanionError | None = None
    """Why the latest attempt failed (reported if it was the last)."""
    final: bool = False
    """A real refusal ended the attempts: only the read-back that says what the vehicle holds is left."""
    holds: str = ""
    """What the latest read-back after a failure showed ("" = not known)."""
    failed_s: float = -math.inf
    """When the latest attempt failed, on the driver's clock."""


# Outcomes: what the driver reports after carrying out an action.
@dataclass(frozen=True, slots=True)
class Uploaded:
    """The upload call returned success."""


@dataclass(frozen=True, slots=True)
class Downloaded:
    items: tuple[MissionItemRecord, ...]


@dataclass(frozen=True, slots=True)
class Lost:
    """The call timed out or the vehicle vanished (mavsdk's TIMEOUT / NO_SYSTEM, or our own bound)."""

    error: TransferLost


@dataclass(frozen=True, slots=True)
class Refused:
    """The vehicle answered with a result other than success (mavsdk's result enum is on the error)."""

    error: VehicleProtocolError


@dataclass(frozen=True, slots=True)
class LinkBack:
    """The link is up again after a wait."""


@dataclass(frozen=True, slots=True)
class LinkDown:
    """The wait for the link ran out."""

    error: CompanionError


@dataclass(frozen=True, slots=True)
class Paused:
    """A `Pause` has elapsed."""


Outcome: TypeAlias = Uploaded | Downloaded | Lost | Refused | LinkBack | LinkDown | Paused


# Actions: what the decisions ask the driver to do next.
@dataclass(frozen=True, slots=True)
class Upload:
    attempt: int
    bound_s: float = math.inf
    """End the call (as lost) after this long."""


@dataclass(frozen=True, slots=True)
class WaitForLink:
    """Wait for the vehicle to be connected again."""

    bound_s: float = math.inf


@dataclass(frozen=True, slots=True)
class ReadBack:
    verify: bool
    """True: the check after an accepted upload; False: after a failed attempt (did it land?) or a fetch."""
    bound_s: float = math.inf


@dataclass(frozen=True, slots=True)
class Pause:
    """Sleep before the next attempt (backoff)."""

    delay_s: float


@dataclass(frozen=True, slots=True)
class Done:
    readback: tuple[MissionItemRecord, ...]
    """The verified read-back (or, for a fetch job, the list downloaded)."""


@dataclass(frozen=True, slots=True)
class Fail:
    error: CompanionError
    cause: BaseException | None = None
    """Raised `from` this (the mavsdk-level failure behind the reported error)."""


Action: TypeAlias = Upload | WaitForLink | ReadBack | Pause | Done | Fail


@dataclass(frozen=True, slots=True)
class Step:
    state: TransferState
    action: Action
    notes: tuple[str, ...] = ()
    """Lines for the operator's log, in order, before the action runs."""
