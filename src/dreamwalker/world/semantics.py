"""Semantic classes, room types and surface materials of the procedural world (shared tables).

Semantic ids are what the renderer writes into the ``semantic`` channel; 0 means unknown (any
face of a scene made elsewhere that carries no label). The tables are documented in
``docs/world.md``; change them only everywhere at once.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum


@dataclass(frozen=True)
class SemanticClass:
    """One semantic class: ``id`` (int), ``name`` (English, as instructions say it), map ``color``
    (RGB uint8), and whether it is furniture an instruction may use as a landmark."""

    id: int
    name: str
    color: tuple[int, int, int]
    landmark: bool


SEMANTIC_CLASSES: tuple[SemanticClass, ...] = (
    SemanticClass(0, "unknown", (0, 0, 0), False),
    SemanticClass(1, "wall", (174, 199, 232), False),
    SemanticClass(2, "floor", (152, 223, 138), False),
    SemanticClass(3, "ceiling", (220, 220, 220), False),
    SemanticClass(4, "door frame", (140, 86, 75), False),
    SemanticClass(5, "window", (197, 176, 213), False),
    SemanticClass(6, "bed", (255, 127, 14), True),
    SemanticClass(7, "sofa", (214, 39, 40), True),
    SemanticClass(8, "armchair", (255, 152, 150), True),
    SemanticClass(9, "chair", (148, 103, 189), True),
    SemanticClass(10, "dining table", (196, 156, 148), True),
    SemanticClass(11, "coffee table", (227, 119, 194), True),
    SemanticClass(12, "desk", (247, 182, 210), True),
    SemanticClass(13, "cabinet", (127, 127, 127), True),
    SemanticClass(14, "counter", (199, 199, 199), True),
    SemanticClass(15, "sink", (188, 189, 34), True),
    SemanticClass(16, "toilet", (219, 219, 141), True),
    SemanticClass(17, "bathtub", (23, 190, 207), True),
    SemanticClass(18, "shower", (158, 218, 229), True),
    SemanticClass(19, "tv", (31, 119, 180), True),
    SemanticClass(20, "shelf", (44, 160, 44), True),
    SemanticClass(21, "plant", (0, 128, 0), True),
    SemanticClass(22, "lamp", (255, 215, 0), True),
    SemanticClass(23, "fridge", (57, 59, 121), True),
    SemanticClass(24, "stove", (132, 60, 57), True),
    SemanticClass(25, "washer", (99, 121, 57), True),
    SemanticClass(26, "picture", (206, 219, 156), True),
    SemanticClass(27, "rug", (231, 186, 82), True),
    SemanticClass(28, "nightstand", (173, 73, 74), True),
    SemanticClass(29, "wardrobe", (165, 81, 148), True),
    SemanticClass(30, "dresser", (107, 110, 207), True),
    SemanticClass(31, "bench", (214, 97, 107), True),
)

CLASS_BY_NAME: dict[str, SemanticClass] = {c.name: c for c in SEMANTIC_CLASSES}
NUM_SEMANTIC_CLASSES = len(SEMANTIC_CLASSES)

UNKNOWN, WALL, FLOOR, CEILING, DOOR_FRAME, WINDOW = 0, 1, 2, 3, 4, 5


def class_id(name: str) -> int:
    """Semantic id of a class name; raises ``KeyError`` naming the unknown class."""
    try:
        return CLASS_BY_NAME[name].id
    except KeyError:
        raise KeyError(f"unknown semantic class {name!r}") from None


def semantic_palette() -> list[tuple[int, int, int]]:
    """Map colours indexed by semantic id (for pictures of the semantic channel)."""
    return [c.color for c in SEMANTIC_CLASSES]


class Material(IntEnum):
    """Procedural surface texture applied by the renderer on top of a face's base colour."""

    PLAIN = 0
    PAINT = 1  # faint low-frequency mottling, for walls
    WOOD = 2  # grain stripes along one axis, for floors and furniture
    TILE = 3  # square tiles with dark grout
    CARPET = 4  # fine high-frequency noise
    STRIPES = 5  # broad stripes, for fabric and rugs
    METAL = 6  # brushed streaks, for appliances


class FloorKind(IntEnum):
    WOOD = 0
    TILE = 1
    CARPET = 2


FLOOR_MATERIAL: dict[FloorKind, Material] = {
    FloorKind.WOOD: Material.WOOD,
    FloorKind.TILE: Material.TILE,
    FloorKind.CARPET: Material.CARPET,
}


@dataclass(frozen=True)
class RoomType:
    """A room type: ``id``, ``name`` (as instructions say it), its ``floor`` kind, map ``color``,
    and its size range ``min_side_m``/``max_side_m``."""

    id: int
    name: str
    floor: FloorKind
    color: tuple[int, int, int]
    min_side_m: float
    max_side_m: float


ROOM_TYPES: tuple[RoomType, ...] = (
    RoomType(0, "living room", FloorKind.WOOD, (255, 224, 178), 4.0, 7.0),
    RoomType(1, "kitchen", FloorKind.TILE, (255, 183, 77), 3.0, 5.5),
    RoomType(2, "dining room", FloorKind.WOOD, (244, 143, 177), 3.0, 5.5),
    RoomType(3, "bedroom", FloorKind.CARPET, (144, 202, 249), 3.0, 5.5),
    RoomType(4, "bathroom", FloorKind.TILE, (128, 222, 234), 2.5, 4.0),
    RoomType(5, "hallway", FloorKind.WOOD, (224, 224, 224), 2.5, 7.0),
    RoomType(6, "office", FloorKind.CARPET, (197, 225, 165), 2.5, 4.5),
    RoomType(7, "laundry room", FloorKind.TILE, (179, 157, 219), 2.5, 3.5),
    RoomType(8, "entryway", FloorKind.TILE, (188, 170, 164), 2.5, 4.0),
    RoomType(9, "closet", FloorKind.CARPET, (176, 190, 197), 2.5, 3.0),
)

ROOM_TYPE_BY_NAME: dict[str, RoomType] = {r.name: r for r in ROOM_TYPES}
