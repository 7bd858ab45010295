"""F_d on the agent's own states (evaluation/distance_probe.py): the traces agents keep, the
scorer's labels, and the summary measures."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from data_helpers import agent_settings
from dreamwalker.evaluation.agents import build_agent
from dreamwalker.evaluation.distance_probe import auroc, balanced_accuracy, probe_metrics
from dreamwalker.evaluation.episode_run import run_episode
from dreamwalker.evaluation.session import split_episodes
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
    assert summary["sibling_regret_m"] == pytest.approx(0.5)  # 3.5 m chosen, 3.0 m nearest
    assert summary["sibling_near"] == 1.0  # within the 0.5 m slack
    # The two nearest siblings are 0.5 m apart: the miss falls in the [0.5, 1) m gap bin.
    ((gap_bin,),) = [summary["sibling_by_gap"]]
    assert (gap_bin["gap_from_m"], gap_bin["gap_to_m"]) == (0.5, 1.0)
    assert gap_bin["decisions"] == 1 and gap_bin["right"] == 0.0 and gap_bin["share"] == 1.0
    row["true"][1] = 3.6
    assert probe_metrics([{"distance_probe": [row]}])["sibling_near"] == 0.0
    row["fd"][2] = 1.0
    right = probe_metrics([{"distance_probe": [row]}])
    assert right["sibling_right"] == 1.0 and right["sibling_regret_m"] == 0.0
    assert [b["right"] for b in right["sibling_by_gap"]] == [1.0]
    row["true"][1] = 6.0  # the gap grows to 3 m: the last, open bin
    (last,) = probe_metrics([{"distance_probe": [row]}])["sibling_by_gap"]
    assert last["gap_from_m"] == 2.0 and math.isinf(last["gap_to_m"])


def test_sibling_ranking_on_imagined_panoramas_reads_each_siblings_imagined_f_d():
    row = {
        "xz": [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [2.0, 2.0]],
        "fd": [5.0, 2.0, 3.0, 4.0],
        "true": [5.0, 3.5, 3.0, 4.0],
        "visited": [1, 0, 0, 0],
        "stop": None,
        "siblings": [1, 2],
        # The search imagined walking to both siblings (and to node 3): once imagined, node 2
        # looks nearer (1.5 m) than node 1 (2.5 m), the other way round from the real graph.
        "imagined_xz": [[0.0, 1.0], [2.0, 2.0], [1.0, 0.0]],
        "imagined_fd": [1.5, 0.5, 2.5],
        "imagined_true": [3.0, 4.0, 3.5],
        "current": 0,
    }
    summary = probe_metrics([{"distance_probe": [row]}])
    assert summary["imagined_sibling_decisions"] == 1
    assert summary["imagined_sibling_right"] == 1.0  # node 2 is truly the nearest
    assert summary["imagined_sibling_real_right"] == 0.0  # the real graph's F_d picks node 1
    assert summary["imagined_sibling_chance"] == pytest.approx(0.5)
    # The next decision stands 0.1 m from node 2: the agent walked to the nearest sibling.
    following = {**row, "xz": [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [2.0, 2.0], [0.1, 1.0]]}
    following.update(current=4, fd=[5.0, 2.0, 3.0, 4.0, 3.0], true=[5.0, 3.5, 3.0, 4.0, 3.0])
    following["visited"] = [1, 0, 0, 0, 1]
    walked = probe_metrics([{"distance_probe": [row, following]}])
    assert walked["chosen_sibling_decisions"] == 1
    assert walked["chosen_sibling_right"] == 1.0 and walked["chosen_sibling_real_right"] == 0.0
    following["xz"][4] = [0.0, 3.0]  # 2 m from every sibling: it walked elsewhere
    assert probe_metrics([{"distance_probe": [row, following]}])["chosen_sibling_decisions"] == 0
    # A sibling the search never imagined leaves the decision out of the imagined ranking.
    row["imagined_xz"], row["imagined_fd"] = row["imagined_xz"][:2], row["imagined_fd"][:2]
    row["imagined_true"] = row["imagined_true"][:2]
    summary = probe_metrics([{"distance_probe": [row]}])
    assert summary["imagined_sibling_decisions"] == 0
    assert math.isnan(summary["imagined_sibling_right"])
    assert summary["sibling_decisions"] == 1


def test_probe_command_summarises_a_run_and_refuses_one_without_probe_rows(
    tiny_benchmark, tmp_path
):
    from typer.testing import CliRunner

    from dreamwalker.cli import app

    def run(agent: str) -> Path:
        out = tmp_path / agent
        args = ["eval", "--data", str(tiny_benchmark), "--agent", agent, "--preset", "test",
                "--out", str(out), "--max-episodes", "2", "--workers", "1"]  # fmt: skip
        result = CliRunner().invoke(app, args)
        assert result.exit_code == 0, result.output
        return out

    greedy = run("greedy")
    result = CliRunner().invoke(app, ["probe", str(greedy)])
    assert result.exit_code == 0, result.output
    stored = json.loads((greedy / "distance_probe.json").read_text())
    records = [json.loads(line) for line in (greedy / "episodes.jsonl").read_text().splitlines()]
    assert stored["episodes"] == 2
    assert stored["decisions"] == sum(len(r["distance_probe"]) for r in records) > 0
    assert f"{stored['decisions']} decisions of 2 episodes" in result.output
    assert f"AUROC {stored['within_auroc']:.3f}" in result.output or math.isnan(
        stored["within_auroc"]
    )
    forward = run("forward")
    result = CliRunner().invoke(app, ["probe", str(forward)])
    assert result.exit_code == 2
    assert "no record has a 'distance_probe' field" in result.output
    assert not (forward / "distance_probe.json").exists()
