"""The Dreamwalker agent on the tiny test preset: it plans by MCTS in imagination at every
decision, follows the search's answer, stops where the answer is a visited node, and runs with
each imagination variant."""

from __future__ import annotations

import numpy as np
import pytest

from data_helpers import agent_settings
from dreamwalker.checkpoint_kinds import load
from dreamwalker.evaluation.agents import build_agent
from dreamwalker.evaluation.session import split_episodes
from dreamwalker.planning.dream_world import DreamWorld, WorldState
from dreamwalker.planning.mcts import SearchConfig
from dreamwalker.world.env import VLNCEEnv
from dreamwalker.world_model.imagination import LearnedImagination

TORCH_THREADS = 1
"""One torch thread for the whole module (``conftest.module_torch_threads``)."""


def run_episode(agent, env, episode):
    observations = env.reset(episode)
    agent.reset(episode)
    while not env.episode_over:
        observations = env.step(agent.act(observations)).observations
    return env


@pytest.mark.parametrize("variant", ["learned", "copy_memory", "perfect"])
def test_dreamwalker_plans_every_decision_and_follows_the_search(
    variant, tiny_benchmark, test_config
):
    env = VLNCEEnv(test_config.world, test_config.env)
    settings = agent_settings(f"imagination={variant}", "search.iterations=6", "search.horizon=2")
    agent = build_agent("dreamwalker", env, settings, preset="test")
    agent.keep_trees = True
    episode = split_episodes(tiny_benchmark, "val_unseen")[0]
    run_episode(agent, env, episode)
    assert env.episode_over
    assert len(agent.records) == len(agent.searches) >= 1
    for t, (record, result) in enumerate(zip(agent.records, agent.searches, strict=True)):
        if result is None:  # the final stop: the last decision, a stop, no search
            assert t == len(agent.records) - 1 and record.decision.stop
            continue
        assert record.decision.node == result.action
        assert result.action in result.q
        assert result.root.visits == 7  # 1 + iterations
    # A stop is always at a visited node.
    for record in agent.records:
        if record.decision.stop:
            assert agent.graph.is_visited(record.decision.node)
    imagined = sum(r.transitions for r in agent.searches if r is not None)
    assert imagined > 0  # it did imagine


def test_dream_world_caches_transitions_and_marks_imagined_nodes(tiny_benchmark, test_config):
    env = VLNCEEnv(test_config.world, test_config.env)
    predictor = load("waypoints", None, "test")
    distance = load("distance", None, "test")
    imagination = LearnedImagination(load("synthesizer", None, "test"), predictor, 16)
    agent = build_agent("greedy", env, preset="test")  # builds the graph the same way
    episode = split_episodes(tiny_benchmark, "val_unseen")[0]
    observations = env.reset(episode)
    agent.reset(episode)
    agent.act(observations)  # observes the start and decides once
    graph = agent.graph
    pose = observations["pose"]
    start = imagination.observe(
        {k: observations[k] for k in ("rgb", "depth", "semantic")},
        np.asarray(pose["position"]),
        float(pose["heading"]),
    )
    world = DreamWorld(
        imagination,
        distance,
        distance.sentence(episode.instruction.instruction_text),
        distance.config.node_features,
    )
    root = WorldState(graph, {graph.current: start})
    candidates = [a for a in world.actions(root) if not world.is_visited(root, a)]
    assert candidates, "the start should predict some waypoints"
    child = world.transition(root, candidates[0])
    assert world.transition(root, candidates[0]) is child  # cached: imagined once
    assert world.imagined == 1
    assert child.graph.is_visited(candidates[0]) and child.graph.is_imagined(candidates[0])
    assert not root.graph.is_visited(candidates[0])  # the parent graph is unchanged
    assert candidates[0] in child.dreams and child.dreams[candidates[0]].imagined
    d_root, d_child = world.distances_of([root, child])
    assert d_root.shape == (root.graph.num_nodes,) and d_child.shape == (child.graph.num_nodes,)
    with pytest.raises(ValueError, match="visited"):
        world.transition(root, graph.current)


def test_horizon_zero_is_greedy_selection_by_f_d(tiny_benchmark, test_config):
    env = VLNCEEnv(test_config.world, test_config.env)
    agent = build_agent("dreamwalker", env, agent_settings("search.horizon=0"), preset="test")
    agent.keep_trees = True
    episode = split_episodes(tiny_benchmark, "val_unseen")[0]
    run_episode(agent, env, episode)
    for result in filter(None, agent.searches):
        assert result.transitions == 0
        d = result.root.distances
        assert result.action == max(result.q, key=lambda a: (result.q[a], -d[a], -a))
    assert isinstance(agent.search_config, SearchConfig)


def test_reuse_across_decisions_saves_imaginations_and_changes_no_decision(
    tiny_benchmark, test_config
):
    """The caches and batches (``reuse``) are only speed: the straightforward world model makes
    the same decisions, imagining more."""
    episode = split_episodes(tiny_benchmark, "val_unseen")[0]
    runs = {}
    for reuse in (True, False):
        env = VLNCEEnv(test_config.world, test_config.env)
        settings = agent_settings("search.iterations=8", "search.horizon=3")
        agent = build_agent("dreamwalker", env, settings, preset="test")
        agent.reuse = reuse
        run_episode(agent, env, episode)
        runs[reuse] = (agent, env.trajectory())
    fast, slow = runs[True][0], runs[False][0]
    assert [r.decision for r in fast.records] == [r.decision for r in slow.records]
    np.testing.assert_array_equal(runs[True][1], runs[False][1])
    assert len(fast.records) >= 2, "the episode should take several decisions"
    assert sum(fast.decision_imagined) < sum(slow.decision_imagined)
    info = fast.episode_info()
    assert info["decisions"] == len(fast.records) - fast.final_stops  # searched decisions
    assert info["imagined"] == sum(fast.decision_imagined) and info["search_seconds"] > 0


