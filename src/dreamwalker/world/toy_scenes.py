"""Hand-made scenes for tests, benchmarks and examples: axis-aligned boxes as a ``SceneMesh``.

Box scenes are small and exact: a wall, a doorway or a table leg stands where its numbers say, so
a test can check the navigable area, a geodesic or a rendered pixel against a value worked out by
hand. Coordinates are metres in the Habitat frame (y up, the floor at y = 0 unless shifted).

Building blocks:

- ``box_part`` / ``parts_to_mesh``: boxes with their own colour, semantic class and material,
  joined into one mesh (for rendering tests).
- ``boxes_to_mesh``: plain grey boxes ``(lo, hi)`` of unknown class (for navigation tests).
- ``shell`` (floor, ceiling and four outer walls) and ``table`` (a top on four legs): box lists.

Scenes (``WALL_H`` high walls ``WALL_T`` thick):

- ``two_room_mesh`` / ``two_room_layout``: two 4 x 4 m rooms joined by one doorway, with a thin
  pillar, a table and a rug.
- ``l_room_mesh``: an L-shaped room, for geodesics around a reflex corner.
- ``grid_house_mesh`` / ``grid_house_layout``: a ``rooms x rooms`` grid of rooms joined by
  doorways with a table in every other room, a stand-in for a large house.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import trimesh

from dreamwalker.world.layout import Door, HouseLayout, Room
from dreamwalker.world.mesh import SceneMesh
from dreamwalker.world.semantics import FloorKind, Material

__all__ = [
    "DOOR_Z",
    "WALL_H",
    "WALL_T",
    "BoxSpec",
    "MeshPart",
    "box_part",
    "boxes_to_mesh",
    "grid_house_layout",
    "grid_house_mesh",
    "l_room_mesh",
    "parts_to_mesh",
    "shell",
    "table",
    "two_room_layout",
    "two_room_mesh",
]

WALL_H = 2.5
"""Wall (and ceiling) height of the box scenes, metres."""
WALL_T = 0.1
"""Wall thickness of the box scenes, metres."""
DOOR_Z = (1.5, 2.4)
"""The z range of the doorway in the two-room scene's wall at x = 4."""

BoxSpec = tuple[Sequence[float], Sequence[float]]
"""An axis-aligned box by its ``(lo, hi)`` corners, metres."""
MeshPart = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""``(vertices, faces, face_semantic, face_color, face_material)`` of one piece of a mesh."""

GREY = (128, 128, 128)


def box_part(
    lo: Sequence[float],
    hi: Sequence[float],
    color: Sequence[int] = GREY,
    semantic: int = 0,
    material: int = Material.PLAIN,
) -> MeshPart:
    """A box between the corners ``lo`` and ``hi``; all its faces share colour, class, material."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    box = trimesh.creation.box(extents=hi - lo)
    box.apply_translation((lo + hi) / 2)
    n = len(box.faces)
    return (
        np.asarray(box.vertices),
        np.asarray(box.faces),
        np.full(n, semantic, np.int16),
        np.tile(np.asarray(color, np.uint8), (n, 1)),
        np.full(n, int(material), np.uint8),
    )


def parts_to_mesh(parts: Sequence[MeshPart], name: str = "") -> SceneMesh:
    """Join ``box_part`` pieces (or any ``MeshPart``) into one ``SceneMesh``."""
    offsets = np.cumsum([0] + [len(p[0]) for p in parts[:-1]])
    return SceneMesh(
        vertices=np.concatenate([p[0] for p in parts]),
        faces=np.concatenate([p[1] + o for p, o in zip(parts, offsets, strict=True)]).astype(
            np.int32
        ),
        face_semantic=np.concatenate([p[2] for p in parts]),
        face_color=np.concatenate([p[3] for p in parts]),
        face_material=np.concatenate([p[4] for p in parts]),
        name=name,
    )


def boxes_to_mesh(boxes: Sequence[BoxSpec], name: str, dy: float = 0.0) -> SceneMesh:
    """A grey ``SceneMesh`` of axis-aligned boxes ``(lo, hi)`` (class 0), shifted up by ``dy``."""
    mesh = parts_to_mesh([box_part(lo, hi) for lo, hi in boxes], name)
    if dy:
        mesh = SceneMesh(
            mesh.vertices + np.array([0.0, dy, 0.0]),
            mesh.faces,
            mesh.face_semantic,
            mesh.face_color,
            mesh.face_material,
            name,
        )
    return mesh


def shell(x1: float, z1: float) -> list[BoxSpec]:
    """Floor slab, ceiling slab and four exterior walls of a ``[0, x1] x [0, z1]`` house."""
    t = WALL_T / 2
    return [
        ((0, -0.1, 0), (x1, 0, z1)),
        ((0, WALL_H, 0), (x1, WALL_H + 0.1, z1)),
        ((-t, 0, 0), (t, WALL_H, z1)),
        ((x1 - t, 0, 0), (x1 + t, WALL_H, z1)),
        ((0, 0, -t), (x1, WALL_H, t)),
        ((0, 0, z1 - t), (x1, WALL_H, z1 + t)),
    ]


def table(x0: float, z0: float, x1: float, z1: float, top: float = 0.74) -> list[BoxSpec]:
    """A table over ``[x0, x1] x [z0, z1]``: a 4 cm top at height ``top`` on four 4 cm legs."""
    legs = [
        ((x, 0, z), (x + 0.04, top - 0.04, z + 0.04))
        for x in (x0, x1 - 0.04)
        for z in (z0, z1 - 0.04)
    ]
    return [((x0, top - 0.04, z0), (x1, top, z1))] + legs


