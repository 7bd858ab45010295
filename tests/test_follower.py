"""Shortest-path follower and R2R-CE ground truth (world/follower.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dreamwalker.actions import Action
from dreamwalker.geometry import wrap_angle
from dreamwalker.world.follower import FollowResult, ShortestPathFollower, follow_path
from dreamwalker.world.navigation import Navigator
from dreamwalker.world.toy_scenes import grid_house_mesh, l_room_mesh, two_room_mesh
from nav_helpers import procedural_houses

STEP = 0.25
TURN = math.radians(15)


@pytest.fixture(scope="module")
def navigators() -> list[Navigator]:
    meshes = [two_room_mesh(), l_room_mesh(), grid_house_mesh()]
    meshes += [mesh for mesh, _ in procedural_houses((0,))]
    return [Navigator(m) for m in meshes]


def replay(nav: Navigator, start: np.ndarray, heading: float, actions: list[int]) -> list:
    """Locations from re-running ``actions`` with the navigator (start + one per forward)."""
    position, locations = np.asarray(start, float), [list(map(float, start))]
    for action in actions:
        if action == Action.MOVE_FORWARD:
            position, _ = nav.step_forward(position, heading, STEP)
            locations.append(position.tolist())
        elif action == Action.TURN_LEFT:
            heading = float(wrap_angle(heading + TURN))
        elif action == Action.TURN_RIGHT:
            heading = float(wrap_angle(heading - TURN))
    return locations


def check_result(nav: Navigator, start: np.ndarray, heading: float, result: FollowResult) -> None:
    actions = result.actions
    assert actions[-1] == Action.STOP and Action.STOP not in actions[:-1]
    assert len(actions) <= 500
    assert result.forward_steps == actions.count(Action.MOVE_FORWARD)
    assert len(result.locations) == result.forward_steps + 1
    locations = np.array(result.locations)
    assert np.allclose(locations[0], start)
    steps = np.linalg.norm(np.diff(locations[:, [0, 2]], axis=0), axis=1)
    assert (steps <= STEP + 1e-9).all()
    assert np.allclose(replay(nav, start, heading, actions), locations)
    # no oscillation: a left turn is never directly undone by a right turn and vice versa
    pairs = set(zip(actions[:-1], actions[1:], strict=True))
    assert (Action.TURN_LEFT, Action.TURN_RIGHT) not in pairs
    assert (Action.TURN_RIGHT, Action.TURN_LEFT) not in pairs


def test_reaches_random_targets_in_every_scene(navigators):
    rng = np.random.default_rng(0)
    for nav in navigators:
        for _ in range(12):
            start, goal = nav.sample_navigable(rng), nav.sample_navigable(rng)
            heading = float(rng.uniform(-math.pi, math.pi))
            result = follow_path(nav, start, heading, [goal])
            check_result(nav, start, heading, result)
            assert result.reached, (nav.name, start, goal)
            final = np.array(result.locations[-1])
            assert np.linalg.norm(final[[0, 2]] - goal[[0, 2]]) <= 0.25 + 1e-9
            # near-optimal walking: at most ~25 % over the geodesic, plus the last step
            geodesic = nav.geodesic_distance(start, goal)
            assert result.forward_steps * STEP <= 1.25 * geodesic + 0.5


def test_through_waypoints_in_order(navigators):
    nav = navigators[2]  # the 5 x 5 room grid
    y = nav.floor_y
    waypoints = [[2.0, y, 2.0], [6.0, y, 2.0], [6.0, y, 10.0], [14.0, y, 10.5], [14.0, y, 18.0]]
    start = np.array([2.0, y, 3.5])
    result = follow_path(nav, start, 0.0, waypoints)
    check_result(nav, start, 0.0, result)
    assert result.reached
    locations = np.array(result.locations)[:, [0, 2]]
    passed = [
        int(np.argmin(np.linalg.norm(locations - np.array(w)[[0, 2]], axis=1))) for w in waypoints
    ]
    for w, k in zip(waypoints, passed, strict=True):
        assert np.linalg.norm(locations[k] - np.array(w)[[0, 2]]) <= 0.5 + 1e-9
    assert passed == sorted(passed)


def test_next_action_turns_then_walks_then_stops(navigators):
    nav = navigators[0]  # two rooms
    follower = ShortestPathFollower(nav, goal_radius_m=0.2)
    y = nav.floor_y
    position, target = np.array([1.0, y, 2.0]), np.array([3.0, y, 2.8])
    # the target is to the right (+x) of an agent facing -z: turn right
    assert follower.next_action(position, 0.0, target) == Action.TURN_RIGHT
    facing = math.atan2(-(3.0 - 1.0), -(2.8 - 2.0))
    assert follower.next_action(position, facing, target) == Action.MOVE_FORWARD
    assert follower.next_action(position, facing + math.radians(7.0), target) == Action.MOVE_FORWARD
    assert follower.next_action(position, facing + math.radians(8.0), target) == Action.TURN_RIGHT
    assert follower.next_action(target + [0.1, 0, 0.1], 1.0, target) == Action.STOP


def test_next_action_goes_around_the_wall(navigators):
    nav = navigators[0]
    follower = ShortestPathFollower(nav)
    y = nav.floor_y
    position, target = np.array([3.5, y, 3.5]), np.array([4.5, y, 3.5])  # across the wall
    heading = -math.pi / 2  # facing the target, through the wall
    # the path goes down to the doorway (smaller z): the follower turns toward -z first
    action = follower.next_action(position, heading, target)
    assert action == Action.TURN_LEFT  # from facing +x, turning left faces -z


def test_max_actions_budget(navigators):
    nav = navigators[2]
    y = nav.floor_y
    result = follow_path(nav, [2.0, y, 2.0], 0.0, [[18.0, y, 18.0]], max_actions=40)
    assert len(result.actions) == 40 and result.actions[-1] == Action.STOP
    assert not result.reached


def test_margin_planner_is_a_cached_subset(navigators):
    nav = navigators[0]
    safe = nav.with_margin(0.1)
    assert nav.with_margin(0.1) is safe
    assert not (safe.grid.navigable & ~nav.grid.navigable).any()
    assert 0.6 * nav.navigable_area_m2 < safe.navigable_area_m2 < nav.navigable_area_m2


@pytest.mark.slow
def test_many_houses_many_episodes():
    houses = procedural_houses(tuple(range(6)))
    if not houses:
        pytest.skip("world.house / world.house_mesh not available yet")
    rng = np.random.default_rng(123)
    for mesh, _ in houses:
        nav = Navigator(mesh)
        for _ in range(50):
            start, goal = nav.sample_navigable(rng), nav.sample_navigable(rng)
            heading = float(rng.uniform(-math.pi, math.pi))
            result = follow_path(nav, start, heading, [goal])
            check_result(nav, start, heading, result)
            assert result.reached, (nav.name, start, goal, heading)
