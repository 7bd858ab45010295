"""House meshes: determinism, closedness, winding, labels, wall paint and openings."""

from __future__ import annotations

import numpy as np
import pytest

from dreamwalker.world.house import build_house
from dreamwalker.world.house_mesh import house_to_mesh
from dreamwalker.world.layout import HouseLayout
from dreamwalker.world.raycast import RayCaster
from dreamwalker.world.semantics import CEILING, DOOR_FRAME, FLOOR, WALL, WINDOW

SEEDS = (0, 3, 5, 13, 21)


@pytest.fixture(scope="module")
def scenes() -> list[tuple[HouseLayout, object, RayCaster]]:
    out = []
    for seed in SEEDS:
        layout = build_house(seed)
        mesh = house_to_mesh(layout)
        out.append((layout, mesh, RayCaster(mesh, threads=2)))
    return out


def _free_points(layout: HouseLayout, n: int, rng: np.random.Generator, y: float) -> np.ndarray:
    """``[n, 3]`` points inside rooms, at height ``y``, outside every furniture footprint."""
    points = []
    while len(points) < n:
        room = layout.rooms[int(rng.integers(len(layout.rooms)))]
        x = rng.uniform(room.x0 + 0.1, room.x1 - 0.1)
        z = rng.uniform(room.z0 + 0.1, room.z1 - 0.1)
        inside = any(
            f.footprint[0] <= x <= f.footprint[2] and f.footprint[1] <= z <= f.footprint[3]
            for f in layout.furniture_in(room.index)
        )
        if not inside:
            points.append((x, y, z))
    return np.array(points)


def _unit_rays(n: int, rng: np.random.Generator) -> np.ndarray:
    d = rng.normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def test_mesh_arrays_are_typed_and_deterministic():
    a, b = house_to_mesh(build_house(4)), house_to_mesh(build_house(4))
    for field in ("vertices", "faces", "face_semantic", "face_color", "face_material"):
        assert np.array_equal(getattr(a, field), getattr(b, field))
    assert a.vertices.dtype == np.float64 and a.vertices.shape[1] == 3
    assert a.faces.dtype == np.int32 and a.faces.shape[1] == 3
    assert a.face_semantic.dtype == np.int16 and a.face_semantic.shape == (a.num_faces,)
    assert a.face_color.dtype == np.uint8 and a.face_color.shape == (a.num_faces, 3)
    assert a.face_material.dtype == np.uint8 and a.face_material.shape == (a.num_faces,)
    assert a.faces.max() < len(a.vertices) and a.name == "house/00004"
    other = house_to_mesh(build_house(5))
    assert a.num_faces != other.num_faces or not np.array_equal(a.vertices, other.vertices)


def test_face_counts_stay_modest(scenes):
    for _, mesh, _ in scenes:
        assert 500 < mesh.num_faces <= 20_000


def test_house_is_closed(scenes):
    """2,000 random rays from inside rooms at camera height all hit within 30 m."""
    rng = np.random.default_rng(0)
    for layout, _, caster in scenes:
        origins = _free_points(layout, 2000, rng, 1.25)
        hits = caster.cast(origins, _unit_rays(2000, rng))
        assert hits.hit.all() and float(hits.distance_m.max()) < 30.0, f"house {layout.seed} leaks"


def test_every_surface_seen_from_inside_faces_the_viewer(scenes):
    """Outward boxes, inward walls, floor up, ceiling down: no back faces visible from rooms."""
    rng = np.random.default_rng(1)
    for layout, mesh, caster in scenes:
        origins = _free_points(layout, 2000, rng, float(rng.uniform(0.3, 2.3)))
        directions = _unit_rays(2000, rng)
        hits = caster.cast(origins, directions)
        normals = mesh.face_normals()[hits.face]
        facing = np.einsum("ij,ij->i", normals, directions)
        assert (facing < 0).all(), f"house {layout.seed}: {(facing >= 0).sum()} back faces seen"


