"""Procedural single-storey houses: a room programme, a rectilinear floor plan, doors, windows and
furniture, all drawn from one seeded ``numpy.random.Generator`` (same seed, same house).

Generation, in order:

1. **Programme.** The number of rooms ``n`` is drawn in ``[min_rooms, max_rooms]``. Every house has
   a living room, a kitchen, a bedroom and a bathroom; from five rooms on it has a hallway; the rest
   is drawn (weighted) from more bedrooms, bathrooms (never more than bedrooms), a dining room, an
   entryway, an office, a laundry room, closets (never more than bedrooms) and, from nine rooms on,
   a second hallway.
2. **Floor plan.** Rooms are axis-aligned rectangles on a 5 cm grid, placed one at a time in
   programme order, each attached to a side of a *parent* room of a plausible type (kitchen to the
   living room, bedrooms and bathrooms to a hallway, closets to a bedroom or hallway, ...) so that
   the two share a wall segment long enough for a door plus margins. Among
   ``placement_candidates`` random valid placements (no overlap, and any gap to another room at
   least ``room_gap_min_m`` wide) the most compact one wins (smallest bounding box, squarish), with
   a little noise. Side lengths come from each ``RoomType``'s ``min_side_m``/``max_side_m``, except
   hallways, which are ``hallway_width_range_m`` wide and ``hallway_length_range_m`` long (a
   hallway narrower than the table's 2.5 m minimum is what makes it a corridor). The exterior may be
   jagged; it is closed by exterior walls everywhere.
3. **Doors.** The attachment edges form a spanning tree, so every room is reachable; extra doors
   are then added with ``extra_door_probability`` between other neighbouring rooms whose types make
   a plausible pair (never into closets), which makes loops. Hallways and living rooms end up with
   several doors: the decision points of the benchmark.
4. **Windows** go on exterior wall segments (not in closets), clear of wall ends.
5. **Furniture** is drawn per room type from a recipe (``_RECIPES``) of single pieces against walls
   or in corners and groups (bed with nightstands and a lamp, sofa with coffee table and rug, dining
   table with chairs around, desk with chair, a run of kitchen units, a tv on a low cabinet). A piece
   is kept only if it stays inside the room, overlaps nothing, keeps out of every door's clear zone
   (``door_clear_depth_m`` deep on both sides, ``door_clear_extra_m`` wider than the door each side),
   does not cover a window and keeps the room's free floor connected between its doors
   (footprints rasterised at ``floor_cell_m`` and dilated by ``agent_clearance_m``). Otherwise it
   is re-sampled, up to ``furniture_tries`` times, then dropped.

Rugs are floor coverings ``rug_height_m`` (1 cm) thick: they may lie under other furniture and
walkable space and are not obstacles (navigation ignores anything thinner than 5 cm).

Colours: walls take a paint from a palette per room, furniture a base colour per part kind; both get
a seeded jitter. Each part carries a ``Material`` (WOOD, STRIPES for fabric, METAL for appliances,
PLAIN otherwise) so that RGB carries more than the semantic label.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from .layout import Box, Door, Furniture, HouseLayout, Room, Window
from .semantics import ROOM_TYPES, SEMANTIC_CLASSES, Material, class_id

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


# --------------------------------------------------------------------------------------------
# Programme
# --------------------------------------------------------------------------------------------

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

# (type, most in a house, draw weight) of the rooms beyond the fixed core.
_EXTRA_ROOMS: tuple[tuple[int, int, float], ...] = (
    (BEDROOM, 4, 3.0),
    (BATHROOM, 3, 2.0),
    (DINING, 1, 2.0),
    (ENTRYWAY, 1, 1.5),
    (OFFICE, 1, 1.5),
    (LAUNDRY, 1, 1.0),
    (CLOSET, 2, 1.5),
    (HALLWAY, 2, 1.0),
)
_PLACEMENT_ORDER = (
    LIVING,
    HALLWAY,
    KITCHEN,
    DINING,
    ENTRYWAY,
    BEDROOM,
    BATHROOM,
    OFFICE,
    LAUNDRY,
    CLOSET,
)

# Parent types a room may be attached to, with weights.
_PARENTS: dict[int, tuple[tuple[int, float], ...]] = {
    HALLWAY: ((HALLWAY, 3.0), (LIVING, 1.0)),
    KITCHEN: ((LIVING, 3.0), (HALLWAY, 1.0)),
    DINING: ((KITCHEN, 2.0), (LIVING, 2.0)),
    ENTRYWAY: ((LIVING, 2.0), (HALLWAY, 2.0)),
    BEDROOM: ((HALLWAY, 4.0), (LIVING, 1.0)),
    BATHROOM: ((HALLWAY, 2.0), (BEDROOM, 2.0)),
    OFFICE: ((HALLWAY, 2.0), (LIVING, 1.0), (ENTRYWAY, 1.0)),
    LAUNDRY: ((KITCHEN, 2.0), (HALLWAY, 2.0)),
    CLOSET: ((BEDROOM, 2.0), (HALLWAY, 1.0)),
}

_PUBLIC = {LIVING, KITCHEN, DINING, ENTRYWAY}


_MAX_DOORS: dict[int, int] = {
    LIVING: 5, KITCHEN: 3, DINING: 3, BEDROOM: 3, BATHROOM: 2,
    HALLWAY: 8, OFFICE: 2, LAUNDRY: 2, ENTRYWAY: 4, CLOSET: 1,
}  # fmt: skip
"""Most doors of a room of each type (spanning-tree and loop doors together)."""


def _extra_door_allowed(a: int, b: int) -> bool:
    """Whether a loop door between room types ``a`` and ``b`` is plausible."""
    pair = {a, b}
    if CLOSET in pair or (a == b and a != HALLWAY):
        return False
    if BATHROOM in pair:
        return bool(pair & {BEDROOM, HALLWAY}) and len(pair) == 2
    if HALLWAY in pair:
        return True
    if pair <= _PUBLIC:
        return True
    return pair in ({KITCHEN, LAUNDRY}, {LIVING, OFFICE}, {ENTRYWAY, OFFICE})


def _sample_programme(rng: np.random.Generator, config: HouseConfig) -> list[int]:
    """Room type ids in placement order (parents before children)."""
    n = int(rng.integers(config.min_rooms, config.max_rooms + 1))
    types = [LIVING, KITCHEN, BEDROOM, BATHROOM]
    if n >= 5:
        types.append(HALLWAY)
    while len(types) < n:
        counts = {t: types.count(t) for t in _PLACEMENT_ORDER}
        pool = [
            (t, w)
            for t, most, w in _EXTRA_ROOMS
            if counts[t] < most
            and not (t == BATHROOM and counts[BATHROOM] >= counts[BEDROOM])
            and not (t == CLOSET and counts[CLOSET] >= counts[BEDROOM])
            and not (t == HALLWAY and n < 9)
        ]
        weights = np.array([w for _, w in pool])
        types.append(pool[int(rng.choice(len(pool), p=weights / weights.sum()))][0])
    return sorted(types, key=_PLACEMENT_ORDER.index)


# --------------------------------------------------------------------------------------------
# Floor plan (integer rectangles in UNIT_M)
# --------------------------------------------------------------------------------------------

Rect = tuple[int, int, int, int]
"""A room rectangle ``(x0, z0, x1, z1)`` in UNIT_M."""


def _room_size(rng: np.random.Generator, type_id: int, config: HouseConfig) -> tuple[int, int]:
    """Sides ``(along x, along z)`` in UNIT_M for a room of this type."""
    if type_id == HALLWAY:
        width = rng.integers(
            _units(config.hallway_width_range_m[0]), _units(config.hallway_width_range_m[1]) + 1
        )
        length = rng.integers(
            _units(config.hallway_length_range_m[0]), _units(config.hallway_length_range_m[1]) + 1
        )
        sides = (int(length), int(width))
    else:
        rt = ROOM_TYPES[type_id]
        lo, hi = _units(rt.min_side_m), _units(rt.max_side_m)
        sides = (int(rng.integers(lo, hi + 1)), int(rng.integers(lo, hi + 1)))
    return sides if rng.random() < 0.5 else (sides[1], sides[0])


def _offset(rng: np.random.Generator, lo: int, hi: int, size: int, edges: list[int]) -> int | None:
    """A start in ``[lo, hi]`` for a span of ``size``; mostly one that lines up either end of the
    span with an existing room edge (so rooms meet flush and share walls)."""
    if hi < lo:
        return None
    aligned = [e for e in edges if lo <= e <= hi] + [
        e - size for e in edges if lo <= e - size <= hi
    ]
    if aligned and rng.random() < 0.8:
        return aligned[int(rng.integers(len(aligned)))]
    return int(rng.integers(lo, hi + 1))


def _attach(
    rng: np.random.Generator, parent: Rect, size: tuple[int, int], overlap: int, rects: list[Rect]
) -> Rect | None:
    """A rectangle of ``size`` against a random side of ``parent``, sharing >= ``overlap`` units."""
    w, d = size
    px0, pz0, px1, pz1 = parent
    side = int(rng.integers(4))
    if side < 2:  # west / east: share a wall running along z
        edges = sorted({r[1] for r in rects} | {r[3] for r in rects})
        z0 = _offset(rng, pz0 - d + overlap, pz1 - overlap, d, edges)
        if z0 is None:
            return None
        x0 = px1 if side == 1 else px0 - w
        return (x0, z0, x0 + w, z0 + d)
    edges = sorted({r[0] for r in rects} | {r[2] for r in rects})
    x0 = _offset(rng, px0 - w + overlap, px1 - overlap, w, edges)
    if x0 is None:
        return None
    z0 = pz1 if side == 3 else pz0 - d
    return (x0, z0, x0 + w, z0 + d)


def _compatible(rect: Rect, others: list[Rect], min_gap: int) -> bool:
    """No overlap with any other rectangle, and no gap narrower than ``min_gap`` to any."""
    for o in others:
        ix = min(rect[2], o[2]) - max(rect[0], o[0])
        iz = min(rect[3], o[3]) - max(rect[1], o[1])
        if ix > 0 and iz > 0:
            return False
        gx, gz = max(0, -ix), max(0, -iz)
        if (gx > 0 or gz > 0) and math.hypot(gx, gz) < min_gap:
            return False
    return True


def _compactness(rects: list[Rect]) -> float:
    """Bounding-box area times a penalty on elongation (lower is more compact)."""
    x0 = min(r[0] for r in rects)
    z0 = min(r[1] for r in rects)
    x1 = max(r[2] for r in rects)
    z1 = max(r[3] for r in rects)
    w, d = x1 - x0, z1 - z0
    aspect = max(w, d) / max(1, min(w, d))
    return float(w * d) * (1.0 + 0.5 * max(0.0, aspect - 1.5))


def _contact_fraction(rect: Rect, others: list[Rect]) -> float:
    """Share of ``rect``'s perimeter that lies against other rooms (0 to 1)."""
    shared = 0
    for o in others:
        wall = _shared_wall(rect, o)
        if wall is not None:
            shared += wall[3] - wall[2]
    return shared / (2.0 * (rect[2] - rect[0] + rect[3] - rect[1]))


