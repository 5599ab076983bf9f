"""The upload assist on its own: frames built by pymavlink, a fake clock, what it sends and keeps back."""

from __future__ import annotations

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from companion.transfer_assist import COUNT_AGAIN_S, UploadAssist, read
from tests.companion.mission_frames import FENCE, GCS, MISSION, Clock, ack, count, item, request


def assist() -> tuple[UploadAssist, list[bytes], Clock]:
    sent: list[bytes] = []
    clock = Clock()
    return UploadAssist(sent.append, clock=clock), sent, clock


def test_frames_are_read_with_their_trimmed_zero_bytes_put_back():
    # a mission item of type 0 (MISSION) ends in zero bytes, which MAVLink 2 trims off the wire
    frame = item(0, MISSION)
    assert frame[1] < 38
    heard = read(frame)
    assert (heard.msgid, heard.mission_type, heard.seq) == (73, MISSION, 0)
    assert read(request(7)).seq == 7
    assert read(count(227)).seq == 227
    assert read(GCS.heartbeat_encode(18, 8, 0, 0, 4).pack(GCS)) is None
    assert read(b"\xfe\x09garbage") is None


def test_a_repeated_request_is_answered_from_the_kept_item_and_kept_from_mavsdk():
    helper, sent, _ = assist()
    helper.outgoing(count(3))
    assert helper.incoming(request(0))  # the first request for each item goes to mavsdk
    helper.outgoing(item(0))
    assert not helper.incoming(request(0))  # the vehicle lost item 0 (or our answer to its request)
    assert sent == [item(0)]
    assert helper.incoming(request(1))
    helper.outgoing(item(1))
    assert not helper.incoming(request(1))
    assert not helper.incoming(request(0))  # an older one again: still the kept copy
    assert sent == [item(0), item(1), item(0)]
    assert helper.incoming(request(5))  # a skip ahead is mavsdk's to judge
    assert helper.answered == 3


def test_the_vehicles_ack_ends_the_upload_and_a_new_count_starts_afresh():
    helper, sent, _ = assist()
    helper.outgoing(count(1))
    helper.outgoing(item(0))
    assert helper.incoming(ack())
    assert helper.incoming(request(0))  # nothing is answered once the upload is over
    helper.outgoing(count(2))
    assert helper.incoming(request(0))
    assert sent == []


def test_another_list_and_downloads_pass_untouched():
    helper, sent, _ = assist()
    helper.outgoing(count(2, FENCE))
    helper.outgoing(item(0, FENCE))
    assert helper.incoming(request(0, MISSION))
    helper.outgoing(GCS.mission_request_list_encode(1, 1, FENCE).pack(GCS))  # a download begins
    assert helper.incoming(request(0, FENCE))
    assert sent == []


def test_a_count_without_any_request_is_sent_again_until_one_comes():
    helper, sent, clock = assist()
    helper.outgoing(count(4))
    helper.tick()
    assert sent == []
    clock.now += COUNT_AGAIN_S
    helper.tick()
    assert sent == [count(4)]
    clock.now += COUNT_AGAIN_S / 2
    helper.tick()
    assert sent == [count(4)]
    assert helper.incoming(request(0))
    clock.now += 10 * COUNT_AGAIN_S
    helper.tick()
    assert sent == [count(4)]  # the vehicle has started: a COUNT now would be one mid-upload


def test_several_frames_in_one_buffer_and_signed_frames_are_read():
    helper, sent, _ = assist()
    helper.outgoing(count(2) + item(0))
    signed = bytearray(request(0))
    signed[2] |= 0x01  # flagged as signed: 13 signature bytes follow the checksum
    signed += bytes(13)
    assert not helper.incoming(bytes(signed))
    assert sent == [item(0)]


def ardupilot_upload() -> tuple[UploadAssist, list[bytes], Clock]:
    """An ArduPilot upload of 3 items, item 0 sent on the vehicle's first request."""
    helper, sent, clock = assist()
    helper.ardupilot = True
    helper.outgoing(count(3))
    assert helper.incoming(request(0))
    helper.outgoing(item(0))
    return helper, sent, clock


def test_ardupilots_latest_item_is_sent_once_more_unasked_when_the_next_request_is_overdue():
    helper, sent, clock = ardupilot_upload()
    clock.now += 0.05
    assert helper.incoming(request(1))  # answered at the first try: a round-trip sample
    assert helper.round_trip.smoothed_s == pytest.approx(0.05)
    helper.outgoing(item(1))
    wait = helper.round_trip.timeout_s
    clock.now += wait * 0.9
    helper.tick()
    assert sent == []
    clock.now += wait * 0.2
    helper.tick()
    assert sent == [item(1)]  # the vehicle takes it if it was lost, NACKs it (kept from mavsdk) if not
    clock.now += 10.0
    helper.tick()
    assert sent == [item(1)]  # once: ArduPilot's own re-request follows after 1 s
    assert not helper.incoming(request(1))  # that re-request is answered from the kept copy
    assert sent == [item(1), item(1)]
    assert helper.incoming(request(2))
    helper.outgoing(item(2))
    clock.now += 10.0
    helper.tick()
    assert sent == [item(1), item(1)]  # never the last item: ArduPilot, done, would flag an error
    assert helper.resent == 1


def test_without_ardupilot_nothing_is_sent_unasked():
    helper, sent, clock = assist()
    helper.outgoing(count(3))
    assert helper.incoming(request(0))
    helper.outgoing(item(0))
    clock.now += 10.0
    helper.tick()
    assert sent == []


def test_ardupilots_invalid_sequence_nack_does_not_end_the_upload():
    helper, sent, clock = ardupilot_upload()
    clock.now += 10.0
    helper.tick()  # item 0 unasked; the vehicle had it: INVALID_SEQUENCE, and it goes on
    nack = ack(result=mavlink2.MAV_MISSION_INVALID_SEQUENCE)
    assert helper.incoming(nack)  # to mavsdk (its watch drops it)
    assert not helper.incoming(request(0))  # still assisted: answered from the kept copy
    assert sent == [item(0), item(0)]
    helper.ardupilot = False
    assert helper.incoming(nack)  # PX4: final
    assert helper.incoming(request(0))
    assert sent == [item(0), item(0)]