def two_room_mesh(dy: float = 0.0) -> SceneMesh:
    """Two 4 x 4 m rooms side by side (x in [0, 4] and [4, 8]); the wall at x = 4 has one
    0.9 m doorway (z in ``DOOR_Z``) with a lintel; a thin 8 cm pillar at (2.04, 2.04), a table
    with legs over ``[5.5, 6.5] x [2.5, 3.2]``, a 1 cm rug. The floor is at ``y = dy``."""
    t = WALL_T / 2
    boxes = shell(8.0, 4.0)
    boxes += [
        ((4 - t, 0, 0), (4 + t, WALL_H, DOOR_Z[0])),
        ((4 - t, 0, DOOR_Z[1]), (4 + t, WALL_H, 4)),
        ((4 - t, 2.1, DOOR_Z[0]), (4 + t, WALL_H, DOOR_Z[1])),
        ((2.0, 0, 2.0), (2.08, WALL_H, 2.08)),  # pillar
        ((1.0, 0.0, 0.5), (2.0, 0.01, 1.2)),  # rug, walked over
    ]
    boxes += table(5.5, 2.5, 6.5, 3.2)
    return boxes_to_mesh(boxes, "two_room", dy)


def two_room_layout() -> HouseLayout:
    """The layout of ``two_room_mesh``: its two rooms and the doorway between them."""
    rooms = (
        Room(0, 0, 0.0, 0.0, 4.0, 4.0, (200, 200, 200), FloorKind.WOOD),
        Room(1, 1, 4.0, 0.0, 8.0, 4.0, (200, 200, 200), FloorKind.TILE),
    )
    door = Door((4.0, 0.5 * sum(DOOR_Z)), "z", DOOR_Z[1] - DOOR_Z[0], 2.1, (0, 1))
    return HouseLayout(0, rooms, (door,), (), (), WALL_H, WALL_T)


def l_room_mesh() -> SceneMesh:
    """An L-shaped room: ``[0, 6] x [0, 6]`` minus ``[3, 6] x [3, 6]`` (the reflex corner at
    (3, 3)), walls along its outline."""
    t = WALL_T / 2
    boxes = [
        ((0, -0.1, 0), (6, 0, 3)),
        ((0, -0.1, 3), (3, 0, 6)),
        ((0, WALL_H, 0), (6, WALL_H + 0.1, 6)),
        ((-t, 0, 0), (t, WALL_H, 6)),
        ((0, 0, -t), (6, WALL_H, t)),
        ((6 - t, 0, 0), (6 + t, WALL_H, 3)),
        ((0, 0, 6 - t), (3, WALL_H, 6 + t)),
        ((3 - t, 0, 3), (3 + t, WALL_H, 6)),
        ((3, 0, 3 - t), (6, WALL_H, 3 + t)),
    ]
    return boxes_to_mesh(boxes, "l_room")


def grid_house_mesh(rooms: int = 5, size: float = 4.0) -> SceneMesh:
    """A closed ``rooms x rooms`` grid of ``size`` m rooms (20 x 20 m by default), every interior
    wall with a 0.9 m doorway in its middle, a 1.2 x 0.8 m table in every other room: a stand-in
    for a large house."""
    t = WALL_T / 2
    extent = rooms * size
    boxes = shell(extent, extent)
    for k in range(1, rooms):
        c = k * size
        for r in range(rooms):
            a, b = r * size, (r + 1) * size
            m = 0.5 * (a + b)
            boxes += [
                ((c - t, 0, a), (c + t, WALL_H, m - 0.45)),
                ((c - t, 0, m + 0.45), (c + t, WALL_H, b)),
            ]
            boxes += [
                ((a, 0, c - t), (m - 0.45, WALL_H, c + t)),
                ((m + 0.45, 0, c - t), (b, WALL_H, c + t)),
            ]
    for r in range(rooms):
        for q in range(rooms):
            if (r + q) % 2 == 0:
                x, z = r * size + 1.0, q * size + 1.0
                boxes += table(x, z, x + 1.2, z + 0.8)
    return boxes_to_mesh(boxes, "grid_house")


def grid_house_layout(rooms: int = 5, size: float = 4.0) -> HouseLayout:
    """The layout of ``grid_house_mesh``: its rooms and the doorways between them."""
    cells = [(r, q) for r in range(rooms) for q in range(rooms)]
    room_list = tuple(
        Room(
            k,
            0,
            r * size,
            q * size,
            (r + 1) * size,
            (q + 1) * size,
            (200, 200, 200),
            FloorKind.WOOD,
        )
        for k, (r, q) in enumerate(cells)
    )
    doors = []
    for k in range(1, rooms):
        for r in range(rooms):
            m = (r + 0.5) * size
            a, b = (k - 1) * rooms + r, k * rooms + r  # rooms across the wall x = k * size
            doors.append(Door((k * size, m), "z", 0.9, 2.1, (a, b)))
            a, b = r * rooms + k - 1, r * rooms + k  # rooms across the wall z = k * size
            doors.append(Door((m, k * size), "x", 0.9, 2.1, (a, b)))
    return HouseLayout(0, room_list, tuple(doors), (), (), WALL_H, WALL_T)
