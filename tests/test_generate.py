"""Benchmark generation: determinism, the episode rules, splits, ground truth, oracle success."""

from __future__ import annotations

import gzip
import json
from functools import partial

import numpy as np
import pytest

from data_helpers import generate_two_houses_then_stop
from dreamwalker.actions import Action
from dreamwalker.data.digest import digest_benchmark, split_files
from dreamwalker.data.generate import house_seeds, write_benchmark
from dreamwalker.data.io import read_episodes, read_ground_truth
from dreamwalker.data.layout import episodes_file, ground_truth_file, scoring_episodes_file
from dreamwalker.evaluation.agents import agent_factory
from dreamwalker.evaluation.run_identity import RunIdentity
from dreamwalker.evaluation.runner import EvalConfig, run_evaluation
from dreamwalker.execution import ExecutionConfig
from dreamwalker.world.env import VLNCEEnv
from dreamwalker.world.scene import house_seed


def _split(folder, split):
    return read_episodes(episodes_file(folder, split)).episodes


def _scoring(folder, split):
    return read_episodes(scoring_episodes_file(folder, split)).episodes


def test_same_seed_gives_identical_files(tiny_benchmark, test_config, tmp_path):
    write_benchmark(tmp_path, test_config.benchmark, test_config.world, workers=2)
    for split in ("train", "val_seen", "val_unseen", "test"):
        for path in (
            episodes_file(tiny_benchmark, split),
            ground_truth_file(tiny_benchmark, split),
        ):
            name = path.relative_to(tiny_benchmark)
            ours = json.loads(gzip.decompress((tmp_path / name).read_bytes()))
            theirs = json.loads(gzip.decompress(path.read_bytes()))
            assert ours == theirs, name


def test_episodes_follow_the_rules(tiny_benchmark, test_config):
    rules = test_config.benchmark
    for split in ("train", "val_seen", "val_unseen"):
        for episode in _split(tiny_benchmark, split):
            assert rules.min_viewpoints <= len(episode.reference_path) <= rules.max_viewpoints
            assert rules.min_geodesic_m <= episode.geodesic_distance <= rules.max_geodesic_m
            assert episode.reference_path[0] == episode.start_position
            assert episode.reference_path[-1] == episode.goal_position
            tokens = episode.instruction.instruction_tokens
            assert len(tokens) == 200 and tokens[0] != 0
            words = episode.instruction.instruction_text.split()
            assert 15 <= len(words) <= 60


def test_splits_use_the_right_houses(tiny_benchmark, test_config):
    seeds = house_seeds(test_config.benchmark)
    scenes = {
        split: {house_seed(e.scene_id) for e in _split(tiny_benchmark, split)}
        for split in ("train", "val_seen", "val_unseen")
    }
    scenes["test"] = {house_seed(e.scene_id) for e in _split(tiny_benchmark, "test")}
    assert scenes["val_seen"] <= scenes["train"] == set(seeds["train"])
    assert scenes["val_unseen"].isdisjoint(scenes["train"])
    assert scenes["test"].isdisjoint(scenes["train"] | scenes["val_unseen"])
    pairs = lambda split: {  # noqa: E731
        (e.start_position, e.goal_position) for e in _split(tiny_benchmark, split)
    }
    assert pairs("val_seen").isdisjoint(pairs("train"))


def test_test_split_hides_goals_in_a_separate_folder(tiny_benchmark):
    public = _split(tiny_benchmark, "test")
    scoring = _scoring(tiny_benchmark, "test")
    assert all(e.goals is None and e.reference_path is None and e.info is None for e in public)
    assert [e.episode_id for e in public] == [e.episode_id for e in scoring]
    assert all(e.goals for e in scoring)
    raw = json.loads(gzip.decompress((tiny_benchmark / "test" / "test.json.gz").read_bytes()))
    assert not any("goals" in e or "reference_path" in e for e in raw["episodes"])
    # The public folder holds the episodes and nothing else: ground truth is scoring-only too.
    assert sorted(p.name for p in (tiny_benchmark / "test").iterdir()) == ["test.json.gz"]
    assert ground_truth_file(tiny_benchmark, "test").is_file()


