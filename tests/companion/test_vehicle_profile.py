"""The vehicle profile from heartbeat and parameters (units per autopilot), PARAM_VALUE decoding, and the
capacity check before an upload."""

from __future__ import annotations

import asyncio
import math
import struct

import pytest
from pymavlink.dialects.v20 import common as mavlink

import missions
from companion.capacity import check_capacity, upload_within_capacity
from companion.errors import EXIT_REJECTED, CapacityExceeded, VehicleRejected
from companion.vehicle_profile import (
    VehicleProfile,
    params_to_read,
    profile_from_params,
    vehicle_type_of,
)
from companion.vehicle_state import VehicleState, apply_message
from missions.records import MissionType
from sim_harness.params import Parameters


@pytest.mark.parametrize(
    ("mav_type", "expected"),
    [
        (mavlink.MAV_TYPE_QUADROTOR, "copter"),
        (mavlink.MAV_TYPE_HEXAROTOR, "copter"),
        (mavlink.MAV_TYPE_VTOL_TILTROTOR, "copter"),
        (mavlink.MAV_TYPE_FIXED_WING, "plane"),
        (mavlink.MAV_TYPE_GROUND_ROVER, "rover"),
        (mavlink.MAV_TYPE_SURFACE_BOAT, "rover"),
        (None, "copter"),
    ],
)
def test_vehicle_type_from_the_heartbeat(mav_type, expected):
    assert vehicle_type_of(mav_type) == expected


@pytest.mark.parametrize(
    ("autopilot", "vehicle_type", "params", "radius_m", "source"),
    [
        ("ardupilot", "copter", {"WPNAV_RADIUS": 350.0}, 3.5, "WPNAV_RADIUS 350 cm"),
        ("ardupilot", "rover", {"WP_RADIUS": 1.5}, 1.5, "WP_RADIUS 1.5 m"),
        ("ardupilot", "plane", {"WP_RADIUS": 90.0}, 90.0, "WP_RADIUS 90 m"),
        ("px4", "copter", {"NAV_ACC_RAD": 10.0}, 10.0, "NAV_ACC_RAD 10 m"),
        ("px4", "rover", {}, 2.0, "default"),
        ("ardupilot", "copter", {"WPNAV_RADIUS": 0.0}, 2.0, "default"),
    ],
)
def test_acceptance_radius_in_each_autopilots_units(autopilot, vehicle_type, params, radius_m, source):
    profile = profile_from_params(autopilot, vehicle_type, params)
    assert profile.acceptance_radius_m == pytest.approx(radius_m)
    assert profile.acceptance_from == source
    assert profile.flight_model().kind == ("turn" if vehicle_type == "plane" else "switch")


@pytest.mark.parametrize(
    ("autopilot", "params", "radius_m"),
    [
        ("ardupilot", {"AIRSPEED_CRUISE": 12.0, "ROLL_LIMIT_DEG": 45.0}, 144 / 9.80665),
        ("px4", {"FW_AIRSPD_TRIM": 15.0, "FW_R_LIM": 50.0}, 225 / (9.80665 * math.tan(math.radians(50)))),
        ("px4", {"FW_AIRSPD_TRIM": 15.0}, 30.0),  # no roll limit: the default
        ("ardupilot", {"AIRSPEED_CRUISE": 12.0, "ROLL_LIMIT_DEG": 90.0}, 30.0),  # implausible: the default
    ],
)
def test_a_planes_turn_radius_from_airspeed_and_roll_limit(autopilot, params, radius_m):
    profile = profile_from_params(autopilot, "plane", params)
    assert profile.turn_radius_m == pytest.approx(radius_m)
    assert profile.with_turn_radius(55.0).turn_radius_m == 55.0
    assert profile.with_turn_radius(55.0).turn_from == "--turn-radius"
    assert profile.with_turn_radius(None) == profile


def test_the_harness_serves_what_the_companion_reads_with_documented_defaults():
    expected = {
        ("px4", "copter"): 10.0,
        ("px4", "plane"): 10.0,
        ("ardupilot", "copter"): 2.0,
        ("ardupilot", "rover"): 2.0,
        ("ardupilot", "plane"): 90.0,
    }
    for (autopilot, vehicle_type), radius in expected.items():
        served = Parameters(autopilot, {}, vehicle_type).values
        names = params_to_read(autopilot, vehicle_type)
        assert set(names) <= set(served), (autopilot, vehicle_type)
        profile = profile_from_params(autopilot, vehicle_type, {n: served[n] for n in names})
        assert profile.acceptance_radius_m == radius
        if vehicle_type == "plane":
            assert profile.turn_from != "default" and 10.0 < profile.turn_radius_m < 25.0


def _param_value(name: str, value: float, kind: int):
    return mavlink.MAVLink_param_value_message(name.encode(), value, kind, 1, 0)


def test_param_values_decode_as_each_autopilot_sends_them():
    px4 = VehicleState(system_id=1, component_id=1, autopilot="px4")
    as_bytes = struct.unpack("<f", struct.pack("<i", 7))[0]
    state = apply_message(px4, _param_value("MAV_SYS_ID", as_bytes, mavlink.MAV_PARAM_TYPE_INT32), 0.0)
    assert state.params == {"MAV_SYS_ID": 7.0}
    state = apply_message(state, _param_value("NAV_ACC_RAD", 10.0, mavlink.MAV_PARAM_TYPE_REAL32), 0.0)
    assert state.params == {"MAV_SYS_ID": 7.0, "NAV_ACC_RAD": 10.0}
    ardupilot = VehicleState(system_id=1, component_id=1, autopilot="ardupilot")
    state = apply_message(ardupilot, _param_value("WP_RADIUS", 90.0, mavlink.MAV_PARAM_TYPE_INT16), 0.0)
    assert state.params == {"WP_RADIUS": 90.0}
    nan = _param_value("WPNAV_RADIUS", float("nan"), mavlink.MAV_PARAM_TYPE_REAL32)
    assert apply_message(ardupilot, nan, 0.0) is None


