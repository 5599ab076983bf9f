"""The listening UDP side on real loopback sockets: datagrams parsed one by one, peers bounded."""

from __future__ import annotations

import socket
from types import SimpleNamespace

import pytest
from pymavlink.dialects.v20 import common as mavlink

from companion.udp_peers import MAX_PEERS, ListeningPeers, VehicleSource

pytestmark = pytest.mark.e2e


def heartbeat() -> bytes:
    message = mavlink.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3)
    return message.pack(mavlink.MAVLink(None, srcSystem=1, srcComponent=1))


@pytest.fixture
def pair():
    with (
        socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as server,
        socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as client,
    ):
        server.bind(("127.0.0.1", 0))
        client.bind(("127.0.0.1", 0))
        yield server, client


def test_a_truncated_datagram_does_not_swallow_the_next_frame(pair):
    server, client = pair
    peers = ListeningPeers(SimpleNamespace(port=server))
    frame = heartbeat()
    client.sendto(frame[:9], server.getsockname())
    client.sendto(frame, server.getsockname())
    first = [m.get_type() for m, _ in peers.receive(5.0)]
    second = peers.receive(5.0)
    assert "HEARTBEAT" not in first
    assert [m.get_type() for m, _ in second] == ["HEARTBEAT"]
    assert second[0][1] == client.getsockname()
    # the control: one parser carried across both datagrams loses the valid frame
    carried = mavlink.MAVLink(None)
    carried.robust_parsing = True
    kinds = [m.get_type() for data in (frame[:9], frame) for m in carried.parse_buffer(data) or []]
    assert "HEARTBEAT" not in kinds


def test_only_the_latest_peers_are_kept_and_written_to(pair):
    server, client = pair
    peers = ListeningPeers(SimpleNamespace(port=server))
    for port in range(1, MAX_PEERS + 3):
        peers.heard(("127.0.0.1", 40000 + port))
    peers.heard(client.getsockname())
    assert len(peers.peers) == MAX_PEERS and peers.peers[-1] == client.getsockname()
    assert ("127.0.0.1", 40001) not in peers.peers
    peers.write(b"hello")
    client.settimeout(5.0)
    assert client.recv(64) == b"hello"


def _heartbeat_from(system: int, autopilot: int = 12, kind: int = 2):
    message = mavlink.MAVLink_heartbeat_message(kind, autopilot, 0, 0, 4, 3)
    message.pack(mavlink.MAVLink(None, srcSystem=system, srcComponent=1))
    return message


def test_the_vehicle_is_one_address_held_while_it_sends():
    """The first autopilot heartbeat's sender is the vehicle; its system id from elsewhere is dropped while
    the vehicle keeps sending (HOLD_S), other systems pass, and a silent vehicle's place can be taken."""
    vehicle, stray, gcs = ("127.0.0.1", 1000), ("127.0.0.1", 2000), ("127.0.0.1", 3000)
    onboard = _heartbeat_from(7, autopilot=mavlink.MAV_AUTOPILOT_INVALID, kind=mavlink.MAV_TYPE_GCS)
    fresh = VehicleSource(hold_s=3.0)
    assert fresh.admit(onboard, gcs, 0.0) and fresh.address is None  # a ground station pins nothing
    assert fresh.admit(_heartbeat_from(1), vehicle, 0.1) and fresh.address == vehicle
    assert not fresh.admit(_heartbeat_from(1), stray, 0.2)  # same system id, another address
    assert fresh.admit(_heartbeat_from(2), stray, 0.3)  # another system: not the vehicle's to judge
    assert fresh.admit(_heartbeat_from(1), vehicle, 2.0)
    assert not fresh.admit(_heartbeat_from(1), stray, 4.9)  # held: the vehicle was heard at 2.0
    assert fresh.admit(_heartbeat_from(1), stray, 5.1) and fresh.address == stray  # silent > 3 s
    assert not fresh.admit(_heartbeat_from(1), vehicle, 5.2)
    assert fresh.refused == 3