def test_ground_truth_replays_to_the_goal(tiny_benchmark, test_config):
    """The gt actions, replayed in the environment, walk through the gt locations and stop
    at the goal."""
    env = VLNCEEnv(test_config.world, test_config.env)
    truth = read_ground_truth(tiny_benchmark / "val_unseen" / "val_unseen_gt.json.gz")
    for episode in _split(tiny_benchmark, "val_unseen"):
        gt = truth[str(episode.episode_id)]
        assert gt.actions[-1] == Action.STOP
        assert len(gt.locations) == gt.forward_steps + 1 == gt.actions.count(1) + 1
        env.reset(episode)
        visited = [env.position]
        for action in gt.actions:
            result = env.step(action)
            if action == Action.MOVE_FORWARD:
                visited.append(env.position)
        np.testing.assert_allclose(np.asarray(visited), np.asarray(gt.locations), atol=2e-3)
        assert result.measures["success"] == 1.0
        assert result.measures["distance_to_goal"] < 0.5


def test_oracle_succeeds_on_a_generated_split(tiny_benchmark, test_config, tmp_path):
    episodes = list(_split(tiny_benchmark, "val_unseen")) + list(_scoring(tiny_benchmark, "test"))
    summary = run_evaluation(
        EvalConfig(RunIdentity("val_unseen", "oracle"), str(tmp_path)),
        ExecutionConfig(workers=1, progress=False),
        episodes,
        partial(VLNCEEnv, test_config.world, test_config.env),
        agent_factory("oracle"),
    )
    assert summary.count == len(episodes)
    assert summary.metrics["sr"] >= 0.99


@pytest.mark.slow
def test_oracle_succeeds_on_cpu_preset_val_unseen(tmp_path):
    from dreamwalker.config import preset

    config = preset("cpu")
    write_benchmark(tmp_path / "b", config.benchmark, config.world, workers=2)
    episodes = list(_split(tmp_path / "b", "val_unseen"))
    summary = run_evaluation(
        EvalConfig(RunIdentity("val_unseen", "oracle"), str(tmp_path / "run")),
        ExecutionConfig(workers=2, progress=False),
        episodes,
        partial(VLNCEEnv, config.world, config.env),
        agent_factory("oracle"),
    )
    assert summary.metrics["sr"] >= 0.99


def test_an_interrupted_generation_resumes_with_identical_files(
    tiny_benchmark, test_config, tmp_path
):
    generate_two_houses_then_stop(tmp_path, test_config)
    saved = sorted((tmp_path / ".generation").glob("*.json"))
    assert len(saved) == 2, "each finished house is saved as soon as it is done"
    progress = []
    write_benchmark(
        tmp_path, test_config.benchmark, test_config.world, on_house=lambda d, t: progress.append(d)
    )
    assert progress[0] == 2, "the two saved houses were loaded, not generated again"
    assert not (tmp_path / ".generation").exists(), "the cache goes once the files are written"
    assert digest_benchmark(tmp_path) == digest_benchmark(tiny_benchmark)
    for path in split_files(tiny_benchmark):
        name = path.relative_to(tiny_benchmark)
        assert (tmp_path / name).read_bytes() == path.read_bytes(), name


def test_more_training_houses_leave_the_held_out_episodes_the_same(tmp_path):
    """``dreamwalker episodes --set benchmark.train_houses=N``: ten times the training data
    costs only cores, and the development and test episodes do not move."""
    from dreamwalker.commands.episodes import run_episodes
    from dreamwalker.data.io import read_episodes

    plain = run_episodes(out=tmp_path / "plain", preset="test", seed=0, workers=1)
    more = run_episodes(
        out=tmp_path / "more",
        preset="test",
        seed=0,
        workers=1,
        overrides=["benchmark.train_houses=3"],
    )
    assert more["episodes"]["train"] > plain["episodes"]["train"]

    def held_out(folder, split):
        episodes = read_episodes(folder / split / f"{split}.json.gz").episodes
        return [(e.scene_id, e.instruction.instruction_text, e.goal_position) for e in episodes]

    assert held_out(tmp_path / "plain", "val_unseen") == held_out(tmp_path / "more", "val_unseen")
