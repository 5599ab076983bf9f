"""The companion with `--signing-key` against a signing sim-harness: its traffic (mavsdk's included, through
the raw:// bridge) is signed, and a forged position or heartbeat sent as the vehicle is ignored."""

from __future__ import annotations

import asyncio
import json
import socket
import threading

import pytest

from companion.cli import main
from companion.link import mavlink
from companion.session import LinkOptions, VehicleSession
from companion.urls import parse_url
from tests.companion.scenes import FRAME, GOAL_M, HOME, to_global
from tests.conftest import free_udp_port

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(90)]

KEY = bytes(range(7, 39))
WRONG_KEY = bytes(range(8, 40))
FAKE_M = (380.0, 200.0)  # inside the fence, far from home: a route from here would start elsewhere


def _to(point_m) -> str:
    lat, lon = to_global(*point_m)
    return f"{lat:.8f},{lon:.8f}"


def forged_frames(key: bytes | None) -> list[bytes]:
    """A GLOBAL_POSITION_INT at FAKE_M and an armed HEARTBEAT as the vehicle (sysid 1, compid 1),
    unsigned or signed with `key`."""
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    if key is not None:
        mav.signing.secret_key, mav.signing.sign_outgoing, mav.signing.link_id = key, True, 0
        mav.signing.timestamp = (1 << 48) - 1_000_000  # far future: the pymavlink 2.4.50 poisoning
    lat, lon = FRAME.to_global(*FAKE_M)
    position = mavlink.MAVLink_global_position_int_message(
        0, round(lat * 1e7), round(lon * 1e7), 518_000, 30_000, 0, 0, 0, 0
    )
    armed = mavlink.MAV_MODE_FLAG_SAFETY_ARMED | mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    heartbeat = mavlink.MAVLink_heartbeat_message(
        mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, armed, 4 << 16, mavlink.MAV_STATE_ACTIVE, 3
    )
    return [position.pack(mav), heartbeat.pack(mav)]


class Flood:
    """Sends forged frames to 127.0.0.1:port every 10 ms from a thread until stopped; counts them."""

    def __init__(self, port: int, key: bytes | None) -> None:
        self.port, self.key, self.sent = port, key, 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> Flood:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(5.0)

    def _run(self) -> None:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            while not self._stop.wait(0.01):
                for frame in forged_frames(self.key):  # packed afresh: each is a new forgery
                    sock.sendto(frame, ("127.0.0.1", self.port))
                    self.sent += 1


def _listening_vehicle(start_vehicle, *, signing_key: bytes | None):
    """A vehicle streaming to a fixed free port where the companion listens (udpin), so a forger knows it."""
    port = free_udp_port()
    vehicle = start_vehicle(outs=(("127.0.0.1", port),), signing_key=signing_key)
    return vehicle, port


def test_route_signed_end_to_end(start_vehicle, capsys):
    vehicle = start_vehicle(signing_key=KEY)
    link = [
        "--connect",
        f"udpout://127.0.0.1:{vehicle.address[1]}",
        "--timeout",
        "8",
        "--signing-key",
        KEY.hex(),
    ]
    code = main(["route", "--to", _to(GOAL_M), "--json", *link])
    out, err = capsys.readouterr()
    assert code == 0, err
    summary = json.loads(out)
    assert summary["uploaded"] and summary["verified"]
    counters = vehicle.call(lambda: vehicle.vehicle.counters)
    assert not [key for key in counters if key.startswith("rx_rejected")], counters
    assert counters["rx_MISSION_ITEM_INT"] >= len(vehicle.vehicle.mission) > 0  # mavsdk's, signed by us


def test_a_wrong_key_is_named_when_no_vehicle_answers(start_vehicle, capsys):
    _vehicle, port = _listening_vehicle(start_vehicle, signing_key=KEY)  # its stream reaches us
    link = ["--connect", f"udpin://127.0.0.1:{port}", "--timeout", "2"]
    assert main(["route", "--to", _to(GOAL_M), *link, "--signing-key", WRONG_KEY.hex()]) == 4
    err = capsys.readouterr().err
    assert "frames refused for their signature: is --signing-key the vehicle's?" in err
    assert WRONG_KEY.hex() not in err and KEY.hex() not in err