def _pick_parent(
    rng: np.random.Generator, type_id: int, types: list[int], parents: list[int]
) -> int | None:
    """Index of a placed room to attach a room of ``type_id`` to (weighted by parent type, and
    only rooms with fewer than their ``_MAX_DOORS``); ``parents`` of the rooms placed so far."""
    placed = len(parents)
    weights = dict(_PARENTS[type_id])
    degree = [0] * placed
    for i, p in enumerate(parents):
        if p >= 0:
            degree[i] += 1
            degree[p] += 1
    typed = [i for i in range(placed) if types[i] in weights]
    candidates = [i for i in typed if degree[i] < _MAX_DOORS[types[i]]] or typed
    if not candidates:
        return 0  # the living room
    w = np.array([weights[types[i]] for i in candidates])
    return candidates[int(rng.choice(len(candidates), p=w / w.sum()))]


def _place_rooms(
    rng: np.random.Generator, types: list[int], config: HouseConfig
) -> tuple[list[Rect], list[int]] | None:
    """Rectangles for all rooms and each room's parent index (-1 for the root), or None."""
    overlap = _units(config.door_width_range_m[0] + 2 * config.door_margin_m)
    min_gap = _units(config.room_gap_min_m)
    w, d = _room_size(rng, types[0], config)
    rects: list[Rect] = [(0, 0, w, d)]
    parents = [-1]
    for i in range(1, len(types)):
        best: tuple[float, Rect, int] | None = None
        for _ in range(config.placement_candidates):
            parent = _pick_parent(rng, types[i], types, parents)
            if parent is None:
                return None
            rect = _attach(rng, rects[parent], _room_size(rng, types[i], config), overlap, rects)
            if rect is None or not _compatible(rect, rects, min_gap):
                continue
            score = _compactness(rects + [rect]) * (1.0 + config.compactness_noise * rng.random())
            score /= 1.0 + config.contact_weight * _contact_fraction(rect, rects)
            if best is None or score < best[0]:
                best = (score, rect, parent)
        if best is None:
            return None
        rects.append(best[1])
        parents.append(best[2])
    return rects, parents


def _shared_wall(a: Rect, b: Rect) -> tuple[str, int, int, int] | None:
    """The wall segment two rectangles share: ``(along, line, lo, hi)`` in UNIT_M, or None.

    ``along`` is ``"x"`` for a wall running along x at ``z = line`` and ``"z"`` for one running
    along z at ``x = line``; ``[lo, hi]`` is the shared extent along the wall.
    """
    if a[2] == b[0] or b[2] == a[0]:
        lo, hi = max(a[1], b[1]), min(a[3], b[3])
        if hi > lo:
            return ("z", a[2] if a[2] == b[0] else a[0], lo, hi)
    if a[3] == b[1] or b[3] == a[1]:
        lo, hi = max(a[0], b[0]), min(a[2], b[2])
        if hi > lo:
            return ("x", a[3] if a[3] == b[1] else a[1], lo, hi)
    return None


def _exterior_segments(index: int, rects: list[Rect]) -> list[tuple[str, int, int, int]]:
    """Parts of room ``index``'s border shared with no other room: ``(along, line, lo, hi)``."""
    x0, z0, x1, z1 = rects[index]
    edges = [("x", z0, x0, x1), ("x", z1, x0, x1), ("z", x0, z0, z1), ("z", x1, z0, z1)]
    out = []
    for along, line, lo, hi in edges:
        covered = []
        for j, o in enumerate(rects):
            shared = _shared_wall(rects[index], o) if j != index else None
            if shared and shared[0] == along and shared[1] == line:
                covered.append((shared[2], shared[3]))
        cursor = lo
        for a, b in sorted(covered):
            if a > cursor:
                out.append((along, line, cursor, a))
            cursor = max(cursor, b)
        if cursor < hi:
            out.append((along, line, cursor, hi))
    return out


# --------------------------------------------------------------------------------------------
# Rooms, doors, windows
# --------------------------------------------------------------------------------------------

_PAINTS: tuple[tuple[int, int, int], ...] = (
    (236, 232, 222), (226, 214, 190), (208, 212, 214), (196, 214, 226), (206, 220, 196),
    (232, 208, 196), (220, 206, 226), (240, 226, 180), (188, 196, 204), (230, 224, 212),
)  # fmt: skip


def _jitter(
    rng: np.random.Generator, color: tuple[int, int, int], sigma: float
) -> tuple[int, int, int]:
    """A colour with seeded Gaussian per-channel noise of ``sigma`` (RGB units), clipped."""
    c = np.clip(np.asarray(color, float) + rng.normal(0.0, sigma, 3), 0, 255)
    return (int(c[0]), int(c[1]), int(c[2]))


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


