"""Upload, download, read back and verify: the thin async driver of `companion.transfer`'s decisions.

`upload_verified` and `download_retrying` carry out one action at a time on a `MissionUploader`
(production: `MavsdkUploader`, which bounds every wait on mavsdk) and feed the outcome back to
`transfer.step` with the loop's clock. The mavsdk names other modules import from here
(`first_difference`, `to_mavsdk`, `from_mavsdk`, `MavsdkUploader`, `TransferLost`) stay importable.
"""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable, Sequence
from typing import Protocol

from companion import transfer
from companion.compare import first_difference
from companion.errors import BadVehicleData, ConnectionTimeout, TransferLost, VehicleProtocolError
from companion.mavsdk_client import MavsdkUploader, Progress, stderr_line
from companion.mavsdk_support import from_mavsdk, to_mavsdk
from missions.records import MissionItemRecord, MissionType

__all__ = [
    "MavsdkUploader",
    "MissionUploader",
    "TransferLost",
    "download_retrying",
    "first_difference",
    "from_mavsdk",
    "to_mavsdk",
    "upload_verified",
]


class MissionUploader(Protocol):
    """The mission-protocol side of a vehicle connection; `bound_s` ends a call as `TransferLost`."""

    async def upload(
        self, mission_type: MissionType, items: Sequence[MissionItemRecord], *, bound_s: float | None = None
    ) -> None: ...

    async def download(
        self, mission_type: MissionType, *, bound_s: float | None = None
    ) -> list[MissionItemRecord]: ...

    async def wait_connected(self, timeout_s: float) -> None: ...


async def upload_verified(
    uploader: MissionUploader,
    mission_type: MissionType,
    items: Sequence[MissionItemRecord],
    *,
    autopilot: str,
    timeout_s: float = 15.0,
    deadline_s: float | None = None,
    policy: transfer.TransferPolicy | None = None,
    previous: Sequence[MissionItemRecord] | None = None,
    log: Progress = stderr_line,
    wait_link: Callable[[], Awaitable[None]] | None = None,
) -> list[MissionItemRecord]:
    """Upload, read back and compare item by item; return the read-back.

    A failed attempt (lost, or a protocol retry case such as INVALID_SEQUENCE) is followed by a read-back:
    if the list landed, that is success; otherwise the whole upload is tried again after a backoff, within
    `deadline_s`. Raises `VerificationFailed` naming the first differing item, `VehicleRejected` (a real
    refusal, or retry cases to the last attempt), or `ConnectionTimeout`; each says what the vehicle holds.
    """
    job = transfer.TransferJob(
        MissionType(mission_type),
        tuple(items),
        autopilot,
        url=getattr(uploader, "url", "vehicle"),
        policy=policy or transfer.TransferPolicy(),
        timeout_s=timeout_s,
        deadline_s=deadline_s,
        previous=None if previous is None else tuple(previous),
    )
    return await _drive(job, uploader, wait_link or (lambda: uploader.wait_connected(timeout_s)), log)


async def download_retrying(
    uploader: MissionUploader,
    mission_type: MissionType,
    *,
    autopilot: str,
    timeout_s: float = 15.0,
    deadline_s: float | None = None,
    policy: transfer.TransferPolicy | None = None,
    log: Progress = stderr_line,
    wait_link: Callable[[], Awaitable[None]] | None = None,
) -> list[MissionItemRecord]:
    """Download one list, retrying lost downloads with backoff within `deadline_s`; `ConnectionTimeout`
    (exit 4) when the vehicle never answers, `VehicleRejected` when it refuses."""
    job = transfer.TransferJob(
        MissionType(mission_type),
        None,
        autopilot,
        url=getattr(uploader, "url", "vehicle"),
        policy=policy or transfer.TransferPolicy(),
        timeout_s=timeout_s,
        deadline_s=deadline_s,
    )
    return await _drive(job, uploader, wait_link or (lambda: uploader.wait_connected(timeout_s)), log)


async def _drive(
    job: transfer.TransferJob,
    uploader: MissionUploader,
    wait_link: Callable[[], Awaitable[None]],
    log: Progress,
) -> list[MissionItemRecord]:
    loop = asyncio.get_running_loop()
    now = transfer.start(job, loop.time())
    while True:
        for line in now.notes:
            log(line)
        action = now.action
        if isinstance(action, transfer.Done):
            return list(action.readback)
        if isinstance(action, transfer.Fail):
            if action.cause is None:
                raise action.error  # as raised (keeps its own cause)
            raise action.error from action.cause
        outcome = await _carry_out(action, uploader, job, wait_link)
        now = transfer.step(now.state, outcome, loop.time())


async def _carry_out(
    action: transfer.Action,
    uploader: MissionUploader,
    job: transfer.TransferJob,
    wait_link: Callable[[], Awaitable[None]],
) -> transfer.Outcome:
    """One action on the uploader, its result or failure as an outcome (anything else propagates)."""
    try:
        if isinstance(action, transfer.Pause):
            await asyncio.sleep(action.delay_s)
            return transfer.Paused()
        if isinstance(action, transfer.Upload):
            await uploader.upload(job.mission_type, job.items, bound_s=action.bound_s)
            return transfer.Uploaded()
        if isinstance(action, transfer.ReadBack):
            items = await uploader.download(job.mission_type, bound_s=action.bound_s)
            return transfer.Downloaded(tuple(items))
        await wait_link()
        return transfer.LinkBack()
    except TransferLost as exc:
        return transfer.Lost(exc)
    except BadVehicleData:
        raise  # nonsense from the vehicle (exit 9): neither a refusal to retry nor silence
    except VehicleProtocolError as exc:
        return transfer.Refused(exc)
    except ConnectionTimeout as exc:
        return transfer.LinkDown(exc)
