"""The floor plan of a scene as plain data: rooms, doors, windows and furniture.

A procedural house (``world/house.py``) produces a ``HouseLayout``; the mesh builder, the top-down
map and the instruction generator read it. A scene loaded from a .glb made elsewhere has no layout
(``None``): everything that uses one must also work without it.

All coordinates are metres in the Habitat frame: planar (x, z), y up with the floor at y = 0.
Rooms are axis-aligned rectangles; walls are centred on room boundaries.
"""

from __future__ import annotations

from dataclasses import dataclass

from .semantics import ROOM_TYPES, SEMANTIC_CLASSES, FloorKind, Material, RoomType


@dataclass(frozen=True)
class Box:
    """An axis-aligned box part: ``lo``/``hi`` corners (x, y, z) in metres, base ``color`` RGB
    uint8 and ``material``."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    color: tuple[int, int, int]
    material: Material


@dataclass(frozen=True)
class Room:
    """A rectangular room ``[x0, x1] x [z0, z1]`` (metres, walls centred on its border)."""

    index: int
    type_id: int
    x0: float
    z0: float
    x1: float
    z1: float
    wall_color: tuple[int, int, int]
    floor: FloorKind

    @property
    def room_type(self) -> RoomType:
        return ROOM_TYPES[self.type_id]

    @property
    def name(self) -> str:
        return self.room_type.name

    @property
    def center_xz(self) -> tuple[float, float]:
        return (0.5 * (self.x0 + self.x1), 0.5 * (self.z0 + self.z1))

    @property
    def size_xz(self) -> tuple[float, float]:
        return (self.x1 - self.x0, self.z1 - self.z0)

    def contains(self, x: float, z: float, margin_m: float = 0.0) -> bool:
        return (
            self.x0 + margin_m <= x <= self.x1 - margin_m
            and self.z0 + margin_m <= z <= self.z1 - margin_m
        )


@dataclass(frozen=True)
class Door:
    """An opening in an interior wall between rooms ``rooms[0]`` and ``rooms[1]``.

    ``center_xz`` is the middle of the opening on the wall line; ``along`` is ``"x"`` when the
    wall runs along x (the door is crossed by walking along z) and ``"z"`` otherwise;
    ``width_m`` is the clear width, ``height_m`` the clear height.
    """

    center_xz: tuple[float, float]
    along: str
    width_m: float
    height_m: float
    rooms: tuple[int, int]


@dataclass(frozen=True)
class Window:
    """A window in an exterior wall of room ``room``: centre, wall direction as for ``Door``,
    width, and the sill and top heights in metres."""

    center_xz: tuple[float, float]
    along: str
    width_m: float
    sill_m: float
    top_m: float
    room: int


@dataclass(frozen=True)
class Furniture:
    """One piece of furniture of semantic class ``class_id`` in room ``room``.

    ``footprint`` is its planar bounding rectangle ``(x0, z0, x1, z1)``; ``height_m`` its top;
    ``parts`` the boxes it is drawn with (a table is a top and four legs). Flat things (rugs,
    pictures on walls) are furniture too: rugs have ``height_m`` of about 0.01, pictures a
    footprint against the wall and parts above the floor.
    """

    class_id: int
    room: int
    footprint: tuple[float, float, float, float]
    height_m: float
    parts: tuple[Box, ...]

    @property
    def name(self) -> str:
        return SEMANTIC_CLASSES[self.class_id].name

    @property
    def center_xz(self) -> tuple[float, float]:
        x0, z0, x1, z1 = self.footprint
        return (0.5 * (x0 + x1), 0.5 * (z0 + z1))


@dataclass(frozen=True)
class HouseLayout:
    """A whole single-storey house: rooms, doors, windows, furniture and its build settings."""

    seed: int
    rooms: tuple[Room, ...]
    doors: tuple[Door, ...]
    windows: tuple[Window, ...]
    furniture: tuple[Furniture, ...]
    wall_height_m: float
    wall_thickness_m: float

    @property
    def bounds_xz(self) -> tuple[float, float, float, float]:
        """``(x0, z0, x1, z1)`` of the union of rooms."""
        return (
            min(r.x0 for r in self.rooms),
            min(r.z0 for r in self.rooms),
            max(r.x1 for r in self.rooms),
            max(r.z1 for r in self.rooms),
        )

    def room_at(self, x: float, z: float) -> Room | None:
        """The room whose rectangle holds (x, z), or ``None`` (inside a wall or outside)."""
        for room in self.rooms:
            if room.contains(x, z):
                return room
        return None

    def furniture_in(self, room_index: int) -> tuple[Furniture, ...]:
        return tuple(f for f in self.furniture if f.room == room_index)