def test_patience_stops_at_the_best_visited_node_once_f_d_stops_improving(
    tiny_benchmark, test_config
):
    episode = split_episodes(tiny_benchmark, "val_unseen")[0]
    env = VLNCEEnv(test_config.world, test_config.env)
    settings = agent_settings("search.iterations=6", "search.horizon=2", "patience=1")
    agent = build_agent("dreamwalker", env, settings, preset="test")
    agent.keep_trees = True
    run_episode(agent, env, episode)
    last, result = agent.records[-1], agent.searches[-1]
    assert last.decision.stop
    d_values = [s.root.d_value for s in agent.searches]
    if len(d_values) >= 2 and d_values[-1] >= min(d_values[:-1]):
        # It stopped for patience: at the visited node of least F_d, whatever the search said.
        graph = result.root.state.graph
        best = min(graph.visited_ids, key=lambda v: (result.root.distances[v], v))
        assert last.decision.node == best
    # Every earlier decision lowered D(s0) (patience 1 allows no stall).
    assert all(b < a for a, b in zip(d_values[:-2], d_values[1:-1], strict=True))
    with pytest.raises(ValueError, match="patience"):
        build_agent("dreamwalker", env, agent_settings("patience=0"), preset="test")


def test_a_reached_stop_probability_stops_without_searching(tiny_benchmark, test_config):
    env = VLNCEEnv(test_config.world, test_config.env)
    episode = split_episodes(tiny_benchmark, "val_unseen")[0]
    settings = agent_settings("stop_probability=1e-9", "search.iterations=4", "search.horizon=2")
    agent = build_agent("dreamwalker", env, settings, preset="test")
    agent.keep_trees = True
    run_episode(agent, env, episode)
    # Any visited node is "probable enough": the first decision stops where the agent stands.
    assert len(agent.records) == 1 and agent.records[0].decision.stop
    assert agent.searches == [None] and agent.decision_seconds == []
    assert agent.episode_info()["satisficed_stops"] == 1
    assert len(agent.distance_traces) == 1  # the probe still sees the decision
    plain = build_agent("dreamwalker", env, agent_settings("search.iterations=4"), preset="test")
    run_episode(plain, env, episode)
    assert plain.episode_info()["satisficed_stops"] == 0 and plain.decision_seconds


def test_a_stop_probability_outside_0_1_is_refused(test_config):
    env = VLNCEEnv(test_config.world, test_config.env)
    with pytest.raises(ValueError, match="stop_probability must be in"):
        build_agent("dreamwalker", env, agent_settings("stop_probability=1.5"), preset="test")


def test_the_search_stop_radius_sets_the_stop_probabilities(tiny_benchmark, test_config):
    """With a stop head, the search's ``stop_radius_m`` is the radius of ``P(d < r)`` in the
    dream world and the final stop's scores (it used to be ignored for the model's own 3 m)."""
    env = VLNCEEnv(test_config.world, test_config.env)
    episode = split_episodes(tiny_benchmark, "val_unseen")[0]
    scores = {}
    for radius in (3.0, 6.0):
        settings = agent_settings(f"search.stop_radius_m={radius}", "search.iterations=4")
        agent = build_agent("dreamwalker", env, settings, preset="test")
        assert agent.distance.has_stop
        observations = env.reset(episode)
        agent.reset(episode)
        agent.act(observations)
        assert agent._world.stop_radius_m == radius
        scores[radius] = agent.stop_scores(agent.graph)
    assert (scores[6.0] >= scores[3.0] - 1e-6).all() and (scores[6.0] > scores[3.0] + 1e-4).any()


def test_arrival_reuse_serves_candidates_from_the_last_search_and_is_off_by_default(
    tiny_benchmark, test_config
):
    """With ``arrival_reuse_m``, candidates of a real arrival take panoramas the last search
    imagined (fewer fresh imaginations, every one counted); it is off by default, and then
    nothing is reused."""
    episodes = split_episodes(tiny_benchmark, "val_unseen")[:2]
    runs = {}
    for radius in (None, 5.0):
        env = VLNCEEnv(test_config.world, test_config.env)
        extra = [] if radius is None else [f"arrival_reuse_m={radius}"]
        settings = agent_settings("search.iterations=8", "search.horizon=3", *extra)
        agent = build_agent("dreamwalker", env, settings, preset="test")
        imagined, reused, decisions = 0, 0, []
        for episode in episodes:
            run_episode(agent, env, episode)
            assert len(agent.reused_on_arrival) == len(agent.decision_imagined)
            info = agent.episode_info()
            imagined += info["imagined"]
            reused += info["reused_on_arrival"]
            decisions.append([r.decision for r in agent.records])
        runs[radius] = (imagined, reused, decisions)
    default = build_agent(
        "dreamwalker",
        VLNCEEnv(test_config.world, test_config.env),
        agent_settings("search.iterations=8", "search.horizon=3"),
        preset="test",
    )
    assert default.arrival_reuse_m is None and runs[None][1] == 0
    assert runs[5.0][1] > 0, "some arrival should find its candidates imagined"
    assert runs[5.0][0] < runs[None][0]
    with pytest.raises(ValueError, match="arrival_reuse_m"):
        DreamWorld(None, None, None, None, arrival_reuse_m=0.0)