def test_an_unsigned_companion_gets_nothing_from_a_signing_vehicle(start_vehicle, capsys):
    vehicle = start_vehicle(signing_key=KEY)
    link = ["--connect", f"udpout://127.0.0.1:{vehicle.address[1]}", "--timeout", "2"]
    assert main(["route", "--to", _to(GOAL_M), *link]) == 4
    assert vehicle.call(lambda: vehicle.vehicle.counters).get("rx_rejected_unsigned", 0) > 0
    assert "heartbeat" in capsys.readouterr().err


@pytest.mark.parametrize("forger_key", [None, WRONG_KEY], ids=["unsigned", "wrong-key"])
def test_route_plans_from_the_real_position_despite_a_forged_one(start_vehicle, capsys, forger_key):
    vehicle, port = _listening_vehicle(start_vehicle, signing_key=KEY)
    link = ["--connect", f"udpin://127.0.0.1:{port}", "--timeout", "8", "--signing-key", KEY.hex()]
    with Flood(port, forger_key) as flood:
        code = main(["route", "--to", _to(GOAL_M), "--json", *link])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert flood.sent > 20
    start = json.loads(out)["waypoints"][0]
    assert start[:2] == pytest.approx(HOME[:2], abs=1e-6)  # not FAKE_M
    assert not vehicle.vehicle.armed


async def _flooded_state(port: int, *, signing_key: bytes | None, forger_key: bytes | None):
    """The link's state while a forger floods the companion's port from its own address, once 100 forged
    frames were dropped: for their signature (with signing), or without signing for carrying the
    vehicle's system id from another address than the vehicle's (`VehicleSource`)."""
    options = LinkOptions(
        connect=parse_url(f"udpin://127.0.0.1:{port}"), timeout_s=8.0, signing_key=signing_key
    )
    async with VehicleSession(options, log=lambda _line: None) as session:
        await session.position()
        with Flood(port, forger_key) as flood:
            dropped = (lambda: session.link.rejected) if signing_key is not None else (
                lambda: session.link.foreign
            )  # fmt: skip
            while dropped() < 100:
                await asyncio.sleep(0.05)
            state = await session.link.wait_alive(5.0, fresh_s=1.5)  # the real vehicle still heard
        return state, flood.sent, session.link.rejected, session.link.foreign


def test_without_signing_a_forger_on_another_address_is_dropped_by_the_vehicle_pin(start_vehicle):
    """The control: unsigned, the forged frames do reach the companion (they would have set its position
    before the vehicle was pinned to its address); only the address, not a signature, refuses them. A
    forger that speaks before the vehicle does is still believed: only signing stops that."""
    _vehicle, port = _listening_vehicle(start_vehicle, signing_key=None)
    state, sent, rejected, foreign = asyncio.run(_flooded_state(port, signing_key=None, forger_key=None))
    assert rejected == 0 and sent >= foreign >= 100
    assert state.position.latitude_deg == pytest.approx(HOME[0], abs=1e-6)


@pytest.mark.parametrize("forger_key", [None, WRONG_KEY], ids=["unsigned", "wrong-key"])
def test_with_signing_forged_frames_never_reach_the_state(start_vehicle, forger_key):
    _vehicle, port = _listening_vehicle(start_vehicle, signing_key=KEY)
    state, sent, rejected, _foreign = asyncio.run(
        _flooded_state(port, signing_key=KEY, forger_key=forger_key)
    )
    assert rejected >= 100 and sent >= rejected
    assert state.position.latitude_deg == pytest.approx(HOME[0], abs=1e-6)
    assert state.position.longitude_deg == pytest.approx(HOME[1], abs=1e-6)
    assert not state.armed
