"""MAVSDK <-> pymavlink connection URLs: parse either style, validate, and render each library's form.

MAVSDK writes `udpin://0.0.0.0:14540`, `udpout://host:port`, `tcpin://`, `tcpout://`,
`serial:///dev/ttyACM0:921600`; pymavlink writes `udpin:0.0.0.0:14550`, `udpout:host:port`, `tcp:host:port`,
`tcpin:host:port` and a bare device path with a separate baud rate. Both parsers accept the other library's
form where it means one thing, and reject the rest with a message that shows the accepted forms.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal

from companion.errors import UsageError

Kind = Literal["udpin", "udpout", "tcpin", "tcpout", "serial"]

DEFAULT_CONNECT = "udpin://127.0.0.1:14540"
"""Default `--connect`: where PX4 SITL's API link and sim_harness send; loopback, never 0.0.0.0 unasked."""

_HOST = re.compile(
    r"^(?:\d{1,3}(?:\.\d{1,3}){3}|[A-Za-z0-9](?:[A-Za-z0-9-]{0,62})(?:\.[A-Za-z0-9-]{1,63})*)$"
)
_MAVSDK_SCHEMES: dict[str, Kind] = {
    "udpin": "udpin",
    "udpout": "udpout",
    "tcpin": "tcpin",
    "tcpout": "tcpout",
    "udp": "udpin",  # MAVSDK 1.x-3.x spelling of udpin
    "tcp": "tcpout",  # MAVSDK 1.x-3.x spelling of tcpout
}
_PYMAVLINK_PREFIXES: dict[str, Kind] = {
    "udpin": "udpin",
    "udpout": "udpout",
    "udp": "udpin",  # pymavlink's legacy udp: listens (input=True by default)
    "tcpin": "tcpin",
    "tcp": "tcpout",
}
_FORMS = (
    "MAVSDK: udpin://HOST:PORT, udpout://HOST:PORT, tcpin://HOST:PORT, tcpout://HOST:PORT, "
    "serial:///dev/DEVICE:BAUD; pymavlink: udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, "
    "tcpin:HOST:PORT, /dev/DEVICE,BAUD"
)


@dataclass(frozen=True, slots=True)
class Endpoint:
    """One MAVLink link end: a UDP/TCP socket (host, port) or a serial device (device, baud)."""

    kind: Kind
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0

    @property
    def mavsdk_url(self) -> str:
        """This endpoint in MAVSDK 4 syntax."""
        if self.kind == "serial":
            return f"serial://{self.device}:{self.baud}"
        return f"{self.kind}://{self.host}:{self.port}"

    @property
    def pymavlink_device(self) -> str:
        """This endpoint as pymavlink's `mavlink_connection` device string (baud is separate for serial)."""
        if self.kind == "serial":
            return self.device
        prefix = "tcp" if self.kind == "tcpout" else self.kind
        return f"{prefix}:{self.host}:{self.port}"


def _bad(text: str, reason: str) -> UsageError:
    return UsageError(f"bad connection URL {text!r}: {reason} (accepted forms: {_FORMS})")


def _socket(text: str, kind: Kind, rest: str) -> Endpoint:
    host, sep, port_text = rest.rpartition(":")
    if not sep:
        raise _bad(text, "expected HOST:PORT")
    if not host:
        if kind != "udpin":
            raise _bad(text, "the host is missing")
        host = "0.0.0.0"  # the old `udp://:14540` means every interface; say it explicitly for MAVSDK 4
    if not _HOST.match(host) or (host[0].isdigit() and any(int(p) > 255 for p in host.split("."))):
        raise _bad(text, f"{host!r} is not a host name or IPv4 address")
    if not port_text.isdigit() or not 1 <= int(port_text) <= 65535:
        raise _bad(text, f"port {port_text!r} is not in 1..65535")
    return Endpoint(kind, host=host, port=int(port_text))


def _serial(text: str, rest: str, sep: str) -> Endpoint:
    device, found, baud_text = rest.rpartition(sep)
    if not found or not device:
        raise _bad(text, "a serial link needs a baud rate, e.g. serial:///dev/ttyACM0:921600")
    if not device.startswith("/") and not re.match(r"^COM\d+$", device):
        raise _bad(text, f"{device!r} is not a device path")
    if not baud_text.isdigit() or int(baud_text) <= 0:
        raise _bad(text, f"baud rate {baud_text!r} is not a positive integer")
    return Endpoint("serial", device=device, baud=int(baud_text))


def parse_url(text: str) -> Endpoint:
    """Parse a MAVSDK or pymavlink connection URL; raise `UsageError` naming the URL when it is nonsense."""
    text = text.strip()
    scheme, sep, rest = text.partition("://")
    if sep:
        if scheme in ("serial", "serial_flowcontrol"):
            return _serial(text, rest, ":")
        if scheme not in _MAVSDK_SCHEMES:
            raise _bad(text, f"unknown scheme {scheme!r}")
        return _socket(text, _MAVSDK_SCHEMES[scheme], rest)
    if text.startswith("/") or re.match(r"^COM\d+", text):
        return _serial(text, text, "," if "," in text else ":")
    prefix, sep, rest = text.partition(":")
    if sep and prefix in _PYMAVLINK_PREFIXES:
        return _socket(text, _PYMAVLINK_PREFIXES[prefix], rest)
    if not text:
        raise _bad(text, "it is empty")
    raise _bad(text, "the direction is ambiguous or the scheme unknown")