def test_floor_and_ceiling_above_and_below_each_room(scenes):
    for layout, mesh, caster in scenes:
        for room in layout.rooms:
            x, z = room.center_xz
            o = np.array([[x, 1.25, z], [x, 1.25, z]])
            hits = caster.cast(o, np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]]))
            up, down = mesh.face_semantic[hits.face]
            assert up == CEILING and hits.distance_m[0] == pytest.approx(
                layout.wall_height_m - 1.25, abs=1e-4
            )
            assert down in (FLOOR, *{f.class_id for f in layout.furniture_in(room.index)})


def test_semantic_labels_match_the_layout(scenes):
    for layout, mesh, _ in scenes:
        present = set(np.unique(mesh.face_semantic).tolist())
        assert {WALL, FLOOR, CEILING, DOOR_FRAME} <= present
        assert (WINDOW in present) == bool(layout.windows)
        classes = {f.class_id for f in layout.furniture}
        assert present - {WALL, FLOOR, CEILING, DOOR_FRAME, WINDOW} == classes
        for c in classes:
            parts = sum(len(f.parts) for f in layout.furniture if f.class_id == c)
            assert int((mesh.face_semantic == c).sum()) == 12 * parts


def test_walls_carry_the_paint_of_the_room_they_face(scenes):
    rng = np.random.default_rng(2)
    for layout, mesh, caster in scenes:
        origins = _free_points(layout, 3000, rng, 1.25)
        d = rng.normal(size=(3000, 3)) * [1.0, 0.1, 1.0]
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        hits = caster.cast(origins, d)
        points = origins + d * hits.distance_m[:, None]
        checked = 0
        for o, p, face in zip(origins, points, hits.face, strict=True):
            room = layout.room_at(o[0], o[2])
            if mesh.face_semantic[face] != WALL or not room.contains(p[0], p[2], margin_m=-1e-3):
                continue
            assert tuple(mesh.face_color[face]) == room.wall_color
            checked += 1
        assert checked > 500


def test_door_openings_are_open_to_their_full_width_and_closed_above(scenes):
    for layout, mesh, caster in scenes:
        for door in layout.doors:
            cx, cz = door.center_xz
            across = np.array([0.0, 0.0, 1.0]) if door.along == "x" else np.array([1.0, 0.0, 0.0])
            along = np.array([1.0, 0.0, 0.0]) if door.along == "x" else np.array([0.0, 0.0, 1.0])
            start = np.array([cx, 0.0, cz]) - 0.3 * across
            offsets = [0.0, 0.5 * door.width_m - 0.03, -(0.5 * door.width_m - 0.03)]
            origins = np.array(
                [start + s * along + [0.0, y, 0.0] for s in offsets for y in (0.3, 1.0, 2.0)]
            )
            hits = caster.cast(origins, np.broadcast_to(across, origins.shape).copy())
            assert (hits.distance_m > 1.2).all(), f"house {layout.seed}: door {door.rooms} blocked"
            lintel = caster.cast(start[None] + [0.0, door.height_m + 0.1, 0.0], across[None])
            assert lintel.distance_m[0] < 0.4
            assert mesh.face_semantic[lintel.face[0]] in (WALL, DOOR_FRAME)


def test_windows_have_a_pane_set_into_the_wall(scenes):
    for layout, mesh, caster in scenes:
        for window in layout.windows:
            room = layout.rooms[window.room]
            cx, cz = window.center_xz
            y = 0.5 * (window.sill_m + window.top_m)
            if window.along == "x":
                s = 1.0 if abs(cz - room.z0) < 1e-6 else -1.0
                o, d = np.array([cx, y, cz + s * 0.5]), np.array([0.0, 0.0, -s])
            else:
                s = 1.0 if abs(cx - room.x0) < 1e-6 else -1.0
                o, d = np.array([cx + s * 0.5, y, cz]), np.array([-s, 0.0, 0.0])
            hit = caster.cast(o[None], d[None])
            face = int(hit.face[0])
            assert mesh.face_semantic[face] == WINDOW and hit.distance_m[0] == pytest.approx(
                0.5, abs=1e-4
            )
            assert mesh.face_color[face][2] > mesh.face_color[face][0]  # sky blue
