"""The simulated vehicle without its socket: stored lists, flight, commands, fence and faults wired together.

`receive(message, peer)`, `poll()`, `advance(dt_s)`, `status()` and `replace(kind, items)` return the
messages to send, in order, each for one peer or for everyone (None). Nothing here sends; time comes from
the `clock` the vehicle passes in (seconds since it started), so the shell in `vehicle.py` only moves bytes.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable

from missions.records import MissionItemRecord, MissionType
from sim_harness.config import Autopilot, VehicleConfig
from sim_harness.faults import LinkDrop
from sim_harness.fence import BreachMonitor, FenceGeometry
from sim_harness.flight import CurrentChanged, Disarmed, Flight, ItemReached
from sim_harness.interpreter import COMMAND_MESSAGES, Interpreter, Reply
from sim_harness.mavlink_io import from_transfer, mavlink, to_transfer
from sim_harness.modes import Mode, ModeTable
from sim_harness.params import Parameters
from sim_harness.telemetry import Telemetry
from sim_harness.transfer import (
    ARDUPILOT_FLAVOUR,
    LISTS,
    PX4_FLAVOUR,
    Denied,
    ItemReceived,
    MissionTransfer,
    Output,
    Peer,
    PlanChanged,
    UploadFailed,
    plan_id,
)

Message = mavlink.MAVLink_message
Send = tuple[Message, Peer | None]
"""A message and the peer it answers (None: to every destination)."""


class VehicleCore:
    """The vehicle's state and reactions (see the module docstring); `counters` as `SimVehicle.counters`."""

    def __init__(self, config: VehicleConfig, clock: Callable[[], float]) -> None:
        self.config = config
        self.clock = clock
        self.ardupilot = ardupilot = config.autopilot == Autopilot.ARDUPILOT
        self.transfer = MissionTransfer(
            max_items=config.max_items,
            capacity={kind: config.capacity(kind) for kind in (MissionType.MISSION, MissionType.FENCE)},
            flavour=ARDUPILOT_FLAVOUR if ardupilot else PX4_FLAVOUR,
            reject_uploads=config.faults.reject_uploads,
            tamper_readback=config.faults.tamper_readback,
            home=config.home,
        )
        self.flight = flight = Flight(
            home=config.home,
            vehicle_type=config.vehicle_type,
            ground_speed_m_s=config.ground_speed_m_s,
            climb_rate_m_s=config.climb_rate_m_s,
            home_at_seq0=ardupilot,
        )
        self.modes = ModeTable(config.autopilot, config.vehicle_type)
        self.params = Parameters(
            config.autopilot,
            {"ground_speed": flight.ground_speed_m_s, "climb_rate": flight.climb_rate_m_s,
             "takeoff_alt": flight.takeoff_alt_m, "rtl_alt": flight.rtl_alt_m},
            config.vehicle_type,
            fixed={"BRD_SD_FENCE": config.sd_fence_kb},
        )  # fmt: skip
        self.counters: Counter[str] = Counter()
        self.plan_ids: Counter[int] = Counter()
        self.reached: list[tuple[float, int, int]] = []
        """(simulated time s, mission version, seq) of every MISSION_ITEM_REACHED, in order."""
        self.monitor = BreachMonitor(FenceGeometry((), flight.to_local, intersect=ardupilot))
        self.link_drop = LinkDrop(config.faults)
        self.telemetry = Telemetry(config, flight, self.modes, clock, self.wire_plan_ids)
        self.interpreter = Interpreter(
            config, flight=flight, modes=self.modes, params=self.params, telemetry=self.telemetry,
            monitor=self.monitor, has_mission=lambda: bool(self.transfer.stored(MissionType.MISSION)),
        )  # fmt: skip

    def wire_plan_ids(self) -> tuple[int, int, int]:
        """The (mission, fence, rally) content ids MISSION_CURRENT carries."""
        return tuple(plan_id(self.transfer.stored(kind)) for kind in LISTS)

    # ----- input ----------------------------------------------------------------------------------------

    def receive(self, message: Message, peer: Peer) -> list[Send]:
        """Handle one message addressed to the vehicle (PING and TIMESYNC are the link's)."""
        transfer_message = to_transfer(message)
        if transfer_message is not None:
            return self._transfer_output(self.transfer.receive(transfer_message, self.clock(), peer=peer))
        if message.get_type() in COMMAND_MESSAGES:
            self.counters["commands"] += 1
        return self._reply(self.interpreter.handle(message, peer), peer)

    def poll(self) -> list[Send]:
        """The transfer machine's re-requests and give-ups that are due."""
        return self._transfer_output(self.transfer.poll(self.clock()))

    def replace(self, mission_type: MissionType, items: tuple[MissionItemRecord, ...]) -> list[Send]:
        """Store a list as if a ground station had uploaded it."""
        return self._events(self.transfer.replace(mission_type, items), from_link=False)

    def _reply(self, reply: Reply, peer: Peer) -> list[Send]:
        if reply.command is not None:
            self.counters[f"command_{reply.command}_result_{reply.result}"] += 1
        return [(outgoing.message, peer if outgoing.to_peer else None) for outgoing in reply.sends]

    def _transfer_output(self, output: Output) -> list[Send]:
        """The events first (a fault may silence the link before the sends go), then the sends."""
        sends = self._events(output, from_link=True)
        return sends + [(from_transfer(send.message, send.peer), send.peer) for send in output.sends]

    def _events(self, output: Output, *, from_link: bool) -> list[Send]:
        sends: list[Send] = []
        for event in output.events:
            match event:
                case PlanChanged():
                    self.counters["uploads_accepted" if from_link else "lists_set"] += 1
                    sends += self._plan_changed(event)
                case ItemReceived():
                    self.counters["items_received"] += 1
                    if event.received == 1:
                        self.counters["uploads_started"] += 1
                    if self.link_drop.item_received(event.received, self.clock()):
                        self.counters["link_drops"] += 1
                case UploadFailed():
                    self.counters["uploads_failed"] += 1
                    self.counters[f"upload_result_{event.result.name}"] += 1
                case Denied():
                    self.counters["denied"] += 1
        return sends

    def _plan_changed(self, event: PlanChanged) -> list[Send]:
        self.plan_ids[event.mission_type] += 1
        if event.mission_type == MissionType.MISSION:
            self.flight.set_mission(event.items, current_seq=self._current_after_replace(event.items))
            return [(self.telemetry.mission_current(), None)]
        if event.mission_type == MissionType.FENCE:
            self.monitor.set_geometry(
                FenceGeometry(event.items, self.flight.to_local, intersect=self.ardupilot)
            )
        return []

    def _current_after_replace(self, items: tuple[MissionItemRecord, ...]) -> int | None:
        """Where a mission replaced in AUTO goes on, as each autopilot does it; None (its first item) when
        the vehicle is not flying a mission.

        PX4 makes the item uploaded with current=1 current (the last one flagged: `_transfer_current_seq` in
        mavlink_mission.cpp) and with none flagged keeps the old seq number, clamped to the new list
        (`updateMavlinkMission` in navigator/mission_base.cpp). ArduPilot keeps its current index across an
        upload (AP_Mission::truncate / replace_cmd leave `_nav_cmd.index` alone); the command it had loaded
        flies on until restarted there, which is not modelled: the harness flies the new item at that index,
        and clamps an index past the new list's end to its last item.
        """
        if not self.flight.flying_mission or not items:
            return None
        flagged = [item.seq for item in items if item.current == 1]
        if not self.ardupilot and flagged:
            return flagged[-1]
        return min(self.flight.current_seq, len(items) - 1)

    # ----- time -----------------------------------------------------------------------------------------

    def advance(self, dt_s: float) -> list[Send]:
        """Fly dt_s seconds of simulated time; what the autopilot reports on the way."""
        sends: list[Send] = []
        for event in self.flight.advance(dt_s):
            match event:
                case ItemReached():
                    self.reached.append((self.flight.t_s, self.flight.mission_version, event.seq))
                    sends.append((mavlink.MAVLink_mission_item_reached_message(event.seq), None))
                case CurrentChanged():
                    sends.append((self.telemetry.mission_current(), None))
                case Disarmed():
                    if self.ardupilot:
                        # Real ArduPilot stays in AUTO / LAND here, but mavsdk 4.1 aborts the whole process
                        # (std::future_error) when asked to arm an ArduPilot vehicle in those modes.
                        self.flight.set_mode(Mode.HOLD)
                    sends.append((self.telemetry.heartbeat(), None))
        if self.monitor.check(self.flight.track, self.flight.to_local):
            sends.append((self.interpreter.fence_status(), None))
        return sends

    def status(self) -> list[Message]:
        """The once-a-second status messages."""
        t = self.telemetry
        messages = [t.heartbeat(), t.sys_status(), t.extended_sys_state(), t.gps_raw(), t.mission_current()]
        if not self.config.faults.no_home:
            messages.append(t.home_position())
        if not self.monitor.geometry.empty:
            messages.append(self.interpreter.fence_status())
        return messages
