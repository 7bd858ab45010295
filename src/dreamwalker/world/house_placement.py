"""The rules a piece of furniture must satisfy to be placed in a room, and the per-room state
that checks them while the room is filled (``house_furniture.py`` proposes the pieces).

A piece is kept only if it stays inside the room, overlaps nothing, keeps out of every door's clear
zone (``door_clear_depth_m`` deep on both sides, ``door_clear_extra_m`` wider than the door each
side), does not cover a window and keeps the room's free floor connected between its doors
(footprints rasterised at ``floor_cell_m`` and dilated by ``agent_clearance_m``).

Rugs are floor coverings ``rug_height_m`` (1 cm) thick: they may lie under other furniture and
walkable space and are not obstacles (navigation ignores anything thinner than 5 cm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from .house_config import HouseConfig
from .house_parts import _Frame
from .layout import Box, Door, Furniture, HouseLayout, Room, Window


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
# Collisions and the room being filled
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
