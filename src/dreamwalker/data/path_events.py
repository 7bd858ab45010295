"""The events of a ``PathDescription`` (``data/path_description.py`` builds them) and the
grounded details they carry (``data/path_details.py`` measures those).

Everything here is language-free: directions, relation kinds and detail kinds are short
constant strings that ``data/instructions.py`` words. Colour names (``data/color_names.py``)
are the one exception, being categories already.

Directions follow the shared frame (``geometry.py``): heading increases turning LEFT, so a
positive heading change is a left turn and a point at a positive relative bearing is on the left.
"""

from __future__ import annotations

from dataclasses import dataclass

LEFT, RIGHT, STRAIGHT, AROUND = "left", "right", "straight", "around"
AHEAD, BEHIND, ON = "ahead", "behind", "on"

# Stop relations (language-free kinds; the generator words them).
NEXT_TO, IN_FRONT_OF, FOOT_OF, ON_TOP, BY = "next_to", "in_front_of", "foot_of", "on", "by"

# Material kinds a landmark may be described by (only where the word is true of its class).
WOODEN, STRIPED, METAL = "wood", "stripes", "metal"
# Size kinds of a landmark or a room.
LARGE, SMALL, TALL, LONG = "large", "small", "tall", "long"
# Sizes of a room relative to the other rooms of its type in the house.
LARGER, SMALLER, LARGEST, SMALLEST = "larger", "smaller", "largest", "smallest"
# Room shapes.
NARROW = "narrow"
# Floor kinds (as ``semantics.FloorKind`` names them, lower case).
WOOD_FLOOR, TILE_FLOOR, CARPET_FLOOR = "wood", "tile", "carpet"

# Furniture that stands against a wall and is used from one open side.
WALL_FACING_CLASSES: tuple[str, ...] = (
    "fridge",
    "stove",
    "counter",
    "sink",
    "toilet",
    "tv",
    "shelf",
    "cabinet",
    "wardrobe",
    "dresser",
    "desk",
    "washer",
    "shower",
    "bathtub",
    "picture",
)


@dataclass(frozen=True)
class LandmarkDetail:
    """What can truthfully be said about one piece of furniture beyond its class.

    ``color``: the name (``color_names.COLOR_NAMES``) of its base colour (the largest part's),
    ``None`` when not reliable or not what one sees. ``material``: WOODEN / STRIPED / METAL when
    that word is true of the piece, else ``None``. ``size``: LARGE / SMALL / TALL / LONG against
    the usual size of its class, else ``None``. ``in_corner``: it stands in a room corner.
    """

    color: str | None = None
    material: str | None = None
    size: str | None = None
    in_corner: bool = False


@dataclass(frozen=True)
class RoomDetail:
    """What can truthfully be said about a room beyond its type.

    ``floor``: WOOD_FLOOR / TILE_FLOOR / CARPET_FLOOR. ``size``: SMALL / LARGE for its type, else
    ``None``. ``relative_size``: LARGER / SMALLER (two rooms of its type in the house) or
    LARGEST / SMALLEST (more), when clearly so, else ``None``. ``shape``: LONG (elongated) or
    NARROW (elongated and narrow), else ``None``. ``wall_color``: the colour name of its paint
    when reliable. ``windows``: how many windows it has.
    """

    floor: str
    size: str | None = None
    relative_size: str | None = None
    shape: str | None = None
    wall_color: str | None = None
    windows: int = 0


@dataclass(frozen=True)
class StartEvent:
    """The start: the turn from the start heading to the first walking direction, and the room
    the agent starts in (``None`` without a layout) with its details."""

    turn: str
    angle_deg: float
    room: str | None
    at_m: float = 0.0
    room_detail: RoomDetail | None = None


@dataclass(frozen=True)
class TurnEvent:
    """A turn while walking: ``direction`` (left/right/around), its signed ``angle_deg`` (positive
    left), the room it happens in and its arc position ``at_m``."""

    direction: str
    angle_deg: float
    room: str | None
    at_m: float


