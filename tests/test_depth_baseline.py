"""The depth-only waypoint baseline: pixel <-> direction geometry on a box room, sectors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dreamwalker.perception.depth_baseline import (
    DepthBaselineConfig,
    depth_baseline_waypoints,
    free_distance_by_angle,
)
from dreamwalker.perception.heatmap import angle_to_bin, bin_angle, waypoint_position
from dreamwalker.world.render import PanoramaRenderer, RenderConfig
from dreamwalker.world.toy_scenes import boxes_to_mesh, shell

LO, HI = 0.05, 3.95  # inner wall faces of the 4 x 4 m box room
CRATE = ((0.8, 0.0, 0.3), (1.2, 0.5, 0.5))  # a 0.5 m high crate


def wall_distance(x: float, z: float, heading: float, angle: float) -> float:
    """Planar distance from (x, z) to the box room's walls, ``angle`` clockwise of ``heading``."""
    world = heading - angle
    d = (-math.sin(world), -math.cos(world))
    best = math.inf
    for p, dk in ((x, d[0]), (z, d[1])):
        if dk > 1e-12:
            best = min(best, (HI - p) / dk)
        elif dk < -1e-12:
            best = min(best, (LO - p) / dk)
    return best


@pytest.fixture(scope="module")
def box_mesh():
    return boxes_to_mesh(shell(4.0, 4.0), "box")


def render(mesh, size: int, x: float, z: float, heading: float) -> np.ndarray:
    renderer = PanoramaRenderer(mesh, RenderConfig(view_size_px=size, threads=2))
    try:
        return renderer.render([x, 0.0, z], heading).depth
    finally:
        renderer.close()


@pytest.mark.parametrize("heading", [0.0, 0.3, -2.0])
def test_free_distance_matches_the_box_room(box_mesh, heading):
    x, z = 1.0, 1.5
    free = free_distance_by_angle(render(box_mesh, 128, x, z, heading))
    assert free.shape == (120,) and free.dtype == np.float32
    hand = np.array([wall_distance(x, z, heading, bin_angle(i)) for i in range(120)])
    # The nearest image column is at most half a column (0.35 deg) off the bin's direction.
    assert np.abs(free - hand).max() < 0.04
    assert np.median(np.abs(free - hand)) < 0.01


def test_left_and_right_are_not_swapped(box_mesh):
    x, z = 1.0, 1.5  # 0.95 m to the wall on the left (-x), 2.95 m on the right (+x)
    free = free_distance_by_angle(render(box_mesh, 64, x, z, 0.0))
    assert free[30] == pytest.approx(HI - x, abs=0.01)  # 90 deg clockwise: right
    assert free[90] == pytest.approx(x - LO, abs=0.01)  # 270 deg clockwise: left
    assert free[0] == pytest.approx(z - LO, abs=0.01)  # ahead (-z)
    assert free[60] == pytest.approx(HI - z, abs=0.01)  # behind
    # Bin 5 (15 deg) is at the edge of view 0 and view 1's centre regions.
    assert free[5] == pytest.approx(wall_distance(x, z, 0.0, math.radians(15)), abs=0.02)


def test_a_low_obstacle_counts_and_the_floor_does_not():
    mesh = boxes_to_mesh(shell(4.0, 4.0) + [CRATE], "crate")
    x, z = 1.0, 1.5
    free = free_distance_by_angle(render(mesh, 64, x, z, 0.0))
    # The crate's face at z = 0.5 is 1.0 m ahead, under the camera's horizon.
    assert free[0] == pytest.approx(z - CRATE[1][2], abs=0.01)
    # The bottom rows see the floor 1.25 m away; it is no obstacle.
    assert free[60] == pytest.approx(HI - z, abs=0.01)
    # Ignoring the floor band entirely would make the floor an obstacle.
    no_band = free_distance_by_angle(
        render(mesh, 64, x, z, 0.0), DepthBaselineConfig(floor_clearance_m=-1.0)
    )
    assert no_band[60] < 1.3


def test_no_hit_is_free_and_ties_pick_the_middle():
    waypoints = depth_baseline_waypoints(np.zeros((12, 16, 16), np.float32))
    assert [angle_to_bin(w.angle_rad) for w in waypoints] == [12, 36, 60, 84, 108]
    assert all(w.distance_m == pytest.approx(3.0) and w.score == 1.0 for w in waypoints)
    assert np.all(free_distance_by_angle(np.zeros((12, 8, 8), np.float32)) == 10.0)


def test_sectors_and_margin_in_the_box_room(box_mesh):
    x, z, heading = 0.5, 2.0, 0.0
    depth = render(box_mesh, 64, x, z, heading)
    free = free_distance_by_angle(depth)
    waypoints = depth_baseline_waypoints(depth)
    bins = [angle_to_bin(w.angle_rad) for w in waypoints]
    # Sector 3 (216 .. 288 deg clockwise: the near wall on the left, 0.45 m away) is at most
    # 0.77 m free, so 0.77 - 0.5 < 0.5 m gives no waypoint there; every other sector gives one.
    assert free[72:96].max() == pytest.approx(wall_distance(x, z, heading, bin_angle(72)), abs=0.02)
    assert [b // 24 for b in bins] == [0, 1, 2, 4]
    for w, i in zip(waypoints, bins, strict=True):
        lo, hi = 24 * (i // 24), 24 * (i // 24) + 24
        assert free[i] == free[lo:hi].max()
        assert w.distance_m == pytest.approx(min(free[i] - 0.5, 3.0))
        # 0.5 m short of the wall along the ray: inside the room, but (toward a corner, where
        # the ray meets the wall at a grazing angle) not always clear of the wall by the
        # agent's radius.
        xz = waypoint_position(np.array([x, z]), heading, w.angle_rad, w.distance_m)
        assert np.all((xz > LO) & (xz < HI))
        assert wall_distance(x, z, heading, w.angle_rad) - w.distance_m >= 0.5 - 0.02
    wide = depth_baseline_waypoints(depth, DepthBaselineConfig(margin_m=1.0, num_sectors=3))
    assert len(wide) == 3 and all(w.distance_m <= 3.0 for w in wide)


def test_bad_input_is_rejected():
    with pytest.raises(ValueError):
        free_distance_by_angle(np.zeros((6, 8, 8), np.float32))
    with pytest.raises(ValueError):
        DepthBaselineConfig(num_sectors=0)
