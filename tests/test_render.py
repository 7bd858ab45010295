"""Panorama rendering: view layout, z-depth, semantics, shading, textures, threads, pictures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dreamwalker.world.materials import texture_colors
from dreamwalker.world.mesh import SceneMesh
from dreamwalker.world.render import (
    Panorama,
    PanoramaRenderer,
    RenderConfig,
    panorama_strip,
    strip_order,
)
from dreamwalker.world.semantics import CEILING, FLOOR, WALL, Material, class_id
from dreamwalker.world.toy_scenes import box_part, parts_to_mesh

RED = class_id("bed")
BLUE = class_id("sofa")
HALF = 3.0  # the room is [-3, 3] x [-3, 3] in x and z, 3 m high
RED_FRONT_Z = -2.0  # the red box's face toward the agent at the origin
BLUE_FRONT_X = 2.0


def room_parts(wall_color=(200, 200, 200)):
    t, h = 0.2, 3.0
    return [
        box_part((-HALF, -t, -HALF), (HALF, 0, HALF), (120, 120, 120), FLOOR),
        box_part((-HALF, h, -HALF), (HALF, h + t, HALF), (230, 230, 230), CEILING),
        box_part((-HALF - t, 0, -HALF), (-HALF, h, HALF), wall_color, WALL),
        box_part((HALF, 0, -HALF), (HALF + t, h, HALF), wall_color, WALL),
        box_part((-HALF, 0, -HALF - t), (HALF, h, -HALF), wall_color, WALL),
        box_part((-HALF, 0, HALF), (HALF, h, HALF + t), wall_color, WALL),
    ]


@pytest.fixture(scope="module")
def room() -> SceneMesh:
    """A closed room with a red box on the -z side and a blue box on the +x side."""
    parts = room_parts() + [
        box_part((-0.5, 0, -2.5), (0.5, 2.5, RED_FRONT_Z), (220, 30, 30), RED),
        box_part((BLUE_FRONT_X, 0, -0.5), (2.5, 2.5, 0.5), (30, 30, 220), BLUE),
    ]
    return parts_to_mesh(parts, "room")


@pytest.fixture(scope="module")
def renderer(room) -> PanoramaRenderer:
    return PanoramaRenderer(room, RenderConfig(view_size_px=32, threads=2))


ORIGIN = np.zeros(3)


def centre(a: np.ndarray):
    """The pixel just below-right of the image centre (sizes are even)."""
    return (
        a[..., a.shape[-2] // 2, a.shape[-1] // 2]
        if a.ndim == 3
        else a[a.shape[0] // 2, a.shape[1] // 2]
    )


def test_panorama_shapes_and_types(renderer):
    pano = renderer.render(ORIGIN, 0.0)
    assert pano.rgb.shape == (12, 32, 32, 3) and pano.rgb.dtype == np.uint8
    assert pano.depth.shape == (12, 32, 32) and pano.depth.dtype == np.float32
    assert pano.semantic.shape == (12, 32, 32) and pano.semantic.dtype == np.int16


def test_views_go_clockwise_from_the_heading(renderer):
    pano = renderer.render(ORIGIN, 0.0)
    sem = pano.semantic[:, 16, 16]
    assert sem[0] == RED  # straight ahead (-z)
    assert sem[3] == BLUE  # 90 deg clockwise: the agent's right (+x)
    assert sem[6] == WALL and sem[9] == WALL
    red = pano.rgb[0, 16, 16].astype(int)
    assert red[0] > 2 * red[1] and red[0] > 2 * red[2]


def test_turning_left_moves_the_right_object_behind(renderer):
    pano = renderer.render(ORIGIN, math.pi / 2)  # now facing -x
    sem = pano.semantic[:, 16, 16]
    assert sem[6] == BLUE  # +x is behind
    assert sem[3] == RED  # -z is to the right
    assert sem[0] == WALL


def test_depth_is_z_depth(renderer):
    pano = renderer.render(ORIGIN, 0.0)
    assert abs(float(pano.depth[0, 16, 16]) - abs(RED_FRONT_Z)) < 0.01
    behind = pano.depth[6]
    wall = pano.semantic[6] == WALL
    assert abs(float(behind[16, 16]) - HALF) < 0.01
    # A flat wall facing the camera has the same z-depth everywhere (a ray length would not).
    assert wall.sum() > 100
    assert np.allclose(behind[wall], HALF, atol=1e-3)
    # The floor at the bottom edge: camera 1.25 m up, 45 deg down -> z-depth of about 1.25 m.
    assert pano.semantic[6, -1, 16] == FLOOR
    assert abs(float(behind[-1, 16]) - 1.25) < 0.1


def test_depth_beyond_range_is_zero_but_still_seen(room):
    renderer = PanoramaRenderer(room, RenderConfig(view_size_px=16, max_depth_m=2.5, threads=1))
    pano = renderer.render(ORIGIN, 0.0)
    assert pano.depth[6, 8, 8] == 0.0  # the wall 3 m behind is out of range
    assert pano.semantic[6, 8, 8] == WALL
    assert pano.depth[0, 8, 8] == pytest.approx(2.0, abs=0.01)


def test_open_scene_misses_are_black_zero_and_unknown():
    mesh = parts_to_mesh([box_part((-0.5, 0.5, -3.0), (0.5, 2.0, -2.0), (200, 200, 0), RED)])
    pano = PanoramaRenderer(mesh, RenderConfig(view_size_px=16, threads=1)).render(ORIGIN, 0.0)
    assert pano.semantic[0, 8, 8] == RED
    miss = pano.semantic[6] == 0
    assert miss.all()
    assert (pano.depth[6] == 0).all() and (pano.rgb[6] == 0).all()
    assert ((pano.semantic == 0) == (pano.depth == 0)).all()


def test_shading_differs_between_face_orientations():
    mesh = parts_to_mesh(room_parts(wall_color=(180, 180, 180)))
    config = RenderConfig(view_size_px=16, fog=0.0, threads=1)
    pano = PanoramaRenderer(mesh, config).render(ORIGIN, 0.0)
    facing_z = pano.rgb[0, 8, 8].astype(int)  # the -z wall, normal along z
    facing_x = pano.rgb[3, 8, 8].astype(int)  # the +x wall, normal along x
    floor = pano.rgb[0, 15, 8].astype(int)
    assert pano.semantic[0, 8, 8] == WALL and pano.semantic[3, 8, 8] == WALL
    assert abs(facing_z[0] - facing_x[0]) >= 3
    ceiling_like_floor = parts_to_mesh(
        [box_part((-3, -0.2, -3), (3, 0, 3), (180, 180, 180), FLOOR)]
    )
    top = PanoramaRenderer(ceiling_like_floor, config).render(ORIGIN, 0.0).rgb[0, 15, 8].astype(int)
    assert abs(top[0] - facing_z[0]) >= 20
    assert floor[0] != facing_z[0]


def test_textures_differ_between_materials():
    xs, zs = np.meshgrid(np.linspace(0.0, 2.0, 64), np.linspace(0.0, 2.0, 64))
    points = np.stack([xs.ravel(), np.zeros(xs.size), zs.ravel()], axis=1)
    normals = np.tile([0.0, 1.0, 0.0], (len(points), 1))
    base = np.tile(np.array([160, 140, 120], np.uint8), (len(points), 1))
    images = {}
    for m in Material:
        out = texture_colors(base, np.full(len(points), int(m), np.uint8), points, normals)
        assert out.dtype == np.float32 and out.shape == (len(points), 3)
        assert (out >= 0).all() and (out <= 1).all()
        images[m] = out
    assert np.allclose(images[Material.PLAIN], base / 255.0)
    for m in Material:
        if m != Material.PLAIN:
            assert images[m][:, 0].std() > 0.005, m  # a pattern, not a flat colour
    names = list(Material)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            assert np.abs(images[a] - images[b]).mean() > 0.005, (a, b)
    again = texture_colors(
        base, np.full(len(points), int(Material.WOOD), np.uint8), points, normals
    )
    assert np.array_equal(again, images[Material.WOOD])  # deterministic


def test_tile_grout_is_darker_than_tiles():
    points = np.array(
        [[0.005, 0.0, 0.15], [0.15, 0.0, 0.15], [0.305, 0.0, 0.45], [0.45, 0.0, 0.45]]
    )
    normals = np.tile([0.0, 1.0, 0.0], (4, 1))
    base = np.tile(np.array([200, 200, 200], np.uint8), (4, 1))
    out = texture_colors(base, np.full(4, int(Material.TILE), np.uint8), points, normals)[:, 0]
    assert out[0] < 0.8 * out[1] and out[2] < 0.8 * out[3]


def test_mixed_materials_in_one_view(room):
    parts = room_parts()
    parts[0] = box_part(
        (-HALF, -0.2, -HALF), (HALF, 0, HALF), (120, 120, 120), FLOOR, Material.TILE
    )
    parts[4] = box_part(
        (-HALF, 0, -HALF - 0.2), (HALF, 3, -HALF), (200, 200, 200), WALL, Material.WOOD
    )
    pano = PanoramaRenderer(parts_to_mesh(parts), RenderConfig(view_size_px=32, threads=1)).render(
        ORIGIN, 0.0
    )
    plain_wall = pano.rgb[6][pano.semantic[6] == WALL]
    wood_wall = pano.rgb[0][pano.semantic[0] == WALL]
    assert plain_wall.std(axis=0).max() < 1.5  # fog varies a little over a flat wall
    assert wood_wall.std(axis=0).max() > 3


def test_threads_do_not_change_the_result(room):
    one = PanoramaRenderer(room, RenderConfig(view_size_px=64, threads=1)).render(ORIGIN + 0.3, 0.4)
    two = PanoramaRenderer(room, RenderConfig(view_size_px=64, threads=2)).render(ORIGIN + 0.3, 0.4)
    for a, b in ((one.rgb, two.rgb), (one.depth, two.depth), (one.semantic, two.semantic)):
        assert np.array_equal(a, b)


def test_render_view_matches_panorama_views(renderer):
    pano = renderer.render(ORIGIN, 0.7)
    for k in (0, 4):
        view = renderer.render_view(ORIGIN, 0.7 - k * math.pi / 6)
        assert np.array_equal(view.semantic, pano.semantic[k])
        assert np.allclose(view.depth, pano.depth[k], atol=1e-4)  # rays rotated differently
        assert np.abs(view.rgb.astype(int) - pano.rgb[k]).max() <= 1


def test_image_rows_run_top_to_bottom_and_columns_left_to_right(renderer):
    view = renderer.render_view(ORIGIN, math.pi / 4)  # looking between the red and the -x wall
    assert view.semantic[0, 16] == CEILING and view.semantic[-1, 16] == FLOOR
    # Facing north-west (+pi/4), the red box (north, -z) is on the right half of the view.
    cols = np.flatnonzero((view.semantic == RED).any(axis=0))
    assert cols.size > 0 and cols.min() >= 16


def test_config_validation():
    with pytest.raises(ValueError):
        RenderConfig(view_size_px=0)
    with pytest.raises(ValueError):
        RenderConfig(light_direction=(0.0, 2.0, 0.0))
    with pytest.raises(ValueError):
        RenderConfig(threads=0)


def test_strip_puts_the_left_on_the_left():
    h = w = 4
    rgb = np.zeros((12, h, w, 3), np.uint8)
    rgb[:, :, :, 0] = np.arange(12, dtype=np.uint8)[:, None, None] * 10
    pano = Panorama(
        rgb=rgb, depth=np.ones((12, h, w), np.float32), semantic=np.ones((12, h, w), np.int16)
    )
    strip = panorama_strip(pano, "rgb")
    assert strip.shape == (h, 12 * w, 3)
    order = [int(strip[0, i * w, 0]) // 10 for i in range(12)]
    assert order == strip_order() == [6, 7, 8, 9, 10, 11, 0, 1, 2, 3, 4, 5]
    assert order.index(9) < order.index(0) < order.index(3)  # left, ahead, right
    assert panorama_strip(pano, "depth").shape == (h, 12 * w, 3)
    assert panorama_strip(pano, "semantic")[0, 0].tolist() == [174, 199, 232]  # wall colour
    with pytest.raises(ValueError):
        panorama_strip(pano, "normals")
