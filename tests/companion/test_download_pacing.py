"""mavsdk's download pacing with and without the download assist (no link: the assist's clock is set)."""

from __future__ import annotations

import asyncio

import pytest

from companion.download_assist import DownloadAssist
from companion.download_pacing import DownloadPacing
from companion.transfer_types import (
    MAVSDK_ASSISTED_RETRY_S,
    MAVSDK_DOWNLOAD_RETRY_MAX_S,
    MAVSDK_DOWNLOAD_RETRY_S,
)
from tests.companion.mission_frames import GCS, Clock, request


def test_without_the_assist_a_lost_download_doubles_mavsdks_step_and_an_answered_one_resets_it():
    pacing = DownloadPacing(None)
    assert pacing.step_s == MAVSDK_DOWNLOAD_RETRY_S
    steps = []
    for _ in range(4):
        pacing.ended(lost=True)
        steps.append(pacing.step_s)
    assert steps == [1.0, 2.0, MAVSDK_DOWNLOAD_RETRY_MAX_S, MAVSDK_DOWNLOAD_RETRY_MAX_S]
    pacing.ended(lost=False)
    assert pacing.step_s == MAVSDK_DOWNLOAD_RETRY_S
    assert not pacing.silent(10.0)


def test_with_the_assist_the_step_is_long_and_silence_beyond_the_timeout_ends_the_wait():
    clock = Clock()
    assist = DownloadAssist(lambda frame: None, clock=clock)
    pacing = DownloadPacing(assist)
    assert pacing.step_s == MAVSDK_ASSISTED_RETRY_S
    pacing.ended(lost=True)
    assert pacing.step_s == MAVSDK_ASSISTED_RETRY_S
    assist.outgoing(GCS.mission_request_list_encode(1, 1, 1).pack(GCS))
    assist.outgoing(request(0, by=GCS))
    clock.now += 2.9
    assert not pacing.silent(3.0)

    async def hanging():
        await asyncio.sleep(60.0)

    async def quick():
        return 7

    async def main():
        assert await pacing.unless_silent(quick(), 3.0) == 7
        clock.now += 0.2
        assert pacing.silent(3.0)
        with pytest.raises(TimeoutError):
            await pacing.unless_silent(hanging(), 3.0)  # returns None after 60 s if the bound fails

    asyncio.run(main())
