"""Navigable grid, collision with sliding, and geodesics (world/navigation.py).

The hand-made scenes (trimesh boxes) come from ``dreamwalker.world.toy_scenes``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from dreamwalker.errors import OffNavigableError, SceneFloorError
from dreamwalker.world.navigation import (
    NavigationConfig,
    Navigator,
    build_nav_grid,
    largest_component,
)
from dreamwalker.world.toy_scenes import (
    DOOR_Z,
    WALL_H,
    WALL_T,
    boxes_to_mesh,
    grid_house_mesh,
    l_room_mesh,
    shell,
    two_room_mesh,
)
from nav_helpers import procedural_houses, segment_on_grid

# --------------------------------------------------------------------------------------------
# Scenes
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def two_room() -> Navigator:
    return Navigator(two_room_mesh())


@pytest.fixture(scope="module")
def l_room() -> Navigator:
    return Navigator(l_room_mesh())


@pytest.fixture(scope="module")
def grid_house() -> Navigator:
    return Navigator(grid_house_mesh())


@pytest.fixture(scope="module")
def houses() -> list[tuple[Navigator, object]]:
    return [(Navigator(mesh), layout) for mesh, layout in procedural_houses()]


def all_navigators(two_room, l_room, grid_house, houses) -> list[Navigator]:
    return [two_room, l_room, grid_house] + [nav for nav, _ in houses]


def at(nav: Navigator, x: float, z: float) -> np.ndarray:
    return np.array([x, nav.floor_y, z])


# --------------------------------------------------------------------------------------------
# The grid
# --------------------------------------------------------------------------------------------


def test_floor_detected_under_ceiling_at_any_height():
    for dy in (0.0, -3.2, 7.5):
        grid = build_nav_grid(two_room_mesh(dy), NavigationConfig())
        assert grid.floor_y == pytest.approx(dy, abs=0.011)
        assert grid.navigable.sum() * grid.cell_m**2 > 20.0


def test_floor_override_elsewhere_is_a_floor_too_small_for_the_agent():
    with pytest.raises(SceneFloorError, match=r"floor at height 1\.00 m has 0\.00 m² clear"):
        build_nav_grid(two_room_mesh(), NavigationConfig(floor_y=1.0))


def test_interior_navigable_outside_and_obstacles_not(two_room):
    nav = two_room
    assert nav.is_navigable(at(nav, 1.0, 3.0)) and nav.is_navigable(at(nav, 7.0, 1.0))
    assert nav.is_navigable(at(nav, 1.5, 0.85))  # on the 1 cm rug
    assert nav.is_navigable(at(nav, 4.0, 1.95))  # in the doorway
    for x, z in [(-0.5, 2.0), (8.5, 2.0), (3.0, -0.3), (3.0, 4.4), (4.0, 0.7), (4.0, 3.0)]:
        assert not nav.is_navigable(at(nav, x, z)), (x, z)
    assert not nav.is_navigable(at(nav, 2.04, 2.04))  # pillar
    assert not nav.is_navigable(at(nav, 2.04, 2.04 + 0.13))  # within the radius of the pillar
    assert not nav.is_navigable(at(nav, 6.0, 2.85))  # under the table top
    assert not nav.is_navigable(at(nav, 0.08, 2.0))  # within the radius of the wall
    assert nav.is_navigable(at(nav, 0.25, 2.0))


def test_radius_erosion_band_width(two_room):
    nav = two_room
    z = 3.0
    xs = np.arange(3.5, 4.5, 0.01)
    blocked = [not nav.is_navigable(at(nav, x, z)) for x in xs]
    width = sum(blocked) * 0.01
    # wall 0.1 m + 2 x 0.1 m radius, give or take the cells the faces fall in
    assert 0.28 <= width <= 0.42


def test_thin_leg_and_tall_solid_block():
    t = WALL_T / 2
    leg = ((2.005, 0, 2.005), (2.045, 1.0, 2.045))  # 4 cm leg between cell centres
    wardrobe = ((4.0, 0, 1.0), (5.0, 2.2, 1.6))  # taller than the agent, 1 x 0.6 m
    mesh = boxes_to_mesh(shell(6.0, 4.0) + [leg, wardrobe], "legs")
    nav = Navigator(mesh)
    assert not nav.is_navigable(at(nav, 2.025, 2.025))
    assert not nav.is_navigable(at(nav, 2.025 + 0.1, 2.025))
    assert not nav.is_navigable(at(nav, 4.5, 1.3))  # inside the wardrobe: an island, dropped
    assert nav.is_navigable(at(nav, 4.5, 2.0))
    assert t > 0


def test_largest_component_keeps_biggest_region():
    mask = np.zeros((6, 10), bool)
    mask[1:3, 1:3] = True  # 4 cells
    mask[1:5, 5:9] = True  # 16 cells
    mask[4, 3] = True  # touches nothing 4-connected
    kept = largest_component(mask)
    assert kept.sum() == 16 and kept[1:5, 5:9].all()
    assert not largest_component(np.zeros((3, 3), bool)).any()


def test_large_house_grid_is_one_connected_region(grid_house):
    nav = Navigator(grid_house_mesh())
    assert nav.grid.shape[0] >= 400 and nav.grid.shape[1] >= 400
    # all 25 rooms are one connected region through their doorways
    field = nav.geodesic_field(at(nav, 2.0, 2.0))
    for r in range(5):
        for q in range(5):
            i, j = nav.grid.to_cell(np.array([r * 4 + 2.0, q * 4 + 3.5]))
            assert math.isfinite(field[i, j])


# --------------------------------------------------------------------------------------------
# Motion
# --------------------------------------------------------------------------------------------


def _random_walk(nav: Navigator, rng: np.random.Generator, steps: int):
    position = nav.sample_navigable(rng)
    heading = rng.uniform(-math.pi, math.pi)
    for _ in range(steps):
        action = rng.choice(3, p=[0.6, 0.2, 0.2])
        if action == 0:
            new, collided = nav.step_forward(position, heading)
            yield position, new, collided
            position = new
        else:
            heading += (1 if action == 1 else -1) * math.radians(15)


def test_random_walks_never_leave_or_cross(two_room, l_room, grid_house, houses):
    rng = np.random.default_rng(7)
    for nav in all_navigators(two_room, l_room, grid_house, houses):
        moves = collisions = 0
        for _ in range(4):
            for old, new, collided in _random_walk(nav, rng, 1200):
                moves += 1
                collisions += collided
                assert nav.is_navigable(new)
                assert new[1] == nav.floor_y
                assert np.linalg.norm(new[[0, 2]] - old[[0, 2]]) <= 0.25 + 1e-9
                assert segment_on_grid(nav, old, new), (old, new)
        assert moves > 2400 and collisions > 0


def test_rooms_joined_only_through_the_doorway(two_room):
    nav = two_room
    rng = np.random.default_rng(3)
    crossings = 0
    for _ in range(8):
        for old, new, _ in _random_walk(nav, rng, 1500):
            if (old[0] - 4.0) * (new[0] - 4.0) < 0:
                crossings += 1
                s = (4.0 - old[0]) / (new[0] - old[0])
                z = old[2] + s * (new[2] - old[2])
                assert DOOR_Z[0] + 0.1 <= z <= DOOR_Z[1] - 0.1
    assert crossings > 0


def test_wall_cannot_be_tunnelled_even_with_long_steps(two_room):
    nav = two_room
    start = at(nav, 3.8, 3.0)  # next to the wall at x = 4, doorway far away
    assert nav.is_navigable(start)
    for distance in (0.25, 0.5, 2.0):
        new, collided = nav.step_forward(start, -math.pi / 2, distance)  # facing +x
        assert collided and new[0] < 4.0 and nav.is_navigable(new)


def test_sliding_along_a_wall(two_room):
    nav = two_room
    start = at(nav, 3.7, 3.0)
    heading = -math.pi / 2 - math.radians(30)  # mostly +x (into the wall), some +z
    position = start
    for _ in range(4):
        position, collided = nav.step_forward(position, heading)
    assert collided
    assert position[0] < 3.9  # never into the wall band
    moved_along = position[2] - start[2]
    assert moved_along > 4 * 0.25 * math.sin(math.radians(30)) * 0.9  # kept the z component


def test_head_on_into_wall_stops_at_it(two_room):
    nav = two_room
    start = at(nav, 3.5, 3.0)
    new, collided = nav.step_forward(start, -math.pi / 2, 0.25)
    assert not collided and new[0] == pytest.approx(3.75)
    new2, collided2 = nav.step_forward(new, -math.pi / 2, 0.25)
    assert collided2 and new2[0] >= new[0] and abs(new2[2] - 3.0) < 1e-6


def test_step_from_off_navigable_raises(two_room):
    with pytest.raises(OffNavigableError):
        two_room.step_forward(at(two_room, 4.0, 3.0), 0.0)


# --------------------------------------------------------------------------------------------
# Geodesics
# --------------------------------------------------------------------------------------------


def _dijkstra8(nav: Navigator, a: np.ndarray) -> np.ndarray:
    """Shortest 8-connected grid distances (metres) from ``a``'s cell (diagonals need both side
    cells): an independent upper estimate of the geodesic (at most ~8 % over)."""
    nav_mask = nav.grid.navigable
    nz, nx = nav_mask.shape
    index = -np.ones(nav_mask.shape, np.int64)
    cells = np.argwhere(nav_mask)
    index[nav_mask] = np.arange(len(cells))
    rows, cols, weights = [], [], []
    for di, dj in [(0, 1), (1, 0), (1, 1), (1, -1)]:
        i, j = cells[:, 0], cells[:, 1]
        ni, nj = i + di, j + dj
        ok = (ni >= 0) & (ni < nz) & (nj >= 0) & (nj < nx)
        ok[ok] &= nav_mask[ni[ok], nj[ok]]
        if di and dj:
            ok[ok] &= nav_mask[i[ok] + di, j[ok]] & nav_mask[i[ok], j[ok] + dj]
        rows.append(index[i[ok], j[ok]])
        cols.append(index[ni[ok], nj[ok]])
        weights.append(np.full(ok.sum(), math.hypot(di, dj) * nav.grid.cell_m))
    graph = coo_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
        shape=(len(cells), len(cells)),
    ).tocsr()
    ai, aj = nav.grid.to_cell(a[[0, 2]])
    dist = dijkstra(graph, directed=False, indices=index[ai, aj])
    out = np.full(nav_mask.shape, np.inf)
    out[nav_mask] = dist
    return out


def test_geodesic_against_grid_dijkstra(two_room, grid_house):
    rng = np.random.default_rng(11)
    for nav in (two_room, grid_house):
        a = nav.sample_navigable(rng)
        reference = _dijkstra8(nav, a)
        for _ in range(40):
            b = nav.sample_navigable(rng)
            geo = nav.geodesic_distance(b, a)
            i, j = nav.grid.to_cell(b[[0, 2]])
            ref = reference[i, j]
            euclid = float(np.linalg.norm(a[[0, 2]] - b[[0, 2]]))
            assert geo >= euclid - 1e-9
            assert ref / 1.085 - 0.1 <= geo <= ref * 1.01 + 0.1, (a, b, geo, ref)


def test_geodesic_around_a_corner_is_two_segments(l_room):
    nav = l_room
    nv = nav.grid.navigable
    centres_x = nav.grid.to_xz(np.argwhere(nv))
    # the reflex corner of the navigable L: the largest x in the upper arm and largest z in the
    # right arm, at the cell edge
    upper = centres_x[centres_x[:, 1] > 4.0]
    right = centres_x[centres_x[:, 0] > 4.0]
    corner = np.array([upper[:, 0].max(), right[:, 1].max()]) + 0.5 * nav.grid.cell_m
    a, b = np.array([1.0, 5.5]), np.array([5.5, 1.0])
    expected = np.linalg.norm(a - corner) + np.linalg.norm(corner - b)
    geo = nav.geodesic_distance(at(nav, *a), at(nav, *b))
    assert geo == pytest.approx(expected, rel=0.01, abs=0.03)
    path = nav.shortest_path(at(nav, *a), at(nav, *b))
    length = np.linalg.norm(np.diff(path[:, [0, 2]], axis=0), axis=1).sum()
    assert length == pytest.approx(expected, rel=0.01, abs=0.05)


def test_geodesic_equals_euclid_in_sight_and_is_symmetric(two_room):
    nav = two_room
    a, b = at(nav, 1.0, 1.0), at(nav, 3.0, 3.5)
    assert nav.line_of_sight(a, b)
    assert nav.geodesic_distance(a, b) == pytest.approx(np.linalg.norm(a - b))
    c, d = at(nav, 1.0, 0.5), at(nav, 7.0, 3.6)
    assert nav.geodesic_distance(c, d) == pytest.approx(nav.geodesic_distance(d, c), rel=0.01)


def test_shortest_paths_are_clear_and_tight(two_room, grid_house, houses):
    rng = np.random.default_rng(5)
    for nav in [two_room, grid_house] + [n for n, _ in houses]:
        for _ in range(15):
            a, b = nav.sample_navigable(rng), nav.sample_navigable(rng)
            path = nav.shortest_path(a, b)
            assert np.allclose(path[0], a) and np.allclose(path[-1], b)
            for p, q in zip(path[:-1], path[1:], strict=True):
                assert segment_on_grid(nav, p, q)
            length = np.linalg.norm(np.diff(path[:, [0, 2]], axis=0), axis=1).sum()
            geo = nav.geodesic_distance(a, b)
            # Fast marching is first order: on a short oblique path its distance runs over the
            # taut path's by up to a couple of 5 cm cells.
            assert length == pytest.approx(geo, rel=0.03, abs=2 * nav.grid.cell_m)


def test_field_cached_and_bounded():
    nav = Navigator(two_room_mesh(), NavigationConfig(field_cache_size=3))
    goal = at(nav, 1.0, 1.0)
    field = nav.geodesic_field(goal)
    assert field.shape == nav.grid.shape and field.dtype == np.float64
    assert np.isinf(field[~nav.grid.navigable]).all()
    assert nav.geodesic_field(goal) is field
    with pytest.raises(ValueError):
        field[0, 0] = 1.0  # read-only
    for x in (2.0, 3.0, 5.0):
        nav.geodesic_field(at(nav, x, 1.0))
    assert nav.geodesic_field(goal) is not field  # evicted: only 3 kept


def test_unreachable_is_inf():
    t = WALL_T / 2
    boxes = shell(8.0, 4.0) + [((4 - t, 0, 0), (4 + t, WALL_H, 4))]  # no doorway
    nav = Navigator(boxes_to_mesh(boxes, "split"), NavigationConfig(keep_largest_component=False))
    a, b = at(nav, 1.0, 1.0), at(nav, 7.0, 1.0)
    assert nav.is_navigable(a) and nav.is_navigable(b)
    assert nav.geodesic_distance(a, b) == math.inf
    assert len(nav.shortest_path(a, b)) == 0
    kept = Navigator(boxes_to_mesh(boxes, "split"))
    assert kept.is_navigable(a) != kept.is_navigable(b)


def test_off_navigable_goal_raises_and_snap(two_room):
    nav = two_room
    start = at(nav, 1.0, 1.0)
    with pytest.raises(OffNavigableError, match=r"\(9\.000, 0\.000, 2\.000\).*m away") as info:
        nav.geodesic_distance(start, at(nav, 9.0, 2.0))
    assert info.value.distance_m == pytest.approx(1.15, abs=0.1)
    in_wall = at(nav, 4.0, 3.0)
    with pytest.raises(OffNavigableError):
        nav.geodesic_field(in_wall)
    snapped = nav.geodesic_distance(start, in_wall, snap=True)
    assert 3.0 < snapped < 6.0
    with pytest.raises(OffNavigableError):
        nav.geodesic_distance(start, at(nav, 9.0, 2.0), snap=True)
    with pytest.raises(OffNavigableError):
        nav.geodesic_distance(at(nav, -2.0, 2.0), start)


def test_snap_and_sample(two_room):
    nav = two_room
    p = nav.snap_to_navigable(at(nav, 4.0, 3.0))
    assert nav.is_navigable(p) and np.linalg.norm(p[[0, 2]] - [4.0, 3.0]) < 0.25
    q = at(nav, 1.0, 1.0)
    assert np.array_equal(nav.snap_to_navigable(q), q)
    first = [nav.sample_navigable(np.random.default_rng(4)) for _ in range(2)]
    assert np.array_equal(first[0], first[1])
    rng = np.random.default_rng(9)
    samples = np.array([nav.sample_navigable(rng) for _ in range(500)])
    assert all(nav.is_navigable(s) for s in samples)
    assert (samples[:, 0] < 4).any() and (samples[:, 0] > 4).any()


def test_procedural_houses(houses):
    if not houses:
        pytest.skip("world.house / world.house_mesh not available yet")
    for nav, layout in houses:
        assert nav.floor_y == pytest.approx(0.0, abs=0.011)
        room_area = sum(r.size_xz[0] * r.size_xz[1] for r in layout.rooms)
        assert 0.3 * room_area < nav.navigable_area_m2 < room_area
        x0, z0, x1, z1 = layout.bounds_xz
        assert not nav.is_navigable(at(nav, x0 - 0.5, z0 - 0.5))
        assert not nav.is_navigable(at(nav, x1 + 0.5, 0.5 * (z0 + z1)))
        goal = nav.snap_to_navigable(at(nav, *layout.rooms[0].center_xz))
        for door in layout.doors:
            d = at(nav, *door.center_xz)
            assert nav.nearest_navigable(d)[1] < 0.3
            assert math.isfinite(nav.geodesic_distance(d, goal, snap=True))


def test_lookahead_point_is_in_sight_and_ahead(two_room):
    nav = two_room
    here, goal = at(nav, 3.0, 3.5), at(nav, 6.0, 3.6)  # around the wall, through the doorway
    aim = nav.lookahead_point(here, goal, 0.75)
    assert nav.line_of_sight(here, aim)
    assert 0.3 <= np.linalg.norm(aim[[0, 2]] - here[[0, 2]]) <= 0.75 + 1e-9
    assert nav.geodesic_distance(aim, goal) < nav.geodesic_distance(here, goal) - 0.25
    near = at(nav, 1.0, 1.0)
    assert np.array_equal(nav.lookahead_point(near, at(nav, 1.5, 1.2), 0.75), at(nav, 1.5, 1.2))
