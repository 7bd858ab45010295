"""Only what an agent may know reaches it: no goal, reference path, distances or simulator.

Every non-privileged agent is built and run on episodes whose goal, reference path and info
raise when read, with an environment handle that raises on everything but its config (the
geodesic oracle, the measures, the scene and its renderer). The real environment steps beside
it, so the agent's actions are real.
"""

from __future__ import annotations

from dataclasses import fields

import pytest

from data_helpers import agent_settings
from dreamwalker.data.io import read_episodes
from dreamwalker.data.layout import episodes_file
from dreamwalker.data.schema import Episode
from dreamwalker.evaluation.agents import build_agent
from dreamwalker.evaluation.episode_run import run_episode
from dreamwalker.world.env import VLNCEEnv

TORCH_THREADS = 1
HIDDEN = ("goals", "reference_path", "info")


class TouchedGroundTruth(AssertionError):
    pass


class GuardedEpisode(Episode):
    """An episode whose goal, reference path and info raise when read."""

    def __getattribute__(self, name):
        if name in HIDDEN:
            raise TouchedGroundTruth(f"the agent read episode.{name}")
        return super().__getattribute__(name)


def guarded(episode: Episode) -> GuardedEpisode:
    values = {f.name: getattr(episode, f.name) for f in fields(Episode)}
    return GuardedEpisode(**values)


class GuardedEnv:
    """An environment handle that gives out its config and nothing else."""

    def __init__(self, env: VLNCEEnv):
        object.__setattr__(self, "_env", env)

    def __getattr__(self, name):
        if name == "world":
            return object.__getattribute__(self, "_env").world
        raise TouchedGroundTruth(f"the agent read env.{name}")


SEARCH = ("search.iterations=4", "search.horizon=2")
NON_PRIVILEGED = [
    ("random", ()),
    ("forward", ()),
    ("greedy", ()),
    ("tuned-greedy", ("tuned_greedy.patience=none", "tuned_greedy.scope=frontier")),
    ("dreamwalker", ("imagination=learned", *SEARCH)),
    ("dreamwalker", ("imagination=copy_memory", *SEARCH)),
]


@pytest.mark.parametrize(("name", "options"), NON_PRIVILEGED)
def test_non_privileged_agents_never_touch_goals_paths_or_the_simulator(
    name, options, tiny_benchmark, test_config
):
    env = VLNCEEnv(test_config.world, test_config.env)
    agent = build_agent(name, GuardedEnv(env), agent_settings(*options), preset="test")
    episodes = read_episodes(episodes_file(tiny_benchmark, "val_unseen")).episodes
    for episode in episodes[:2]:
        observations = env.reset(episode)
        agent.reset(guarded(episode))
        steps = 0
        while not env.episode_over:
            result = env.step(int(agent.act(observations)))
            observations = result.observations
            steps += 1
        assert steps >= 1


def test_the_registry_says_who_is_privileged_and_every_other_agent_is_guarded_here():
    """Every agent the registry calls non-privileged in its default setting is run above, and
    each setting run above is one the registry calls non-privileged; what makes an agent
    privileged is said there once."""
    from dreamwalker.evaluation.agent_registry import AGENTS

    default = agent_settings()
    plain = {name for name, spec in AGENTS.items() if not spec.privileged(default)}
    assert plain == {name for name, _ in NON_PRIVILEGED}
    for name, options in NON_PRIVILEGED:
        assert not AGENTS[name].privileged(agent_settings(*options)), (name, options)
    dreamwalker = AGENTS["dreamwalker"]
    assert dreamwalker.privileged(agent_settings("imagination=perfect"))
    assert dreamwalker.privileged(agent_settings("true_distance_fraction=0.5"))
    assert AGENTS["greedy"].privileged(agent_settings("semantics=ground-truth"))
    assert AGENTS["oracle"].privileged(default) and AGENTS["perfect-distance"].privileged(default)


def test_the_guard_catches_a_privileged_agent(tiny_benchmark, test_config):
    """The same harness fails the oracle, which reads the goal and the simulator."""
    env = VLNCEEnv(test_config.world, test_config.env)
    episode = read_episodes(episodes_file(tiny_benchmark, "val_unseen")).episodes[0]
    agent = build_agent("oracle", GuardedEnv(env), preset="test")
    env.reset(episode)
    with pytest.raises(TouchedGroundTruth):
        agent.reset(guarded(episode))
        agent.act(env.reset(episode))


def test_dreamwalker_holds_the_simulator_only_for_the_true_distance_probe(test_config):
    env = VLNCEEnv(test_config.world, test_config.env)
    plain = build_agent("dreamwalker", env, agent_settings("imagination=copy_memory"), "test")
    assert plain.env is None and not plain.privileged
    settings = agent_settings("imagination=copy_memory", "true_distance_fraction=0.5")
    probe = build_agent("dreamwalker", env, settings, "test")
    assert probe.env is env and probe.privileged


def test_the_runner_hands_non_privileged_agents_the_public_episode(tiny_benchmark, test_config):
    seen: list[Episode] = []

    class Spy:
        privileged = False

        def reset(self, episode):
            seen.append(episode)

        def act(self, observations):
            return 0

    env = VLNCEEnv(test_config.world, test_config.env)
    episode = read_episodes(episodes_file(tiny_benchmark, "val_unseen")).episodes[0]
    record = run_episode(env, Spy(), episode, None)
    assert seen[0].goals is None and seen[0].reference_path is None and seen[0].info is None
    assert seen[0].instruction == episode.instruction
    assert record["metrics"] is not None  # the scorer still had the goal
