"""A ``HouseLayout`` as a closed triangle mesh with per-face semantics, colours and materials.

Every room is drawn as its own inside-out box: a floor (normal +y) and a ceiling (normal -y) over
the whole room rectangle, out to the wall centre lines, and four inner wall faces half a wall
thickness in from its border, each facing into the room and painted in the room's colour (so a
wall between two rooms has two differently painted sides). Wall faces run out to the border lines
so that they overlap at corners instead of meeting on an edge (no cracks for rays to slip through).

Door openings are holes in both rooms' wall faces up to the door height, lined through the wall's
thickness by two jambs and a soffit (the lintel's underside), with a thin casing on each side;
all of it is ``DOOR_FRAME``. The casing sits on the wall around the opening and does not narrow it.
Window holes are lined the same way (sill, top and sides, ``WINDOW``) and closed by a sky-blue pane
on the wall's centre line, half a wall thickness behind the inner face. Furniture is drawn from
its ``Box`` parts (six faces each, outward normals, semantic = the piece's class).

The house is closed: a ray from any point inside a room meets a face.
"""

from __future__ import annotations

import numpy as np

from .layout import Box, Door, HouseLayout, Room, Window
from .mesh import SceneMesh
from .semantics import CEILING, DOOR_FRAME, FLOOR, FLOOR_MATERIAL, WALL, WINDOW, FloorKind, Material

Color = tuple[int, int, int]

_FLOOR_COLORS: dict[FloorKind, tuple[Color, ...]] = {
    FloorKind.WOOD: ((150, 108, 70), (176, 134, 88), (122, 86, 56), (196, 160, 118)),
    FloorKind.TILE: ((206, 206, 200), (182, 188, 192), (222, 214, 198), (150, 150, 146)),
    FloorKind.CARPET: ((140, 128, 116), (112, 120, 132), (152, 142, 160), (170, 160, 140)),
}
_CEILING_COLOR: Color = (238, 238, 234)
_FRAME_COLORS: tuple[Color, ...] = ((236, 234, 228), (120, 84, 54), (160, 120, 80), (70, 66, 62))
_PANE_COLOR: Color = (168, 208, 238)
_WINDOW_FRAME_COLOR: Color = (242, 242, 240)
_CASING_WIDTH_M = 0.06
_CASING_DEPTH_M = 0.015


class _Builder:
    """Collects axis-aligned rectangles (two triangles each) and boxes into mesh arrays."""

    def __init__(self) -> None:
        self.corners: list[np.ndarray] = []
        self.semantic: list[int] = []
        self.color: list[Color] = []
        self.material: list[int] = []

    def rect(
        self,
        axis: int,
        sign: int,
        coord: float,
        a: tuple[float, float],
        b: tuple[float, float],
        semantic: int,
        color: Color,
        material: Material,
    ) -> None:
        """A rectangle in the plane ``p[axis] = coord`` with normal ``sign * e_axis``.

        ``a`` and ``b`` are its ranges (metres) along axes ``(axis + 1) % 3`` and
        ``(axis + 2) % 3``, a right-handed pair with the normal axis, so the corners below are
        counter-clockwise seen from the side the normal points to.
        """
        if a[1] - a[0] <= 1e-9 or b[1] - b[0] <= 1e-9:
            return
        ia, ib = (axis + 1) % 3, (axis + 2) % 3
        quad = np.zeros((4, 3))
        quad[:, axis] = coord
        quad[:, ia] = (a[0], a[1], a[1], a[0])
        quad[:, ib] = (b[0], b[0], b[1], b[1])
        self.corners.append(quad if sign > 0 else quad[::-1])
        self.semantic.append(semantic)
        self.color.append(color)
        self.material.append(int(material))

    def box(self, lo, hi, semantic: int, color: Color, material: Material) -> None:
        """An axis-aligned box ``lo``-``hi`` (x, y, z metres) with outward-facing sides."""
        for axis in range(3):
            ia, ib = (axis + 1) % 3, (axis + 2) % 3
            a, b = (lo[ia], hi[ia]), (lo[ib], hi[ib])
            self.rect(axis, -1, lo[axis], a, b, semantic, color, material)
            self.rect(axis, +1, hi[axis], a, b, semantic, color, material)

    def part(self, part: Box, semantic: int) -> None:
        self.box(part.lo, part.hi, semantic, part.color, part.material)

    def mesh(self, name: str) -> SceneMesh:
        n = len(self.corners)
        vertices = np.concatenate(self.corners).astype(np.float64) if n else np.zeros((0, 3))
        base = 4 * np.arange(n, dtype=np.int32)[:, None]
        faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]], axis=1).reshape(-1, 3)
        return SceneMesh(
            vertices=vertices,
            faces=faces.astype(np.int32),
            face_semantic=np.repeat(np.asarray(self.semantic, np.int16), 2),
            face_color=np.repeat(np.asarray(self.color, np.uint8).reshape(-1, 3), 2, axis=0),
            face_material=np.repeat(np.asarray(self.material, np.uint8), 2),
            name=name,
        )