@pytest.mark.parametrize(
    ("autopilot", "kind", "limit"),
    [("px4", MissionType.MISSION, 500), ("px4", MissionType.FENCE, 64),
     ("ardupilot", MissionType.MISSION, 718), ("ardupilot", MissionType.FENCE, 84)],
)  # fmt: skip
def test_capacity_is_checked_against_the_usual_limit(autopilot, kind, limit):
    check_capacity(autopilot, kind, limit)
    with pytest.raises(CapacityExceeded) as refused:
        check_capacity(autopilot, kind, limit + 1)
    assert refused.value.exit_code == EXIT_REJECTED
    assert f"{limit + 1} " in str(refused.value) and f"at most {limit}" in str(refused.value)
    assert "nothing was sent" in str(refused.value)


class _Vehicle:
    """An upload seam that records calls and answers like the vehicle (the capacity logic only)."""

    def __init__(self, autopilot: str, refusal: str | None = None) -> None:
        self.autopilot = autopilot
        self.refusal = refusal
        self.uploads: list[int] = []

    async def upload(self, mission_type, items, *, previous=None):
        self.uploads.append(len(items))
        if self.refusal:
            raise VehicleRejected("upload_mission", self.refusal)
        return list(items)


def test_nothing_is_sent_over_the_limit_and_no_space_names_count_and_limit():
    items = [object()] * 501
    vehicle = _Vehicle("px4")
    with pytest.raises(CapacityExceeded):
        asyncio.run(upload_within_capacity(vehicle, MissionType.MISSION, items))
    assert vehicle.uploads == []
    full = _Vehicle("px4", refusal="TOO_MANY_MISSION_ITEMS")
    with pytest.raises(CapacityExceeded) as refused:
        asyncio.run(upload_within_capacity(full, MissionType.MISSION, items[:12]))
    assert full.uploads == [12]
    text = str(refused.value)
    assert "12 mission items" in text and "NO_SPACE" in text and "500" in text
    denied = _Vehicle("ardupilot", refusal="DENIED")
    with pytest.raises(VehicleRejected) as other:
        asyncio.run(upload_within_capacity(denied, MissionType.MISSION, items[:3]))
    assert not isinstance(other.value, CapacityExceeded)


def test_profile_json_names_sources():
    plane = VehicleProfile(missions.VehicleType.PLANE).to_json()
    assert plane == {
        "vehicle_type": "plane", "acceptance_radius_m": 2.0, "acceptance_from": "default",
        "turn_radius_m": 30.0, "turn_from": "default",
    }  # fmt: skip
    assert VehicleProfile(missions.VehicleType.COPTER).to_json()["turn_radius_m"] is None


@pytest.mark.parametrize(
    ("kind", "size_kb", "limit"),
    [(MissionType.FENCE, 1, 128), (MissionType.FENCE, 4, 255), (MissionType.FENCE, 64, 255),
     (MissionType.MISSION, 1, 68), (MissionType.MISSION, 64, 4368)],
)  # fmt: skip
def test_an_ardupilot_list_on_microsd_holds_what_its_file_size_holds(kind, size_kb, limit):
    """AC_PolyFence_loader: bytes / 8, at most 255; AP_Mission: (bytes - 4) / 15; at most 0xFFFF bytes. A
    small file holds fewer than the board: the setting decides either way."""
    check_capacity("ardupilot", kind, limit, sd_kb=size_kb)
    with pytest.raises(CapacityExceeded) as refused:
        check_capacity("ardupilot", kind, limit + 1, sd_kb=size_kb)
    assert f"BRD_SD_{'FENCE' if kind == MissionType.FENCE else 'MISSION'} {size_kb} kB" in str(refused.value)
    assert f"at most {limit};" in str(refused.value)


class _SdVehicle(_Vehicle):
    """An ArduPilot vehicle whose fence lives on microSD: it answers BRD_SD_FENCE."""

    def __init__(self, size_kb: float | None) -> None:
        super().__init__("ardupilot")
        self.size_kb = size_kb
        self.asked: list[str] = []

    async def setting(self, name):
        self.asked.append(name)
        return self.size_kb if name == "BRD_SD_FENCE" else None


def test_the_microsd_setting_is_read_only_for_a_list_over_the_usual_limit():
    fence = [object()] * 227
    on_sd = _SdVehicle(4)
    asyncio.run(upload_within_capacity(on_sd, MissionType.FENCE, fence[:84]))
    assert on_sd.asked == [] and on_sd.uploads == [84]
    asyncio.run(upload_within_capacity(on_sd, MissionType.FENCE, fence))
    assert on_sd.asked == ["BRD_SD_FENCE"] and on_sd.uploads == [84, 227]
    for board in (_SdVehicle(0), _SdVehicle(None)):
        with pytest.raises(CapacityExceeded) as refused:
            asyncio.run(upload_within_capacity(board, MissionType.FENCE, fence))
        assert board.uploads == [] and "at most 84 on the board (BRD_SD_FENCE" in str(refused.value)
