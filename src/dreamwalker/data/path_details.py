"""Grounded details for ``describe_path``: what rooms and landmarks look like, and where the goal
is by geometry.

``landmark_detail`` gives a piece of furniture its colour name (from its base colour, the colour
of its largest part), a material word where one is true of its class (wooden tables, striped
rugs, metal fridges), a size against the usual size of its class, and whether it stands in a room
corner. ``room_detail`` gives a room its floor kind, its size for its type and against the
house's other rooms of its type, its shape (long, narrow) and its wall paint's colour name. The
spatial tests (``goal_at_room_end``, ``door_at_room_end``, ``goal_between``,
``goal_across_room``) hold only when the geometry makes the phrase true. Thresholds are fields of
``PathDescriptionConfig``.
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np

from ..world.layout import Box, Door, Furniture, HouseLayout, Room
from ..world.semantics import SEMANTIC_CLASSES, FloorKind, Material
from .color_names import color_name
from .path_description_config import PathDescriptionConfig
from .path_events import (
    CARPET_FLOOR,
    LARGE,
    LARGER,
    LARGEST,
    LONG,
    METAL,
    NARROW,
    SMALL,
    SMALLER,
    SMALLEST,
    STRIPED,
    TALL,
    TILE_FLOOR,
    WOOD_FLOOR,
    WOODEN,
    LandmarkDetail,
    RoomDetail,
)

# Classes whose largest part is not the colour one sees: a bed's frame under its linen, a
# picture's frame behind the art, a shower's tray beside its glass, a sink's cabinet under it.
NO_COLOR_CLASSES: tuple[str, ...] = ("bed", "picture", "shower", "sink")

# The material kind a part material stands for, and the classes it may be said of.
MATERIAL_WORD_CLASSES: dict[Material, tuple[str, tuple[str, ...]]] = {
    Material.WOOD: (
        WOODEN,
        (
            "bed",
            "chair",
            "dining table",
            "coffee table",
            "desk",
            "cabinet",
            "shelf",
            "nightstand",
            "dresser",
            "wardrobe",
            "bench",
        ),
    ),
    Material.STRIPES: (STRIPED, ("rug", "sofa", "armchair")),
    Material.METAL: (METAL, ("fridge", "stove")),
}

# Size rules per class: (measure, at most this is SMALL, at least this is LARGE, or TALL for
# heights). Measures: "long" (longer footprint side, m), "short" (shorter side, m), "height"
# (m), "area" (footprint, m^2). The bands leave a middle of ordinary sizes unnamed.
SIZE_RULES: dict[str, tuple[str, float, float]] = {
    "bed": ("short", 1.15, 1.35),
    "sofa": ("long", 1.95, 2.25),
    "dining table": ("long", 1.1, 1.7),
    "coffee table": ("long", 0.95, 1.25),
    "desk": ("long", 1.2, 1.5),
    "wardrobe": ("long", 1.2, 1.6),
    "rug": ("area", 1.0, 3.5),
    "plant": ("height", 0.95, 1.3),
    "lamp": ("height", 0.6, 1.3),
    "shelf": ("height", 1.4, 1.75),
}
RUNNER_MIN_ASPECT = 2.2
"""A rug at least this many times longer than wide is LONG (a runner)."""

_FLOORS: dict[FloorKind, str] = {
    FloorKind.WOOD: WOOD_FLOOR,
    FloorKind.TILE: TILE_FLOOR,
    FloorKind.CARPET: CARPET_FLOOR,
}


def _volume(box: Box) -> float:
    return float(np.prod(np.subtract(box.hi, box.lo)))


def base_part(item: Furniture) -> Box | None:
    """The largest part (by volume) of a piece of furniture, whose colour is its base colour."""
    return max(item.parts, key=_volume) if item.parts else None


def landmark_color(item: Furniture, config: PathDescriptionConfig) -> str | None:
    """The colour name of a landmark's base colour, when reliable and what one sees."""
    part = base_part(item)
    if part is None or item.name in NO_COLOR_CLASSES:
        return None
    return color_name(part.color, config.colors)


def landmark_material(item: Furniture) -> str | None:
    """WOODEN / STRIPED / METAL when the base part has that material and the word suits the
    class, else ``None``."""
    part = base_part(item)
    if part is None or part.material not in MATERIAL_WORD_CLASSES:
        return None
    kind, classes = MATERIAL_WORD_CLASSES[part.material]
    return kind if item.name in classes else None


