"""The waypoint controller (planning/controller.py): reaching nearby points with the four
low-level actions from the observed pose alone, in box scenes and generated houses."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from dreamwalker.actions import Action
from dreamwalker.data.generate import house_seeds
from dreamwalker.data.schema import Episode, Instruction
from dreamwalker.geometry import heading_to_quaternion, relative_heading, wrap_angle
from dreamwalker.planning.controller import (
    ControllerConfig,
    PathController,
    WaypointController,
    drive,
    episode_budget,
    min_arrive_radius,
)
from dreamwalker.world.env import EnvConfig, VLNCEEnv
from dreamwalker.world.gltf_export import export_glb
from dreamwalker.world.scene import house_scene_id, load_scene
from dreamwalker.world.toy_scenes import DOOR_Z, WALL_H, WALL_T, boxes_to_mesh, shell, two_room_mesh

TURN = math.radians(15)
STEP = 0.25
RADIUS = ControllerConfig().arrive_radius_m
WALL_X = 4.0
WALL_END_Z = 6.0  # the wall of the wall room runs along x = 4 from z = 0 to here
BLOCKED_X = WALL_X - WALL_T / 2  # no part of the agent passes this from the west


def _room_meshes():
    t = WALL_T / 2
    wall = ((WALL_X - t, 0.0, 0.0), (WALL_X + t, WALL_H, WALL_END_Z))
    return {
        "open_room.glb": boxes_to_mesh(shell(8.0, 8.0), "open_room"),
        "wall_room.glb": boxes_to_mesh([*shell(8.0, 8.0), wall], "wall_room"),
        "two_room.glb": two_room_mesh(),
    }


@pytest.fixture(scope="module")
def env(tmp_path_factory, test_config) -> VLNCEEnv:
    """An environment over the box scenes (exported as .glb files) and the generated houses."""
    folder = tmp_path_factory.mktemp("controller_scenes")
    for name, mesh in _room_meshes().items():
        export_glb(mesh, folder / name)
    return VLNCEEnv(test_config.world, test_config.env, scene_dir=folder, scene_cache_size=4)


def episode(scene_id: str, start_xz, heading: float) -> Episode:
    """An episode without a goal (the controller needs none) starting at ``start_xz``."""
    return Episode(
        episode_id=0,
        trajectory_id=0,
        scene_id=scene_id,
        start_position=(float(start_xz[0]), 0.0, float(start_xz[1])),
        start_rotation=tuple(heading_to_quaternion(heading)),
        instruction=Instruction("walk", (2,) + (0,) * 199),
    )


def xyz(point_xz) -> np.ndarray:
    """The floor-level position ``[3]`` of a planar point (x, z)."""
    return np.array([point_xz[0], 0.0, point_xz[1]])


def planar_distance(position, target_xz) -> float:
    return float(np.linalg.norm(np.asarray(position)[[0, 2]] - np.asarray(target_xz)))


def assert_no_swing_back(actions: list[int]) -> None:
    """A left turn is never directly undone by a right turn, nor the other way round."""
    pairs = set(zip(actions[:-1], actions[1:], strict=False))
    assert (Action.TURN_LEFT, Action.TURN_RIGHT) not in pairs
    assert (Action.TURN_RIGHT, Action.TURN_LEFT) not in pairs


def walk(env: VLNCEEnv, scene_id: str, start_xz, heading: float, target, config=None, **drive_args):
    """Reset ``env`` at the start pose, drive a fresh controller toward ``target`` (a point
    ``[2]`` for ``WaypointController``, points ``[K, 2]`` for ``PathController``)."""
    env.reset(episode(scene_id, start_xz, heading))
    target = np.asarray(target, dtype=np.float64)
    kind = PathController if target.ndim == 2 else WaypointController
    controller = kind(config)
    controller.start(target)
    run = drive(env, controller, **drive_args)
    assert Action.STOP not in run.actions
    assert run.actions == env.actions, "drive issued exactly the env's actions"
    assert run.num_actions == controller.actions_taken
    assert_no_swing_back(run.actions)
    return run, controller


# --- configuration -------------------------------------------------------------------------
def test_arrive_radius_is_about_half_a_step_and_checked():
    least = min_arrive_radius(STEP, TURN)
    assert math.isclose(least, 0.25 / (2 * math.cos(math.radians(7.5))))
    assert 0.125 < least < RADIUS < 0.2
    with pytest.raises(ValueError, match="arrive_radius_m"):
        ControllerConfig(arrive_radius_m=0.1)
    with pytest.raises(ValueError, match="pass_radius_m"):
        ControllerConfig(pass_radius_m=0.05)
    with pytest.raises(ValueError):
        ControllerConfig(blocked_after=0)


def test_needs_a_target_first():
    with pytest.raises(RuntimeError, match="start"):
        WaypointController().next_action([0.0, 0.0, 0.0], 0.0)
    with pytest.raises(RuntimeError, match="start"):
        PathController().next_action([0.0, 0.0, 0.0], 0.0)
    with pytest.raises(ValueError):
        PathController().start(np.zeros((0, 2)))


# --- open floor ----------------------------------------------------------------------------
def test_reaches_targets_all_around_in_few_actions(env):
    rng = np.random.default_rng(0)
    start = np.array([4.0, 4.0])
    extras = []
    for k in range(24):
        for distance in (0.5, 1.3, 2.2, 3.0):
            angle = k * math.radians(15) + rng.uniform(-0.1, 0.1)
            offset = distance * np.array([-math.sin(angle), -math.cos(angle)])
            heading = float(rng.uniform(-math.pi, math.pi))
            run, _ = walk(env, "open_room.glb", start, heading, start + offset)
            assert run.status == "arrived", (k, distance)
            assert run.distance_to_target_m <= RADIUS + 1e-9
            assert planar_distance(env.position, start + offset) <= RADIUS + 1e-9
            aim = abs(wrap_angle(relative_heading(start, start + offset) - heading))
            bound = aim / TURN + distance / STEP
            assert run.num_actions <= bound + 3, (k, distance, run.actions)
            extras.append(run.num_actions - bound)
            walked = np.linalg.norm(np.diff(env.trajectory()[:, [0, 2]], axis=0), axis=1).sum()
            assert math.isclose(run.path_length_m, walked, rel_tol=1e-9, abs_tol=1e-12)
    assert np.mean(extras) <= 1.0, "on average at most one action more than turn + walk"


def test_works_from_the_pose_alone_on_any_turn_grid():
    """Without an environment: the pose is all it reads. An environment whose turns are 20 deg
    (not the configured 15) must not make it swing left and right forever."""
    for env_turn in (TURN, math.radians(20), math.radians(30)):
        controller = WaypointController()
        rng = np.random.default_rng(1)
        for _ in range(50):
            target = rng.uniform(-3.0, 3.0, size=2)
            position, heading = np.zeros(2), float(rng.uniform(-math.pi, math.pi))
            controller.start(target)
            actions = []
            while (action := controller.next_action(position, heading)) is not None:
                actions.append(action)
                if action == Action.MOVE_FORWARD:
                    position = position + STEP * np.array([-math.sin(heading), -math.cos(heading)])
                else:
                    sign = 1 if action == Action.TURN_LEFT else -1
                    heading = float(wrap_angle(heading + sign * env_turn))
            assert len(actions) <= ControllerConfig().max_actions_per_waypoint
            assert_no_swing_back(actions)
            if env_turn == TURN:
                assert controller.status == "arrived"
                assert np.linalg.norm(position - target) <= RADIUS + 1e-9


def test_peek_issues_nothing():
    controller = WaypointController()
    controller.start([0.0, -2.0])
    assert controller.peek([0.0, 0.0, 0.0], 0.0) == Action.MOVE_FORWARD
    assert controller.peek([0.0, 0.0, 0.0], 0.0) == Action.MOVE_FORWARD
    assert controller.actions_taken == 0
    assert controller.next_action([0.0, 0.0, 0.0], 0.0) == Action.MOVE_FORWARD
    assert controller.actions_taken == 1
    assert controller.peek([0.0, 0.0, -1.9], 0.0) is None
    assert controller.status == "arrived"


# --- walls ---------------------------------------------------------------------------------
@pytest.mark.parametrize("target_z", [2.0, 0.8, 3.6])
@pytest.mark.parametrize("heading_deg", [0.0, 90.0, -135.0])
def test_target_behind_a_wall_gives_up_within_bounds(env, target_z, heading_deg):
    start, target = np.array([2.5, 2.0]), np.array([5.5, target_z])
    run, controller = walk(env, "wall_room.glb", start, math.radians(heading_deg), target)
    assert run.status in ("blocked", "out_of_actions")
    assert controller.status == run.status
    assert run.num_actions <= ControllerConfig().max_actions_per_waypoint
    assert (env.trajectory()[:, 0] < BLOCKED_X).all(), "never through the wall"
    if target_z == 2.0:  # head-on: it sees at once that steps gain nothing
        assert run.status == "blocked"
        assert run.forward_steps <= 6 + ControllerConfig().blocked_after


def test_after_a_slide_along_a_wall_it_re_aims_and_arrives(env):
    """The straight line to a target just past the end of a wall runs into it: the agent
    slides along the wall, gets past its end and turns back toward the target."""
    start, target = np.array([2.0, 5.0]), np.array([6.0, 6.6])
    heading = relative_heading(start, target)
    env.reset(episode("wall_room.glb", start, heading))
    navigator = env.scene.navigator
    assert not navigator.line_of_sight(xyz(start), xyz(target)), "the wall is in the way"
    run, _ = walk(env, "wall_room.glb", start, heading, target)
    assert run.status == "arrived"
    assert run.distance_to_target_m <= RADIUS + 1e-9
    steps = np.linalg.norm(np.diff(env.trajectory()[:, [0, 2]], axis=0), axis=1)
    forward = steps[np.asarray(run.actions) == Action.MOVE_FORWARD]
    assert ((forward > 0.01) & (forward < STEP - 0.02)).any(), "some step was a slide"
    trajectory = env.trajectory()
    beyond = trajectory[:, 0] >= BLOCKED_X
    assert (trajectory[beyond, 2] > WALL_END_Z).all(), "it went round the wall's end"


def test_a_step_that_gains_nothing_makes_it_try_the_next_heading(env):
    """Along the long side of the two-room scene's table the line of sight passes just clear
    of a table leg (x = 6.46-6.5, z = 2.5-2.54; on the grid to x = 6.55, since its +x face lies
    on a cell boundary, which belongs to the next cell). Drifting within half a turn of the
    bearing, the agent catches the leg; the neighbouring 15 degree heading slides it past."""
    start, target = np.array([7.51, 2.425]), np.array([5.383, 2.3])
    heading = math.radians(90.0)
    env.reset(episode("two_room.glb", start, heading))
    assert env.scene.navigator.line_of_sight(xyz(start), xyz(target))
    run, _ = walk(env, "two_room.glb", start, heading, target)
    assert run.status == "arrived"
    stubborn = ControllerConfig(max_detour_turns=0)
    run, _ = walk(env, "two_room.glb", start, heading, target, config=stubborn)
    assert run.status == "blocked", "without trying another heading it stays stuck at the leg"


def test_path_through_a_doorway_reaches_the_far_room(env):
    start, far = np.array([1.0, 1.0]), np.array([7.0, 1.0])
    door_z = 0.5 * sum(DOOR_Z)
    # Straight at the far room: the wall is in the way.
    direct, _ = walk(env, "two_room.glb", start, 0.0, far)
    assert direct.status in ("blocked", "out_of_actions")
    assert (env.trajectory()[:, 0] < WALL_X).all()
    # Through the doorway, as an agent walks the nodes of its graph.
    points = np.array([[3.3, door_z], [WALL_X, door_z], [4.7, door_z], far])
    run, controller = walk(env, "two_room.glb", start, 0.0, points)
    assert run.status == "arrived" and controller.index == len(points)
    assert run.distance_to_target_m <= RADIUS + 1e-9
    trajectory = env.trajectory()
    assert trajectory[-1, 0] > WALL_X + 2.0
    crossing = np.abs(trajectory[:, 0] - WALL_X) < WALL_T
    assert (trajectory[crossing, 2] > DOOR_Z[0]).all() and (
        trajectory[crossing, 2] < DOOR_Z[1]
    ).all()
    straight = np.linalg.norm(np.diff(np.vstack([start, points]), axis=0), axis=1).sum()
    assert run.path_length_m <= straight + 0.5


def test_intermediate_points_are_passed_loosely():
    """An intermediate point is passed within ``pass_radius_m``; only the last must be hit
    within ``arrive_radius_m``."""
    config = ControllerConfig()
    controller = PathController(config)
    controller.start([[0.0, -1.0], [0.0, -2.0]])
    # Short of the first point by less than the pass radius (but more than the arrive radius):
    # passed, so the next action already heads for the second.
    short = 0.5 * (config.pass_radius_m + config.arrive_radius_m)
    assert controller.next_action([0.0, 0.0, -1.0 + short], 0.0) == Action.MOVE_FORWARD
    assert controller.index == 1
    assert controller.actions_taken == 1
    assert controller.next_action([0.0, 0.0, -1.8], 0.0) == Action.MOVE_FORWARD
    assert controller.next_action([0.0, 0.0, -1.9], 0.0) is None
    assert controller.status == "arrived" and controller.actions_taken == 2


# --- the episode's budget --------------------------------------------------------------------
def test_drive_respects_the_episode_budget(env):
    start, far = np.array([1.0, 4.0]), np.array([1.0, 7.0])  # 3 m due +z in the open room
    env.reset(episode("open_room.glb", start, 0.0))
    for _ in range(490):
        env.step(Action.TURN_LEFT)
    assert episode_budget(env) == 10
    controller = WaypointController()
    controller.start(far)
    run = drive(env, controller)
    assert run.num_actions == 9, "one action is kept for the agent's STOP"
    assert run.status == "out_of_actions" and not env.episode_over
    assert controller.actions_taken == 9 and len(env.actions) == 499
    run = drive(env, controller, reserve_actions=0)
    assert run.num_actions == 1 and env.episode_over
    assert run.status == "episode_over"
    again = drive(env, controller)  # nothing more may be issued
    assert again.num_actions == 0 and again.status == "episode_over"
    assert len(env.actions) == 500


def test_drive_max_actions_and_arrival_at_the_limit(env):
    start = np.array([4.0, 4.0])
    env.reset(episode("open_room.glb", start, 0.0))
    controller = WaypointController()
    controller.start(start + [0.0, -1.0])  # straight ahead: 4 steps
    run = drive(env, controller, max_actions=2)
    assert run.num_actions == 2 and run.status == "out_of_actions"
    assert controller.status == "running"
    run = drive(env, controller, max_actions=2)
    assert run.num_actions == 2 and run.status == "arrived", "arrival is seen at the limit"
    assert len(env.actions) == 4


def test_short_step_budget_env(test_config, tmp_path):
    """An environment with a smaller cap ends the drive where its budget ends."""
    export_glb(_room_meshes()["open_room.glb"], tmp_path / "open_room.glb")
    small = VLNCEEnv(test_config.world, replace(EnvConfig(), max_actions=6), scene_dir=tmp_path)
    small.reset(episode("open_room.glb", [4.0, 4.0], 0.0))
    controller = WaypointController()
    controller.start([4.0, 1.0])
    run = drive(small, controller)
    assert run.num_actions == 5 and not small.episode_over
    assert run.status == "out_of_actions"


# --- generated houses ----------------------------------------------------------------------
def test_neighbouring_viewpoints_of_generated_houses_are_reached(env, test_config):
    """50 (viewpoint, neighbour within 3 m in straight sight) pairs of the benchmark's train
    houses, from random headings: at least 95 % arrive, none walks through a wall."""
    rng = np.random.default_rng(0)
    candidates = []
    for seed in house_seeds(test_config.benchmark)["train"]:
        scene = load_scene(house_scene_id(seed), test_config.world)
        graph, navigator = scene.viewpoint_graph, scene.navigator
        for (i, j), length in zip(graph.edges, graph.edge_lengths, strict=True):
            if length <= 3.0:
                for a, b in ((i, j), (j, i)):
                    assert navigator.line_of_sight(graph.positions[a], graph.positions[b])
                    candidates.append((scene.scene_id, graph.positions[a], graph.positions[b]))
    assert len(candidates) >= 50
    chosen = rng.choice(len(candidates), size=50, replace=False)
    arrived = 0
    for k in chosen:
        scene_id, a, b = candidates[k]
        heading = float(rng.uniform(-math.pi, math.pi))
        run, _ = walk(env, scene_id, a[[0, 2]], heading, b[[0, 2]])
        assert run.num_actions <= ControllerConfig().max_actions_per_waypoint
        navigator = env.scene.navigator
        trajectory = env.trajectory()
        for p, q in zip(trajectory[:-1], trajectory[1:], strict=True):
            assert navigator.line_of_sight(p, q)
        arrived += run.status == "arrived"
    assert arrived >= 48, f"{arrived} / 50 arrived"
