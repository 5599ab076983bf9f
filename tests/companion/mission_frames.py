"""Mission-protocol frames built by pymavlink for the transfer assists' tests, and a clock to set by hand.

By default the frames go the way of an upload (MISSION_COUNT and items from the ground station, requests
and ACKs from the vehicle); `by=` sends them the other way, as in a download."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink2

FENCE = mavlink2.MAV_MISSION_TYPE_FENCE
MISSION = mavlink2.MAV_MISSION_TYPE_MISSION


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def _mav(system: int) -> mavlink2.MAVLink:
    return mavlink2.MAVLink(None, srcSystem=system, srcComponent=1 if system == 1 else 190)


GCS, VEHICLE = _mav(245), _mav(1)


def count(n: int, kind: int = FENCE, by: mavlink2.MAVLink = GCS) -> bytes:
    return by.mission_count_encode(1, 1, n, kind).pack(by)


def item(seq: int, kind: int = FENCE, by: mavlink2.MAVLink = GCS) -> bytes:
    return by.mission_item_int_encode(
        1, 1, seq, 5, 5003, 0, 1, 4.0, 0, 0, 0, -353632610 + seq, 1491652300, 0.0, kind
    ).pack(by)


def request(seq: int, kind: int = FENCE, by: mavlink2.MAVLink = VEHICLE) -> bytes:
    return by.mission_request_int_encode(245, 190, seq, kind).pack(by)


def ack(kind: int = FENCE, by: mavlink2.MAVLink = VEHICLE, result: int = 0) -> bytes:
    return by.mission_ack_encode(245, 190, result, kind).pack(by)


def request_list(kind: int = FENCE) -> bytes:
    return GCS.mission_request_list_encode(1, 1, kind).pack(GCS)
