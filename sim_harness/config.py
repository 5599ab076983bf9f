"""The frozen configuration of a simulated vehicle; its `Faults` live in `sim_harness.faults`."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from missions.model import Autopilot, VehicleType, as_choice
from missions.records import MissionType
from missions.storage import sd_capacity
from sim_harness.faults import Faults
from sim_harness.netem import NetemConfig

if TYPE_CHECKING:
    from missions import PlanDocument

DEFAULT_HOME: tuple[float, float, float] = (47.397742, 8.545594, 488.0)
"""PX4 SITL's default home (Zurich airfield): latitude deg, longitude deg, altitude m AMSL."""

DEFAULT_OUTS: tuple[tuple[str, int], ...] = (("127.0.0.1", 14540), ("127.0.0.1", 14550))
"""Where PX4 SITL sends its API link (14540) and its GCS link (14550)."""

DEFAULT_MAX_ITEMS = 500
"""Storage limit per list (mission, fence, rally), items."""
SD_FENCE_KB_MAX = 64
"""BRD_SD_FENCE's range: 0-64 kB."""


@dataclass(frozen=True, slots=True)
class VehicleConfig:
    """Everything a `SimVehicle` needs; all endpoints default to loopback.

    `speedup` scales simulated flight time only: protocol timeouts (re-requests, give-up) and the link
    faults run on the wall clock, as a ground station sees them. `seed` fixes the vehicle's UID; the
    flight itself is deterministic. `max_items` limits each list (mission, fence, rally) separately.
    `signing_key` (32 bytes) turns MAVLink 2 signing on: everything sent is signed, and everything
    received without a valid signature is ignored, except RADIO_STATUS (as ArduPilot does).
    """

    home: tuple[float, float, float] = DEFAULT_HOME
    outs: tuple[tuple[str, int], ...] = DEFAULT_OUTS
    bind: tuple[str, int] = ("127.0.0.1", 0)
    autopilot: Autopilot | str = Autopilot.PX4
    vehicle_type: VehicleType | str = VehicleType.COPTER
    plan: PlanDocument | None = None
    speedup: float = 1.0
    seed: int = 0
    max_items: int = DEFAULT_MAX_ITEMS
    sd_fence_kb: int = 0
    """ArduPilot's BRD_SD_FENCE: the fence lives in a file of this many kB on the microSD card, which
    stores `missions.storage.sd_capacity` items (0: the board's storage, `max_items`). PX4 has no such
    setting: ignored there."""
    ground_speed_m_s: float = 10.0
    climb_rate_m_s: float = 3.0
    faults: Faults = field(default_factory=Faults)
    netem: NetemConfig | None = None
    """Seeded link faults (loss, duplicates, delay, corruption, blackhole) on every link, both ways."""
    signing_key: bytes | None = field(default=None, repr=False)

    def capacity(self, mission_type: MissionType) -> int:
        """The items the vehicle stores in a list: `max_items`, or what the microSD file holds."""
        ardupilot_fence = self.autopilot == Autopilot.ARDUPILOT and mission_type == MissionType.FENCE
        on_sd = sd_capacity(mission_type, self.sd_fence_kb) if ardupilot_fence else None
        return self.max_items if on_sd is None else on_sd

    def __post_init__(self) -> None:
        if self.signing_key is not None and len(self.signing_key) != 32:
            raise ValueError(f"signing_key must have 32 bytes, got {len(self.signing_key)}")
        object.__setattr__(self, "autopilot", as_choice(Autopilot, self.autopilot, "autopilot"))
        object.__setattr__(self, "vehicle_type", as_choice(VehicleType, self.vehicle_type, "vehicle type"))
        lat, lon, _alt = self.home
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
            raise ValueError(f"home {self.home!r} is not a valid latitude, longitude")
        for name in ("speedup", "ground_speed_m_s", "climb_rate_m_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        if self.max_items < 1:
            raise ValueError(f"max_items must be >= 1, got {self.max_items!r}")
        if not 0 <= self.sd_fence_kb <= SD_FENCE_KB_MAX:
            raise ValueError(f"sd_fence_kb must be 0..{SD_FENCE_KB_MAX}, got {self.sd_fence_kb!r}")
        object.__setattr__(self, "outs", tuple((str(h), int(p)) for h, p in self.outs))