def door_clear_zone(
    door: Door, config: HouseConfig = HouseConfig()
) -> tuple[float, float, float, float]:
    """The furniture-free rectangle ``(x0, z0, x1, z1)`` (metres) in front of a door, both sides."""
    half = 0.5 * door.width_m + config.door_clear_extra_m
    depth = config.door_clear_depth_m
    cx, cz = door.center_xz
    if door.along == "x":
        return (cx - half, cz - depth, cx + half, cz + depth)
    return (cx - depth, cz - half, cx + depth, cz + half)


# --------------------------------------------------------------------------------------------
# Furniture: local boxes, frames and part builders
# --------------------------------------------------------------------------------------------

LBox = tuple[float, float, float, float, float, float, tuple[int, int, int], Material]
"""A part in an item's local frame: ``(u0, u1, v0, v1, y0, y1, color, material)``; u runs along
the item's width, v from its back (v = 0, against a wall) to its front; metres."""


@dataclass(frozen=True)
class _Frame:
    """A planar frame: world (x, z) = origin + u * (ux, uz) + v * (vx, vz)."""

    ox: float
    oz: float
    ux: float
    uz: float
    vx: float
    vz: float
    length: float = 0.0

    def shifted(self, du: float, dv: float, flip: bool = False) -> _Frame:
        """The frame moved to local (du, dv); ``flip`` turns it by 180 degrees."""
        s = -1.0 if flip else 1.0
        ox = self.ox + du * self.ux + dv * self.vx
        oz = self.oz + du * self.uz + dv * self.vz
        return _Frame(ox, oz, s * self.ux, s * self.uz, s * self.vx, s * self.vz)

    def box(self, b: LBox) -> Box:
        u0, u1, v0, v1, y0, y1, color, material = b
        xs = [self.ox + u * self.ux + v * self.vx for u in (u0, u1) for v in (v0, v1)]
        zs = [self.oz + u * self.uz + v * self.vz for u in (u0, u1) for v in (v0, v1)]
        return Box((min(xs), y0, min(zs)), (max(xs), y1, max(zs)), color, material)


_BASE_COLORS: dict[str, tuple[tuple[int, int, int], ...]] = {
    "wood": ((150, 105, 65), (181, 136, 90), (120, 80, 50), (200, 165, 120)),
    "paint": ((240, 240, 236), (60, 62, 66), (140, 160, 170), (190, 60, 50)),
    "fabric": ((120, 130, 150), (170, 80, 70), (90, 110, 90), (200, 190, 170), (70, 70, 80)),
    "bedding": ((235, 235, 240), (180, 200, 225), (220, 190, 190), (200, 210, 180)),
    "white": ((240, 240, 238), (228, 230, 232)),
    "metal": ((205, 208, 212), (170, 172, 176), (235, 235, 235)),
    "dark": ((35, 36, 40), (55, 55, 60)),
    "stone": ((210, 205, 195), (70, 70, 72), (180, 170, 160)),
    "green": ((60, 130, 50), (40, 100, 45), (90, 150, 60)),
    "pot": ((180, 95, 60), (230, 230, 225), (70, 70, 70)),
    "shade": ((245, 235, 210), (230, 230, 230), (200, 180, 150)),
    "art": ((200, 60, 60), (60, 90, 180), (230, 190, 60), (70, 160, 120), (150, 80, 170)),
    "rug": ((150, 50, 50), (60, 80, 130), (200, 170, 120), (110, 110, 110)),
    "glass": ((200, 225, 235),),
}


class _Palette:
    """Seeded colour choice: a base colour of a kind, jittered."""

    def __init__(self, rng: np.random.Generator, sigma: float):
        self.rng = rng
        self.sigma = sigma

    def __call__(self, kind: str) -> tuple[int, int, int]:
        options = _BASE_COLORS[kind]
        return _jitter(self.rng, options[int(self.rng.integers(len(options)))], self.sigma)


W, S, M, P = Material.WOOD, Material.STRIPES, Material.METAL, Material.PLAIN


def _legs(w: float, d: float, h: float, t: float, c, m) -> list[LBox]:
    return [(u, u + t, v, v + t, 0.0, h, c, m) for u in (0.0, w - t) for v in (0.0, d - t)]


