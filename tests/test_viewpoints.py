"""The Matterport-like viewpoint graph (world/viewpoints.py)."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from dreamwalker.world.navigation import Navigator
from dreamwalker.world.toy_scenes import (
    grid_house_layout,
    grid_house_mesh,
    two_room_layout,
    two_room_mesh,
)
from dreamwalker.world.viewpoints import (
    ViewpointGraph,
    ViewpointGraphConfig,
    build_viewpoint_graph,
)
from nav_helpers import procedural_houses, segment_on_grid


@pytest.fixture(scope="module")
def two_room() -> Navigator:
    return Navigator(two_room_mesh())


@pytest.fixture(scope="module")
def big() -> Navigator:
    return Navigator(grid_house_mesh())


def check_graph(nav: Navigator, graph: ViewpointGraph, config: ViewpointGraphConfig) -> None:
    """Invariants every viewpoint graph must satisfy."""
    n = graph.num_nodes
    assert n >= 2 and graph.positions.shape == (n, 3)
    assert len(graph.kinds) == n and len(graph.room_of) == n and len(graph.adjacency) == n
    adjacency = coo_matrix(
        (np.ones(graph.num_edges), (graph.edges[:, 0], graph.edges[:, 1])), shape=(n, n)
    )
    assert connected_components(adjacency, directed=False)[0] == 1
    assert (graph.edges[:, 0] < graph.edges[:, 1]).all()
    assert graph.edge_lengths.max() <= config.max_edge_m + 1e-9
    for (i, j), length in zip(graph.edges, graph.edge_lengths, strict=True):
        p, q = graph.positions[i], graph.positions[j]
        assert length == pytest.approx(np.linalg.norm(p[[0, 2]] - q[[0, 2]]))
        assert segment_on_grid(nav, p, q, step_m=0.005)
        assert j in graph.neighbors(i) and i in graph.neighbors(j)
    assert all(nav.is_navigable(p) for p in graph.positions)
    assert set(graph.kinds) <= {"grid", "room", "door"}


def test_graph_on_large_scene_spacing_and_clearance(big):
    config = ViewpointGraphConfig()
    layout = grid_house_layout()
    graph = build_viewpoint_graph(big, layout, config, seed=0)
    check_graph(big, graph, config)
    assert (graph.kinds == "door").sum() == len(layout.doors)
    assert (graph.kinds == "room").sum() == len(layout.rooms)
    xz = graph.positions[:, [0, 2]]
    nearest = cKDTree(xz).query(xz, k=2)[0][:, 1]
    assert 1.5 <= float(np.median(nearest)) <= 2.6
    assert nearest.min() >= config.poisson_radius_factor * config.spacing_m - 0.05
    # about one viewpoint per (spacing^2) of navigable area
    per_vp = big.navigable_area_m2 / graph.num_nodes
    assert 2.0 < per_vp < 6.0
    clearance = big.clearance_m() + big.config.agent_radius_m
    cells = big.grid.to_cell(xz)
    grid_kind = graph.kinds == "grid"
    assert (clearance[cells[grid_kind, 0], cells[grid_kind, 1]] >= config.min_clearance_m).all()


def test_deterministic_given_seed(two_room):
    a = build_viewpoint_graph(two_room, None, seed=3)
    b = build_viewpoint_graph(two_room, None, rng=np.random.default_rng(3))
    c = build_viewpoint_graph(two_room, None, seed=4)
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.edges, b.edges)
    assert not np.array_equal(a.positions, c.positions)


def test_layout_doors_and_rooms(two_room):
    layout = two_room_layout()
    config = ViewpointGraphConfig()
    graph = build_viewpoint_graph(two_room, layout, config, seed=0)
    check_graph(two_room, graph, config)
    doors = np.flatnonzero(graph.kinds == "door")
    rooms = np.flatnonzero(graph.kinds == "room")
    assert len(doors) == 1 and len(rooms) == 2
    assert np.linalg.norm(graph.positions[doors[0], [0, 2]] - layout.doors[0].center_xz) < 0.1
    assert sorted(graph.room_of[rooms].tolist()) == [0, 1]
    for k in rooms:
        centre = layout.rooms[graph.room_of[k]].center_xz
        assert np.linalg.norm(graph.positions[k, [0, 2]] - centre) < 0.5
    left, right = graph.nearest([1.0, 0, 1.0]), graph.nearest([7.0, 0, 3.5])
    assert graph.room_of[left] == 0 and graph.room_of[right] == 1
    path = graph.shortest_path(left, right)
    assert path[0] == left and path[-1] == right
    assert doors[0] in path  # the only way between the rooms is the doorway


def test_shortest_path_matches_networkx(big):
    graph = build_viewpoint_graph(big, None, seed=1)
    reference = nx.Graph()
    for (i, j), w in zip(graph.edges, graph.edge_lengths, strict=True):
        reference.add_edge(int(i), int(j), weight=float(w))
    rng = np.random.default_rng(0)
    for _ in range(20):
        i, j = (int(v) for v in rng.integers(graph.num_nodes, size=2))
        path = graph.shortest_path(i, j)
        assert path[0] == i and path[-1] == j
        for u, v in zip(path[:-1], path[1:], strict=True):
            assert v in graph.neighbors(u)
        expected = nx.shortest_path_length(reference, i, j, weight="weight")
        assert graph.path_length(path) == pytest.approx(expected)
        assert graph.distances_from(i)[j] == pytest.approx(expected)
    assert graph.shortest_path(5, 5) == [5]


def test_without_layout_parts_are_bridged_through_doorways(two_room, big):
    # Without a layout there are no door viewpoints; the doorways must still join the rooms.
    graph = build_viewpoint_graph(two_room, None, seed=0)
    xs = graph.positions[:, 0]
    assert (xs < 4).any() and (xs > 4).any()
    check_graph(two_room, graph, ViewpointGraphConfig())
    graph = build_viewpoint_graph(big, None, seed=0)
    check_graph(big, graph, ViewpointGraphConfig())
    xz = graph.positions[:, [0, 2]]
    rooms_hit = {(int(x // 4), int(z // 4)) for x, z in xz}
    assert len(rooms_hit) == 25
    nearest = cKDTree(xz).query(xz, k=2)[0][:, 1]
    assert 1.3 <= float(np.median(nearest)) <= 2.6


def test_procedural_house_graphs():
    houses = procedural_houses((0,))
    if not houses:
        pytest.skip("world.house / world.house_mesh not available yet")
    for mesh, layout in houses:
        nav = Navigator(mesh)
        config = ViewpointGraphConfig()
        graph = build_viewpoint_graph(nav, layout, config, seed=0)
        check_graph(nav, graph, config)
        assert (graph.kinds == "door").sum() >= len(layout.doors) - 1
        assert len(set(graph.room_of[graph.room_of >= 0].tolist())) >= len(layout.rooms) - 1
