"""Waypoint predictor targets: true neighbours, the sector rule, free range, the heatmap."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dreamwalker.perception.heatmap import (
    ANGLE_BIN_RAD,
    angle_to_bin,
    bin_distance,
    distance_to_bin,
    polar_offset,
    waypoint_position,
)
from dreamwalker.perception.waypoint_targets import (
    WaypointTargetConfig,
    free_range_by_angle,
    select_farthest_per_sector,
    true_neighbours,
    waypoint_target,
)
from dreamwalker.world.navigation import Navigator
from dreamwalker.world.scene import load_scene
from dreamwalker.world.toy_scenes import boxes_to_mesh, shell, two_room_mesh
from dreamwalker.world.viewpoints import ViewpointGraph

WALL_LO, WALL_HI = 0.05, 3.95  # inner faces of the 4 x 4 m box room's walls (0.1 m thick)
RADIUS = 0.10
CELL = 0.05


@pytest.fixture(scope="module")
def box() -> Navigator:
    return Navigator(boxes_to_mesh(shell(4.0, 4.0), "box"))


@pytest.fixture(scope="module")
def two_room() -> Navigator:
    return Navigator(two_room_mesh())


@pytest.fixture(scope="module")
def house(test_config):
    return load_scene("house/00000", test_config.world)


def at(x: float, z: float) -> np.ndarray:
    return np.array([x, 0.0, z])


def polar_point(x: float, z: float, heading: float, angle_deg: float, distance: float):
    return waypoint_position(np.array([x, z]), heading, math.radians(angle_deg), distance)


# --------------------------------------------------------------------------------------------
# Free range
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("heading_deg", [0.0, 30.0, -60.0])
def test_free_range_toward_walls_is_wall_distance_minus_radius(box, heading_deg):
    heading = math.radians(heading_deg)
    x, z = 1.0, 1.5
    free = free_range_by_angle(box, at(x, z), heading)
    assert free.shape == (120,) and free.dtype == np.float32
    # The bin facing world heading w is (heading - w) / 3 deg clockwise of the agent's heading.
    walls = {0.0: z - WALL_LO, -90.0: WALL_HI - x, 180.0: WALL_HI - z, 90.0: x - WALL_LO}
    for world_deg, wall in walls.items():
        i = angle_to_bin(math.radians(heading_deg - world_deg))
        expected = min(wall - RADIUS, 3.0)
        assert abs(free[i] - expected) <= CELL + 1e-3, (world_deg, free[i], expected)


def test_free_range_ends_at_the_navigable_border(box):
    position, heading = at(0.7, 2.6), 0.4
    free = free_range_by_angle(box, position, heading)
    for i in range(120):
        angle = i * ANGLE_BIN_RAD
        inside = waypoint_position(position[[0, 2]], heading, angle, free[i] - 0.005)
        assert box.grid.is_navigable_xz(inside), i
        if free[i] < 3.0:
            outside = waypoint_position(position[[0, 2]], heading, angle, free[i] + 0.005)
            assert not box.grid.is_navigable_xz(outside), i


def test_free_range_is_capped_and_zero_off_the_navigable_area(box):
    # From near one corner the diagonal toward the far corner is open for ~5 m: capped at 3.
    free = free_range_by_angle(box, at(0.3, 0.3), 0.0)
    assert free[angle_to_bin(math.radians(135.0))] == pytest.approx(3.0)
    assert free.max() <= 3.0
    assert np.all(free_range_by_angle(box, at(-1.0, 2.0), 0.3) == 0.0)
    assert np.all(free_range_by_angle(box, at(2.0, 2.0), 0.0, max_m=1.0) == pytest.approx(1.0))


def test_spread_takes_the_best_ray_of_the_bin(two_room):
    position, heading = at(3.0, 1.7), 0.1
    centre = free_range_by_angle(two_room, position, heading)
    spread = free_range_by_angle(two_room, position, heading, spread_bins=0.5)
    assert np.all(spread >= centre - 1e-6)
    assert np.any(spread > centre + 0.1)  # the door jambs cut some centre rays short


# --------------------------------------------------------------------------------------------
# The sector rule
# --------------------------------------------------------------------------------------------


def test_farthest_per_sector_hand_case():
    x, z, heading = 0.0, 0.0, 0.0
    pts = np.array(
        [
            polar_point(x, z, heading, 0.0, 1.0),  # A: on the way to B (10 deg off) -> dropped
            polar_point(x, z, heading, 10.0, 2.0),  # B: kept (D is 25 deg from it)
            polar_point(x, z, heading, 90.0, 1.5),  # C: alone -> kept
            polar_point(x, z, heading, 345.0, 2.0),  # D: 15 deg from A, farther -> kept
            polar_point(x, z, heading, 200.0, 2.5),  # E: kept
            polar_point(x, z, heading, 181.0, 2.5),  # F: 19 deg from E, as far, later -> dropped
        ]
    )
    kept = select_farthest_per_sector(np.array([x, z]), heading, pts)
    np.testing.assert_allclose(kept, pts[[1, 2, 3, 4]])
    again = select_farthest_per_sector(np.array([x, z]), heading, kept)
    np.testing.assert_allclose(again, kept)
    np.testing.assert_allclose(select_farthest_per_sector(np.array([x, z]), 1.3, pts), kept)


def test_farthest_per_sector_wraps_and_handles_empty():
    here = np.array([1.0, 1.0])
    near = polar_point(1.0, 1.0, 0.5, 5.0, 1.0)
    far = polar_point(1.0, 1.0, 0.5, 355.0, 2.5)
    kept = select_farthest_per_sector(here, 0.5, np.array([near, far]))
    np.testing.assert_allclose(kept, [far])
    assert select_farthest_per_sector(here, 0.0, np.zeros((0, 2))).shape == (0, 2)


# --------------------------------------------------------------------------------------------
# The heatmap
# --------------------------------------------------------------------------------------------


def test_peak_and_gaussian_wrap_around(box):
    position, heading = at(2.0, 2.0), 0.0
    neighbour = polar_point(2.0, 2.0, heading, 0.0, 1.25)  # bin (0, 4)
    target = waypoint_target(box, position, heading, np.array([neighbour]))
    assert target.shape == (120, 12) and target.dtype == np.float32
    assert np.unravel_index(np.argmax(target), target.shape) == (0, 4)
    assert target[0, 4] == pytest.approx(1.0)
    assert target[1, 4] == pytest.approx(math.exp(-0.5 * 0.25))
    assert target[119, 4] == pytest.approx(target[1, 4])  # wraps across bin 0
    assert target[118, 4] == pytest.approx(math.exp(-0.5))
    assert target[0, 5] == pytest.approx(math.exp(-0.5))
    assert target[0, 3] == pytest.approx(math.exp(-0.5))
    assert target[60, 4] < 1e-6


def test_overlapping_neighbours_take_the_max_not_the_sum(box):
    position, heading = at(2.0, 2.0), 0.0
    a = polar_point(2.0, 2.0, heading, 0.0, 1.0)
    b = polar_point(2.0, 2.0, heading, 24.0, 1.0)  # 8 bins apart, beyond the 20 deg sector
    target = waypoint_target(box, position, heading, np.array([a, b]))
    assert target[0, 3] == pytest.approx(1.0) and target[8, 3] == pytest.approx(1.0)
    assert target[4, 3] == pytest.approx(math.exp(-0.5 * 4.0))
    assert target.max() == pytest.approx(1.0)


def test_nearer_neighbour_in_the_same_direction_is_no_target(box):
    position, heading = at(2.0, 2.0), 0.0
    near = polar_point(2.0, 2.0, heading, 90.0, 0.75)
    far = polar_point(2.0, 2.0, heading, 96.0, 1.5)
    target = waypoint_target(box, position, heading, np.array([near, far]))
    assert target[32, 5] == pytest.approx(1.0)
    assert target[30, 2] < 0.5  # only the far one's tail


def test_neighbour_behind_a_wall_is_zeroed(two_room):
    # Agent in the left room, the neighbour straight through the wall at x = 4.
    position, heading = at(3.0, 1.0), 0.0
    behind = np.array([[5.0, 1.0]])
    angle, distance = polar_offset(position[[0, 2]], heading, behind[0])
    i, j = angle_to_bin(angle), distance_to_bin(distance)
    assert (i, j) == (30, 7)
    target = waypoint_target(two_room, position, heading, behind)
    assert target[i, j] == 0.0
    assert target.max() < 1e-4  # only far tails in front of the wall remain
    free = free_range_by_angle(two_room, position, heading, spread_bins=0.5)
    beyond = bin_distance(np.arange(12))[None, :] > free[:, None]
    assert np.all(target[beyond] == 0.0)
    # The same neighbour distance through the doorway keeps its peak.
    position = at(3.0, 1.95)
    target = waypoint_target(two_room, position, heading, np.array([[5.0, 1.95]]))
    assert target[30, 7] == pytest.approx(1.0)


def test_no_neighbours_and_clamped_distances(box):
    empty = waypoint_target(box, at(2.0, 2.0), 0.0, np.zeros((0, 2)))
    assert empty.shape == (120, 12) and not empty.any()
    # A neighbour 0.1 m away falls in the first distance bin.
    near = polar_point(2.0, 2.0, 0.0, 45.0, 0.1)
    target = waypoint_target(box, at(2.0, 2.0), 0.0, np.array([near]))
    assert target[15, 0] == pytest.approx(1.0)


def test_sigma_zero_gives_single_cells(box):
    config = WaypointTargetConfig(sigma_angle_bins=0.0, sigma_distance_bins=0.0)
    neighbour = polar_point(2.0, 2.0, 0.0, 90.0, 1.5)
    target = waypoint_target(box, at(2.0, 2.0), 0.0, np.array([neighbour]), config)
    assert target.sum() == pytest.approx(1.0) and target[30, 5] == 1.0


def test_config_rejects_bad_values():
    with pytest.raises(ValueError):
        WaypointTargetConfig(min_distance_m=2.0, max_distance_m=1.0)
    with pytest.raises(ValueError):
        WaypointTargetConfig(free_range_step_m=0.0)


# --------------------------------------------------------------------------------------------
# True neighbours
# --------------------------------------------------------------------------------------------


def _hand_graph(nav: Navigator) -> ViewpointGraph:
    xz = np.array(
        [
            [5.0, 1.95],  # 0: through the doorway, 2.0 m: in sight
            [5.0, 0.8],  # 1: 2.3 m behind the wall at x = 4
            [3.2, 1.95],  # 2: 0.2 m away, too near
            [1.0, 3.0],  # 3: 2.26 m, in sight past the pillar
            [7.0, 1.95],  # 4: 4.0 m, too far
            [3.0, 1.95],  # 5: the agent's own viewpoint
        ]
    )
    positions = np.stack([xz[:, 0], np.zeros(len(xz)), xz[:, 1]], axis=1)
    edges = np.array([[0, 5], [2, 5], [3, 5], [4, 5]])
    adjacency = ((5,), (), (5,), (5,), (5,), (0, 2, 3, 4))
    return ViewpointGraph(
        positions=positions,
        kinds=np.array(["grid"] * len(xz)),
        room_of=np.full(len(xz), -1),
        edges=edges,
        edge_lengths=np.linalg.norm(xz[edges[:, 0]] - xz[edges[:, 1]], axis=1),
        adjacency=adjacency,
    )


def test_true_neighbours_hand_graph(two_room):
    graph = _hand_graph(two_room)
    position = at(3.0, 1.95)
    on_graph = true_neighbours(graph, two_room, position, 5)
    np.testing.assert_allclose(on_graph, [[5.0, 1.95], [1.0, 3.0]])
    off_graph = true_neighbours(graph, two_room, position, None)
    np.testing.assert_allclose(off_graph, [[5.0, 1.95], [1.0, 3.0]])
    wide = WaypointTargetConfig(max_distance_m=4.5)
    np.testing.assert_allclose(
        true_neighbours(graph, two_room, position, None, wide),
        [[5.0, 1.95], [1.0, 3.0], [7.0, 1.95]],
    )


def test_true_neighbours_on_a_house(house):
    graph, nav = house.viewpoint_graph, house.navigator
    config = WaypointTargetConfig()
    for node in range(graph.num_nodes):
        position = graph.positions[node]
        on_graph = true_neighbours(graph, nav, position, node, config)
        off_graph = true_neighbours(graph, nav, position, None, config)
        here = position[[0, 2]]
        for points in (on_graph, off_graph):
            d = np.linalg.norm(points - here, axis=1)
            assert np.all((d >= config.min_distance_m) & (d <= config.max_distance_m))
        neighbour_xz = graph.positions[list(graph.neighbors(node))][:, [0, 2]]
        for p in on_graph:
            assert np.min(np.linalg.norm(neighbour_xz - p, axis=1)) < 1e-9
        # Graph edges are straight and clear, so on-graph neighbours are seen off the graph too.
        for p in on_graph:
            assert np.min(np.linalg.norm(off_graph - p, axis=1)) < 1e-9
        for p in off_graph:
            assert nav.line_of_sight(position, [p[0], nav.floor_y, p[1]])


def test_every_kept_house_neighbour_keeps_its_peak(house):
    graph, nav = house.viewpoint_graph, house.navigator
    rng = np.random.default_rng(3)
    for node in range(graph.num_nodes):
        position, heading = graph.positions[node], float(rng.uniform(-math.pi, math.pi))
        near = true_neighbours(graph, nav, position, node)
        target = waypoint_target(nav, position, heading, near)
        for p in select_farthest_per_sector(position[[0, 2]], heading, near):
            angle, distance = polar_offset(position[[0, 2]], heading, p)
            assert target[angle_to_bin(angle), distance_to_bin(distance)] == pytest.approx(1.0)
