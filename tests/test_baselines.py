"""Baseline agents: determinism per (seed, episode), their action rules, the oracle."""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest

from dreamwalker.actions import Action
from dreamwalker.evaluation.baselines import (
    ForwardAgent,
    OracleAgent,
    RandomAgent,
    episode_rng,
    forward_agent_factory,
    oracle_agent_factory,
    random_agent_factory,
)
from dreamwalker.evaluation.runner import run_episode
from plane_world import PlaneEnv, PlaneFollower, make_plane_follower, plane_episodes

EPISODES = plane_episodes(40, seed=5)


def actions_of(agent, episode, limit: int = 600) -> list[int]:
    """The actions an observation-blind agent takes until STOP."""
    agent.reset(episode)
    actions = []
    while not actions or actions[-1] != Action.STOP:
        actions.append(agent.act({}))
        assert len(actions) <= limit
    return actions


def test_random_agent_depends_only_on_seed_and_episode():
    a, b = EPISODES[0], EPISODES[1]
    first = RandomAgent(seed=4)
    in_order = [actions_of(first, a), actions_of(first, b)]
    second = RandomAgent(seed=4)
    reversed_order = [actions_of(second, b), actions_of(second, a)]
    assert in_order == reversed_order[::-1]
    assert actions_of(RandomAgent(seed=5), a) != in_order[0]


def test_random_agent_stops_at_its_drawn_step_after_motion_actions():
    agent = RandomAgent(seed=0, max_actions=50)
    stop_steps, motions = [], []
    for episode in EPISODES:
        actions = actions_of(agent, episode)
        assert len(actions) == agent.stop_step
        assert 1 <= agent.stop_step <= 50
        assert Action.STOP not in actions[:-1]
        stop_steps.append(agent.stop_step)
        motions.extend(actions[:-1])
    assert 15 < np.mean(stop_steps) < 36  # uniform on 1..50 has mean 25.5
    counts = np.bincount(motions, minlength=4)[1:]
    assert counts.min() > 0.25 * counts.sum()  # each motion about a third


def test_episode_rng_treats_int_and_str_ids_alike():
    assert episode_rng(1, 7).integers(1 << 30) == episode_rng(1, "7").integers(1 << 30)
    assert episode_rng(1, 7).integers(1 << 30) != episode_rng(2, 7).integers(1 << 30)


def test_forward_agent_walks_n_steps_then_stops():
    agent = ForwardAgent(num_forward=3)
    assert actions_of(agent, EPISODES[0]) == [1, 1, 1, 0]
    assert actions_of(agent, EPISODES[1]) == [1, 1, 1, 0]  # reset restarts the count
    assert actions_of(ForwardAgent(0), EPISODES[0]) == [0]
    with pytest.raises(ValueError):
        ForwardAgent(-1)


def test_forward_agent_on_the_plane_walks_its_distance():
    env = PlaneEnv()
    record = run_episode(env, ForwardAgent(8), EPISODES[0], None)
    assert record["metrics"]["tl"] == pytest.approx(2.0)
    assert record["stopped"] and record["metrics"]["steps"] == 9


def test_oracle_reaches_every_goal_on_the_plane():
    env = PlaneEnv()
    agent = OracleAgent(env, PlaneFollower(goal_radius_m=0.5))
    for episode in EPISODES[:10]:
        record = run_episode(env, agent, episode, None)
        assert record["stopped"] and record["metrics"]["sr"] == 1.0
        assert record["metrics"]["ne"] < 0.5
        assert record["actions"][-1] == Action.STOP


class _BadFollower:
    def next_action(self, position, heading_rad, target) -> int:
        return 7


def test_oracle_refuses_goalless_episodes_and_bad_actions():
    env = PlaneEnv()
    goalless = dataclasses.replace(EPISODES[0], goals=None)
    with pytest.raises(ValueError, match="no goal"):
        OracleAgent(env, PlaneFollower()).reset(goalless)
    agent = OracleAgent(env, _BadFollower())
    agent.reset(EPISODES[0])
    env.reset(EPISODES[0])
    with pytest.raises(ValueError, match="follower returned 7"):
        agent.act({})


def test_factories_are_picklable_and_build_agents():
    env = PlaneEnv()
    for factory, kind in [
        (random_agent_factory(seed=2, max_actions=10), RandomAgent),
        (forward_agent_factory(5), ForwardAgent),
        (oracle_agent_factory(make_plane_follower), OracleAgent),
    ]:
        rebuilt = pickle.loads(pickle.dumps(factory))
        assert isinstance(rebuilt(env), kind)
    assert random_agent_factory(seed=2, max_actions=10)(env).max_actions == 10