def _table(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    c = pal("wood")
    return [(0.0, w, 0.0, d, h - 0.04, h, c, W)] + _legs(w, d, h - 0.04, 0.06, c, W)


def _chair(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    c = pal("wood")
    seat = 0.45
    return [(0.0, w, 0.0, d, seat - 0.04, seat, c, W), (0.0, w, 0.0, 0.05, seat, h, c, W)] + _legs(
        w, d, seat - 0.04, 0.04, c, W
    )


def _sofa(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    c = pal("fabric")
    arm = 0.18
    return [
        (0.0, w, 0.0, d, 0.0, 0.45, c, S),
        (0.0, w, 0.0, 0.22, 0.45, h, c, S),
        (0.0, arm, 0.22, d, 0.45, 0.62, c, S),
        (w - arm, w, 0.22, d, 0.45, 0.62, c, S),
    ]


def _bed(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    frame, linen = pal("wood"), pal("bedding")
    return [
        (0.0, w, 0.0, d, 0.0, 0.3, frame, W),
        (0.0, w, 0.0, 0.08, 0.3, h, frame, W),
        (0.03, w - 0.03, 0.08, d - 0.03, 0.3, 0.52, linen, S),
        (0.1, w - 0.1, 0.12, 0.5, 0.52, 0.62, pal("white"), P),
    ]


def _cabinet(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    return [
        (0.0, w, 0.0, d, 0.0, h - 0.03, pal("wood"), W),
        (0.0, w, 0.0, d, h - 0.03, h, pal("wood"), W),
    ]


def _painted_cabinet(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    return [(0.0, w, 0.0, d, 0.0, 0.08, pal("dark"), P), (0.0, w, 0.0, d, 0.08, h, pal("paint"), P)]


def _counter(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    return [
        (0.0, w, 0.0, d - 0.03, 0.0, h - 0.04, pal("paint"), P),
        (0.0, w, 0.0, d, h - 0.04, h, pal("stone"), P),
    ]


def _sink(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    return [
        (0.0, w, 0.0, d - 0.03, 0.0, h - 0.12, pal("paint"), P),
        (0.0, w, 0.0, d, h - 0.12, h, pal("white"), P),
        (0.5 * w - 0.03, 0.5 * w + 0.03, 0.02, 0.16, h, h + 0.22, pal("metal"), M),
    ]


def _appliance(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    body = pal("metal")
    return [
        (0.0, w, 0.0, d - 0.02, 0.0, h, body, M),
        (w - 0.1, w - 0.06, d - 0.02, d, 0.35 * h, 0.9 * h, pal("dark"), M),
    ]


def _stove(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    return [
        (0.0, w, 0.0, d, 0.0, h - 0.02, pal("metal"), M),
        (0.03, w - 0.03, 0.05, d - 0.05, h - 0.02, h, pal("dark"), M),
    ]


def _washer(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    return [
        (0.0, w, 0.0, d - 0.02, 0.0, h, pal("white"), M),
        (0.15 * w, 0.85 * w, d - 0.02, d, 0.2 * h, 0.75 * h, pal("dark"), M),
    ]


def _shelf(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    c = pal("wood")
    t = 0.03
    boards = [(t, w - t, t, d, y, y + t, c, W) for y in np.linspace(0.05, h - t, 5)]
    return [
        (0.0, t, 0.0, d, 0.0, h, c, W),
        (w - t, w, 0.0, d, 0.0, h, c, W),
        (t, w - t, 0.0, t, 0.0, h, c, W),
    ] + boards


def _toilet(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    c = pal("white")
    return [(0.0, w, 0.0, 0.2, 0.0, h, c, P), (0.05, w - 0.05, 0.2, d, 0.0, 0.42, c, P)]


def _bathtub(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    c = pal("white")
    return [(0.0, w, 0.0, d, 0.0, h - 0.05, c, P), (0.0, w, 0.0, d, h - 0.05, h, c, P)]


def _shower(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    return [
        (0.0, w, 0.0, d, 0.0, 0.08, pal("white"), P),
        (w - 0.02, w, 0.0, d, 0.08, h, pal("glass"), P),
        (0.5 * w - 0.03, 0.5 * w + 0.03, 0.0, 0.3, h - 0.15, h - 0.1, pal("metal"), M),
    ]


def _plant(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    pot = 0.4 * min(w, d)
    cu, cv = 0.5 * w, 0.5 * d
    return [
        (cu - 0.5 * pot, cu + 0.5 * pot, cv - 0.5 * pot, cv + 0.5 * pot, 0.0, 0.35, pal("pot"), P),
        (0.0, w, 0.0, d, 0.35, h, pal("green"), P),
    ]


def _lamp(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    cu, cv = 0.5 * w, 0.5 * d
    pole = 0.02 if h > 1.0 else 0.015
    shade = 0.3 if h > 1.0 else 0.12
    return [
        (cu - 0.35 * w, cu + 0.35 * w, cv - 0.35 * d, cv + 0.35 * d, 0.0, 0.03, pal("metal"), M),
        (cu - pole, cu + pole, cv - pole, cv + pole, 0.03, h - shade, pal("metal"), M),
        (0.0, w, 0.0, d, h - shade, h, pal("shade"), P),
    ]


def _picture(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    return [
        (0.0, w, 0.0, 0.6 * d, 0.0, h, pal("dark"), W),
        (0.03, w - 0.03, 0.6 * d, d, 0.03, h - 0.03, pal("art"), P),
    ]


def _tv(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    return [
        (0.0, w, 0.0, d, 0.1, h + 0.1, pal("dark"), M),
        (0.4 * w, 0.6 * w, 0.0, d, 0.0, 0.1, pal("dark"), M),
    ]


def _rug(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    return [(0.0, w, 0.0, d, 0.0, h, pal("rug"), S)]


def _bench(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    c = pal("wood")
    return [
        (0.0, w, 0.0, d, h - 0.05, h, c, W),
        (0.05, 0.1, 0.0, d, 0.0, h - 0.05, c, W),
        (w - 0.1, w - 0.05, 0.0, d, 0.0, h - 0.05, c, W),
    ]


def _wardrobe(pal: _Palette, w: float, d: float, h: float) -> list[LBox]:
    c = pal("wood")
    return [
        (0.0, w, 0.0, d, 0.0, 0.06, pal("dark"), P),
        (0.0, w, 0.0, d - 0.02, 0.06, h, c, W),
        (0.5 * w - 0.06, 0.5 * w - 0.03, d - 0.02, d, 0.9, 1.2, pal("metal"), M),
    ]


@dataclass(frozen=True)
class _Spec:
    """A kind of piece: semantic class name, width/depth/height ranges (m) and part builder."""

    cls: str
    w: tuple[float, float]
    d: tuple[float, float]
    h: tuple[float, float]
    build: Callable[[_Palette, float, float, float], list[LBox]]


_SPECS: dict[str, _Spec] = {
    "double bed": _Spec("bed", (1.4, 1.8), (2.0, 2.1), (0.9, 1.1), _bed),
    "single bed": _Spec("bed", (0.9, 1.1), (1.95, 2.05), (0.8, 1.0), _bed),
    "sofa": _Spec("sofa", (1.8, 2.4), (0.85, 0.95), (0.8, 0.9), _sofa),
    "armchair": _Spec("armchair", (0.75, 0.9), (0.75, 0.9), (0.8, 0.95), _sofa),
    "chair": _Spec("chair", (0.42, 0.48), (0.42, 0.48), (0.85, 0.95), _chair),
    "dining table": _Spec("dining table", (1.2, 2.0), (0.8, 1.0), (0.74, 0.78), _table),
    "small table": _Spec("dining table", (0.8, 1.1), (0.7, 0.8), (0.74, 0.76), _table),
    "coffee table": _Spec("coffee table", (0.9, 1.3), (0.5, 0.7), (0.4, 0.48), _table),
    "desk": _Spec("desk", (1.1, 1.6), (0.6, 0.75), (0.72, 0.76), _table),
    "cabinet": _Spec("cabinet", (0.8, 1.4), (0.4, 0.55), (0.75, 0.95), _cabinet),
    "hall cabinet": _Spec("cabinet", (0.8, 1.2), (0.3, 0.35), (0.8, 1.0), _painted_cabinet),
    "kitchen cabinet": _Spec("cabinet", (0.6, 1.0), (0.6, 0.6), (0.9, 0.9), _painted_cabinet),
    "tv stand": _Spec("cabinet", (1.2, 1.8), (0.4, 0.5), (0.45, 0.55), _cabinet),
    "counter": _Spec("counter", (0.6, 1.2), (0.6, 0.6), (0.9, 0.9), _counter),
    "sink": _Spec("sink", (0.6, 0.8), (0.6, 0.6), (0.9, 0.9), _sink),
    "vanity": _Spec("sink", (0.6, 0.9), (0.45, 0.55), (0.85, 0.9), _sink),
    "toilet": _Spec("toilet", (0.38, 0.42), (0.65, 0.72), (0.75, 0.8), _toilet),
    "bathtub": _Spec("bathtub", (1.5, 1.7), (0.7, 0.8), (0.55, 0.6), _bathtub),
    "shower": _Spec("shower", (0.8, 1.0), (0.8, 1.0), (2.0, 2.1), _shower),
    "tv": _Spec("tv", (0.9, 1.2), (0.06, 0.06), (0.5, 0.7), _tv),
    "shelf": _Spec("shelf", (0.8, 1.2), (0.3, 0.38), (1.6, 2.0), _shelf),
    "hall shelf": _Spec("shelf", (0.6, 1.0), (0.25, 0.3), (1.2, 1.8), _shelf),
    "plant": _Spec("plant", (0.4, 0.6), (0.4, 0.6), (0.8, 1.5), _plant),
    "lamp": _Spec("lamp", (0.35, 0.45), (0.35, 0.45), (1.4, 1.7), _lamp),
    "table lamp": _Spec("lamp", (0.22, 0.28), (0.22, 0.28), (0.4, 0.5), _lamp),
    "fridge": _Spec("fridge", (0.6, 0.8), (0.65, 0.72), (1.7, 1.9), _appliance),
    "stove": _Spec("stove", (0.6, 0.6), (0.6, 0.6), (0.9, 0.9), _stove),
    "washer": _Spec("washer", (0.6, 0.6), (0.6, 0.62), (0.85, 0.9), _washer),
    "picture": _Spec("picture", (0.4, 1.0), (0.035, 0.035), (0.3, 0.7), _picture),
    "rug": _Spec("rug", (1.6, 2.6), (1.2, 1.8), (0.01, 0.01), _rug),
    "runner": _Spec("rug", (0.7, 0.9), (1.8, 3.0), (0.01, 0.01), _rug),
    "doormat": _Spec("rug", (0.9, 1.2), (0.6, 0.8), (0.01, 0.01), _rug),
    "nightstand": _Spec("nightstand", (0.4, 0.5), (0.35, 0.42), (0.45, 0.55), _cabinet),
    "wardrobe": _Spec("wardrobe", (1.0, 1.8), (0.58, 0.62), (1.9, 2.1), _wardrobe),
    "dresser": _Spec("dresser", (0.9, 1.3), (0.45, 0.5), (0.75, 0.9), _cabinet),
    "bench": _Spec("bench", (0.9, 1.4), (0.35, 0.42), (0.42, 0.48), _bench),
}


def _sample_dims(rng: np.random.Generator, spec: _Spec) -> tuple[float, float, float]:
    """Width, depth, height (m) of a piece, each on a 1 cm grid."""
    return tuple(round(float(rng.uniform(*r)), 2) for r in (spec.w, spec.d, spec.h))  # type: ignore[return-value]


def _lift(boxes: list[LBox], dy: float) -> list[LBox]:
    return [(u0, u1, v0, v1, y0 + dy, y1 + dy, c, m) for u0, u1, v0, v1, y0, y1, c, m in boxes]


# --------------------------------------------------------------------------------------------
# Free-floor check
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _FloorGrid:
    """A raster of one room's rectangle (to the wall centre lines): ``walls [Nz, Nx]`` is True on
    the wall half-thickness band except in door openings; ``seeds`` one mask per door opening."""

    x0: float
    z0: float
    cell: float
    walls: np.ndarray
    seeds: tuple[np.ndarray, ...]
    structure: np.ndarray


def _disk(radius_cells: int) -> np.ndarray:
    r = np.arange(-radius_cells, radius_cells + 1)
    return (r[:, None] ** 2 + r[None, :] ** 2) <= radius_cells**2 + 1e-9


def _span(lo: float, hi: float, origin: float, cell: float, n: int) -> slice:
    """Cells ``[a, b)`` of a 1D raster overlapping ``[lo, hi]`` metres."""
    a = int(math.floor((lo - origin) / cell + 1e-6))
    b = int(math.ceil((hi - origin) / cell - 1e-6))
    return slice(max(0, a), min(n, b))


def _floor_grid(
    room: Room, doors: list[Door], wall_thickness_m: float, config: HouseConfig
) -> _FloorGrid:
    c = config.floor_cell_m
    nx = int(round((room.x1 - room.x0) / c))
    nz = int(round((room.z1 - room.z0) / c))
    band = max(1, int(round(0.5 * wall_thickness_m / c)))
    walls = np.zeros((nz, nx), bool)
    walls[:band], walls[-band:], walls[:, :band], walls[:, -band:] = True, True, True, True
    seeds = []
    for door in doors:
        cx, cz = door.center_xz
        seed = np.zeros_like(walls)
        if door.along == "x":
            cols = _span(cx - 0.5 * door.width_m, cx + 0.5 * door.width_m, room.x0, c, nx)
            rows = slice(0, band) if abs(cz - room.z0) < 1e-6 else slice(nz - band, nz)
        else:
            rows = _span(cz - 0.5 * door.width_m, cz + 0.5 * door.width_m, room.z0, c, nz)
            cols = slice(0, band) if abs(cx - room.x0) < 1e-6 else slice(nx - band, nx)
        seed[rows, cols] = True
        walls[rows, cols] = False
        seeds.append(seed)
    radius = int(round(config.agent_clearance_m / c))
    return _FloorGrid(room.x0, room.z0, c, walls, tuple(seeds), _disk(radius))


def _connected(grid: _FloorGrid, footprints: list[tuple[float, float, float, float]]) -> bool:
    """Whether one free-floor component touches every door opening of the room."""
    blocked = grid.walls.copy()
    nz, nx = blocked.shape
    for x0, z0, x1, z1 in footprints:
        blocked[_span(z0, z1, grid.z0, grid.cell, nz), _span(x0, x1, grid.x0, grid.cell, nx)] = True
    free = ~ndimage.binary_dilation(blocked, structure=grid.structure)
    labels, _ = ndimage.label(free)
    common: set[int] | None = None
    for seed in grid.seeds:
        found = set(np.unique(labels[seed & free]).tolist()) - {0}
        common = found if common is None else common & found
        if not common:
            return False
    return True


def is_floor_obstacle(item: Furniture, config: HouseConfig = HouseConfig()) -> bool:
    """Whether a piece blocks walking: 5 cm or taller and not entirely above the agent."""
    return item.height_m >= 0.05 and min(p.lo[1] for p in item.parts) < config.agent_height_m


def free_floor_connected(
    layout: HouseLayout, room_index: int, config: HouseConfig = HouseConfig()
) -> bool:
    """Whether room ``room_index``'s free floor (furniture dilated by ``agent_clearance_m``,
    rasterised at ``floor_cell_m``) joins all of its doors in one component."""
    room = layout.rooms[room_index]
    doors = [d for d in layout.doors if room_index in d.rooms]
    grid = _floor_grid(room, doors, layout.wall_thickness_m, config)
    feet = [f.footprint for f in layout.furniture_in(room_index) if is_floor_obstacle(f, config)]
    return _connected(grid, feet)


# --------------------------------------------------------------------------------------------
# Furniture placement
# --------------------------------------------------------------------------------------------

Rectf = tuple[float, float, float, float]


def _overlap(a: Rectf, b: Rectf, eps: float = 1e-6) -> bool:
    """Positive-area intersection of two ``(x0, z0, x1, z1)`` rectangles."""
    return min(a[2], b[2]) - max(a[0], b[0]) > eps and min(a[3], b[3]) - max(a[1], b[1]) > eps


def _boxes_overlap(a: Box, b: Box, eps: float = 1e-6) -> bool:
    return all(min(a.hi[k], b.hi[k]) - max(a.lo[k], b.lo[k]) > eps for k in range(3))


def furniture_collide(a: Furniture, b: Furniture, config: HouseConfig = HouseConfig()) -> bool:
    """Whether two pieces overlap: part boxes intersecting with positive volume. Rugs only collide
    with rugs (by footprint): other furniture may stand on them."""
    rug_a, rug_b = a.height_m < 0.05, b.height_m < 0.05
    if rug_a != rug_b or not _overlap(a.footprint, b.footprint):
        return False
    return rug_a or any(_boxes_overlap(p, q) for p in a.parts for q in b.parts)


@dataclass
class _RoomState:
    """What furniture placement knows of one room while it fills it (internal, per call)."""

    room: Room
    inner: Rectf
    walls: list[_Frame]
    clear: list[Rectf]
    windows: list[tuple[Rectf, float]]
    grid: _FloorGrid
    items: list[Furniture] = field(default_factory=list)


def _wall_frames(inner: Rectf) -> list[_Frame]:
    """The four inner wall faces as frames: u along the face, v into the room."""
    x0, z0, x1, z1 = inner
    return [
        _Frame(x0, z0, 1.0, 0.0, 0.0, 1.0, x1 - x0),
        _Frame(x1, z1, -1.0, 0.0, 0.0, -1.0, x1 - x0),
        _Frame(x0, z1, 0.0, -1.0, 1.0, 0.0, z1 - z0),
        _Frame(x1, z0, 0.0, 1.0, -1.0, 0.0, z1 - z0),
    ]


def _window_zone(window: Window, room: Room, t2: float) -> Rectf:
    """The strip in front of a window that furniture rising 0.2 m above the sill must leave free."""
    half, depth = 0.5 * window.width_m + 0.05, t2 + 0.4
    cx, cz = window.center_xz
    if window.along == "x":
        s = 1.0 if abs(cz - room.z0) < 1e-6 else -1.0
        return (cx - half, min(cz, cz + s * depth), cx + half, max(cz, cz + s * depth))
    s = 1.0 if abs(cx - room.x0) < 1e-6 else -1.0
    return (min(cx, cx + s * depth), cz - half, max(cx, cx + s * depth), cz + half)


def _room_state(
    room: Room, doors: list[Door], windows: list[Window], t: float, config: HouseConfig
) -> _RoomState:
    t2 = 0.5 * t
    inner = (room.x0 + t2, room.z0 + t2, room.x1 - t2, room.z1 - t2)
    return _RoomState(
        room=room,
        inner=inner,
        walls=_wall_frames(inner),
        clear=[door_clear_zone(d, config) for d in doors],
        windows=[(_window_zone(w, room, t2), w.sill_m) for w in windows],
        grid=_floor_grid(room, doors, t, config),
    )


def _fits(state: _RoomState, item: Furniture) -> bool:
    """Inside the room, out of door and window zones, and clear of every placed piece."""
    x0, z0, x1, z1 = item.footprint
    ix0, iz0, ix1, iz1 = state.inner
    if x0 < ix0 - 1e-6 or z0 < iz0 - 1e-6 or x1 > ix1 + 1e-6 or z1 > iz1 + 1e-6:
        return False
    if item.height_m >= 0.05:
        if any(_overlap(item.footprint, zone) for zone in state.clear):
            return False
        if any(
            _overlap(item.footprint, zone) and item.height_m > sill + 0.2
            for zone, sill in state.windows
        ):
            return False
    return not any(furniture_collide(item, other) for other in state.items)


def _try_add(state: _RoomState, item: Furniture, config: HouseConfig) -> bool:
    """Place ``item`` if it fits and the room's doors stay connected; report whether it did."""
    if not _fits(state, item):
        return False
    if is_floor_obstacle(item, config):
        feet = [f.footprint for f in state.items + [item] if is_floor_obstacle(f, config)]
        if not _connected(state.grid, feet):
            return False
    state.items.append(item)
    return True


def _add_group(
    state: _RoomState, required: list[Furniture], optional: list[Furniture], config: HouseConfig
) -> bool:
    """All of ``required`` or nothing; then whichever of ``optional`` fit."""
    added = 0
    for item in required:
        if not _try_add(state, item, config):
            del state.items[len(state.items) - added :]
            return False
        added += 1
    for item in optional:
        _try_add(state, item, config)
    return True


def _realise(state: _RoomState, spec: _Spec, frame: _Frame, boxes: list[LBox]) -> Furniture:
    """A piece of class ``spec.cls`` from local boxes in ``frame``."""
    parts = tuple(frame.box(b) for b in boxes)
    footprint = (
        min(p.lo[0] for p in parts),
        min(p.lo[2] for p in parts),
        max(p.hi[0] for p in parts),
        max(p.hi[2] for p in parts),
    )
    return Furniture(
        class_id(spec.cls), state.room.index, footprint, max(p.hi[1] for p in parts), parts
    )


def _piece(
    state: _RoomState, pal: _Palette, name: str, frame: _Frame, dims, lift: float = 0.0
) -> Furniture:
    spec = _SPECS[name]
    return _realise(state, spec, frame, _lift(spec.build(pal, *dims), lift))


def _pick_wall(rng: np.random.Generator, state: _RoomState, min_length: float) -> _Frame | None:
    walls = [w for w in state.walls if w.length >= min_length]
    if not walls:
        return None
    lengths = np.array([w.length for w in walls])
    return walls[int(rng.choice(len(walls), p=lengths / lengths.sum()))]


def _turned(frame: _Frame, du: float, dv: float, quarter: int) -> _Frame:
    """The frame moved to local (du, dv) and turned by ``quarter`` x 90 degrees."""
    o = frame.shifted(du, dv)
    u, v = (frame.ux, frame.uz), (frame.vx, frame.vz)
    axes = [(u, v), ((-v[0], -v[1]), u), ((-u[0], -u[1]), (-v[0], -v[1])), (v, (-u[0], -u[1]))][
        quarter % 4
    ]
    return _Frame(o.ox, o.oz, axes[0][0], axes[0][1], axes[1][0], axes[1][1])


Proposal = tuple[list[Furniture], list[Furniture]] | None
Proposer = Callable[[np.random.Generator, _Palette, _RoomState], Proposal]


def _against_wall(name: str, corner: bool = False) -> Proposer:
    """A piece with its back to a random wall (at a wall end when ``corner``)."""

    def propose(rng: np.random.Generator, pal: _Palette, state: _RoomState) -> Proposal:
        dims = _sample_dims(rng, _SPECS[name])
        wall = _pick_wall(rng, state, dims[0])
        if wall is None:
            return None
        if corner:
            u = 0.0 if rng.random() < 0.5 else wall.length - dims[0]
        else:
            u = round(float(rng.uniform(0.0, wall.length - dims[0])), 2)
        return [_piece(state, pal, name, wall.shifted(u, 0.01), dims)], []

    return propose


def _on_floor(name: str) -> Proposer:
    """A free-standing piece at a random spot and orientation (rugs, mats)."""

    def propose(rng: np.random.Generator, pal: _Palette, state: _RoomState) -> Proposal:
        w, d, h = _sample_dims(rng, _SPECS[name])
        x0, z0, x1, z1 = state.inner
        quarter = int(rng.integers(2))
        half_x, half_z = (0.5 * w, 0.5 * d) if quarter == 0 else (0.5 * d, 0.5 * w)
        if x1 - x0 < 2 * half_x or z1 - z0 < 2 * half_z:
            return None
        cx, cz = rng.uniform(x0 + half_x, x1 - half_x), rng.uniform(z0 + half_z, z1 - half_z)
        frame = _turned(_Frame(cx, cz, 1.0, 0.0, 0.0, 1.0), 0.0, 0.0, quarter).shifted(
            -0.5 * w, -0.5 * d
        )
        return [_piece(state, pal, name, frame, (w, d, h))], []

    return propose


def _picture(rng: np.random.Generator, pal: _Palette, state: _RoomState) -> Proposal:
    dims = _sample_dims(rng, _SPECS["picture"])
    wall = _pick_wall(rng, state, dims[0] + 0.2)
    if wall is None:
        return None
    u = float(rng.uniform(0.1, wall.length - dims[0] - 0.1))
    lift = float(rng.uniform(1.35, 1.65)) - 0.5 * dims[2]
    return [_piece(state, pal, "picture", wall.shifted(u, 0.0), dims, lift)], []


def _bed_group(rng: np.random.Generator, pal: _Palette, state: _RoomState) -> Proposal:
    """Bed with its headboard to a wall; nightstands, a table lamp and a picture optional."""
    x0, z0, x1, z1 = state.inner
    roomy = min(x1 - x0, z1 - z0) >= 3.2 and rng.random() < 0.8
    name = "double bed" if roomy else "single bed"
    dims = _sample_dims(rng, _SPECS[name])
    w, h = dims[0], dims[2]
    wall = _pick_wall(rng, state, w)
    if wall is None:
        return None
    u = round(float(rng.uniform(0.0, wall.length - w)), 2)
    bed = _piece(state, pal, name, wall.shifted(u, 0.01), dims)
    optional = []
    lamp_side = int(rng.integers(2))
    for side, nu in enumerate((u - 0.5, u + w + 0.05)):
        ns = _sample_dims(rng, _SPECS["nightstand"])
        optional.append(_piece(state, pal, "nightstand", wall.shifted(nu, 0.01), ns))
        if side == lamp_side and rng.random() < 0.7:
            lamp = _sample_dims(rng, _SPECS["table lamp"])
            frame = wall.shifted(nu + 0.5 * (ns[0] - lamp[0]), 0.01 + 0.5 * (ns[1] - lamp[1]))
            optional.append(_piece(state, pal, "table lamp", frame, lamp, lift=ns[2]))
    if rng.random() < 0.5:
        pic = _sample_dims(rng, _SPECS["picture"])
        optional.append(
            _piece(
                state, pal, "picture", wall.shifted(u + 0.5 * (w - pic[0]), 0.0), pic, lift=h + 0.25
            )
        )
    return [bed], optional


def _sofa_group(rng: np.random.Generator, pal: _Palette, state: _RoomState) -> Proposal:
    """Sofa to a wall; a coffee table in front and a rug under it optional."""
    sofa = _sample_dims(rng, _SPECS["sofa"])
    wall = _pick_wall(rng, state, sofa[0])
    if wall is None:
        return None
    u = round(float(rng.uniform(0.0, wall.length - sofa[0])), 2)
    table = _sample_dims(rng, _SPECS["coffee table"])
    tu, tv = u + 0.5 * (sofa[0] - table[0]), 0.01 + sofa[1] + 0.4
    rug_w, rug_d = min(sofa[0] + 0.6, 3.0), table[1] + 1.1
    optional = [
        _piece(state, pal, "coffee table", wall.shifted(tu, tv), table),
        _piece(
            state,
            pal,
            "rug",
            wall.shifted(u + 0.5 * (sofa[0] - rug_w), tv + 0.5 * table[1] - 0.5 * rug_d),
            (rug_w, rug_d, 0.01),
        ),
    ]
    return [_piece(state, pal, "sofa", wall.shifted(u, 0.01), sofa)], optional


def _tv_group(rng: np.random.Generator, pal: _Palette, state: _RoomState) -> Proposal:
    """A tv standing on a low cabinet against a wall."""
    stand = _sample_dims(rng, _SPECS["tv stand"])
    wall = _pick_wall(rng, state, stand[0])
    if wall is None:
        return None
    u = round(float(rng.uniform(0.0, wall.length - stand[0])), 2)
    tv = _sample_dims(rng, _SPECS["tv"])
    tv = (min(tv[0], stand[0] - 0.1), tv[1], tv[2])
    screen = wall.shifted(u + 0.5 * (stand[0] - tv[0]), 0.1)
    return [
        _piece(state, pal, "tv stand", wall.shifted(u, 0.01), stand),
        _piece(state, pal, "tv", screen, tv, lift=stand[2]),
    ], []


def _chairs_around(
    state: _RoomState, pal: _Palette, table: _Frame, tw: float, td: float, ends: bool, rng
) -> list[Furniture]:
    """Chairs facing a table that occupies ``[0, tw] x [0, td]`` of frame ``table``."""
    chair = _sample_dims(rng, _SPECS["chair"])
    cw, cd = chair[0], chair[1]
    out = []
    n = max(1, int(tw // 0.6))
    for k in range(n):
        uc = (k + 0.5) * tw / n
        out.append(_piece(state, pal, "chair", _turned(table, uc - 0.5 * cw, -0.05 - cd, 0), chair))
        out.append(
            _piece(state, pal, "chair", _turned(table, uc + 0.5 * cw, td + 0.05 + cd, 2), chair)
        )
    if ends:
        vc = 0.5 * td
        out.append(_piece(state, pal, "chair", _turned(table, -0.05 - cd, vc + 0.5 * cw, 1), chair))
        out.append(
            _piece(state, pal, "chair", _turned(table, tw + 0.05 + cd, vc - 0.5 * cw, 3), chair)
        )
    return out


def _dining_group(name: str) -> Proposer:
    """A table at a random spot with chairs around it (chairs optional)."""

    def propose(rng: np.random.Generator, pal: _Palette, state: _RoomState) -> Proposal:
        w, d, h = _sample_dims(rng, _SPECS[name])
        x0, z0, x1, z1 = state.inner
        quarter = int(rng.integers(2))
        reach = 0.6
        half_x, half_z = (
            (0.5 * w + reach, 0.5 * d + reach)
            if quarter == 0
            else (0.5 * d + reach, 0.5 * w + reach)
        )
        if x1 - x0 < 2 * half_x or z1 - z0 < 2 * half_z:
            return None
        cx, cz = rng.uniform(x0 + half_x, x1 - half_x), rng.uniform(z0 + half_z, z1 - half_z)
        table = _turned(_Frame(cx, cz, 1.0, 0.0, 0.0, 1.0), 0.0, 0.0, quarter).shifted(
            -0.5 * w, -0.5 * d
        )
        chairs = _chairs_around(state, pal, table, w, d, bool(rng.random() < 0.5) and w >= 1.4, rng)
        return [_piece(state, pal, name, table, (w, d, h))], chairs

    return propose


def _desk_group(rng: np.random.Generator, pal: _Palette, state: _RoomState) -> Proposal:
    """A desk against a wall with a chair in front of it (the chair optional)."""
    desk = _sample_dims(rng, _SPECS["desk"])
    wall = _pick_wall(rng, state, desk[0])
    if wall is None:
        return None
    u = round(float(rng.uniform(0.0, wall.length - desk[0])), 2)
    chair = _sample_dims(rng, _SPECS["chair"])
    frame = _turned(wall, u + 0.5 * (desk[0] + chair[0]), 0.01 + desk[1] + 0.1 + chair[1], 2)
    return [_piece(state, pal, "desk", wall.shifted(u, 0.01), desk)], [
        _piece(state, pal, "chair", frame, chair)
    ]


_KITCHEN_RUN = ("fridge", "counter", "sink", "counter", "stove", "kitchen cabinet")


def _kitchen_run(rng: np.random.Generator, pal: _Palette, state: _RoomState) -> Proposal:
    """A row of kitchen units side by side along one wall (at least three of them)."""
    names = list(_KITCHEN_RUN if rng.random() < 0.5 else reversed(_KITCHEN_RUN))
    dims = [_sample_dims(rng, _SPECS[n]) for n in names]
    wall = _pick_wall(rng, state, 2.0)
    if wall is None:
        return None
    widths = np.cumsum([dm[0] for dm in dims])
    keep = int(np.searchsorted(widths, wall.length, side="right"))
    if keep < 3:
        return None
    u = round(float(rng.uniform(0.0, wall.length - widths[keep - 1])), 2)
    items = []
    for name, dm in zip(names[:keep], dims[:keep], strict=True):
        items.append(_piece(state, pal, name, wall.shifted(u, 0.01), dm))
        u += dm[0]
    return items, []


@dataclass(frozen=True)
class _Entry:
    """One line of a room recipe: how to propose it, its chance, how many, the classes it brings
    (for the docs) and a class whose presence in the room skips it (``unless``)."""

    propose: Proposer
    probability: float
    count: tuple[int, int]
    classes: tuple[str, ...]
    unless: str = ""


def _e(
    propose: Proposer, p: float, classes: str, count: tuple[int, int] = (1, 1), unless: str = ""
) -> _Entry:
    return _Entry(propose, p, count, tuple(classes.split(",")), unless)


_PLANT, _LAMP = _against_wall("plant", corner=True), _against_wall("lamp", corner=True)
_RECIPES: dict[int, tuple[_Entry, ...]] = {
    LIVING: (
        _e(_sofa_group, 1.0, "sofa,coffee table,rug"),
        _e(_tv_group, 0.9, "tv,cabinet"),
        _e(_against_wall("armchair"), 0.7, "armchair", (1, 2)),
        _e(_against_wall("shelf"), 0.6, "shelf"),
        _e(_PLANT, 0.7, "plant", (1, 2)),
        _e(_LAMP, 0.6, "lamp"),
        _e(_picture, 0.9, "picture", (1, 2)),
    ),
    KITCHEN: (
        _e(_kitchen_run, 1.0, "fridge,counter,sink,stove,cabinet"),
        _e(_against_wall("fridge"), 1.0, "fridge", unless="fridge"),
        _e(_against_wall("stove"), 1.0, "stove", unless="stove"),
        _e(_against_wall("sink"), 1.0, "sink", unless="sink"),
        _e(_against_wall("counter"), 0.5, "counter"),
        _e(_dining_group("small table"), 0.3, "dining table,chair"),
        _e(_PLANT, 0.3, "plant"),
        _e(_picture, 0.4, "picture"),
    ),
    DINING: (
        _e(_dining_group("dining table"), 1.0, "dining table,chair"),
        _e(_against_wall("cabinet"), 0.6, "cabinet"),
        _e(_PLANT, 0.6, "plant", (1, 2)),
        _e(_LAMP, 0.4, "lamp"),
        _e(_picture, 0.9, "picture", (1, 2)),
        _e(_against_wall("shelf"), 0.2, "shelf"),
    ),
    BEDROOM: (
        _e(_bed_group, 1.0, "bed,nightstand,lamp,picture"),
        _e(_against_wall("wardrobe"), 0.8, "wardrobe"),
        _e(_against_wall("dresser"), 0.5, "dresser"),
        _e(_desk_group, 0.25, "desk,chair"),
        _e(_against_wall("armchair"), 0.2, "armchair"),
        _e(_PLANT, 0.3, "plant"),
        _e(_on_floor("rug"), 0.3, "rug"),
        _e(_picture, 0.4, "picture"),
    ),
    BATHROOM: (
        _e(_against_wall("toilet"), 1.0, "toilet"),
        _e(_against_wall("vanity"), 1.0, "sink"),
        _e(_against_wall("bathtub", corner=True), 0.5, "bathtub"),
        _e(_against_wall("shower", corner=True), 1.0, "shower", unless="bathtub"),
        _e(_against_wall("hall cabinet"), 0.3, "cabinet"),
        _e(_PLANT, 0.2, "plant"),
    ),
    HALLWAY: (
        _e(_picture, 1.0, "picture", (1, 3)),
        _e(_against_wall("hall cabinet"), 0.4, "cabinet"),
        _e(_PLANT, 0.5, "plant"),
        _e(_LAMP, 0.3, "lamp"),
        _e(_against_wall("hall shelf"), 0.3, "shelf"),
        _e(_against_wall("bench"), 0.3, "bench"),
        _e(_on_floor("runner"), 0.4, "rug"),
    ),
    OFFICE: (
        _e(_desk_group, 1.0, "desk,chair"),
        _e(_against_wall("shelf"), 0.9, "shelf", (1, 2)),
        _e(_against_wall("cabinet"), 0.4, "cabinet"),
        _e(_against_wall("armchair"), 0.3, "armchair"),
        _e(_PLANT, 0.5, "plant"),
        _e(_LAMP, 0.5, "lamp"),
        _e(_picture, 0.6, "picture"),
    ),
    LAUNDRY: (
        _e(_against_wall("washer"), 1.0, "washer", (1, 2)),
        _e(_against_wall("sink"), 0.6, "sink"),
        _e(_against_wall("kitchen cabinet"), 0.6, "cabinet"),
        _e(_against_wall("hall shelf"), 0.5, "shelf"),
    ),
    ENTRYWAY: (
        _e(_against_wall("bench"), 0.8, "bench"),
        _e(_against_wall("hall cabinet"), 0.7, "cabinet"),
        _e(_on_floor("doormat"), 0.6, "rug"),
        _e(_PLANT, 0.6, "plant"),
        _e(_picture, 0.7, "picture"),
        _e(_LAMP, 0.3, "lamp"),
        _e(_against_wall("hall shelf"), 0.2, "shelf"),
    ),
    CLOSET: (
        _e(_against_wall("shelf"), 1.0, "shelf", (1, 3)),
        _e(_against_wall("wardrobe"), 0.5, "wardrobe"),
        _e(_against_wall("dresser"), 0.4, "dresser"),
    ),
}


def _furnish_room(
    rng: np.random.Generator, pal: _Palette, state: _RoomState, config: HouseConfig
) -> None:
    """Fill one room from its type's recipe (see the module docstring for the rules)."""
    for entry in _RECIPES[state.room.type_id]:
        p = (
            entry.probability
            if entry.probability >= 1.0
            else min(1.0, entry.probability * config.furniture_density)
        )
        if rng.random() >= p or (entry.unless and any(f.name == entry.unless for f in state.items)):
            continue
        tries = config.furniture_tries * (4 if entry.probability >= 1.0 else 1)
        for _ in range(int(rng.integers(entry.count[0], entry.count[1] + 1))):
            for _ in range(tries):
                proposal = entry.propose(rng, pal, state)
                if proposal is not None and _add_group(state, *proposal, config):
                    break


_KEY_CLASSES: dict[int, frozenset[str]] = {
    LIVING: frozenset({"sofa"}),
    KITCHEN: frozenset({"fridge", "stove", "sink"}),
    DINING: frozenset({"dining table"}),
    BEDROOM: frozenset({"bed"}),
    BATHROOM: frozenset({"toilet", "sink"}),
    OFFICE: frozenset({"desk"}),
    LAUNDRY: frozenset({"washer"}),
}
"""The landmarks every room of a type must show (instructions rely on them)."""


def _furnished_room(
    rng: np.random.Generator,
    pal: _Palette,
    make_state: Callable[[], _RoomState],
    config: HouseConfig,
) -> list[Furniture]:
    """A room's furniture; refilled from scratch (up to ``refurnish_tries`` times) while one of
    its type's key landmarks is missing, keeping the fill with the most of them."""
    best: tuple[int, list[Furniture]] | None = None
    for _ in range(config.refurnish_tries):
        state = make_state()
        _furnish_room(rng, pal, state, config)
        keys = _KEY_CLASSES.get(state.room.type_id, frozenset())
        found = len(keys & {f.name for f in state.items})
        if best is None or found > best[0]:
            best = (found, state.items)
        if found == len(keys):
            break
    assert best is not None
    return best[1]


def _furnish(
    rng: np.random.Generator,
    rooms: tuple[Room, ...],
    doors: tuple[Door, ...],
    windows: tuple[Window, ...],
    config: HouseConfig,
) -> tuple[Furniture, ...]:
    pal = _Palette(rng, config.color_jitter)
    out: list[Furniture] = []
    for room in rooms:
        room_doors = [d for d in doors if room.index in d.rooms]
        room_windows = [w for w in windows if w.room == room.index]
        out.extend(
            _furnished_room(
                rng,
                pal,
                lambda r=room, d=room_doors, w=room_windows: _room_state(
                    r, d, w, config.wall_thickness_m, config
                ),
                config,
            )
        )
    return tuple(out)


# --------------------------------------------------------------------------------------------
# Public entry points
# --------------------------------------------------------------------------------------------


def _normalised(rects: list[Rect]) -> list[Rect]:
    """The rectangles shifted so the house's bounding box starts at (0, 0)."""
    x0 = min(r[0] for r in rects)
    z0 = min(r[1] for r in rects)
    return [(r[0] - x0, r[1] - z0, r[2] - x0, r[3] - z0) for r in rects]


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


def house_statistics(layout: HouseLayout) -> dict:
    """Counts for the docs: rooms, room types, doors, windows, rooms with >= 2 doors, furniture
    per class, floor area (m^2, sum of rooms) and bounding box (m)."""
    doors_per_room = [sum(r.index in d.rooms for d in layout.doors) for r in layout.rooms]
    per_class: dict[str, int] = {}
    for f in layout.furniture:
        per_class[f.name] = per_class.get(f.name, 0) + 1
    types: dict[str, int] = {}
    for r in layout.rooms:
        types[r.name] = types.get(r.name, 0) + 1
    x0, z0, x1, z1 = layout.bounds_xz
    return {
        "rooms": len(layout.rooms),
        "room_types": types,
        "doors": len(layout.doors),
        "windows": len(layout.windows),
        "rooms_with_2plus_doors": sum(n >= 2 for n in doors_per_room),
        "furniture": len(layout.furniture),
        "furniture_per_class": dict(sorted(per_class.items())),
        "floor_area_m2": round(sum((r.x1 - r.x0) * (r.z1 - r.z0) for r in layout.rooms), 2),
        "bounds_m": (round(x1 - x0, 2), round(z1 - z0, 2)),
    }


def _recipe_classes(type_id: int) -> list[str]:
    seen: list[str] = []
    for entry in _RECIPES[type_id]:
        seen.extend(c for c in entry.classes if c not in seen)
    return seen


def room_type_table_markdown(config: HouseConfig = HouseConfig()) -> str:
    """A markdown table of room types: id, name, floor, side range and furniture classes."""
    rows = ["| id | room type | floor | sides (m) | furniture |", "|---|---|---|---|---|"]
    for rt in ROOM_TYPES:
        if rt.id == HALLWAY:
            lo, hi = config.hallway_width_range_m
            sides = f"{lo:g}–{hi:g} wide, {config.hallway_length_range_m[0]:g}–{config.hallway_length_range_m[1]:g} long"
        else:
            sides = f"{rt.min_side_m:g}–{rt.max_side_m:g}"
        furniture = ", ".join(_recipe_classes(rt.id))
        rows.append(f"| {rt.id} | {rt.name} | {rt.floor.name.lower()} | {sides} | {furniture} |")
    return "\n".join(rows)


def semantic_class_table_markdown() -> str:
    """A markdown table of semantic classes: id, name, landmark flag, map colour and rooms."""
    rows = ["| id | class | landmark | map colour | rooms |", "|---|---|---|---|---|"]
    for c in SEMANTIC_CLASSES:
        rooms = [rt.name for rt in ROOM_TYPES if c.name in _recipe_classes(rt.id)]
        where = ", ".join(rooms) if rooms else ("every room" if 1 <= c.id <= 3 else "—")
        if c.id in (4, 5):
            where = "door openings" if c.id == 4 else "exterior walls"
        colour = "#{:02x}{:02x}{:02x}".format(*c.color)
        rows.append(
            f"| {c.id} | {c.name} | {'yes' if c.landmark else 'no'} | `{colour}` | {where} |"
        )
    return "\n".join(rows)


__all__ = [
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
