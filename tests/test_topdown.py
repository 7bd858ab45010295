"""Top-down maps: room colours, walls, doors, furniture, navigable overlay, paths, no-layout scenes."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from dreamwalker.world.grid import NavGrid
from dreamwalker.world.layout import Box, Door, Furniture, HouseLayout, Room, Window
from dreamwalker.world.semantics import (
    ROOM_TYPE_BY_NAME,
    SEMANTIC_CLASSES,
    FloorKind,
    Material,
    class_id,
)
from dreamwalker.world.topdown import (
    EXTRA_PATH_COLORS,
    GOAL_COLOR,
    NAV_ALPHA,
    NAV_COLOR,
    PATH_COLOR,
    SCALE_COLOR,
    START_COLOR,
    WALL_COLOR,
    map_frame,
    map_key,
    save_png,
    scale_bar_m,
    topdown_map,
)
from dreamwalker.world.toy_scenes import box_part, parts_to_mesh

PPM = 40


def _room(index: int, name: str, x0: float, x1: float) -> Room:
    rt = ROOM_TYPE_BY_NAME[name]
    return Room(index, rt.id, x0, 0.0, x1, 3.0, (220, 220, 220), rt.floor)


@pytest.fixture(scope="module")
def layout() -> HouseLayout:
    sofa = class_id("sofa")
    sofa_box = Box((0.5, 0.0, 2.2), (2.0, 0.8, 2.8), (200, 40, 40), Material.STRIPES)
    return HouseLayout(
        seed=0,
        rooms=(_room(0, "living room", 0.0, 4.0), _room(1, "kitchen", 4.0, 7.0)),
        doors=(Door((4.0, 1.0), "z", 0.9, 2.1, (0, 1)),),
        windows=(Window((5.5, 0.0), "x", 1.0, 0.9, 2.0, 1),),
        furniture=(Furniture(sofa, 0, (0.5, 2.2, 2.0, 2.8), 0.8, (sofa_box,)),),
        wall_height_m=2.6,
        wall_thickness_m=0.1,
    )


@pytest.fixture(scope="module")
def grid() -> NavGrid:
    cell = 0.05
    xs = np.arange(0, 7, cell) + cell / 2
    zs = np.arange(0, 3, cell) + cell / 2
    x, z = np.meshgrid(xs, zs)
    nav = (z > 0.15) & (z < 2.85) & (x > 0.15) & (x < 6.85) & (np.abs(x - 4.0) > 0.15)
    nav |= (np.abs(z - 1.0) < 0.3) & (x > 3.0) & (x < 5.0)  # through the door
    nav &= ~((x > 0.4) & (x < 2.1) & (z > 2.1))  # the sofa
    return NavGrid(nav, (0.0, 0.0), cell, 0.0)


def pixel(image: np.ndarray, frame, x: float, z: float) -> np.ndarray:
    col, row = np.floor(frame.to_px(np.array([x, z]))).astype(int)
    return image[row, col].astype(int)


def test_rooms_have_their_colours_at_their_centres(layout):
    image = topdown_map(layout, None, None, px_per_m=PPM)
    frame = map_frame(layout, None, None, PPM)
    assert image.shape == (frame.height, frame.width, 3) == (4 * PPM, 8 * PPM, 3)
    for room in layout.rooms:
        assert pixel(image, frame, *room.center_xz).tolist() == list(room.room_type.color)


def test_walls_doors_and_furniture(layout):
    image = topdown_map(layout, None, None, px_per_m=PPM)
    frame = map_frame(layout, None, None, PPM)
    assert pixel(image, frame, 4.0, 2.5).tolist() == list(WALL_COLOR)  # the shared wall
    assert pixel(image, frame, 0.0, 1.5).tolist() == list(WALL_COLOR)  # an outer wall
    assert pixel(image, frame, 4.0, 1.0).tolist() != list(WALL_COLOR)  # the door: a gap
    assert pixel(image, frame, 1.25, 2.5).tolist() == list(SEMANTIC_CLASSES[class_id("sofa")].color)
    assert pixel(image, frame, 5.5, 0.0).tolist() != list(WALL_COLOR)  # the window


def test_navigable_overlay_is_translucent(layout, grid):
    plain = topdown_map(layout, None, None, px_per_m=PPM)
    image = topdown_map(layout, grid, None, px_per_m=PPM)
    frame = map_frame(layout, grid, None, PPM)
    on = pixel(image, frame, 2.0, 1.5)  # navigable floor of the living room
    base = np.array(ROOM_TYPE_BY_NAME["living room"].color)
    expected = np.round(base * (1 - NAV_ALPHA) + np.array(NAV_COLOR) * NAV_ALPHA)
    assert np.abs(on - expected).max() <= 1
    off = pixel(image, frame, 2.0, 0.1)  # too near the wall to stand
    assert off.tolist() == pixel(plain, frame, 2.0, 0.1).tolist()


def test_paths_and_markers_are_drawn(layout, grid):
    path = np.array([[1.0, 1.0], [3.0, 1.0], [5.0, 1.0], [6.0, 2.0]])
    other = np.array([[1.0, 2.0], [3.0, 2.0]])
    image = topdown_map(
        layout, grid, None, path_xz=path, extra_paths={"agent": other}, px_per_m=PPM
    )
    frame = map_frame(layout, grid, None, PPM)
    assert pixel(image, frame, 2.0, 1.0).tolist() == list(PATH_COLOR)
    assert pixel(image, frame, 4.5, 1.0).tolist() == list(PATH_COLOR)
    assert pixel(image, frame, 2.5, 2.0).tolist() == list(EXTRA_PATH_COLORS[0])
    assert pixel(image, frame, 1.0, 1.0).tolist() == list(START_COLOR)
    assert pixel(image, frame, 6.0, 2.0).tolist() == list(GOAL_COLOR)
    assert image.shape[0] > frame.height and image.shape[1] == frame.width
    legend = image[frame.height :].reshape(-1, 3)  # a band below the map
    for color in (EXTRA_PATH_COLORS[0], PATH_COLOR, START_COLOR, GOAL_COLOR):
        assert (legend == color).all(axis=1).any(), f"the key has no {color} swatch"


def test_key_names_the_reference_path_start_and_goal():
    path = np.array([[1.0, 1.0], [3.0, 1.0]])
    key = map_key(path, {"Dreamwalker": path, "greedy": path}, True, True, "decision points")
    assert [(e.name, e.kind) for e in key] == [
        ("Dreamwalker", "path"),
        ("greedy", "path"),
        ("reference path", "path"),
        ("start", "marker"),
        ("goal", "marker"),
        ("decision points", "marker"),
    ]
    assert key[2].color == PATH_COLOR and key[3].color == START_COLOR
    assert key[4].color == GOAL_COLOR
    assert [e.name for e in map_key(None, None, False, False)] == []


def longest_run(row: np.ndarray, color) -> int:
    """The longest run of pixels of ``color`` in ``row [W, 3]``."""
    best = run = 0
    for hit in (row == color).all(axis=1):
        run = run + 1 if hit else 0
        best = max(best, run)
    return best


def test_key_band_holds_a_scale_bar_of_whole_metres(layout, grid):
    path = np.array([[1.0, 1.0], [6.0, 1.0]])
    image = topdown_map(layout, grid, None, path_xz=path, px_per_m=PPM)
    frame = map_frame(layout, grid, None, PPM)
    assert scale_bar_m(frame) == 2.0  # a quarter of the 8 m wide map, rounded down
    band = image[frame.height :]
    runs = [longest_run(row, SCALE_COLOR) for row in band]
    assert max(runs) == round(scale_bar_m(frame) * PPM), "no bar of exactly 2 m in the band"
    assert sum(r == max(runs) for r in runs) >= 3, "the bar is a few pixels thick"
    assert max(longest_run(row, SCALE_COLOR) for row in image[: frame.height]) < max(runs)


def test_the_first_extra_path_is_drawn_on_top(layout, grid):
    path = np.array([[1.0, 1.5], [3.0, 1.5]])
    image = topdown_map(layout, grid, None, extra_paths={"top": path, "under": path},
                        px_per_m=PPM)  # fmt: skip
    frame = map_frame(layout, grid, None, PPM)
    assert pixel(image, frame, 2.0, 1.5).tolist() == list(EXTRA_PATH_COLORS[0])


def test_without_layout_projects_the_mesh(grid):
    mesh = parts_to_mesh([box_part((1.5, 0.0, 1.0), (2.5, 1.0, 2.0), (1, 2, 3), class_id("bed"))])
    image = topdown_map(None, None, mesh, px_per_m=PPM)
    frame = map_frame(None, None, mesh, PPM)
    assert image.shape[:2] == (2 * PPM, 2 * PPM)
    assert pixel(image, frame, 2.0, 1.5).tolist() == list(SEMANTIC_CLASSES[class_id("bed")].color)
    assert pixel(image, frame, 1.6, 1.1).tolist() == list(SEMANTIC_CLASSES[class_id("bed")].color)
    assert pixel(image, frame, 1.4, 1.5).tolist() != list(SEMANTIC_CLASSES[class_id("bed")].color)
    with_grid = topdown_map(None, grid, mesh, px_per_m=PPM)
    assert with_grid.shape[0] > 0 and with_grid.dtype == np.uint8
    with pytest.raises(ValueError):
        topdown_map(None, None, None)


def test_save_png(tmp_path, layout):
    path = save_png(
        topdown_map(layout, None, None, points={"here": (1.0, 1.0)}), tmp_path / "m.png"
    )
    assert Image.open(path).size == (8 * PPM, 4 * PPM)
    assert FloorKind.WOOD is not None