def _choose(rng: np.random.Generator, options: tuple[Color, ...], sigma: float) -> Color:
    c = np.asarray(options[int(rng.integers(len(options)))], float) + rng.normal(0.0, sigma, 3)
    c = np.clip(c, 0, 255)
    return (int(c[0]), int(c[1]), int(c[2]))


def _wall_face(
    builder: _Builder,
    axis: int,
    sign: int,
    coord: float,
    span: tuple[float, float],
    height: float,
    holes: list[tuple[float, float, float, float]],
    color: Color,
) -> None:
    """A vertical wall face with rectangular holes ``(u0, u1, y0, y1)`` (u along the wall).

    ``axis`` (0 = x, 2 = z) is the face's normal axis; u runs along the other horizontal axis.
    The face is cut into columns at the hole edges.
    """

    def piece(u: tuple[float, float], y: tuple[float, float]) -> None:
        a, b = (y, u) if axis == 0 else (u, y)
        builder.rect(axis, sign, coord, a, b, WALL, color, Material.PAINT)

    cursor = span[0]
    for u0, u1, y0, y1 in sorted(holes):
        piece((cursor, u0), (0.0, height))
        piece((u0, u1), (0.0, y0))
        piece((u0, u1), (y1, height))
        cursor = u1
    piece((cursor, span[1]), (0.0, height))


def _on_edge(center_xz: tuple[float, float], along: str, edge_along: str, line: float) -> bool:
    """Whether an opening centred at ``center_xz`` lies on the room edge ``(edge_along, line)``."""
    coord = center_xz[1] if along == "x" else center_xz[0]
    return along == edge_along and abs(coord - line) < 1e-6


def _room_walls(builder: _Builder, layout: HouseLayout, room: Room) -> None:
    """The four inner wall faces of one room, with holes for its doors and windows."""
    t2 = 0.5 * layout.wall_thickness_m
    height = layout.wall_height_m
    doors = [d for d in layout.doors if room.index in d.rooms]
    windows = [w for w in layout.windows if w.room == room.index]
    edges = [
        ("x", room.z0, 2, +1, room.z0 + t2, (room.x0, room.x1)),
        ("x", room.z1, 2, -1, room.z1 - t2, (room.x0, room.x1)),
        ("z", room.x0, 0, +1, room.x0 + t2, (room.z0, room.z1)),
        ("z", room.x1, 0, -1, room.x1 - t2, (room.z0, room.z1)),
    ]
    for along, line, axis, sign, coord, span in edges:
        holes = []
        for d in doors:
            if _on_edge(d.center_xz, d.along, along, line):
                u = d.center_xz[0] if along == "x" else d.center_xz[1]
                holes.append((u - 0.5 * d.width_m, u + 0.5 * d.width_m, 0.0, d.height_m))
        for w in windows:
            if _on_edge(w.center_xz, w.along, along, line):
                u = w.center_xz[0] if along == "x" else w.center_xz[1]
                holes.append((u - 0.5 * w.width_m, u + 0.5 * w.width_m, w.sill_m, w.top_m))
        _wall_face(builder, axis, sign, coord, span, height, holes, room.wall_color)


def _opening_frame(
    builder: _Builder,
    along: str,
    center_xz,
    width: float,
    y: tuple[float, float],
    depth: tuple[float, float],
    semantic: int,
    color: Color,
) -> None:
    """Lining of a wall opening: two jambs, the top (and a sill when ``y[0] > 0``).

    The opening spans ``width`` along the wall and heights ``y``; ``depth`` is the range across
    the wall (metres, on the wall's normal axis). Faces look into the opening.
    """
    normal_axis = 2 if along == "x" else 0
    u_axis = 0 if along == "x" else 2
    u = center_xz[0] if along == "x" else center_xz[1]
    u0, u1 = u - 0.5 * width, u + 0.5 * width
    jamb = (y, depth) if u_axis == 0 else (depth, y)  # ranges along (u_axis+1)%3, (u_axis+2)%3
    builder.rect(u_axis, +1, u0, *jamb, semantic, color, Material.PLAIN)
    builder.rect(u_axis, -1, u1, *jamb, semantic, color, Material.PLAIN)
    flat = (depth, (u0, u1)) if normal_axis == 2 else ((u0, u1), depth)  # ranges along z, x
    builder.rect(1, -1, y[1], *flat, semantic, color, Material.PLAIN)
    if y[0] > 0.0:
        builder.rect(1, +1, y[0], *flat, semantic, color, Material.PLAIN)