def landmark_size(item: Furniture) -> str | None:
    """SMALL / LARGE / TALL / LONG by the class's ``SIZE_RULES``, else ``None``."""
    rule = SIZE_RULES.get(item.name)
    if rule is None:
        return None
    x0, z0, x1, z1 = item.footprint
    long_side, short_side = max(x1 - x0, z1 - z0), min(x1 - x0, z1 - z0)
    if item.name == "rug" and short_side > 0 and long_side / short_side >= RUNNER_MIN_ASPECT:
        return LONG
    measure, small, large = rule
    value = {
        "long": long_side,
        "short": short_side,
        "height": item.height_m,
        "area": long_side * short_side,
    }[measure]
    if value <= small:
        return SMALL
    if value >= large:
        return TALL if measure == "height" else LARGE
    return None


def in_corner(room: Room, item: Furniture, config: PathDescriptionConfig) -> bool:
    """Whether a piece stands in a corner: near two perpendicular walls, and small against the
    room (no more than half its extent either way)."""
    x0, z0, x1, z1 = item.footprint
    w, d = room.size_xz
    if x1 - x0 > 0.5 * w or z1 - z0 > 0.5 * d:
        return False
    m = config.corner_margin_m
    near_x = min(x0 - room.x0, room.x1 - x1) <= m
    near_z = min(z0 - room.z0, room.z1 - z1) <= m
    return near_x and near_z


def landmark_detail(room: Room, item: Furniture, config: PathDescriptionConfig) -> LandmarkDetail:
    """Everything ``describe_path`` may say about a landmark beyond its class."""
    return LandmarkDetail(
        color=landmark_color(item, config),
        material=landmark_material(item),
        size=landmark_size(item),
        in_corner=in_corner(room, item, config),
    )


# --------------------------------------------------------------------------------------------
# Rooms
# --------------------------------------------------------------------------------------------


def _area(room: Room) -> float:
    w, d = room.size_xz
    return w * d


def _elongated(room: Room, min_aspect: float) -> bool:
    w, d = room.size_xz
    return min(w, d) > 0 and max(w, d) / min(w, d) >= min_aspect


def room_shape(room: Room, config: PathDescriptionConfig) -> str | None:
    """LONG for an elongated room, NARROW when it is also narrow, else ``None``."""
    w, d = room.size_xz
    if not _elongated(room, config.long_room_aspect) or max(w, d) < config.long_room_min_m:
        return None
    return NARROW if min(w, d) <= config.narrow_room_max_width_m else LONG


def room_size(room: Room, config: PathDescriptionConfig) -> str | None:
    """SMALL / LARGE for the room's type (from its type's side range), else ``None``.
    Elongated rooms (hallways) get no size: their type's range does not describe them."""
    if _elongated(room, config.long_room_aspect):
        return None
    kind = room.room_type
    lo, hi = kind.min_side_m, kind.max_side_m
    small_frac, large_frac = config.room_size_fractions
    area = _area(room)
    if area <= (lo + small_frac * (hi - lo)) ** 2:
        return SMALL
    if area >= (lo + large_frac * (hi - lo)) ** 2 and area >= config.large_room_min_area_m2:
        return LARGE
    return None


def relative_room_size(
    layout: HouseLayout, room: Room, config: PathDescriptionConfig
) -> str | None:
    """LARGER / SMALLER (two rooms of the type) or LARGEST / SMALLEST (more) when the room's area
    is clearly (``relative_size_ratio``) above or below every other room of its type."""
    others = [_area(r) for r in layout.rooms if r.type_id == room.type_id and r.index != room.index]
    if not others:
        return None
    area, ratio = _area(room), config.relative_size_ratio
    if all(area >= ratio * a for a in others):
        return LARGER if len(others) == 1 else LARGEST
    if all(ratio * area <= a for a in others):
        return SMALLER if len(others) == 1 else SMALLEST
    return None


def room_detail(layout: HouseLayout, room: Room, config: PathDescriptionConfig) -> RoomDetail:
    """Everything ``describe_path`` may say about a room beyond its type."""
    return RoomDetail(
        floor=_FLOORS.get(room.floor, WOOD_FLOOR),
        size=room_size(room, config),
        relative_size=relative_room_size(layout, room, config),
        shape=room_shape(room, config),
        wall_color=color_name(room.wall_color, config.colors),
        windows=sum(1 for w in layout.windows if w.room == room.index),
    )


# --------------------------------------------------------------------------------------------
# Where the goal is
# --------------------------------------------------------------------------------------------


def _long_axis(room: Room) -> tuple[int, float, float]:
    """The long axis (0: x, 1: z) of a room and its extent along it."""
    w, d = room.size_xz
    return (0, room.x0, room.x1) if w >= d else (1, room.z0, room.z1)


