"""The upload / download / verify / recover decisions, sans I/O.

`start(job, now_s)` and `step(state, outcome, now_s)` return a `Step`: the next frozen state, the one
`Action` the driver (`companion.uploader`) carries out next, and the lines to log. Nothing here awaits,
reads a clock or touches mavsdk: the driver passes its clock in, turns each action into one bounded call
(or a sleep, for `Pause`) and its result into an `Outcome`.

Whole transfers are retried (they are atomic on the vehicle) with exponential backoff inside one
deadline; after any failed upload attempt the list is read back before anything is decided or reported.
Success (`Done`) only ever follows an item-by-item read-back that equals the upload.
"""

from __future__ import annotations

import math
from dataclasses import replace

from companion.compare import first_difference
from companion.errors import (
    CompanionError,
    ConnectionTimeout,
    TransferLost,
    VehicleProtocolError,
    VehicleRejected,
    VerificationFailed,
)
from companion.transfer_types import (  # noqa: F401 (the vocabulary, imported from here too)
    DOWNLOAD_ITEMS,
    MAVSDK_ASSISTED_RETRY_S,
    MAVSDK_DOWNLOAD_RETRY_MAX_S,
    MAVSDK_DOWNLOAD_RETRY_S,
    MAVSDK_RETRIES,
    MAVSDK_RETRY_S,
    MAVSDK_STEP_S,
    NAMES,
    READBACK_GRACE_S,
    RETRY_RESULTS,
    Action,
    Done,
    Downloaded,
    Fail,
    LinkBack,
    LinkDown,
    Lost,
    Outcome,
    Pause,
    Paused,
    Phase,
    ReadBack,
    Refused,
    Step,
    TransferJob,
    TransferPolicy,
    TransferState,
    Upload,
    Uploaded,
    WaitForLink,
    wait_bound_s,
)
from missions.records import MissionItemRecord


def start(job: TransferJob, now_s: float = 0.0) -> Step:
    """The first step: upload attempt 1, or the first download of a fetch job."""
    ends = math.inf if job.deadline_s is None else now_s + job.deadline_s
    state = TransferState(job, Phase.UPLOAD, ends_s=ends)
    if job.items is None:
        return _fetch(state, now_s)
    return _upload(state, now_s)


def step(state: TransferState, outcome: Outcome, now_s: float = 0.0) -> Step:
    """The next step after `outcome` of the action `state` was waiting for, at `now_s` on the driver's
    clock (the one `start` was given)."""
    handler = _HANDLERS.get(state.phase)
    if handler is None:
        raise ValueError(f"no outcome expected in phase {state.phase.value}")
    return handler(state, outcome, now_s)


# ----- helpers ------------------------------------------------------------------------------------------
def _retryable(error: VehicleProtocolError) -> bool:
    return isinstance(error, TransferLost) or getattr(error.result, "name", None) in RETRY_RESULTS


def _unexpected(state: TransferState, outcome: Outcome) -> ValueError:
    return ValueError(f"{type(outcome).__name__} not expected in phase {state.phase.value}")


def _bound(state: TransferState, now_s: float, *, grace: bool = False) -> float:
    """One call's bound: mavsdk's own give-up plus `--timeout`, cut at the deadline (a read-back after a
    failure keeps at least `--timeout`, so that the report can say whether the list landed)."""
    job = state.job
    left = state.ends_s - now_s
    if grace:
        left = max(left, job.timeout_s * READBACK_GRACE_S)
    return max(0.0, min(wait_bound_s(job.timeout_s, job.count), left))


def _fail(state: TransferState, error: CompanionError, cause: BaseException | None = None) -> Step:
    return Step(replace(state, phase=Phase.FAILED), Fail(error, cause))


def _upload(state: TransferState, now_s: float, *notes: str) -> Step:
    attempt = state.uploads + 1
    new = replace(state, phase=Phase.UPLOAD, uploads=attempt, readbacks=0)
    return Step(new, Upload(attempt, _bound(new, now_s)), notes)


def _fetch(state: TransferState, now_s: float, *notes: str) -> Step:
    new = replace(state, phase=Phase.FETCH, uploads=state.uploads + 1)
    return Step(new, ReadBack(verify=False, bound_s=_bound(new, now_s)), notes)


def _verify(state: TransferState, now_s: float, *notes: str) -> Step:
    new = replace(state, phase=Phase.VERIFY_READ, readbacks=state.readbacks + 1)
    return Step(new, ReadBack(verify=True, bound_s=_bound(new, now_s, grace=True)), notes)


