"""The environment graph (world_model/graph.py): start frame, merging, edges and their features,
visits, immutability under branching, shortest paths, long chains."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from dreamwalker.perception.heatmap import Waypoint, polar_offset, waypoint_position
from dreamwalker.world_model.graph import EnvironmentGraph, GraphConfig, StartFrame

D = 8
IDENTITY = StartFrame((0.0, 0.0), 0.0)


def feat(value: float = 1.0) -> np.ndarray:
    return np.full(D, value, dtype=np.float32)


def toward(agent_xz, heading: float, targets) -> list[Waypoint]:
    """Waypoints that ``waypoint_position`` puts at the given world ``(x, z)`` targets."""
    return [Waypoint(*polar_offset(np.asarray(agent_xz), heading, np.asarray(t))) for t in targets]


def start_at(targets, frame: StartFrame = IDENTITY, config: GraphConfig | None = None):
    origin = np.array(frame.origin_xz)
    return EnvironmentGraph.start(
        frame, feat(0.0), toward(origin, frame.heading_rad, targets), frame.heading_rad, config
    )


def visit_at(graph, node, world_xz, targets, heading=0.0, value=1.0, **kw):
    return graph.visit(
        node, world_xz, heading, feat(value), toward(world_xz, heading, targets), **kw
    )


def check_invariants(graph: EnvironmentGraph) -> None:
    """What every graph must satisfy, checked from the public views only."""
    n = graph.num_nodes
    positions, mask, features = graph.positions, graph.visited_mask, graph.features
    assert positions.shape == (n, 2) and mask.shape == (n,) and features.shape == (n, D)
    assert features.dtype == np.float32 and graph.edge_index.dtype == np.int64
    assert mask.sum() == graph.num_visited == len(graph.visited_ids)
    assert sorted(graph.visited_ids + graph.candidate_ids) == list(range(n))
    assert not features[~mask].any()
    index = graph.edge_index
    assert index.shape == (2, 2 * graph.num_edges)
    assert graph.edge_features.shape == (2 * graph.num_edges, 3)
    pairs = set(zip(index[0].tolist(), index[1].tolist(), strict=True))
    assert len(pairs) == index.shape[1], "duplicate directed edge"
    for u, v in pairs:
        assert u != v and (v, u) in pairs
        assert v in graph.neighbours(u) and mask[u] | mask[v], "candidates never touch"
    assert sum(len(graph.neighbours(i)) for i in range(n)) == index.shape[1]
    for i in graph.candidate_ids:
        assert graph.predictors(i) and all(mask[p] for p in graph.predictors(i))
    for k, (u, v) in enumerate(index.T):
        d = positions[v] - positions[u]
        theta = math.atan2(-d[0], -d[1])
        expected = [math.cos(theta), math.sin(theta), math.hypot(*d)]
        np.testing.assert_allclose(graph.edge_features[k], expected, atol=1e-5)


# ---- frame --------------------------------------------------------------------------------


@pytest.mark.parametrize("heading", [0.0, 0.7, -2.9, math.pi, 5.0])
def test_frame_round_trips(heading):
    rng = np.random.default_rng(1)
    frame = StartFrame(np.array([3.5, -1.25]), heading)
    world = rng.uniform(-20, 20, (4, 3, 2))
    local = frame.to_local(world)
    assert local.shape == world.shape
    np.testing.assert_allclose(frame.to_world(local), world, atol=1e-12)
    np.testing.assert_allclose(frame.to_local(frame.to_world(world)), world, atol=1e-12)
    np.testing.assert_allclose(
        np.linalg.norm(local, axis=-1), np.linalg.norm(world - [3.5, -1.25], axis=-1)
    )
    hs = rng.uniform(-10, 10, 50)
    back = frame.heading_to_world(frame.heading_to_local(hs))
    np.testing.assert_allclose(np.cos(back - hs), 1.0, atol=1e-12)
    assert frame.heading_to_local(heading) == pytest.approx(0.0, abs=1e-12)
    assert isinstance(frame.heading_to_local(0.1), float)
    assert np.all((frame.heading_to_local(hs) >= -math.pi) & (frame.heading_to_local(hs) < math.pi))


def test_frame_axes_follow_the_start_pose():
    frame = StartFrame((2.0, 5.0), 1.1)
    origin = np.array(frame.origin_xz)
    ahead = waypoint_position(origin, 1.1, 0.0, 2.0)
    left = waypoint_position(origin, 1.1, 1.5 * math.pi, 1.0)  # 270 deg clockwise = 90 left
    np.testing.assert_allclose(frame.to_local(origin), [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(frame.to_local(ahead), [0.0, -2.0], atol=1e-12)
    np.testing.assert_allclose(frame.to_local(left), [-1.0, 0.0], atol=1e-12)
    assert frame.heading_to_local(1.1 + 0.5) == pytest.approx(0.5)


# ---- start and merging -----------------------------------------------------------------------


def test_start_graph_in_a_rotated_frame():
    frame = StartFrame((4.0, -3.0), -0.6)
    cands = [Waypoint(0.0, 2.0), Waypoint(math.pi / 2, 1.5), Waypoint(math.pi, 3.0)]
    graph = EnvironmentGraph.start(frame, feat(), cands, -0.6)
    assert graph.num_nodes == 4 and graph.num_visited == 1 and graph.num_edges == 3
    assert graph.visited_ids == (0,) and graph.candidate_ids == (1, 2, 3) and graph.current == 0
    np.testing.assert_allclose(graph.positions[0], [0.0, 0.0])
    np.testing.assert_allclose(graph.positions[1], [0.0, -2.0], atol=1e-12)  # straight ahead
    np.testing.assert_allclose(graph.positions[2], [1.5, 0.0], atol=1e-12)  # to the right
    np.testing.assert_allclose(graph.positions[3], [0.0, 3.0], atol=1e-12)  # behind
    for i, w in zip((1, 2, 3), cands, strict=True):
        world = waypoint_position(np.array(frame.origin_xz), -0.6, w.angle_rad, w.distance_m)
        np.testing.assert_allclose(graph.world_position(i), world, atol=1e-12)
        assert graph.predictors(i) == (0,) and not graph.is_visited(i)
    assert graph.heading(0) == pytest.approx(0.0) and math.isnan(graph.heading(1))
    assert graph.feature(1) is None and graph.feature(0).dtype == np.float32
    check_invariants(graph)


def test_candidate_at_0p3_m_merges_and_at_0p7_m_does_not():
    graph = start_at([(0.0, -2.0), (2.0, 0.0)])  # node 1 ahead, node 2 right
    graph, a = visit_at(graph, 1, (0.0, -2.0), [])
    assert a == 1
    near, n_near = visit_at(graph, a, (0.0, -2.0), [(1.7, -0.15)])  # 0.34 m from node 2
    assert near.num_nodes == graph.num_nodes and n_near == a
    assert near.has_edge(1, 2) and near.predictors(2) == (0, 1)
    far, _ = visit_at(graph, a, (0.0, -2.0), [(2.0, -0.7)])  # 0.7 m from node 2
    assert far.num_nodes == graph.num_nodes + 1 and not far.has_edge(1, 2)
    assert far.neighbours(far.num_nodes - 1) == (1,) and far.predictors(2) == (0,)
    exact, _ = visit_at(graph, a, (0.0, -2.0), [(2.0, -0.3)])
    assert exact.num_nodes == graph.num_nodes and exact.has_edge(1, 2)
    # Into a visited node: the start; the edge 0-1 exists already, so nothing is added.
    back, _ = visit_at(graph, a, (0.0, -2.0), [(0.2, -0.2)])
    assert (back.num_nodes, back.num_edges) == (graph.num_nodes, graph.num_edges)
    for g in (near, far, exact, back):
        check_invariants(g)


def test_merge_rules_nearest_self_same_visit_and_disabled():
    graph = start_at([(1.0, -2.0), (1.6, -2.0)])  # 0.6 m apart, both kept
    assert graph.num_nodes == 3
    # A point 0.25 m from node 1 and 0.35 m from node 2 merges into the nearer node 1.
    merged, _ = visit_at(graph, 1, (1.0, -2.0), [(1.25, -2.0)])
    assert merged.num_nodes == 3 and not merged.has_edge(1, 2)  # it fell on node 1 itself
    merged, _ = visit_at(graph, 2, (1.6, -2.0), [(1.25, -2.0)])
    assert merged.num_nodes == 3 and merged.has_edge(2, 1)
    # Two predictions of one visit that lie close together become one candidate.
    pair = start_at([(0.0, -2.0), (0.2, -2.1)])
    assert pair.num_nodes == 2 and pair.num_edges == 1
    # A prediction within the radius of the visiting node itself is dropped.
    self_hit = start_at([(0.0, -0.3)])
    assert self_hit.num_nodes == 1 and self_hit.num_edges == 0
    off = start_at([(0.0, -2.0), (0.2, -2.1)], config=GraphConfig(merge_radius_m=0.0))
    assert off.num_nodes == 3
    with pytest.raises(ValueError):
        GraphConfig(merge_radius_m=-1.0)


def test_merging_is_found_across_cell_borders_and_hash_buckets():
    rng = np.random.default_rng(3)
    for buckets in (1, 7, 256):
        config = GraphConfig(spatial_buckets=buckets)
        graph = start_at([], config=config)
        points = rng.uniform(-6, 6, (60, 2))
        for p in points:
            graph, _ = visit_at(graph, 0, (0.0, 0.0), [p])
        positions = graph.positions
        # No two nodes closer than the radius, and every point has a node within the radius
        # (or is within the radius of the start, where it was dropped).
        d = np.linalg.norm(positions[:, None] - positions[None], axis=-1)
        assert d[np.triu_indices(len(d), 1)].min() > 0.5
        assert np.linalg.norm(points[:, None] - positions[None], axis=-1).min(1).max() <= 0.5
        check_invariants(graph)


# ---- edges ------------------------------------------------------------------------------------


def test_edges_both_ways_with_matching_features():
    frame = StartFrame((1.0, 1.0), 0.4)
    cands = [Waypoint(0.0, 2.0), Waypoint(1.5 * math.pi, 1.0)]  # ahead 2 m; left 1 m
    graph = EnvironmentGraph.start(frame, feat(), cands, 0.4)
    index, edge = graph.edge_index, graph.edge_features
    assert index.tolist() == [[0, 1, 0, 2], [1, 0, 2, 0]]
    np.testing.assert_allclose(edge[0], [1.0, 0.0, 2.0], atol=1e-6)  # 0 -> ahead: theta 0
    np.testing.assert_allclose(edge[1], [-1.0, 0.0, 2.0], atol=1e-6)  # back: theta pi
    np.testing.assert_allclose(edge[2], [0.0, 1.0, 1.0], atol=1e-6)  # 0 -> left: theta pi/2
    np.testing.assert_allclose(edge[3], [0.0, -1.0, 1.0], atol=1e-6)
    assert edge.dtype == np.float32
    rng = np.random.default_rng(0)
    for _ in range(6):
        c = graph.candidate_ids[-1]
        targets = rng.uniform(-3, 3, (4, 2)) + graph.world_position(c)
        graph, _ = graph.visit(
            c, graph.world_position(c), 0.4, feat(), toward(graph.world_position(c), 0.4, targets)
        )
    check_invariants(graph)
    arrays = graph.arrays()
    assert arrays.edge_index is graph.edge_index and arrays.features is graph.features


# ---- visits -----------------------------------------------------------------------------------


def test_visiting_a_candidate_keeps_its_id_and_edges():
    graph = start_at([(0.0, -2.0), (2.0, 0.0)])
    graph, _ = visit_at(graph, 2, (2.0, 0.0), [(2.0, -2.0)])  # node 3, predicted by 2
    graph, _ = visit_at(graph, 1, (0.0, -2.0), [(1.9, -2.1)])  # merges into 3
    assert graph.neighbours(3) == (2, 1) and graph.predictors(3) == (2, 1)
    before_edges = graph.num_edges
    child, reached = visit_at(graph, 3, (2.1, -1.8), [(2.1, -3.8)], heading=0.3, value=7.0)
    assert reached == 3 and child.current == 3
    assert child.neighbours(3)[:2] == (2, 1) and child.num_edges == before_edges + 1
    assert child.is_visited(3) and not child.is_imagined(3)
    np.testing.assert_allclose(child.position(3), [2.1, -1.8])  # where the agent stands
    assert child.heading(3) == pytest.approx(0.3) and child.feature(3)[0] == 7.0
    assert child.num_visited == graph.num_visited + 1 and child.predictors(3) == (2, 1)
    check_invariants(child)
    dream, _ = visit_at(graph, 3, (2.0, -2.0), [], imagined=True)
    assert dream.is_imagined(3) and dream.imagined_mask.tolist().count(True) == 1


def test_a_moved_node_merges_at_its_new_place_only():
    graph = start_at([(0.0, -2.0)])
    moved, _ = visit_at(graph, 1, (1.5, -2.5), [])  # it was predicted 1.58 m from here
    old_spot, _ = visit_at(moved, 0, (0.0, 0.0), [(0.0, -2.1)])
    assert old_spot.num_nodes == 3 and old_spot.neighbours(2) == (0,)
    new_spot, _ = visit_at(moved, 0, (0.0, 0.0), [(1.4, -2.4)])
    assert new_spot.num_nodes == 2 and new_spot.has_edge(0, 1)


def test_visit_none_merges_or_adds_a_linked_node():
    graph = start_at([(0.0, -2.0)])
    graph, _ = visit_at(graph, 1, (0.0, -2.0), [(0.0, -4.0), (2.0, -2.0)])  # 2, 3
    merged, reached = visit_at(graph, None, (0.1, -3.8), [])
    assert reached == 2 and merged.is_visited(2) and merged.num_nodes == graph.num_nodes
    new, reached = visit_at(graph, None, (-1.0, -2.5), [])  # nearest visited node: 1
    assert reached == graph.num_nodes and new.neighbours(reached) == (1,)
    assert new.is_visited(reached) and new.predictors(reached) == ()
    linked, reached = visit_at(graph, None, (-1.0, -2.5), [], came_from=0)
    assert linked.neighbours(reached) == (0,)
    # Revisiting a visited node keeps its data, but a real visit replaces an imagined one.
    dream, d = visit_at(graph, 2, (0.0, -4.0), [], value=5.0, imagined=True)
    again, r = visit_at(dream, None, (0.2, -4.0), [], value=9.0, heading=1.0, imagined=True)
    assert r == d and again.feature(d)[0] == 5.0 and again.is_imagined(d)
    real, r = visit_at(dream, d, (0.2, -4.0), [(0.2, -6.0)], value=9.0, heading=1.0)
    assert real.feature(d)[0] == 9.0 and not real.is_imagined(d)
    np.testing.assert_allclose(real.position(d), [0.0, -4.0])
    assert real.num_visited == dream.num_visited and real.num_nodes == dream.num_nodes + 1
    for g in (merged, new, linked, again, real):
        check_invariants(g)


def test_visit_checks_its_inputs_and_copies_writable_features():
    graph = start_at([(0.0, -2.0)])
    with pytest.raises(ValueError):
        graph.visit(1, (0.0, -2.0), 0.0, np.zeros(D + 1), [])
    with pytest.raises(ValueError):
        graph.visit(1, (0.0, 0.0, -2.0), 0.0, feat(), [])
    with pytest.raises(IndexError):
        graph.visit(5, (0.0, -2.0), 0.0, feat(), [])
    mine = feat(3.0)
    child, _ = graph.visit(1, (0.0, -2.0), 0.0, mine, [])
    mine[:] = -1.0
    assert child.feature(1)[0] == 3.0 and not child.feature(1).flags.writeable
    shared = feat(4.0)
    shared.setflags(write=False)
    a, _ = graph.visit(1, (0.0, -2.0), 0.0, shared, [])
    b, _ = graph.visit(1, (0.0, -2.0), 0.0, shared, [])
    assert a.feature(1) is shared and b.feature(1) is shared  # shared, not copied


# ---- immutability -------------------------------------------------------------------------------


def test_parent_is_unchanged_by_its_children():
    rng = np.random.default_rng(5)
    graph = start_at([(0.0, -2.0), (2.0, 0.0), (-2.0, 0.0)])
    for _ in range(5):
        c = graph.candidate_ids[0]
        p = graph.world_position(c)
        graph, _ = visit_at(graph, c, p, p + rng.uniform(-3, 3, (5, 2)), value=rng.normal())
    parent = graph
    views = {
        name: getattr(parent, name)
        for name in (
            "positions",
            "visited_mask",
            "imagined_mask",
            "features",
            "edge_index",
            "edge_features",
            "headings",
        )
    }
    saved = {name: array.copy() for name, array in views.items()}
    scalars = (
        parent.num_nodes,
        parent.num_edges,
        parent.num_visited,
        parent.current,
        parent.visited_ids,
        parent.candidate_ids,
        [parent.neighbours(i) for i in range(parent.num_nodes)],
        [parent.predictors(i) for i in range(parent.num_nodes)],
    )
    for array in views.values():
        assert not array.flags.writeable
        with pytest.raises(ValueError):
            array[...] = 0
    children = []
    for c in parent.candidate_ids:
        p = parent.world_position(c) + 0.2
        child, _ = visit_at(parent, c, p, p + rng.uniform(-3, 3, (5, 2)), value=9.0, imagined=True)
        grandchild, _ = visit_at(child, child.candidate_ids[-1], p + 1.0, [p + 2.5], imagined=True)
        children += [child, grandchild]
    children.append(visit_at(parent, None, (30.0, 30.0), [(31.0, 30.0)])[0])
    children.append(visit_at(parent, 0, (0.0, 0.0), [(-0.8, -0.8)])[0])
    for child in children:
        child.arrays()
        check_invariants(child)
        assert child.num_nodes >= parent.num_nodes
        np.testing.assert_array_equal(
            child.features[: parent.num_nodes][parent.visited_mask],
            parent.features[parent.visited_mask],
        )
    assert any(child.num_nodes > parent.num_nodes for child in children)
    for name, array in views.items():
        assert getattr(parent, name) is array, f"{name} was rebuilt"
        np.testing.assert_array_equal(array, saved[name])
    assert scalars == (
        parent.num_nodes,
        parent.num_edges,
        parent.num_visited,
        parent.current,
        parent.visited_ids,
        parent.candidate_ids,
        [parent.neighbours(i) for i in range(parent.num_nodes)],
        [parent.predictors(i) for i in range(parent.num_nodes)],
    )
    check_invariants(parent)


def test_pickle_round_trip_keeps_the_graph_read_only():
    graph = hand_made()
    graph.arrays()
    back = pickle.loads(pickle.dumps(graph))
    assert back.num_nodes == graph.num_nodes and back.current == graph.current
    for a, b in zip(back.arrays(), graph.arrays(), strict=True):
        np.testing.assert_array_equal(a, b)
    assert not back.feature(1).flags.writeable and not back.positions.flags.writeable
    child, _ = visit_at(back, 3, (2.0, -2.0), [(2.0, -4.0)])
    check_invariants(child)
    assert back.num_nodes == graph.num_nodes


# ---- paths --------------------------------------------------------------------------------------


def hand_made() -> EnvironmentGraph:
    """0 (0,0) visited; 1 (0,-2) visited; 2 (3,0) visited; 3 (2,-2) candidate predicted by 1 and
    2; 4 (0,-4) candidate predicted by 1."""
    graph = start_at([(0.0, -2.0), (3.0, 0.0)])
    graph, _ = visit_at(graph, 1, (0.0, -2.0), [(2.0, -2.0), (0.0, -4.0)])
    graph, _ = visit_at(graph, 2, (3.0, 0.0), [(2.1, -2.1)])
    assert graph.visited_ids == (0, 1, 2) and graph.candidate_ids == (3, 4)
    assert graph.neighbours(3) == (1, 2)
    return graph


def test_shortest_paths_on_a_hand_made_graph():
    graph = hand_made()
    assert graph.shortest_path(0, 3) == [0, 1, 3]  # 4.0 m, vs 0-2-3 at 5.2 m
    assert graph.path_length([0, 1, 3]) == pytest.approx(4.0)
    # 1 -> 3 -> 2 (4.2 m) would pass through candidate 3: walking goes 1 -> 0 -> 2 (5 m).
    assert graph.shortest_path(1, 2) == [1, 0, 2]
    assert graph.path_length(graph.shortest_path(1, 2)) == pytest.approx(5.0)
    assert graph.shortest_path(3, 4) == [3, 1, 4]  # candidates may start and end a path
    assert graph.shortest_path(4, 2) == [4, 1, 0, 2]
    assert graph.shortest_path(2, 2) == [2] and graph.path_length([2]) == 0.0
    with pytest.raises(IndexError):
        graph.shortest_path(0, 9)


def test_shortest_paths_match_dijkstra_over_visited_interiors():
    rng = np.random.default_rng(11)
    graph = start_at(rng.uniform(-3, 3, (5, 2)))
    for _ in range(12):
        c = int(rng.choice(graph.candidate_ids))
        p = graph.world_position(c)
        graph, _ = visit_at(graph, c, p + rng.uniform(-0.2, 0.2, 2), p + rng.uniform(-3, 3, (5, 2)))
    n, index, length = graph.num_nodes, graph.edge_index, graph.edge_features[:, 2]
    for a in range(n):
        for b in range(n):
            allowed = graph.visited_mask.copy()
            allowed[[a, b]] = True
            keep = allowed[index[0]] & allowed[index[1]]
            # A candidate endpoint may only be left when it is the path's start.
            keep &= graph.visited_mask[index[0]] | (index[0] == a)
            matrix = csr_matrix(
                (length[keep].astype(np.float64), (index[0][keep], index[1][keep])), shape=(n, n)
            )
            expected = dijkstra(matrix, indices=a)[b]
            path = graph.shortest_path(a, b)
            assert path and path[0] == a and path[-1] == b
            assert all(graph.has_edge(u, v) for u, v in zip(path, path[1:], strict=False))
            assert all(graph.is_visited(i) for i in path[1:-1])
            assert graph.path_length(path) == pytest.approx(expected, abs=1e-4)


# ---- long chains ------------------------------------------------------------------------------


@pytest.mark.parametrize("steps", [50, 80])
def test_a_chain_of_visits_stays_consistent(steps):
    """Walk 2 m steps straight ahead (local -z); each visit predicts ahead, left, right, behind
    and ahead-left (45 deg). Behind merges into the previous node (edge already there), the
    rest are new: the start adds 5 candidates, every visit 4 nodes and 4 edges. (80 steps make
    326 nodes, past the 256 that two levels of the 16-wide storage tries hold.)"""
    frame = StartFrame((10.0, -4.0), 2.0)
    waypoints = [
        Waypoint(0.0, 2.0),
        Waypoint(1.5 * math.pi, 2.0),
        Waypoint(0.5 * math.pi, 2.0),
        Waypoint(math.pi, 2.0),
        Waypoint(1.75 * math.pi, 2.0),
    ]
    graph = EnvironmentGraph.start(frame, feat(1.0), waypoints, 2.0)
    visited = [0]
    for k in range(1, steps + 1):
        ahead = graph.neighbours(visited[-1])[0] if k == 1 else graph.neighbours(visited[-1])[1]
        assert graph.position(ahead) == pytest.approx([0.0, -2.0 * k], abs=1e-9)
        graph, reached = graph.visit(
            ahead, graph.world_position(ahead), 2.0, feat(k + 1.0), waypoints
        )
        assert reached == ahead
        visited.append(reached)
        assert graph.num_nodes == 6 + 4 * k and graph.num_edges == 5 + 4 * k
        assert graph.num_visited == k + 1
    check_invariants(graph)
    assert graph.visited_ids == tuple(visited)
    assert graph.num_edges == graph.num_nodes - 1  # a tree
    np.testing.assert_allclose(graph.positions[visited, 1], -2.0 * np.arange(steps + 1), atol=1e-9)
    np.testing.assert_allclose(graph.features[visited, 0], np.arange(1, steps + 2))
    path = graph.shortest_path(0, visited[-1])
    assert path == visited and graph.path_length(path) == pytest.approx(2.0 * steps)
    far = graph.world_position(visited[-1])
    np.testing.assert_allclose(frame.to_local(far), [0.0, -2.0 * steps], atol=1e-9)
