"""``visualization``: every agent's path visible on the episode map, search-tree labels clear of
the edges, panoramas labelled by heading and cropped to the rows the views cover, and the
settings that differ from the preset."""

from __future__ import annotations

import math
import re
from xml.etree import ElementTree

import numpy as np
import pytest
from PIL import Image

from dreamwalker.config import override
from dreamwalker.geometry import NUM_VIEWS
from dreamwalker.planning.mcts import Edge, Node
from dreamwalker.visualization.episode_map import episode_map, offset_polyline, path_slots
from dreamwalker.visualization.panorama import (
    TICK,
    covered_rows,
    equirect_picture,
    panorama_picture,
    save_panorama_png,
    view_label,
)
from dreamwalker.visualization.report_page import preset_differences, settings_table_html
from dreamwalker.visualization.search_tree import RADIUS_PX, tree_svg
from dreamwalker.world.scene import load_scene
from dreamwalker.world.topdown import EXTRA_PATH_COLORS, GOAL_COLOR, START_COLOR, map_frame
from dreamwalker.world_model.projection import ViewEquirectMap

SVG = "{http://www.w3.org/2000/svg}"


@pytest.fixture(scope="module")
def scene(test_config):
    return load_scene("house/00003", test_config.world)


@pytest.fixture(scope="module")
def panorama(scene):
    start = scene.viewpoint_graph.positions[0]
    return scene.renderer.render(start, 0.3)


# --- the episode map -------------------------------------------------------------------------


def distance_to_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    t = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * (b - a))))


def test_an_offset_path_runs_beside_its_own_at_the_offset():
    path = np.array([[0.0, 0.0], [0.0, 0.0], [2.0, 0.0], [2.0, 3.0], [0.0, 3.0]])  # a repeat
    shifted = offset_polyline(path, 0.1)
    assert len(shifted) == 4  # the turn in place is dropped; both corners mitred
    for point in np.linspace(shifted[:-1], shifted[1:], 11).reshape(-1, 2):
        gap = min(
            distance_to_segment(point, a, b) for a, b in zip(path[1:-1], path[2:], strict=True)
        )
        assert gap == pytest.approx(0.1, abs=1e-9)
    # The same corridor walked the other way keeps the same side.
    there = offset_polyline(np.array([[0.0, 0.0], [2.0, 0.0]]), 0.1)
    back = offset_polyline(np.array([[2.0, 0.0], [0.0, 0.0]]), 0.1)
    assert np.allclose(there, back[::-1])
    assert np.allclose(offset_polyline(path, 0.0), path[1:])
    assert path_slots(5) == [1, -1, 2, -2, 3]


def test_every_agent_on_the_same_path_shows_on_the_map(scene):
    graph = scene.viewpoint_graph
    route = np.asarray(graph.positions)[:3][:, [0, 2]]
    names = ["Dreamwalker", "greedy", "oracle", "random"]
    image = episode_map(scene, {name: route for name in names}, route, route[0], route[-1])
    frame = map_frame(scene.layout, scene.navigator.grid, scene.mesh)
    pixels = image[: frame.height].reshape(-1, 3)
    for i, name in enumerate(names):
        color = EXTRA_PATH_COLORS[i]
        assert (pixels == color).all(axis=1).sum() > 20, f"{name}'s path is hidden"
    for color in (START_COLOR, GOAL_COLOR):
        assert (pixels == color).all(axis=1).any()
    assert image.shape[0] > frame.height  # the key band


# --- the search tree -------------------------------------------------------------------------


def toy_tree() -> Node:
    """A root with a stop and ten goes, far apart (long, nearly flat edges), some with
    children."""

    def node(depth, visits, value, terminal=False):
        return Node(None, depth, np.zeros(1), 0.0, visits=visits, value=value, terminal=terminal)

    root = node(0, 120, 0.2)
    root.edges[0] = Edge(0, True, 3, -1.0, -1.0, node(1, 3, 0.0, terminal=True))
    for action in range(1, 11):
        child = node(1, 10 + action, 0.1 * action - 0.5)
        root.edges[action] = Edge(action, False, 10 + action, child.value, 0.1, child)
        for grand in range(3):
            leaf = node(2, 2 + grand, 0.05 * grand)
            child.edges[100 + grand] = Edge(100 + grand, False, 2 + grand, leaf.value, 0.0, leaf)
    return root


def label_boxes(svg: str) -> list[tuple[float, float, float, float, ElementTree.Element]]:
    """``(x0, y0, x1, y1, shape)`` of every ``N=`` label (width 0.6 em a character, from the
    baseline up 0.8 em and down 0.25 em) with its node's shape."""
    boxes = []
    for group in ElementTree.fromstring(svg).iter(f"{SVG}g"):
        label = group.find(f"{SVG}text[@class='visits']")
        if label is None:
            continue
        size = float(label.get("font-size"))
        half = 0.3 * size * len(label.text)
        x, y = float(label.get("x")), float(label.get("y"))
        shape = group.find(f"{SVG}circle")
        if shape is None:
            shape = group.find(f"{SVG}rect")
        boxes.append((x - half, y - 0.8 * size, x + half, y + 0.25 * size, shape))
    return boxes


def segments(svg: str) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """Every drawn line (edges and the chosen edge's halo): ends and stroke width."""
    out = []
    for line in ElementTree.fromstring(svg).iter(f"{SVG}line"):
        a = np.array([float(line.get("x1")), float(line.get("y1"))])
        b = np.array([float(line.get("x2")), float(line.get("y2"))])
        out.append((a, b, float(line.get("stroke-width"))))
    return out