def _wait(state: TransferState, phase: Phase, *notes: str) -> Step:
    """Wait for the link (`--timeout`; an outage longer than that ends the transfer)."""
    return Step(replace(state, phase=phase), WaitForLink(state.job.timeout_s), notes)


def _can_retry(state: TransferState, now_s: float) -> bool:
    return not state.final and state.uploads < state.job.policy.upload_attempts and now_s < state.ends_s


def _retry(state: TransferState, now_s: float, note: str, holds: str = "") -> Step:
    """Pause (backoff, cut at the deadline) before the next attempt."""
    state = replace(state, holds=holds)
    policy = state.job.policy
    delay = policy.backoff(state.uploads)
    if _vehicle_busy(state):
        delay = max(delay, policy.busy_wait_s - (now_s - state.failed_s))
    delay = min(delay, max(0.0, state.ends_s - now_s))
    what = "download" if state.job.items is None else "upload"
    line = f"{note}; {what} attempt {state.uploads + 1} of {policy.upload_attempts} in {delay:.2g} s"
    return Step(replace(state, phase=Phase.BACKOFF), Pause(delay), (line,))


def _vehicle_busy(state: TransferState) -> bool:
    """Whether a PX4 vehicle may still run the failed attempt's upload (see `TransferPolicy.busy_wait_s`)."""
    error = state.failure
    return (
        state.job.items is not None
        and state.job.autopilot != "ardupilot"
        and isinstance(error, VehicleProtocolError)
        and getattr(error.result, "name", None) == "PROTOCOL_ERROR"
    )


def _gave_up(state: TransferState, now_s: float) -> str:
    if now_s >= state.ends_s:
        return f"gave up at the {state.job.deadline_s:g} s deadline"
    return f"gave up after {state.uploads} attempt{'s' if state.uploads != 1 else ''}"


def _holding(state: TransferState, items: tuple[MissionItemRecord, ...]) -> str:
    """What a read-back after a failure says about the vehicle's list (it differs from ours)."""
    job = state.job
    previous = job.previous
    if previous is not None and first_difference(previous, items, autopilot=job.autopilot) is None:
        return f"the vehicle still holds the previous {job.what}"
    seq, name, want, got = first_difference(job.items, items, autopilot=job.autopilot)
    return (
        f"the vehicle does not hold the new {job.what} (its {len(items)} items differ at item {seq} {name}: "
        f"ours {want!r}, the vehicle's {got!r})"
    )


def _unknown(state: TransferState) -> str:
    what = state.job.what
    if state.job.items is None:
        return f"the vehicle's {what} could not be read"
    return f"the vehicle's {what} is unknown: download it before flying"


def _report(state: TransferState, now_s: float, landed: str) -> Step:
    """Fail with the latest attempt's error, saying whether the list landed."""
    error = state.failure
    why = _gave_up(state, now_s)
    if isinstance(error, ConnectionTimeout):
        return _fail(state, ConnectionTimeout(error.url, f"{error.reason}; {landed}"), error)
    if isinstance(error, TransferLost) or error is None:
        reason = f"{error}; {why}; {landed}"
        return _fail(state, ConnectionTimeout(state.job.url, reason), error)
    if isinstance(error, VehicleProtocolError):
        parts = (error.detail, why if _retryable(error) else "", landed)
        detail = "; ".join(part for part in parts if part)
        return _fail(state, VehicleRejected(error.call, error.result, detail), error)
    return _fail(state, error)


# ----- handlers -----------------------------------------------------------------------------------------
def _after_upload(state: TransferState, outcome: Outcome, now_s: float) -> Step:
    job = state.job
    if isinstance(outcome, Uploaded):
        return _verify(state, now_s)
    if not isinstance(outcome, Lost | Refused):
        raise _unexpected(state, outcome)
    failed = replace(state, failure=outcome.error, failed_s=now_s)
    if isinstance(outcome, Refused) and not _retryable(outcome.error):
        # A real refusal: no retry, but read back so that the report says what the vehicle holds.
        read = replace(failed, phase=Phase.RECOVER_READ, final=True)
        return Step(read, ReadBack(verify=False, bound_s=_bound(read, now_s, grace=True)))
    note = (
        f"{job.what} upload attempt {state.uploads} interrupted ({outcome.error}); "
        "waiting for the link to read back"
    )
    return _wait(failed, Phase.RECOVER_WAIT, note)


def _link_gone(state: TransferState, outcome: Outcome, now_s: float) -> Step | None:
    """After a wait for the link after a failure: the report if the link never came back, else None."""
    if isinstance(outcome, LinkDown):
        return _report(replace(state, failure=outcome.error), now_s, _unknown(state))
    if not isinstance(outcome, LinkBack):
        raise _unexpected(state, outcome)
    return None


