"""A vehicle in a background thread, driven by pymavlink (a plain synchronous client)."""

from __future__ import annotations

import os

os.environ["MAVLINK20"] = "1"

from pymavlink import mavutil

from missions.records import MissionType
from sim_harness import VehicleConfig, run_in_thread
from tests.sim_harness.scenes import HOME_LAT, same_items, square_mission


def connect(address):
    """A pymavlink udpout link to the vehicle; the vehicle answers whoever talks to it."""
    link = mavutil.mavlink_connection(
        f"udpout:{address[0]}:{address[1]}", source_system=250, source_component=190
    )
    link.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    return link


def test_run_in_thread_heartbeat_version_and_pymavlink_upload():
    handle = run_in_thread(VehicleConfig(outs=()))
    link = connect(handle.address)
    try:
        heartbeat = link.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
        assert heartbeat is not None
        assert heartbeat.autopilot == mavutil.mavlink.MAV_AUTOPILOT_PX4
        assert (heartbeat.get_srcSystem(), heartbeat.get_srcComponent()) == (1, 1)
        link.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0)
        ack = link.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
        assert ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED
        version = link.recv_match(type="AUTOPILOT_VERSION", blocking=True, timeout=5)
        assert version.capabilities & mavutil.mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
        assert version.capabilities & mavutil.mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
        position = link.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=5)
        assert abs(position.lat / 1e7 - HOME_LAT) < 1e-6

        items = square_mission()
        link.mav.mission_count_send(1, 1, len(items), MissionType.MISSION)
        while True:
            message = link.recv_match(type=["MISSION_REQUEST_INT", "MISSION_ACK"], blocking=True, timeout=5)
            assert message is not None
            if message.get_type() == "MISSION_ACK":
                break
            it = items[message.seq]
            link.mav.mission_item_int_send(
                1, 1, it.seq, it.frame, it.command, it.current, it.autocontinue,
                it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, it.mission_type,
            )  # fmt: skip
        assert message.type == mavutil.mavlink.MAV_MISSION_ACCEPTED
        assert same_items(handle.vehicle.mission, items)
    finally:
        link.close()
        handle.stop()
    assert not handle.running
