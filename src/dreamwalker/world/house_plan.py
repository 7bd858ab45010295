"""The room programme and the floor plan of a procedural house (integer rectangles on the 5 cm
``UNIT_M`` grid), drawn from the house's seeded generator.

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

The parent links form the spanning tree of doors; ``_MAX_DOORS`` and ``_extra_door_allowed`` (which
room types may share a loop door) live here with the rest of the programme rules.
"""

from __future__ import annotations

import math

import numpy as np

from .house_config import (
    BATHROOM,
    BEDROOM,
    CLOSET,
    DINING,
    ENTRYWAY,
    HALLWAY,
    KITCHEN,
    LAUNDRY,
    LIVING,
    OFFICE,
    HouseConfig,
    _units,
)
from .semantics import ROOM_TYPES

# --------------------------------------------------------------------------------------------
# Programme
# --------------------------------------------------------------------------------------------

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
    side = int(rng.integers(4))
    if side < 2:  # west / east: share a wall running along z
        return _attach_beside(rng, parent, (w, d), overlap, rects, east=side == 1)
    # north / south: the same with x and z swapped
    swapped = _attach_beside(
        rng, _swap_xz(parent), (d, w), overlap, [_swap_xz(r) for r in rects], east=side == 3
    )
    return None if swapped is None else _swap_xz(swapped)


def _attach_beside(
    rng: np.random.Generator,
    parent: Rect,
    size: tuple[int, int],
    overlap: int,
    rects: list[Rect],
    east: bool,
) -> Rect | None:
    """A rectangle of ``size`` west (or ``east``) of ``parent``, sharing >= ``overlap`` units of
    its wall along z, at an offset drawn by ``_offset`` against the other rooms' z edges."""
    w, d = size
    px0, pz0, px1, pz1 = parent
    edges = sorted({r[1] for r in rects} | {r[3] for r in rects})
    z0 = _offset(rng, pz0 - d + overlap, pz1 - overlap, d, edges)
    if z0 is None:
        return None
    x0 = px1 if east else px0 - w
    return (x0, z0, x0 + w, z0 + d)


def _swap_xz(rect: Rect) -> Rect:
    """``rect`` mirrored across the x = z diagonal."""
    x0, z0, x1, z1 = rect
    return (z0, x0, z1, x1)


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


def _normalised(rects: list[Rect]) -> list[Rect]:
    """The rectangles shifted so the house's bounding box starts at (0, 0)."""
    x0 = min(r[0] for r in rects)
    z0 = min(r[1] for r in rects)
    return [(r[0] - x0, r[1] - z0, r[2] - x0, r[3] - z0) for r in rects]