def _after_recover_wait(state: TransferState, outcome: Outcome, now_s: float) -> Step:
    if (gone := _link_gone(state, outcome, now_s)) is not None:
        return gone
    read = replace(state, phase=Phase.RECOVER_READ)
    return Step(read, ReadBack(verify=False, bound_s=_bound(read, now_s, grace=True)))


def _after_recover_read(state: TransferState, outcome: Outcome, now_s: float) -> Step:
    job = state.job
    if isinstance(outcome, Lost | Refused | LinkDown):
        if _can_retry(state, now_s):
            return _retry(state, now_s, f"the read-back failed too ({outcome.error})")
        return _report(state, now_s, _unknown(state))
    if not isinstance(outcome, Downloaded):
        raise _unexpected(state, outcome)
    if first_difference(job.items, outcome.items, autopilot=job.autopilot) is None:
        done = f"{job.what}: {len(job.items)} items uploaded and verified (the failed attempt had landed)"
        return Step(replace(state, phase=Phase.DONE), Done(outcome.items), (done,))
    holds = _holding(state, outcome.items)
    if _can_retry(state, now_s):
        return _retry(state, now_s, f"the vehicle's {job.what} differs from ours", holds)
    return _report(state, now_s, holds)


def _after_backoff(state: TransferState, outcome: Outcome, now_s: float) -> Step:
    if not isinstance(outcome, Paused):
        raise _unexpected(state, outcome)
    if now_s >= state.ends_s:
        return _report(state, now_s, state.holds or _unknown(state))
    if state.job.items is None:
        return _wait(state, Phase.FETCH_WAIT)
    return _upload(state, now_s)


def _after_verify_wait(state: TransferState, outcome: Outcome, now_s: float) -> Step:
    if isinstance(outcome, LinkDown):
        return _verify_lost(state, outcome.error)
    if not isinstance(outcome, LinkBack):
        raise _unexpected(state, outcome)
    return _verify(state, now_s)


def _verify_lost(state: TransferState, error: CompanionError) -> Step:
    job = state.job
    reason = (
        f"{error}; the vehicle accepted the {job.what} but its read-back was lost, so it probably holds "
        "the new list: download it to check before flying"
    )
    return _fail(state, ConnectionTimeout(job.url, reason), error)


def _after_verify_read(state: TransferState, outcome: Outcome, now_s: float) -> Step:
    job = state.job
    if isinstance(outcome, Lost):
        if state.readbacks >= job.policy.readback_attempts:
            return _verify_lost(state, outcome.error)
        return _wait(state, Phase.VERIFY_WAIT)
    if isinstance(outcome, Refused):
        return _fail(state, outcome.error)
    if not isinstance(outcome, Downloaded):
        raise _unexpected(state, outcome)
    diff = first_difference(job.items, outcome.items, autopilot=job.autopilot)
    if diff is None:
        done = f"{job.what}: {len(job.items)} items uploaded and verified"
        return Step(replace(state, phase=Phase.DONE), Done(outcome.items), (done,))
    failed = VerificationFailed(job.what, *diff)
    if _can_retry(state, now_s):
        return _retry(replace(state, failure=failed), now_s, f"the upload was accepted but {failed}")
    return _fail(state, failed)


def _after_fetch_wait(state: TransferState, outcome: Outcome, now_s: float) -> Step:
    if (gone := _link_gone(state, outcome, now_s)) is not None:
        return gone
    return _fetch(state, now_s)


def _after_fetch(state: TransferState, outcome: Outcome, now_s: float) -> Step:
    job = state.job
    if isinstance(outcome, Downloaded):
        return Step(replace(state, phase=Phase.DONE), Done(outcome.items))
    if not isinstance(outcome, Lost | Refused):
        raise _unexpected(state, outcome)
    failed = replace(state, failure=outcome.error)
    if isinstance(outcome, Refused) and not _retryable(outcome.error):
        return _fail(failed, outcome.error)
    if _can_retry(failed, now_s):
        return _retry(failed, now_s, f"{job.what} download failed ({outcome.error})")
    return _report(failed, now_s, _unknown(state))


_HANDLERS = {
    Phase.UPLOAD: _after_upload,
    Phase.RECOVER_WAIT: _after_recover_wait,
    Phase.RECOVER_READ: _after_recover_read,
    Phase.BACKOFF: _after_backoff,
    Phase.VERIFY_WAIT: _after_verify_wait,
    Phase.VERIFY_READ: _after_verify_read,
    Phase.FETCH_WAIT: _after_fetch_wait,
    Phase.FETCH: _after_fetch,
}
