"""Connection URLs: both libraries' syntaxes parse to one endpoint; nonsense is a UsageError naming it."""

import pytest

from companion.errors import EXIT_USAGE, UsageError
from companion.urls import DEFAULT_CONNECT, Endpoint, parse_url


@pytest.mark.parametrize(
    ("text", "mavsdk", "pymavlink"),
    [
        ("udpin://0.0.0.0:14540", "udpin://0.0.0.0:14540", "udpin:0.0.0.0:14540"),
        ("udpin://127.0.0.1:14540", "udpin://127.0.0.1:14540", "udpin:127.0.0.1:14540"),
        ("udpout://10.0.0.2:14550", "udpout://10.0.0.2:14550", "udpout:10.0.0.2:14550"),
        ("tcpout://localhost:5760", "tcpout://localhost:5760", "tcp:localhost:5760"),
        ("tcpin://0.0.0.0:5760", "tcpin://0.0.0.0:5760", "tcpin:0.0.0.0:5760"),
        ("serial:///dev/ttyACM0:921600", "serial:///dev/ttyACM0:921600", "/dev/ttyACM0"),
        # the other library's style, translated
        ("udpin:0.0.0.0:14550", "udpin://0.0.0.0:14550", "udpin:0.0.0.0:14550"),
        ("udpout:127.0.0.1:14551", "udpout://127.0.0.1:14551", "udpout:127.0.0.1:14551"),
        ("udp:127.0.0.1:14550", "udpin://127.0.0.1:14550", "udpin:127.0.0.1:14550"),
        ("tcp:sitl.local:5760", "tcpout://sitl.local:5760", "tcp:sitl.local:5760"),
        ("/dev/ttyUSB0,57600", "serial:///dev/ttyUSB0:57600", "/dev/ttyUSB0"),
        (
            "/dev/serial/by-id/usb-ArduPilot:115200",
            "serial:///dev/serial/by-id/usb-ArduPilot:115200",
            "/dev/serial/by-id/usb-ArduPilot",
        ),
        # MAVSDK 3.x spellings
        ("udp://:14540", "udpin://0.0.0.0:14540", "udpin:0.0.0.0:14540"),
        ("tcp://127.0.0.1:5760", "tcpout://127.0.0.1:5760", "tcp:127.0.0.1:5760"),
    ],
)
def test_good_urls_translate(text, mavsdk, pymavlink):
    endpoint = parse_url(text)
    assert endpoint.mavsdk_url == mavsdk
    assert endpoint.pymavlink_device == pymavlink
    assert parse_url(endpoint.mavsdk_url) == endpoint


def test_serial_keeps_baud():
    assert parse_url("serial:///dev/ttyACM0:921600") == Endpoint("serial", device="/dev/ttyACM0", baud=921600)


def test_default_is_loopback():
    assert parse_url(DEFAULT_CONNECT).host == "127.0.0.1"


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("", "empty"),
        ("14540", "ambiguous"),
        ("127.0.0.1:14540", "ambiguous"),
        ("http://127.0.0.1:80", "unknown scheme"),
        ("udpin://127.0.0.1", "HOST:PORT"),
        ("udpin://127.0.0.1:0", "1..65535"),
        ("udpin://127.0.0.1:70000", "1..65535"),
        ("udpout://:14550", "host is missing"),
        ("udpin://300.1.1.1:14540", "not a host"),
        ("udpin://bad_host!:14540", "not a host"),
        ("tcpout://host:port", "not in 1..65535"),
        ("serial:///dev/ttyACM0", "baud rate"),
        ("serial:///dev/ttyACM0:fast", "positive integer"),
        ("serial://ttyACM0:57600", "device path"),
        ("/dev/ttyACM0", "baud rate"),
    ],
)
def test_bad_urls_are_rejected_clearly(text, reason):
    with pytest.raises(UsageError) as info:
        parse_url(text)
    message = str(info.value)
    assert reason in message
    assert repr(text) in message
    assert "\n" not in message
    assert info.value.exit_code == EXIT_USAGE
