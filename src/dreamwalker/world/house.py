"""Procedural single-storey houses: a room programme, a rectilinear floor plan, doors, windows and
furniture, all drawn from one seeded ``numpy.random.Generator`` (same seed, same house).

Generation, in order (each step documented in its module):

1. **Programme** and 2. **floor plan** (``house_plan.py``): the room types, then one axis-aligned
   rectangle per room on the 5 cm grid, each attached to a plausible parent room so that the two
   share a wall long enough for a door.
3. **Doors** (here). The attachment edges form a spanning tree, so every room is reachable; extra
   doors are then added with ``extra_door_probability`` between other neighbouring rooms whose types
   make a plausible pair (never into closets), which makes loops. Hallways and living rooms end up
   with several doors: the decision points of the benchmark.
4. **Windows** (here) go on exterior wall segments (not in closets), clear of wall ends.
5. **Furniture** (``house_furniture.py``: recipes and proposers; ``house_parts.py``: part builders
   and piece specs; ``house_placement.py``: the placement rules and the free-floor check).

Walls take a paint from ``_PAINTS`` per room, with a seeded jitter. Settings live in
``house_config.py`` (``HouseConfig``), the docs tables and statistics in ``house_tables.py``; the
public API is re-exported from here.
"""

from __future__ import annotations

import numpy as np

from .house_config import BATHROOM, CLOSET, UNIT_M, HouseConfig, _units
from .house_furniture import _furnish
from .house_parts import _jitter
from .house_placement import (
    door_clear_zone,
    free_floor_connected,
    furniture_collide,
    is_floor_obstacle,
)
from .house_plan import (
    _MAX_DOORS,
    Rect,
    _exterior_segments,
    _extra_door_allowed,
    _normalised,
    _place_rooms,
    _sample_programme,
    _shared_wall,
)
from .house_tables import house_statistics, room_type_table_markdown, semantic_class_table_markdown
from .layout import Door, HouseLayout, Room, Window
from .semantics import ROOM_TYPES

_PAINTS: tuple[tuple[int, int, int], ...] = (
    (236, 232, 222), (226, 214, 190), (208, 212, 214), (196, 214, 226), (206, 220, 196),
    (232, 208, 196), (220, 206, 226), (240, 226, 180), (188, 196, 204), (230, 224, 212),
)  # fmt: skip


def _make_rooms(
    rng: np.random.Generator, types: list[int], rects: list[Rect], config: HouseConfig
) -> tuple[Room, ...]:
    rooms = []
    for i, (t, r) in enumerate(zip(types, rects, strict=True)):
        paint = _PAINTS[int(rng.integers(len(_PAINTS)))]
        rooms.append(
            Room(
                index=i,
                type_id=t,
                x0=r[0] * UNIT_M,
                z0=r[1] * UNIT_M,
                x1=r[2] * UNIT_M,
                z1=r[3] * UNIT_M,
                wall_color=_jitter(rng, paint, config.color_jitter * 0.6),
                floor=ROOM_TYPES[t].floor,
            )
        )
    return tuple(rooms)


def _door_on(
    rng: np.random.Generator,
    shared: tuple[str, int, int, int],
    rooms: tuple[int, int],
    config: HouseConfig,
) -> Door:
    """A door of random width and position on a shared wall segment."""
    along, line, lo, hi = shared
    margin = _units(config.door_margin_m)
    room_w = rng.uniform(*config.door_width_range_m)
    width = min(_units(room_w), hi - lo - 2 * margin)
    start = int(rng.integers(lo + margin, hi - margin - width + 1))
    centre = (start + 0.5 * width) * UNIT_M
    xz = (centre, line * UNIT_M) if along == "x" else (line * UNIT_M, centre)
    return Door(
        center_xz=xz,
        along=along,
        width_m=width * UNIT_M,
        height_m=config.door_height_m,
        rooms=rooms,
    )


