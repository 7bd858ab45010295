"""Waypoint-space agents: the free-space check on candidates, and the perfect-distance agent
with the shipped predictor reaching goals in unseen houses through real low-level actions."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from dreamwalker.actions import MAX_EPISODE_ACTIONS, Action
from dreamwalker.checkpoint_kinds import KINDS, load
from dreamwalker.data.io import read_episodes
from dreamwalker.evaluation.episode_run import run_episode
from dreamwalker.perception.heatmap import Waypoint
from dreamwalker.perception.waypoints import check_free_space
from dreamwalker.planning.agents import PerfectDistanceAgent
from dreamwalker.world.env import VLNCEEnv
from dreamwalker.world.render import PanoramaRenderer, RenderConfig
from dreamwalker.world.toy_scenes import boxes_to_mesh, shell

needs_shipped = pytest.mark.skipif(
    not KINDS["waypoints"].shipped_path("cpu").is_file(), reason="no shipped waypoint checkpoint"
)


def box_depth(x: float, z: float, heading: float) -> np.ndarray:
    renderer = PanoramaRenderer(boxes_to_mesh(shell(4.0, 4.0), "box"), RenderConfig(64, threads=2))
    try:
        return renderer.render([x, 0.0, z], heading).depth
    finally:
        renderer.close()


def test_free_space_check_pulls_candidates_back_from_walls_and_drops_hopeless_ones():
    depth = box_depth(2.0, 2.0, 0.0)  # the wall ahead (-z) is 1.95 m away
    through_wall = Waypoint(0.0, 3.0, 0.9)
    short = Waypoint(0.0, 1.0, 0.8)
    right = Waypoint(math.pi / 2, 2.5, 0.7)  # wall at 1.95 m to the right too
    kept = check_free_space([through_wall, short, right], depth, margin_m=0.35)
    assert [w.score for w in kept] == [0.9, 0.8, 0.7]
    assert kept[0].distance_m == pytest.approx(1.6, abs=0.06)
    assert kept[1].distance_m == 1.0
    assert kept[2].distance_m == pytest.approx(1.6, abs=0.06)
    near_wall = box_depth(2.0, 0.6, 0.0)  # 0.55 m to the wall ahead
    assert check_free_space([Waypoint(0.0, 2.0)], near_wall, margin_m=0.35) == []
    assert len(check_free_space([Waypoint(math.pi, 2.0)], near_wall, margin_m=0.35)) == 1


@needs_shipped
def test_perfect_distance_agent_reaches_unseen_goals_with_low_level_actions(
    tiny_benchmark, test_config
):
    world = replace(test_config.world, render=RenderConfig(view_size_px=64))
    env = VLNCEEnv(world, test_config.env)
    agent = PerfectDistanceAgent(env, load("waypoints"))
    episodes = list(read_episodes(tiny_benchmark / "val_unseen" / "val_unseen.json.gz").episodes)
    successes = 0
    for episode in episodes[:4]:
        record = run_episode(env, agent, episode, None)
        actions = record["actions"]
        assert len(actions) <= MAX_EPISODE_ACTIONS
        assert set(actions) <= {0, 1, 2, 3}
        assert actions[-1] == Action.STOP or len(actions) == MAX_EPISODE_ACTIONS
        # Every move was a real low-level step: consecutive positions differ by <= 0.25 m. The
        # record rounds x and z to the millimetre (at most 0.5 mm off at each end), so a step
        # read back from it may be up to sqrt(2) mm longer.
        steps = np.linalg.norm(np.diff(np.asarray(record["trajectory"]), axis=0), axis=1)
        assert steps.max() <= 0.25 + math.sqrt(2) * 1e-3 + 1e-9
        assert agent.records and agent.graph is not None and agent.graph.num_visited >= 1
        successes += record["metrics"]["sr"] > 0
    assert successes >= 3


def test_perfect_distance_agent_refuses_episodes_without_goals(tiny_benchmark, test_config):
    from dreamwalker.perception.waypoints import WaypointPredictor

    env = VLNCEEnv(test_config.world, test_config.env)
    agent = PerfectDistanceAgent(env, WaypointPredictor(test_config.waypoints.model).eval())
    episode = next(iter(read_episodes(tiny_benchmark / "test" / "test.json.gz").episodes))
    with pytest.raises(ValueError, match="needs the goal"):
        agent.reset(episode)


def test_weak_candidates_are_added_only_when_the_graph_runs_dry(tiny_benchmark, test_config):
    """With an NMS threshold no peak reaches, the agent has no candidate unless the fallback
    re-reads the heatmap at the low threshold: without it the agent can only stop at once."""
    from dreamwalker.planning.waypoint_agent import WaypointAgentConfig

    model = load("waypoints", None, "test", fresh=True)  # its config is changed below
    model.config = replace(model.config, nms=replace(model.config.nms, min_score=1.01))
    episode = next(
        iter(read_episodes(tiny_benchmark / "val_unseen" / "val_unseen.json.gz").episodes)
    )
    env = VLNCEEnv(test_config.world, test_config.env)

    stuck = PerfectDistanceAgent(env, model, WaypointAgentConfig(fallback_min_score=None))
    record = run_episode(env, stuck, episode, None)
    assert record["actions"] == [Action.STOP]

    helped = PerfectDistanceAgent(env, model, WaypointAgentConfig(fallback_min_score=0.05))
    record = run_episode(env, helped, episode, None)
    assert len(record["actions"]) > 5 and helped.graph.num_visited >= 2