def _door(builder: _Builder, door: Door, t2: float, color: Color) -> None:
    """Jambs and soffit through the wall, and a casing on both wall faces."""
    cx, cz = door.center_xz
    line = cz if door.along == "x" else cx
    _opening_frame(
        builder,
        door.along,
        door.center_xz,
        door.width_m,
        (0.0, door.height_m),
        (line - t2, line + t2),
        DOOR_FRAME,
        color,
    )
    u = cx if door.along == "x" else cz
    u0, u1 = u - 0.5 * door.width_m, u + 0.5 * door.width_m
    top = door.height_m + _CASING_WIDTH_M
    for s in (-1.0, 1.0):
        face = line + s * t2
        across = (min(face, face + s * _CASING_DEPTH_M), max(face, face + s * _CASING_DEPTH_M))
        for a, b, y0 in (
            (u0 - _CASING_WIDTH_M, u0, 0.0),
            (u1, u1 + _CASING_WIDTH_M, 0.0),
            (u0, u1, door.height_m),
        ):
            if door.along == "x":
                builder.box(
                    (a, y0, across[0]), (b, top, across[1]), DOOR_FRAME, color, Material.WOOD
                )
            else:
                builder.box(
                    (across[0], y0, a), (across[1], top, b), DOOR_FRAME, color, Material.WOOD
                )


def _window(builder: _Builder, window: Window, room: Room, t2: float) -> None:
    """Lining from the room's wall face to the pane, and the pane on the wall centre line."""
    cx, cz = window.center_xz
    line = cz if window.along == "x" else cx
    lo_side = room.z0 if window.along == "x" else room.x0
    s = 1 if abs(line - lo_side) < 1e-6 else -1  # the room lies on the +s side of the line
    depth = (min(line, line + s * t2), max(line, line + s * t2))
    y = (window.sill_m, window.top_m)
    _opening_frame(
        builder,
        window.along,
        window.center_xz,
        window.width_m,
        y,
        depth,
        WINDOW,
        _WINDOW_FRAME_COLOR,
    )
    u = cx if window.along == "x" else cz
    span = (u - 0.5 * window.width_m, u + 0.5 * window.width_m)
    if window.along == "x":
        builder.rect(2, s, line, span, y, WINDOW, _PANE_COLOR, Material.PLAIN)
    else:
        builder.rect(0, s, line, y, span, WINDOW, _PANE_COLOR, Material.PLAIN)


def _floor_and_ceiling(builder: _Builder, room: Room, height: float, color: Color) -> None:
    xs, zs = (room.x0, room.x1), (room.z0, room.z1)
    builder.rect(1, +1, 0.0, zs, xs, FLOOR, color, FLOOR_MATERIAL[room.floor])
    builder.rect(1, -1, height, zs, xs, CEILING, _CEILING_COLOR, Material.PLAIN)


def house_to_mesh(layout: HouseLayout, name: str = "") -> SceneMesh:
    """The closed mesh of a house (see the module docstring). Deterministic given the layout.

    Floor colours (per floor kind, with a slight variation per room) and the door frame colour
    are drawn from generators seeded by ``layout.seed``.
    """
    builder = _Builder()
    t2 = 0.5 * layout.wall_thickness_m
    for room in layout.rooms:
        rng = np.random.default_rng([layout.seed, 11, room.index])
        floor_color = _choose(rng, _FLOOR_COLORS[room.floor], 6.0)
        _floor_and_ceiling(builder, room, layout.wall_height_m, floor_color)
        _room_walls(builder, layout, room)
    frame_color = _choose(np.random.default_rng([layout.seed, 7]), _FRAME_COLORS, 4.0)
    for door in layout.doors:
        _door(builder, door, t2, frame_color)
    for window in layout.windows:
        _window(builder, window, layout.rooms[window.room], t2)
    for item in layout.furniture:
        for part in item.parts:
            builder.part(part, item.class_id)
    return builder.mesh(name or f"house/{layout.seed:05d}")
