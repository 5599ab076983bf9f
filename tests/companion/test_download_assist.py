"""The download assist on its own: pymavlink frames, a fake clock, what it asks again and keeps back."""

from __future__ import annotations

import pytest

from companion.download_assist import BACKOFF_CAP_S, GIVE_UP_S, IN_ORDER_MIN_WAIT_S, DownloadAssist
from companion.round_trip import FIRST_WAIT_S, MIN_WAIT_S
from tests.companion.mission_frames import (
    FENCE,
    GCS,
    MISSION,
    VEHICLE,
    Clock,
    ack,
    count,
    item,
    request,
    request_list,
)


def assist(min_wait_s: float = MIN_WAIT_S) -> tuple[DownloadAssist, list[bytes], Clock]:
    """An assist for a vehicle that serves requests in any order (ArduPilot), unless `min_wait_s` says."""
    sent: list[bytes] = []
    clock = Clock()
    helper = DownloadAssist(sent.append, clock=clock)
    helper.min_wait_s = min_wait_s
    return helper, sent, clock


def ask_item(helper: DownloadAssist, seq: int, kind: int = FENCE) -> bytes:
    frame = request(seq, kind, by=GCS)
    helper.outgoing(frame)
    return frame


def answer(helper: DownloadAssist, seq: int, kind: int = FENCE) -> bool:
    return helper.incoming(item(seq, kind, by=VEHICLE))


def started(rtt_s: float = 0.1, min_wait_s: float = MIN_WAIT_S) -> tuple[DownloadAssist, list[bytes], Clock]:
    """A fence download past its COUNT, the list's round trip measured at `rtt_s`."""
    helper, sent, clock = assist(min_wait_s)
    helper.outgoing(request_list())
    clock.now += rtt_s
    assert helper.incoming(count(5, by=VEHICLE))
    return helper, sent, clock


def test_an_unanswered_item_request_is_sent_again_after_the_measured_wait_and_then_doubled():
    helper, sent, clock = started(rtt_s=0.1)
    wait = helper.round_trip.timeout_s
    assert wait == pytest.approx(0.3)  # 0.1 s + 4 x 0.05 s from the first sample (1.5 x 0.1 s is less)
    frame = ask_item(helper, 0)
    clock.now += wait * 0.99
    helper.tick()
    assert sent == []  # not overdue yet
    clock.now += wait * 0.02
    helper.tick()
    assert sent == [frame]
    clock.now += 2 * wait * 0.99
    helper.tick()
    assert sent == [frame]  # the second re-ask waits twice as long
    clock.now += 2 * wait * 0.02
    helper.tick()
    assert sent == [frame, frame]
    for _ in range(3):  # the doubling stops at BACKOFF_CAP_S
        clock.now += BACKOFF_CAP_S
        helper.tick()
    assert len(sent) == 5
    assert helper.asked == 5
    assert helper.silent_s() == pytest.approx(clock.now - 100.0 - 0.1)


def test_an_answered_request_is_not_asked_again_and_only_first_tries_are_measured():
    helper, sent, clock = started(rtt_s=0.1)
    ask_item(helper, 0)
    clock.now += 0.1
    assert answer(helper, 0)
    clock.now += 10.0
    helper.tick()
    assert sent == []
    frame = ask_item(helper, 1)
    clock.now += 1.0
    helper.tick()  # overdue: asked again
    assert sent == [frame]
    before = (helper.round_trip.smoothed_s, helper.round_trip.variation_s)
    clock.now += 0.05
    assert answer(helper, 1)  # which try it answers is unknown (Karn's rule): no sample
    assert (helper.round_trip.smoothed_s, helper.round_trip.variation_s) == before


def test_mavsdks_own_repeat_counts_as_a_try_of_the_open_request():
    helper, sent, clock = started(rtt_s=0.1)
    frame = ask_item(helper, 2)
    clock.now += 0.2
    ask_item(helper, 2)  # mavsdk's step timeout: the same request again
    clock.now += 0.5
    helper.tick()
    assert sent == []  # the wait restarted from mavsdk's repeat, doubled: 0.6 s
    clock.now += 0.15
    helper.tick()
    assert sent == [frame]


def test_a_lost_count_is_asked_for_again_and_a_second_count_is_kept_from_mavsdk():
    helper, sent, clock = assist()
    listing = request_list()
    helper.outgoing(listing)
    clock.now += FIRST_WAIT_S
    helper.tick()
    assert sent == [listing]  # no round trip measured yet: the first wait
    assert helper.incoming(count(5, by=VEHICLE))
    assert not helper.incoming(count(5, by=VEHICLE))  # mavsdk would restart its list on it
    ask_item(helper, 0)
    assert not helper.incoming(count(5, by=VEHICLE))
    assert answer(helper, 0)


def test_mavsdks_ack_or_an_upload_ends_the_download_but_the_vehicles_ack_does_not():
    helper, sent, clock = started()
    frame = ask_item(helper, 4)
    assert helper.incoming(ack(FENCE, result=1))  # PX4's ERROR: mavsdk's download does not read it
    clock.now += 1.0
    helper.tick()
    assert sent == [frame]
    helper.outgoing(ack(FENCE, by=GCS))  # mavsdk's ACK (or its cancel)
    clock.now += 10.0
    helper.tick()
    assert sent == [frame]
    assert helper.incoming(count(5, by=VEHICLE))  # no download: passed untouched

    helper, sent, clock = started()
    ask_item(helper, 0)
    helper.outgoing(count(3, MISSION))  # mavsdk starts an upload
    clock.now += 10.0
    helper.tick()
    assert sent == []


def test_the_assist_gives_up_with_mavsdk():
    helper, sent, clock = started()
    ask_item(helper, 0)
    while clock.now < 100.0 + GIVE_UP_S + 1.0:
        clock.now += 0.05
        helper.tick()
    asked = len(sent)
    assert 4 <= asked <= 10
    clock.now += 60.0
    helper.tick()
    assert len(sent) == asked


def test_other_lists_and_an_upload_pass_untouched():
    helper, _, _ = started()
    ask_item(helper, 0)
    assert helper.incoming(count(2, MISSION, by=VEHICLE))  # another list's count
    assert helper.incoming(request(0))  # a vehicle's request: an upload's business
    helper2, sent2, clock2 = assist()
    helper2.outgoing(count(2))
    assert helper2.incoming(request(0))
    clock2.now += 10.0
    helper2.tick()
    assert sent2 == []


def test_a_vehicle_that_ends_downloads_on_stale_requests_is_asked_again_no_sooner_than_mavsdk_would():
    assert DownloadAssist(print).min_wait_s == IN_ORDER_MIN_WAIT_S  # PX4 unless told otherwise
    helper, sent, clock = started(rtt_s=0.001, min_wait_s=IN_ORDER_MIN_WAIT_S)
    frame = ask_item(helper, 0)
    clock.now += IN_ORDER_MIN_WAIT_S * 0.99
    helper.tick()
    assert sent == []  # the round trip alone would allow 0.2 s
    clock.now += IN_ORDER_MIN_WAIT_S * 0.02
    helper.tick()
    assert sent == [frame]