def goal_at_room_end(room: Room, points: np.ndarray, config: PathDescriptionConfig) -> bool:
    """Whether a walk ``points`` ``[N, 2]`` in an elongated room ends near one of its end walls,
    having come at least ``end_min_walk_m`` along the room towards that end."""
    if len(points) == 0 or not _elongated(room, config.end_min_aspect):
        return False
    axis, lo, hi = _long_axis(room)
    goal, entry = float(points[-1, axis]), float(points[0, axis])
    if hi - goal <= config.end_margin_m:
        return goal - entry >= config.end_min_walk_m
    if goal - lo <= config.end_margin_m:
        return entry - goal >= config.end_min_walk_m
    return False


def door_at_room_end(
    room: Room, door: Door, points: np.ndarray, config: PathDescriptionConfig
) -> bool:
    """Whether ``door`` is in an end wall of an elongated room and the walk ``points`` in that
    room came at least ``end_min_walk_m`` along the room towards it."""
    if len(points) == 0 or not _elongated(room, config.end_min_aspect):
        return False
    axis, lo, hi = _long_axis(room)
    # An end wall runs across the long axis: along z for a room long in x, and vice versa.
    if door.along != ("z" if axis == 0 else "x"):
        return False
    at = float(door.center_xz[axis])
    walked = float(points[-1, axis] - points[0, axis])
    if abs(at - hi) < 0.25:
        return walked >= config.end_min_walk_m
    if abs(at - lo) < 0.25:
        return -walked >= config.end_min_walk_m
    return False


def _nearest_on_box(point: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray:
    x0, z0, x1, z1 = box
    return np.array([min(max(point[0], x0), x1), min(max(point[1], z0), z1)])


def goal_between(
    layout: HouseLayout, room: Room, goal: np.ndarray, config: PathDescriptionConfig
) -> tuple[str, str] | None:
    """Two distinctive standing landmarks of the goal's room on opposite sides of the goal (seen
    from it at least ``between_min_angle_deg`` apart, each within ``between_max_dist_m``), the
    nearer first; ``None`` if there are none."""
    counts = Counter(f.class_id for f in layout.furniture_in(room.index))
    near: list[tuple[float, str, np.ndarray]] = []
    for item in layout.furniture_in(room.index):
        if not SEMANTIC_CLASSES[item.class_id].landmark or counts[item.class_id] != 1:
            continue
        if item.height_m < 0.3 or item.name == "picture":
            continue
        offset = _nearest_on_box(goal, item.footprint) - goal
        dist = float(np.hypot(*offset))
        if 0.0 < dist <= config.between_max_dist_m:
            near.append((dist, item.name, offset / dist))
    best: tuple[float, str, str] | None = None
    cos_max = math.cos(math.radians(config.between_min_angle_deg))
    for i, (da, a, ua) in enumerate(near):
        for db, b, ub in near[i + 1 :]:
            if float(ua @ ub) <= cos_max and (best is None or da + db < best[0]):
                best = (da + db, a, b) if da <= db else (da + db, b, a)
    return None if best is None else (best[1], best[2])


def goal_in_middle(room: Room, points: np.ndarray, config: PathDescriptionConfig) -> bool:
    """Whether the walk ``points`` in a room ends in its middle: within ``middle_fraction`` of
    its size from its centre on both axes (rooms at least ``middle_min_side_m`` wide); for an
    elongated room, halfway along it, having walked at least ``end_min_walk_m`` along it."""
    if len(points) == 0:
        return False
    goal = points[-1]
    (cx, cz), (w, d) = room.center_xz, room.size_xz
    frac = config.middle_fraction
    if _elongated(room, config.end_min_aspect):
        axis, lo, hi = _long_axis(room)
        walked = abs(float(points[-1, axis] - points[0, axis]))
        lateral = abs(float(goal[1 - axis]) - (cz if axis == 0 else cx))
        along = abs(float(goal[axis]) - 0.5 * (lo + hi)) <= frac * (hi - lo)
        return along and lateral <= 0.25 * min(w, d) and walked >= config.end_min_walk_m
    if min(w, d) < config.middle_min_side_m:
        return False
    return abs(float(goal[0]) - cx) <= frac * w and abs(float(goal[1]) - cz) <= frac * d


def goal_across_room(
    room: Room, entry: np.ndarray, goal: np.ndarray, config: PathDescriptionConfig
) -> bool:
    """Whether the goal is on the far side of the room from the wall it was entered by: the room
    is at least ``across_min_depth_m`` deep from that wall and the goal at least
    ``across_min_fraction`` of that depth away from it."""
    gaps = {
        (0, room.x0): entry[0] - room.x0,
        (0, room.x1): room.x1 - entry[0],
        (1, room.z0): entry[1] - room.z0,
        (1, room.z1): room.z1 - entry[1],
    }
    axis, wall = min(gaps, key=gaps.get)  # type: ignore[arg-type]
    depth = room.size_xz[axis]
    return (
        depth >= config.across_min_depth_m
        and abs(float(goal[axis]) - wall) >= config.across_min_fraction * depth
    )