def _make_doors(
    rng: np.random.Generator,
    types: list[int],
    rects: list[Rect],
    parents: list[int],
    config: HouseConfig,
) -> tuple[Door, ...]:
    """Spanning-tree doors (child to parent) plus random loop doors between plausible neighbours."""
    need = _units(config.door_width_range_m[0] + 2 * config.door_margin_m)
    doors = []
    tree = set()
    for child, parent in enumerate(parents):
        if parent < 0:
            continue
        shared = _shared_wall(rects[child], rects[parent])
        assert shared is not None and shared[3] - shared[2] >= need
        pair = (min(child, parent), max(child, parent))
        tree.add(pair)
        doors.append(_door_on(rng, shared, pair, config))
    count = [sum(i in d.rooms for d in doors) for i in range(len(rects))]
    for i in range(len(rects)):
        for j in range(i + 1, len(rects)):
            shared = _shared_wall(rects[i], rects[j])
            if (i, j) in tree or shared is None or shared[3] - shared[2] < need:
                continue
            if count[i] >= _MAX_DOORS[types[i]] or count[j] >= _MAX_DOORS[types[j]]:
                continue
            if (
                _extra_door_allowed(types[i], types[j])
                and rng.random() < config.extra_door_probability
            ):
                doors.append(_door_on(rng, shared, (i, j), config))
                count[i] += 1
                count[j] += 1
    return tuple(doors)


def _make_windows(
    rng: np.random.Generator, types: list[int], rects: list[Rect], config: HouseConfig
) -> tuple[Window, ...]:
    windows = []
    margin = _units(config.window_margin_m)
    for i, t in enumerate(types):
        if t == CLOSET:
            continue
        segments = _exterior_segments(i, rects)
        order = rng.permutation(len(segments))
        count = 0
        for k in order:
            along, line, lo, hi = segments[int(k)]
            width = _units(rng.uniform(*config.window_width_range_m))
            room_for = hi - lo - 2 * margin
            if count >= config.max_windows_per_room or room_for < _units(
                config.window_width_range_m[0]
            ):
                continue
            if rng.random() >= config.window_probability:
                continue
            width = min(width, room_for)
            start = int(rng.integers(lo + margin, hi - margin - width + 1))
            centre = (start + 0.5 * width) * UNIT_M
            sill = (
                config.bathroom_sill_m
                if t == BATHROOM
                else rng.uniform(*config.window_sill_range_m)
            )
            xz = (centre, line * UNIT_M) if along == "x" else (line * UNIT_M, centre)
            windows.append(Window(xz, along, width * UNIT_M, float(sill), config.window_top_m, i))
            count += 1
    return tuple(windows)


def build_house(seed: int, config: HouseConfig = HouseConfig()) -> HouseLayout:
    """The procedural house of ``seed`` (a non-negative int); the same seed gives the same house.

    Raises ``RuntimeError`` if no floor plan fits in ``config.max_attempts`` tries (it does not
    happen with the defaults).
    """
    rng = np.random.default_rng(seed)
    for _ in range(config.max_attempts):
        types = _sample_programme(rng, config)
        plan = _place_rooms(rng, types, config)
        if plan is None:
            continue
        rects, parents = _normalised(plan[0]), plan[1]
        rooms = _make_rooms(rng, types, rects, config)
        doors = _make_doors(rng, types, rects, parents, config)
        windows = _make_windows(rng, types, rects, config)
        furniture = _furnish(rng, rooms, doors, windows, config)
        return HouseLayout(
            seed=seed,
            rooms=rooms,
            doors=doors,
            windows=windows,
            furniture=furniture,
            wall_height_m=config.wall_height_m,
            wall_thickness_m=config.wall_thickness_m,
        )
    raise RuntimeError(f"no floor plan for seed {seed} in {config.max_attempts} attempts")


__all__ = [
    "UNIT_M",
    "HouseConfig",
    "build_house",
    "door_clear_zone",
    "free_floor_connected",
    "furniture_collide",
    "house_statistics",
    "is_floor_obstacle",
    "room_type_table_markdown",
    "semantic_class_table_markdown",
]