@dataclass(frozen=True)
class LandmarkEvent:
    """A piece of furniture passed: class ``name``, ``side`` of the walking direction (left,
    right, ahead, or on for a rug walked over), ``count_in_room`` of its class in that room
    (1: distinctive), the room, the arc position of the closest approach, and its ``detail``."""

    name: str
    side: str
    count_in_room: int
    room: str
    at_m: float
    distance_m: float
    detail: LandmarkDetail | None = None


@dataclass(frozen=True)
class DoorEvent:
    """Crossing from room ``from_room`` to ``to_room``.

    ``turn_before``: the last turn made in ``from_room`` (straight if none). ``side``: where the
    door was seen from the start of its approach (left/right/ahead/behind), measured before that
    last turn, or from the room entry (or start heading) when there was none. ``ordinal``: the
    door's rank among the doors on that side passed on the way (1 = first). ``through_door``:
    whether a real door was crossed (open-plan boundaries have none). ``to_detail``: details of
    the room entered. ``at_end_of_room``: the door is in the far end wall of an elongated
    ``from_room``, walked towards along its length ("the door at the end of the hallway").
    """

    from_room: str
    to_room: str
    turn_before: str
    side: str
    ordinal: int
    through_door: bool
    at_m: float
    to_detail: RoomDetail | None = None
    at_end_of_room: bool = False


@dataclass(frozen=True)
class WalkEvent:
    """A straight stretch of ``length_m`` metres (without a layout), or the crossing of a whole
    intermediate room (with one: ``room`` named, ``length_m`` its path length, ``room_detail``
    its details)."""

    length_m: float
    room: str | None
    at_m: float
    room_detail: RoomDetail | None = None


@dataclass(frozen=True)
class StopEvent:
    """The stop: its ``room`` (``None`` without layout), the nearest distinctive ``landmark``
    within reach of the goal with its ``relation`` kind, and whether the goal is ``just_inside``
    the room (reached right after entering).

    Grounded extras (all false or ``None`` without a layout): ``landmark_detail`` and
    ``room_detail``; ``at_room_end``: the goal is at the far end of an elongated room, walked
    along its length; ``between``: two distinctive landmarks on opposite sides of the goal;
    ``across_room``: the goal is on the far side of the room from where it was entered;
    ``in_middle``: the goal is in the middle of its room (halfway along an elongated one).
    """

    room: str | None
    landmark: str | None
    relation: str | None
    just_inside: bool
    at_m: float
    landmark_detail: LandmarkDetail | None = None
    room_detail: RoomDetail | None = None
    at_room_end: bool = False
    between: tuple[str, str] | None = None
    across_room: bool = False
    in_middle: bool = False


Event = StartEvent | TurnEvent | LandmarkEvent | DoorEvent | WalkEvent | StopEvent


@dataclass(frozen=True)
class PathDescription:
    """A walk as ordered events, from a ``StartEvent`` to a ``StopEvent``.

    ``rooms`` is the sequence of room names visited (empty without a layout); ``length_m`` the
    walked length; ``has_layout`` whether rooms and landmarks are known.
    """

    events: tuple[Event, ...]
    rooms: tuple[str, ...]
    length_m: float
    has_layout: bool

    @property
    def start(self) -> StartEvent:
        return self.events[0]  # type: ignore[return-value]

    @property
    def stop(self) -> StopEvent:
        return self.events[-1]  # type: ignore[return-value]

    @property
    def transitions(self) -> tuple[DoorEvent, ...]:
        return tuple(e for e in self.events if isinstance(e, DoorEvent))

    @property
    def turns(self) -> tuple[TurnEvent, ...]:
        return tuple(e for e in self.events if isinstance(e, TurnEvent))

    @property
    def landmarks(self) -> tuple[LandmarkEvent, ...]:
        return tuple(e for e in self.events if isinstance(e, LandmarkEvent))