def assert_labels_clear_of_edges(svg: str) -> None:
    """Every ``N=`` label lies inside its node's shape, no edge runs through it, and the
    shapes are drawn after (over) every line."""
    boxes = label_boxes(svg)
    assert boxes, "no N= labels"
    order = [
        e.tag for e in ElementTree.fromstring(svg).iter() if e.tag in (f"{SVG}line", f"{SVG}g")
    ]
    assert f"{SVG}line" not in order[order.index(f"{SVG}g") :], "a line is drawn over a node"
    for x0, y0, x1, y1, shape in boxes:
        for a, b, _ in segments(svg):
            for p in np.linspace(a, b, 400):
                inside = x0 <= p[0] <= x1 and y0 <= p[1] <= y1
                assert not inside, f"label box {(x0, y0, x1, y1)} lies on the edge {a}-{b}"
        corners = [(x0, y0), (x1, y0), (x0, y1), (x1, y1)]
        if shape.tag == f"{SVG}circle":
            cx, cy, r = (float(shape.get(k)) for k in ("cx", "cy", "r"))
            assert all(math.hypot(x - cx, y - cy) <= r for x, y in corners), "label spills out"
        else:
            left, top = float(shape.get("x")), float(shape.get("y"))
            side = float(shape.get("width"))
            assert all(left <= x <= left + side and top <= y <= top + side for x, y in corners)


def test_tree_labels_sit_inside_their_nodes_clear_of_every_edge():
    svg = tree_svg(toy_tree(), chosen=4, decision=1, max_nodes=40)
    assert_labels_clear_of_edges(svg)
    assert len(label_boxes(svg)) == 1 + 11 + 28  # root, its 11 children, then 28 of 30 leaves
    assert "40 of 42 tree nodes drawn" in svg
    # Edges stop at the node borders: none reaches into the root's circle.
    root = ElementTree.fromstring(svg).find(f"{SVG}g/{SVG}circle")
    centre = np.array([float(root.get("cx")), float(root.get("cy"))])
    for a, b, _ in segments(svg):
        assert (
            min(np.linalg.norm(a - centre), np.linalg.norm(b - centre)) >= RADIUS_PX - 0.1
        )  # 0.1: coordinates are rounded


# --- panoramas -------------------------------------------------------------------------------


def test_views_are_named_by_heading():
    labels = [view_label(k) for k in range(NUM_VIEWS)]
    assert labels == ["ahead", "+30°", "+60°", "right", "+120°", "+150°", "behind", "-150°",
                      "-120°", "left", "-60°", "-30°"]  # fmt: skip


def test_panorama_picture_has_a_heading_band_over_its_strips(panorama):
    picture = panorama_picture(panorama, min_width_px=768)
    s = panorama.rgb.shape[1]
    scale = math.ceil(768 / (NUM_VIEWS * s))
    band = picture.shape[0] - 3 * s * scale
    assert band > 10 and picture.shape[1] == NUM_VIEWS * s * scale
    view_px = s * scale
    for i in range(NUM_VIEWS):  # a tick under every view's label, at the view's centre
        column = int((i + 0.5) * view_px)
        assert (picture[band - 3, column - 1 : column + 2] == TICK).all(axis=1).any()
        assert (picture[: band - 5, i * view_px : (i + 1) * view_px] < 128).any(), "no text"


def black_rows(pixels: np.ndarray) -> int:
    return int((pixels.max(axis=(1, 2)) < 8).sum())


def test_equirect_picture_keeps_only_the_covered_rows_ahead_in_the_middle(panorama):
    s = panorama.rgb.shape[1]
    mapping = ViewEquirectMap.build(s, 2 * s)
    rgb, _, _ = mapping.views_to_equirect(panorama.rgb, panorama.depth, panorama.semantic)
    assert black_rows(rgb) >= rgb.shape[0] // 3  # the uncropped panorama has black bands
    rows = covered_rows(mapping.covered)
    picture = equirect_picture(rgb, mapping.covered, min_width_px=768)
    scale = picture.shape[1] // rgb.shape[1]
    band = picture.shape[0] - (rows.stop - rows.start) * scale
    body = picture[band:]
    assert black_rows(body) == 0
    # The picture's middle column is the panorama's column 0: the heading.
    middle = picture.shape[1] // 2
    assert (body[::scale, middle] == rgb[rows, 0]).all()
    assert (body[::scale, middle - 1] == rgb[rows, -1]).all()


# --- settings against the preset -------------------------------------------------------------


def test_settings_table_lists_exactly_the_settings_that_differ(test_config):
    assert preset_differences(test_config) == []
    assert "Every setting is the <b>test</b> preset's" in settings_table_html(test_config)
    config = override(test_config, "agent.search.iterations", 4)
    config = override(config, "world.render.view_size_px", 24)
    assert preset_differences(config) == [
        ("agent.search.iterations", test_config.agent.search.iterations, 4),
        ("world.render.view_size_px", 16, 24),
    ]
    table = settings_table_html(config)
    assert re.findall(r"<tr><th>([^<]+)</th><td>", table) == [
        "agent.search.iterations",
        "world.render.view_size_px",
    ]
    assert "AgentConfig" not in table and "{" not in table


def test_save_panorama_png_writes_the_picture(panorama, tmp_path):
    path = save_panorama_png(panorama, tmp_path / "sub" / "pano.png")
    assert np.array_equal(np.asarray(Image.open(path)), panorama_picture(panorama))
