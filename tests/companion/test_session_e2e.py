"""The link end to end against sim_harness over real UDP: connect, read, upload, read back, recover.

Both flavours (PX4, ArduPilot) and both connection styles (--connect alone: pymavlink fed through mavsdk
forwarding; --connect + --mavlink: pymavlink on its own endpoint).
"""

from __future__ import annotations

import asyncio
import threading
import time

import pytest

import missions
import sim_harness
from companion.errors import EXIT_REJECTED, EXIT_VERIFICATION, VehicleRejected, VerificationFailed
from companion.session import LinkOptions, VehicleSession
from companion.uploader import first_difference, from_mavsdk
from companion.urls import parse_url
from missions.records import MissionResult, MissionType
from tests.companion.conftest import gcs_download
from tests.companion.scenes import CONCAVE, HOME, clean_mission
from tests.conftest import free_udp_port

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(60)]


def _options(port: int, style: str, timeout_s: float = 8.0) -> LinkOptions:
    mavlink = parse_url(f"udpout:127.0.0.1:{port}") if style == "mavlink" else None
    return LinkOptions(connect=parse_url(f"udpout://127.0.0.1:{port}"), mavlink=mavlink, timeout_s=timeout_s)


async def _upload(port: int, style: str, autopilot: str, log: list) -> dict:
    async with VehicleSession(_options(port, style), log=log.append) as vehicle:
        home = await vehicle.home()
        position = await vehicle.position()
        _records, fence = await vehicle.fence()
        items = clean_mission(vehicle.autopilot)
        readback = await vehicle.upload(MissionType.MISSION, items)
        return {"autopilot": vehicle.autopilot, "home": home, "position": position, "fence": fence,
                "items": items, "readback": readback}  # fmt: skip


@pytest.mark.parametrize("style", ["connect", "mavlink"])
@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_read_upload_verify(start_vehicle, autopilot, style):
    vehicle = start_vehicle(autopilot)
    port = vehicle.address[1]
    log: list[str] = []
    got = asyncio.run(_upload(port, style, autopilot, log))
    assert got["autopilot"] == autopilot
    assert got["home"].latitude_deg == pytest.approx(HOME[0], abs=1e-7)
    assert got["position"].longitude_deg == pytest.approx(HOME[1], abs=1e-6)
    assert got["fence"] == missions.items_to_fence(missions.fence_to_items(CONCAVE.fence))
    # what the vehicle stores, and what an independent ground station reads, is what we uploaded
    assert first_difference(got["items"], list(vehicle.vehicle.mission), autopilot=autopilot) is None
    gcs = [from_mavsdk(item) for item in gcs_download(port)]
    assert first_difference(got["items"], gcs, autopilot=autopilot) is None
    assert any("uploaded and verified" in line for line in log)
    assert any("uploading mission" in line for line in log)


def test_rejected_upload_keeps_result_and_call(start_vehicle):
    vehicle = start_vehicle(faults=sim_harness.Faults(reject_uploads=MissionResult.DENIED))
    with pytest.raises(VehicleRejected) as info:
        asyncio.run(_upload(vehicle.address[1], "connect", "px4", []))
    assert info.value.exit_code == EXIT_REJECTED
    assert info.value.call == "upload_mission"
    assert info.value.result.name == "DENIED"
    assert vehicle.vehicle.mission == ()


def test_tampered_readback_names_the_item(start_vehicle):
    vehicle = start_vehicle("ardupilot", faults=sim_harness.Faults(tamper_readback=True))
    with pytest.raises(VerificationFailed) as info:
        asyncio.run(_upload(vehicle.address[1], "mavlink", "ardupilot", []))
    assert info.value.exit_code == EXIT_VERIFICATION
    assert f"item {info.value.seq} {info.value.field}" in str(info.value)


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_link_drop_mid_upload_recovers_without_duplicates(start_vehicle, autopilot):
    # behind raw:// mavsdk gives up after 5 silent steps of MAVSDK_ASSISTED_RETRY_S (10 s)
    faults = sim_harness.Faults(drop_link_after_items=2, silence_s=11.0)
    vehicle = start_vehicle(autopilot, faults=faults)
    log: list[str] = []
    got = asyncio.run(_upload(vehicle.address[1], "connect", autopilot, log))
    assert any("interrupted" in line for line in log)
    assert first_difference(got["items"], list(vehicle.vehicle.mission), autopilot=autopilot) is None
    assert len(vehicle.vehicle.mission) == len(got["items"])


def test_companion_started_first_waits_for_the_vehicle(start_vehicle):
    port = free_udp_port()
    result: dict = {}

    def companion():
        options = LinkOptions(connect=parse_url(f"udpin://127.0.0.1:{port}"), timeout_s=20.0)

        async def connect():
            async with VehicleSession(options, log=lambda _line: None) as vehicle:
                return (await vehicle.position()).latitude_deg

        result["lat"] = asyncio.run(connect())

    thread = threading.Thread(target=companion)
    thread.start()
    time.sleep(2.0)  # the companion is listening; no vehicle yet
    assert thread.is_alive()
    start_vehicle(outs=(("127.0.0.1", port),))
    thread.join(timeout=30)
    assert result["lat"] == pytest.approx(HOME[0], abs=1e-6)


def test_a_second_vehicle_with_the_same_id_on_the_port_is_not_mixed_in(start_vehicle):
    """Two simulated vehicles (both system 1) stream to one listening port: the companion keeps the one it
    connected to for its home, position, peers and downloads, and never plans at the other's home (the
    link-fault bench once read a stray vehicle's HOME_POSITION, 16,489 km away, as its vehicle's)."""
    port = free_udp_port()
    ours = start_vehicle(outs=(("127.0.0.1", port),))
    far = (-35.363261, 149.165230, 584.0)

    stray = sim_harness.VehicleConfig(home=far, outs=(("127.0.0.1", port),))

    async def session():
        options = LinkOptions(connect=parse_url(f"udpin://127.0.0.1:{port}"), timeout_s=10.0)
        async with VehicleSession(options, log=lambda _line: None) as vehicle:
            await vehicle.home()
            with sim_harness.run_in_thread(stray):
                await asyncio.sleep(1.5)  # the stray streams home and position at several Hz meanwhile
                fence = await vehicle.download(MissionType.FENCE)
            return vehicle.state, vehicle.link.peers, fence, vehicle.link.foreign

    state, peers, fence, refused = asyncio.run(session())
    assert state.home.latitude_deg == pytest.approx(HOME[0], abs=1e-6)
    assert state.position.latitude_deg == pytest.approx(HOME[0], abs=1e-3)
    assert peers == (ours.address,)
    held = ours.call(lambda: list(ours.vehicle.fence))
    assert held and first_difference(held, fence, autopilot="px4") is None and refused > 0
