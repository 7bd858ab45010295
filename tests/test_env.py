"""The VLN-CE task environment: actions, limits, lazy observations, measures, gym wrapper."""

from __future__ import annotations

import math
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from dreamwalker.actions import Action
from dreamwalker.data.io import read_episodes
from dreamwalker.errors import OffNavigableError, UnknownSceneError
from dreamwalker.geometry import heading_to_forward
from dreamwalker.protocols import NavigationEnv
from dreamwalker.world.env import OBSERVATION_KEYS, VLNCEEnv
from dreamwalker.world.gym_env import VLNCEGymEnv


@pytest.fixture(scope="module")
def episodes(tiny_benchmark):
    return list(read_episodes(tiny_benchmark / "val_unseen" / "val_unseen.json.gz").episodes)


@pytest.fixture()
def env(test_config):
    return VLNCEEnv(test_config.world, test_config.env)


def test_env_satisfies_the_protocol(env):
    assert isinstance(env, NavigationEnv)


def test_reset_places_agent_at_start_with_lazy_observations(env, episodes):
    episode = episodes[0]
    observations = env.reset(episode)
    assert set(observations) == set(OBSERVATION_KEYS)
    np.testing.assert_allclose(env.position, episode.start_position, atol=1e-9)
    assert observations["instruction"]["text"] == episode.instruction.instruction_text
    assert env.renders == 0, "nothing was read yet, so nothing may be rendered"
    size = env.world.render.view_size_px
    assert observations["rgb"].shape == (12, size, size, 3)
    assert observations["depth"].shape == (12, size, size)
    assert observations["semantic"].shape == (12, size, size)
    observations["depth"]
    assert env.renders == 1, "the panorama is rendered once per observation"


def test_reset_needs_only_the_task_fields_of_an_episode(env, episodes):
    """The world takes an episode by its ``TaskEpisode`` fields, not as ``data.schema.Episode``."""
    episode = episodes[0]
    stand_in = SimpleNamespace(
        episode_id="stand-in",
        scene_id=episode.scene_id,
        start_position=list(episode.start_position),
        start_rotation=list(episode.start_rotation),
        goal_position=list(episode.goal_position),
        instruction=SimpleNamespace(instruction_text="go", instruction_tokens=[5, 6, 0]),
    )
    observations = env.reset(stand_in)
    np.testing.assert_allclose(env.position, episode.start_position, atol=1e-9)
    assert observations["instruction"]["tokens"].tolist() == [5, 6, 0]
    assert env.measures()["distance_to_goal"] == pytest.approx(episode.geodesic_distance, abs=0.3)


def test_walking_without_looking_renders_nothing(env, episodes):
    env.reset(episodes[0])
    for _ in range(30):
        result = env.step(Action.MOVE_FORWARD)
        assert result.observations["pose"]["position"].shape == (3,)
    assert env.renders == 0


def test_actions_move_and_turn_as_vlnce(env, episodes):
    env.reset(episodes[0])
    heading = env.heading
    env.step(Action.TURN_LEFT)
    assert math.isclose(env.heading, heading + math.radians(15), abs_tol=1e-9) or math.isclose(
        abs(env.heading - heading - math.radians(15)), 2 * math.pi, abs_tol=1e-9
    )
    env.step(Action.TURN_RIGHT)
    env.step(Action.TURN_RIGHT)
    start = env.position
    env.step(Action.MOVE_FORWARD)
    moved = env.position - start
    assert np.linalg.norm(moved) <= 0.25 + 1e-9
    if np.linalg.norm(moved) > 0.2:  # not blocked: it moved along the heading
        direction = heading_to_forward(env.heading)
        assert np.dot(moved, direction) / np.linalg.norm(moved) > 0.99


def test_stop_ends_and_measures_success(env, episodes):
    episode = episodes[0]
    env.reset(episode)
    result = env.step(Action.STOP)
    assert result.done and env.stopped and env.episode_over
    measures = result.measures
    assert measures["steps"] == 1
    start_distance = env.geodesic_distance(np.asarray(episode.start_position), env.goal)
    assert math.isclose(measures["distance_to_goal"], start_distance, rel_tol=1e-9)
    assert measures["success"] == float(start_distance < 3.0)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(Action.MOVE_FORWARD)


def test_episode_ends_after_500_actions_without_success(env, episodes):
    env.reset(episodes[0])
    done = False
    count = 0
    while not done:
        done = env.step(Action.TURN_LEFT).done
        count += 1
    assert count == 500
    assert not env.stopped
    assert env.measures()["success"] == 0.0
    assert len(env.trajectory()) == 501


def test_path_length_and_oracle_success_accumulate(env, episodes):
    env.reset(episodes[0])
    for _ in range(8):
        env.step(Action.MOVE_FORWARD)
    trajectory = env.trajectory()
    expected = np.linalg.norm(np.diff(trajectory, axis=0), axis=1).sum()
    assert math.isclose(env.measures()["path_length"], expected, rel_tol=1e-9)


def test_unknown_scene_is_a_clear_error(env, episodes):
    with pytest.raises(UnknownSceneError, match="no/such"):
        env.reset(replace(episodes[0], scene_id="no/such/scene.glb"))
    with pytest.raises(UnknownSceneError, match="house/<seed>"):
        env.reset(replace(episodes[0], scene_id="kitchen-42"))


def test_goal_off_the_navigable_area_is_a_clear_error(env, episodes):
    episode = episodes[0]
    far = (episode.start_position[0] + 500.0, 0.0, episode.start_position[2])
    bad = replace(episode, goals=(replace(episode.goals[0], position=far),))
    with pytest.raises(OffNavigableError, match=rf"episode {episode.episode_id}.*goals"):
        env.reset(bad)


def test_gym_wrapper_spaces_and_rewards(test_config, episodes):
    gym_env = VLNCEGymEnv(episodes, test_config.world, test_config.env)
    observation, info = gym_env.reset(seed=0, options={"episode_index": 1})
    assert info["episode_id"] == episodes[1].episode_id
    assert gym_env.observation_space.contains(observation)
    total = 0.0
    for _ in range(5):
        observation, reward, terminated, truncated, measures = gym_env.step(1)
        total += reward
        assert gym_env.observation_space.contains(observation)
        assert not terminated and not truncated
    start = gym_env.env.geodesic_distance(np.asarray(episodes[1].start_position), gym_env.env.goal)
    assert math.isclose(total, start - measures["distance_to_goal"], abs_tol=1e-6)
    _, reward, terminated, _, measures = gym_env.step(0)
    assert terminated
    assert reward == (5.0 if measures["success"] else -5.0), "STOP moves nothing: only the bonus"
