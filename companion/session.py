"""One live vehicle connection: pymavlink for the reads, mavsdk for the mission protocol, set up together.

With only `--connect`, pymavlink owns the link and mavsdk sits behind `raw://` (`companion.raw_bridge`),
so the companion opens exactly the socket the URL names and nothing else; with `--mavlink` too, pymavlink
has its own endpoint and mavsdk opens `--connect`. With a signing key (only without `--mavlink`, since
mavsdk cannot sign), every frame sent is signed and every frame received needs a valid signature.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from types import SimpleNamespace

import missions
from companion.errors import ConnectionTimeout, UsageError
from companion.link import MavlinkLink, Position, VehicleState, mavlink
from companion.link_signing import LinkSigning
from companion.mavsdk_client import MavsdkUploader
from companion.raw_bridge import TICK_S, RawBridge
from companion.uploader import download_retrying, upload_verified
from companion.urls import Endpoint
from companion.vehicle_data import BoundedDownloads, download_bounded, vehicle_fence
from missions.records import MissionItemRecord, MissionType

Log = Callable[[str], None]


DEFAULT_DEADLINE_S = 300.0
"""`--deadline`: how long one whole transfer (all its attempts) may take."""


@dataclass(frozen=True, slots=True)
class LinkOptions:
    """How to reach the vehicle (`--connect`, `--mavlink`, `--timeout` per wait, `--deadline` per
    transfer, `--signing-key`: 32 bytes)."""

    connect: Endpoint
    mavlink: Endpoint | None = None
    timeout_s: float = 10.0
    deadline_s: float | None = DEFAULT_DEADLINE_S
    signing_key: bytes | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.signing_key is not None and self.mavlink is not None:
            raise UsageError(
                "--signing-key cannot be used with --mavlink: mavsdk would open --connect itself and "
                "mavsdk 4 cannot sign; drop --mavlink (the signing side then carries mavsdk's traffic)"
            )


async def _first_failure(*aws: object) -> None:
    """Await all; on the first failure cancel the rest and raise it."""
    tasks = [asyncio.ensure_future(a) for a in aws]
    try:
        await asyncio.gather(*tasks)
    finally:
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)


class VehicleSession:
    """`async with VehicleSession(options) as vehicle:` connected to the autopilot on both halves."""

    def __init__(self, options: LinkOptions, *, log: Log) -> None:
        self.options = options
        self.log = log
        self.link: MavlinkLink | None = None
        self.uploader: MavsdkUploader | None = None
        self._settings: dict[str, float | None] = {}

    async def __aenter__(self) -> VehicleSession:
        try:
            await self._open()
        except BaseException:
            self.close()
            raise
        return self

    async def __aexit__(self, *exc: object) -> None:
        if self.uploader is not None:
            await self.uploader.aclose()
        self.close()

    async def _open(self) -> None:
        opts = self.options
        url = opts.connect.mavsdk_url
        if opts.mavlink is None:
            bridge = RawBridge()
            signing = LinkSigning(opts.signing_key) if opts.signing_key is not None else None
            self.link = MavlinkLink(
                opts.connect.pymavlink_device, baud=opts.connect.baud or 115200, url=url,
                signing=signing, on_frame=bridge.to_mavsdk, on_tick=bridge.tick, tick_s=TICK_S,
            )  # fmt: skip
            bridge.attach_link(self.link.write_frames)
            self.link.open()
        else:
            bridge = None
            self.link = MavlinkLink(
                opts.mavlink.pymavlink_device, baud=opts.mavlink.baud or 115200, url=opts.mavlink.mavsdk_url
            )
            self.link.open()
        self.uploader = MavsdkUploader(url, bridge=bridge, progress=self.log, timeout_s=opts.timeout_s)
        await self.uploader.open()
        self.log(f"waiting for the autopilot on {url} (up to {opts.timeout_s:g} s)")
        try:
            await _first_failure(
                self.link.wait_heartbeat(opts.timeout_s), self.uploader.wait_connected(opts.timeout_s)
            )
        except ConnectionTimeout as exc:
            if opts.signing_key is None:
                raise
            if self.link.rejected:
                refused = self.link.rejected
                hint = f"{refused} frames refused for their signature: is --signing-key the vehicle's?"
            else:
                hint = "signing is on: a vehicle with another key ignores every frame we send"
            raise ConnectionTimeout(exc.url, f"{exc.reason} ({hint})") from exc
        state = self.link.state
        self.uploader.ardupilot = self.autopilot == "ardupilot"
        if bridge is not None:
            bridge.flavour(ardupilot=self.uploader.ardupilot)
        self.log(f"connected: system {state.system_id}, autopilot {state.autopilot}")

    def close(self) -> None:
        """Close both halves; idempotent."""
        if self.uploader is not None:
            self.uploader.close()
            self.uploader = None
        if self.link is not None:
            self.link.close()
            self.link = None

    @property
    def state(self) -> VehicleState:
        return self.link.state

    @property
    def autopilot(self) -> str:
        """ "px4" or "ardupilot" (the mission flavour; anything else is treated like PX4)."""
        return "ardupilot" if self.link.state.autopilot == "ardupilot" else "px4"

    async def position(self) -> Position:
        """The vehicle's position (GLOBAL_POSITION_INT)."""
        state = await self.link.wait_until(
            lambda s: s.position is not None, self.options.timeout_s, "GLOBAL_POSITION_INT"
        )
        return state.position

    async def home(self) -> Position:
        """The home position (HOME_POSITION; asked for once when it is not streamed)."""
        if self.link.state.home is None:
            try:
                await self.link.wait_until(lambda s: s.home is not None, 1.5, "HOME_POSITION")
            except ConnectionTimeout:
                try:
                    await self.link.request_message(mavlink.MAVLINK_MSG_ID_HOME_POSITION)
                except Exception as exc:  # a refusal just means: keep waiting for the stream
                    self.log(f"HOME_POSITION request not accepted ({exc}); waiting for the stream")
        state = await self.link.wait_until(
            lambda s: s.home is not None, self.options.timeout_s, "HOME_POSITION"
        )
        return state.home

    async def setting(self, name: str) -> float | None:
        """One parameter that needs a reboot to change (a storage size), read once per session; None when
        the vehicle does not answer it within `--timeout`."""
        if name not in self._settings:
            values = await self.link.read_params([name], timeout_s=self.options.timeout_s)
            self._settings[name] = values.get(name)
        return self._settings[name]

    async def download(self, mission_type: MissionType) -> list[MissionItemRecord]:
        """One list from the vehicle (mission, fence or rally), no longer than an autopilot stores; lost
        downloads are retried within the deadline, and a vehicle that stops answering is
        `ConnectionTimeout` (exit 4)."""
        retrying = SimpleNamespace(download=self._download_retrying)  # download_bounded's Downloader
        return await download_bounded(self.link, retrying, mission_type)

    async def _download_retrying(self, mission_type: MissionType) -> list[MissionItemRecord]:
        return await download_retrying(
            self.uploader,
            mission_type,
            autopilot=self.autopilot,
            timeout_s=self.options.timeout_s,
            deadline_s=self.options.deadline_s,
            log=self.log,
            wait_link=self._wait_link,
        )

    async def fence(self) -> tuple[list[MissionItemRecord], missions.Fence]:
        """The vehicle's geofence as records and as the model (`BadVehicleData` for a malformed one)."""
        items = await self.download(MissionType.FENCE)
        return items, vehicle_fence(items)

    async def upload(
        self,
        mission_type: MissionType,
        items: Sequence[MissionItemRecord],
        *,
        previous: Sequence[MissionItemRecord] | None = None,
    ) -> list:
        """Upload, read back and verify, retrying within the deadline; returns the read-back. `previous`
        (the list the vehicle held, when known) lets a failure say whether the vehicle still holds it."""
        return await upload_verified(
            BoundedDownloads(self.link, self.uploader),
            mission_type,
            items,
            autopilot=self.autopilot,
            timeout_s=self.options.timeout_s,
            deadline_s=self.options.deadline_s,
            previous=previous,
            log=self.log,
            wait_link=self._wait_link,
        )

    async def _wait_link(self) -> None:
        """After a lost transfer: a fresh heartbeat on the reader, and mavsdk connected again."""
        await self.link.wait_alive(self.options.timeout_s, fresh_s=1.5)
        await self.uploader.wait_connected(self.options.timeout_s)

    async def start_mission(self) -> None:
        """Arm and start the mission (only ever called for an explicit `--start` or the demo)."""
        self.log("arming and starting the mission")
        await self.link.arm()
        await self.link.start_mission()
