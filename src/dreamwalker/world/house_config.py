"""Settings of the house generator (``HouseConfig``), the 5 cm floor-plan grid and the room-type
ids every part of the generator refers to (``LIVING``, ``KITCHEN``, ...)."""

from __future__ import annotations

from dataclasses import dataclass

from .semantics import ROOM_TYPES

UNIT_M = 0.05
"""The floor-plan grid: every room corner lies on a multiple of 5 cm."""


@dataclass(frozen=True)
class HouseConfig:
    """Settings of the house generator. Lengths in metres."""

    min_rooms: int = 4
    """Fewest rooms in a house (at least 4: living room, kitchen, bedroom, bathroom)."""
    max_rooms: int = 12
    """Most rooms in a house (at most 17, the size of the programme pool)."""
    wall_height_m: float = 2.6
    """Floor-to-ceiling height."""
    wall_thickness_m: float = 0.1
    """Wall thickness; walls are centred on room borders. A multiple of 2 * UNIT_M."""
    door_width_range_m: tuple[float, float] = (0.9, 1.2)
    """Clear width of a door opening, drawn uniformly (clipped to the shared wall)."""
    door_height_m: float = 2.1
    """Clear height of door openings; a lintel closes the wall above."""
    door_margin_m: float = 0.25
    """Least wall left between a door opening and the end of the shared wall segment."""
    door_clear_depth_m: float = 1.0
    """Depth of the furniture-free zone in front of a door, each side, from the wall centre line."""
    door_clear_extra_m: float = 0.2
    """How much wider than the door its clear zone is, on each side."""
    extra_door_probability: float = 0.7
    """Chance of a door between neighbouring rooms beyond the spanning tree (loops)."""
    hallway_width_range_m: tuple[float, float] = (1.4, 2.0)
    """Width of hallways (corridors are narrower than the room table's minimum side)."""
    hallway_length_range_m: tuple[float, float] = (3.0, 8.0)
    """Length of hallways."""
    room_gap_min_m: float = 1.0
    """Least gap between two rooms that do not touch (no slivers of outside between walls)."""
    placement_candidates: int = 80
    """Random placements tried per room; the most compact valid one is kept."""
    compactness_noise: float = 0.15
    """Relative noise on the compactness score (0: always the most compact)."""
    contact_weight: float = 2.0
    """How much a placement is preferred for touching more rooms (more neighbours, more loops)."""
    window_width_range_m: tuple[float, float] = (0.8, 1.6)
    """Width of windows."""
    window_sill_range_m: tuple[float, float] = (0.95, 1.05)
    """Sill height of windows (bathrooms use ``bathroom_sill_m``)."""
    bathroom_sill_m: float = 1.4
    """Sill height of bathroom windows."""
    window_top_m: float = 2.1
    """Height of the top of windows."""
    window_margin_m: float = 0.4
    """Least wall between a window and the end of its exterior wall segment."""
    window_probability: float = 0.8
    """Chance that an exterior wall segment long enough gets a window."""
    max_windows_per_room: int = 2
    """Most windows in one room."""
    furniture_density: float = 1.0
    """Scales the chance of every optional piece of furniture (1: the recipes as written)."""
    furniture_tries: int = 25
    """Random poses tried for a piece or group before it is dropped (four times as many for the
    pieces every room of its type has: bed, sofa, toilet, ...)."""
    refurnish_tries: int = 8
    """Fills tried for a room until it holds its type's key landmarks (bed, sofa, toilet, ...)."""
    floor_cell_m: float = 0.05
    """Cell of the free-floor check raster."""
    agent_clearance_m: float = 0.15
    """Dilation of obstacles and walls in the free-floor check (agent radius plus margin)."""
    agent_height_m: float = 1.5
    """Parts entirely above this are not floor obstacles."""
    rug_height_m: float = 0.01
    """Thickness of rugs; must stay below 0.05 m so navigation ignores them."""
    color_jitter: float = 10.0
    """Standard deviation of the per-channel colour jitter (RGB units)."""
    max_attempts: int = 30
    """Floor plans tried before giving up (a failed room placement restarts the plan)."""

    def __post_init__(self) -> None:
        if not 4 <= self.min_rooms <= self.max_rooms <= 17:
            raise ValueError(
                f"need 4 <= min_rooms <= max_rooms <= 17, got {self.min_rooms}, {self.max_rooms}"
            )
        if self.door_height_m > self.wall_height_m - 0.2:
            raise ValueError("door_height_m must leave at least 0.2 m of lintel below the ceiling")
        if self.rug_height_m >= 0.05:
            raise ValueError("rug_height_m must stay below 0.05 m (rugs are walkable)")
        if (
            abs(self.wall_thickness_m / (2 * UNIT_M) - round(self.wall_thickness_m / (2 * UNIT_M)))
            > 1e-9
        ):
            raise ValueError(f"wall_thickness_m must be a multiple of {2 * UNIT_M} m")


def _units(metres: float) -> int:
    return int(round(metres / UNIT_M))


_T = {r.name: r.id for r in ROOM_TYPES}
LIVING, KITCHEN, DINING, BEDROOM, BATHROOM = (
    _T["living room"],
    _T["kitchen"],
    _T["dining room"],
    _T["bedroom"],
    _T["bathroom"],
)
HALLWAY, OFFICE, LAUNDRY, ENTRYWAY, CLOSET = (
    _T["hallway"],
    _T["office"],
    _T["laundry room"],
    _T["entryway"],
    _T["closet"],
)


__all__ = [
    "BATHROOM",
    "BEDROOM",
    "CLOSET",
    "DINING",
    "ENTRYWAY",
    "HALLWAY",
    "KITCHEN",
    "LAUNDRY",
    "LIVING",
    "OFFICE",
    "UNIT_M",
    "HouseConfig",
]
