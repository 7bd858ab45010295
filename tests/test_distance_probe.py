"""F_d on the agent's own states (evaluation/distance_probe.py): the traces agents keep, the
scorer's labels, and the summary measures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from data_helpers import agent_settings
from dreamwalker.commands.evaluate import split_episodes
from dreamwalker.evaluation.agents import build_agent
from dreamwalker.evaluation.distance_probe import auroc, balanced_accuracy, probe_metrics
from dreamwalker.evaluation.episode_run import run_episode
from dreamwalker.world.env import VLNCEEnv


def test_auroc_is_the_share_of_correctly_ordered_pairs():
    rng = np.random.default_rng(0)
    scores = np.round(rng.normal(size=60), 1)  # with ties
    positive = rng.random(60) < 0.4
    pairs = scores[positive][:, None] - scores[~positive][None, :]
    brute = float((pairs > 0).mean() + 0.5 * (pairs == 0).mean())
    assert auroc(scores, positive) == pytest.approx(brute)
    assert math.isnan(auroc(scores, np.zeros(60, bool)))
    verdict = np.array([True, True, False, False])
    truth = np.array([True, False, False, False])
    assert balanced_accuracy(verdict, truth) == pytest.approx(0.5 * (1.0 + 2 / 3))


@pytest.mark.parametrize("name", ["greedy", "dreamwalker"])
def test_runs_record_f_d_beside_the_true_distances(name, tiny_benchmark, test_config):
    env = VLNCEEnv(test_config.world, test_config.env)
    settings = agent_settings("search.iterations=6", "search.horizon=2")
    agent = build_agent(name, env, settings, preset="test")
    episode = split_episodes(tiny_benchmark, "val_unseen")[0]
    record = run_episode(env, agent, episode, None)
    probe = record["distance_probe"]
    # one trace per decision but a final stop
    assert len(probe) == len(agent.records) - agent.final_stops
    goal = np.asarray(episode.goal_position)
    floor_y = episode.start_position[1]
    first = probe[0]
    assert len(first["fd"]) == len(first["true"]) == len(first["visited"])
    x, z = first["xz"][first["current"]]
    start = env.geodesic_distance(np.array([x, floor_y, z]), goal)
    assert first["true"][first["current"]] == pytest.approx(start, abs=0.01)
    if name == "dreamwalker":
        assert any(row["imagined_fd"] for row in probe)
        assert all(len(r["imagined_fd"]) == len(r["imagined_true"]) for r in probe)
    summary = probe_metrics([record])
    assert summary["decisions"] == len(probe) and summary["nodes"] > 0
    assert summary["mae_m"] >= 0 and summary["by_true_distance"]


def test_sibling_ranking_counts_the_least_f_d_being_truly_nearest():
    row = {
        "fd": [5.0, 2.0, 3.0, 4.0],
        "true": [5.0, 3.5, 3.0, None],
        "visited": [1, 0, 0, 0],
        "stop": None,
        "siblings": [1, 2, 3],
        "imagined_fd": [],
        "imagined_true": [],
        "current": 0,
    }
    summary = probe_metrics([{"distance_probe": [row]}])
    # Siblings of known distance: 1 (F_d 2, true 3.5) and 2 (3, 3.0): F_d picks 1, wrongly.
    assert summary["sibling_decisions"] == 1 and summary["sibling_right"] == 0.0
    assert summary["sibling_chance"] == pytest.approx(0.5)
    row["fd"][2] = 1.0
    assert probe_metrics([{"distance_probe": [row]}])["sibling_right"] == 1.0
