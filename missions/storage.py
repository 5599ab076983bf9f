"""How many items an ArduPilot vehicle stores when a list lives on its microSD card.

ArduPilot keeps the mission and the fence in the flight controller's storage (about 718 mission and 84
fence items on a 16 KB board) unless BRD_SD_MISSION / BRD_SD_FENCE (kilobytes, 0-64, reboot required)
moves the list into a file of that size on the microSD card; the file then replaces the board's area
(AP_BoardConfig, StorageAccess::attach_file: at most 0xFFFF bytes). From that size: AP_Mission stores
(bytes - 4) / 15 commands; AC_PolyFence_loader::max_items() is bytes / 8, at most 255 items in the
releases that have BRD_SD_FENCE (newer ones drop that cap: 255 is the safe bound). PX4 has no such
setting: its dataman sizes (64 fence items, 500 mission items) are fixed at build time.
"""

from __future__ import annotations

from missions.records import MissionType

SD_STORAGE_PARAMS: dict[MissionType, str] = {
    MissionType.MISSION: "BRD_SD_MISSION",
    MissionType.FENCE: "BRD_SD_FENCE",
}
"""ArduPilot's parameter that puts the list on the microSD card, in kilobytes (0 = the board's storage)."""
SD_MAX_BYTES = 0xFFFF
FENCE_ITEM_BYTES = 8
FENCE_MAX_ITEMS = 255
MISSION_HEADER_BYTES = 4
MISSION_ITEM_BYTES = 15


def sd_capacity(mission_type: MissionType, size_kb: float) -> int | None:
    """The items an ArduPilot vehicle stores with `size_kb` of microSD for the list; None when the list
    stays on the board (0, or a list without such a setting)."""
    if MissionType(mission_type) not in SD_STORAGE_PARAMS or not size_kb >= 1:
        return None
    size = min(SD_MAX_BYTES, int(size_kb) * 1024)
    if mission_type == MissionType.FENCE:
        return min(FENCE_MAX_ITEMS, size // FENCE_ITEM_BYTES)
    return (size - MISSION_HEADER_BYTES) // MISSION_ITEM_BYTES
