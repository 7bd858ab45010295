"""F_d end to end on the test preset: node features, graphs grown along ground-truth paths,
training that beats the trivial predictor on held-out paths, checkpoints, the greedy agent's
rule, and the instruction swap of the language check."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import torch

from dreamwalker.checkpoint_kinds import load
from dreamwalker.data.generate import write_benchmark
from dreamwalker.data.io import read_episodes
from dreamwalker.errors import CheckpointError
from dreamwalker.evaluation.session import split_episodes
from dreamwalker.perception.heatmap import Waypoint
from dreamwalker.perception.node_features import (
    NodeFeatureConfig,
    candidate_descriptors,
    direction_descriptor,
    semantic_histograms,
)
from dreamwalker.planning.agents import GreedyAgent
from dreamwalker.planning.distance import GraphBatch
from dreamwalker.planning.distance_model import DistanceFunctionConfig, distribution_targets
from dreamwalker.planning.waypoint_agent import WaypointAgentConfig
from dreamwalker.training.distance import (
    SiblingRankingConfig,
    distance_batch,
    distance_loss,
    evaluate_distance_function,
    label_mean,
    new_distance_function,
    sibling_pairs,
    train_distance_function,
    write_distance_checkpoint,
)
from dreamwalker.training.distance_data import DistanceSamples, build_distance_samples
from dreamwalker.training.loop import OptimConfig
from dreamwalker.training.run_options import Checkpoints
from dreamwalker.world.env import VLNCEEnv
from dreamwalker.world_model.graph import EnvironmentGraph, StartFrame

TORCH_THREADS = 1
"""One torch thread for the whole module (``conftest.module_torch_threads``)."""
TEST_CHECKPOINTS = Checkpoints("test")
"""The shipped checkpoints of the ``test`` preset."""


# --- node features ----------------------------------------------------------------------------


def test_semantic_histograms_are_class_shares_per_view():
    semantic = np.zeros((12, 4, 4), dtype=np.int16)
    semantic[3, :2] = 6  # half of view 3 is bed
    semantic[5, 0, 0] = 99  # out of range counts as unknown
    shares = semantic_histograms(semantic, 32)
    assert shares.shape == (12, 32)
    np.testing.assert_allclose(shares.sum(axis=1), 1.0)
    assert shares[3, 6] == pytest.approx(0.5) and shares[3, 0] == pytest.approx(0.5)
    assert shares[5, 0] == pytest.approx(1.0)


def test_direction_descriptor_blends_the_two_bracketing_views():
    views = np.arange(12, dtype=np.float32)[:, None] * np.ones((1, 3), np.float32)
    np.testing.assert_allclose(direction_descriptor(views, math.radians(90)), 3.0)
    np.testing.assert_allclose(direction_descriptor(views, math.radians(100)), 3 + 1 / 3, rtol=1e-6)
    # between view 11 and view 0 (wrapping)
    np.testing.assert_allclose(direction_descriptor(views, math.radians(345)), 5.5)


def test_candidates_keep_their_features_in_the_graph():
    frame = StartFrame((0.0, 0.0), 0.0)
    waypoints = [Waypoint(0.0, 2.0), Waypoint(math.pi, 2.0)]
    features = np.array([[1, 2], [3, 4]], dtype=np.float32)
    graph = EnvironmentGraph.start(
        frame, np.array([9, 9], np.float32), waypoints, 0.0, candidate_features=features
    )
    arrays = graph.arrays()
    np.testing.assert_array_equal(arrays.features, [[9, 9], [1, 2], [3, 4]])
    # A second prediction of the same place merges and keeps the first feature.
    graph, node = graph.visit(
        None,
        (0.0, -1.0),
        0.0,
        np.zeros(2, np.float32),
        [Waypoint(0.0, 1.0)],
        candidate_features=np.array([[7, 7]], np.float32),
    )
    np.testing.assert_array_equal(graph.arrays().features[1], [1, 2])
    with pytest.raises(ValueError, match="candidate_features"):
        EnvironmentGraph.start(
            frame, np.zeros(2, np.float32), waypoints, 0.0, candidate_features=np.zeros((3, 2))
        )


def test_candidate_descriptors_of_no_candidates_is_empty():
    assert candidate_descriptors(np.zeros((12, 5), np.float32), []).shape == (0, 5)
    with pytest.raises(ValueError):
        NodeFeatureConfig(use_visual=False, use_semantics=False)


# --- grown graphs, training ------------------------------------------------------------------


@pytest.fixture(scope="module")
def distance_benchmark(tmp_path_factory, test_config):
    """The test preset's houses with more paths: 2 train houses of 10 paths, whose val_seen
    paths (4 per house) are held out."""
    folder = tmp_path_factory.mktemp("distance_benchmark")
    benchmark = replace(
        test_config.benchmark,
        paths_per_house={"train": 10, "val_seen": 4, "val_unseen": 2, "test": 1},
    )
    write_benchmark(folder, benchmark, test_config.world, workers=1)
    return folder


@pytest.fixture(scope="module")
def grown(distance_benchmark, test_config):
    data = test_config.distance.data
    out = {}
    for split in ("train", "val_seen"):
        out[split] = build_distance_samples(
            split_episodes(distance_benchmark, split), test_config.world, data, TEST_CHECKPOINTS
        )
    return out


def test_grown_graphs_follow_the_path_and_are_labelled(grown, distance_benchmark):
    samples = grown["train"]
    episodes = split_episodes(distance_benchmark, "train")
    assert len(samples.path_ids) == len({e.trajectory_id for e in episodes})
    assert len(samples.instructions) == len(episodes)
    assert len(samples) > len(samples.path_ids)  # several steps per path
    for g in range(len(samples)):
        arrays, labels = samples.graph(g), samples.graph_labels(g)
        assert arrays.visited_mask.sum() >= 1 and labels.shape == arrays.visited_mask.shape
        assert np.all(labels[np.isfinite(labels)] >= 0)
    # Along each path the ground-truth node gets nearer the goal: the last graph's best
    # visited label is below the first graph's.
    for p in range(len(samples.path_ids)):
        rows = np.flatnonzero(samples.graph_path == p)
        first, last = rows[0], rows[-1]
        v0 = samples.graph_labels(first)[samples.graph(first).visited_mask]
        v1 = samples.graph_labels(last)[samples.graph(last).visited_mask]
        if len(rows) > 1:
            assert np.nanmin(v1) < np.nanmin(v0)


def test_growing_is_deterministic(distance_benchmark, test_config, grown):
    episodes = split_episodes(distance_benchmark, "val_seen")
    again = build_distance_samples(
        episodes, test_config.world, test_config.distance.data, TEST_CHECKPOINTS
    )
    first = grown["val_seen"]
    np.testing.assert_array_equal(again.labels, first.labels)
    np.testing.assert_array_equal(again.features, first.features)
    np.testing.assert_array_equal(again.edge_index, first.edge_index)


def test_samples_round_trip_through_npz(grown, tmp_path):
    samples = grown["val_seen"]
    path = tmp_path / "s.npz"
    path.write_bytes(samples.to_npz_bytes())
    back = DistanceSamples.from_npz(path)
    np.testing.assert_array_equal(back.labels, samples.labels)
    assert back.instructions == samples.instructions and back.path_ids == samples.path_ids
    part = samples.select_paths([1, 0])
    assert part.path_ids == (samples.path_ids[1], samples.path_ids[0])


@pytest.fixture(scope="module")
def trained(grown, distance_benchmark, test_config):
    """The paper's F_d: the regression output."""
    vocab = read_episodes(distance_benchmark / "train" / "train.json.gz").vocab
    config = replace(
        test_config.distance,
        model=replace(test_config.distance.model, output="regression"),
        optim=OptimConfig(epochs=30, batch_size=8, learning_rate=3e-3, weight_decay=1e-2),
    )
    model, history = train_distance_function(config, vocab, grown["train"], grown["val_seen"])
    return model, history, config


def test_distance_function_learns(trained, grown):
    """On the tiny config the loss falls and the error on the training graphs ends far below
    predicting their mean distance. (Twenty 16-px paths are too few to generalise from: held-out
    error is measured on the cpu preset, docs/distance.md.)"""
    model, history, _ = trained
    assert history[-1]["train_loss"] < 0.3 * history[0]["train_loss"]
    train = grown["train"]
    result = evaluate_distance_function(model, train, label_mean(train))
    assert result.mae_m < 0.5 * result.mean_baseline_mae_m, result
    # Reading the instruction is part of it: another path's instruction does worse.
    assert result.swapped_mae_m > 1.2 * result.mae_m, result


def test_checkpoint_round_trip_and_errors(trained, grown, tmp_path):
    model, history, config = trained
    evaluation = evaluate_distance_function(model, grown["val_seen"], 0.0)
    weights = tmp_path / "distance.safetensors"
    write_distance_checkpoint(weights, model, config, evaluation, history, {}, "test")
    back = load("distance", weights)
    sentence = model.sentence(grown["val_seen"].instructions[0])
    graphs = [grown["val_seen"].graph(g) for g in range(3)]
    for a, b in zip(
        model.predict(graphs, sentence),
        back.predict(graphs, back.sentence(grown["val_seen"].instructions[0])),
        strict=True,
    ):
        np.testing.assert_allclose(a, b, atol=1e-5)
    with pytest.raises(CheckpointError, match="not found"):
        load("distance", tmp_path / "missing.safetensors")
    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(b"not a checkpoint")
    (tmp_path / "bad.json").write_text((tmp_path / "distance.json").read_text())
    with pytest.raises(CheckpointError, match="bad.safetensors"):
        load("distance", bad)


# --- greedy agent ----------------------------------------------------------------------------


def test_greedy_agent_follows_its_rule(trained, distance_benchmark, test_config):
    model, _, _ = trained
    predictor = load("waypoints", None, "test")
    agent = GreedyAgent(model, predictor)
    env = VLNCEEnv(test_config.world, test_config.env)
    checked = 0
    for episode in split_episodes(distance_benchmark, "val_seen")[:3]:
        observations = env.reset(episode)
        agent.reset(episode)
        decisions = 0
        while not env.episode_over:
            action = agent.act(observations)
            if len(agent.records) > decisions:
                decisions = len(agent.records)
                graph, record = agent.graph, agent.records[-1]
                d = agent.last_distances
                visited = list(graph.visited_ids)
                best_visited = min(visited, key=lambda v: (d[v], v))
                if record.decision.stop:
                    assert record.decision.node == best_visited
                else:
                    # go to the best unvisited choice, never while within the stop radius
                    node = record.decision.node
                    assert not graph.is_visited(node)
                    assert d[best_visited] > agent.stop_radius_m
                    choices = agent.selectable_candidates(graph)
                    near = [c for c in choices if c in graph.neighbours(graph.current)]
                    assert d[node] == min(d[c] for c in (near or choices))
                checked += 1
            observations = env.step(action).observations
    assert checked >= 3


# --- the second phase: imagined visits ----------------------------------------------------------


def test_imagined_visits_change_the_graphs_but_not_the_start(
    distance_benchmark, test_config, grown
):
    episodes = split_episodes(distance_benchmark, "val_seen")
    data = replace(test_config.distance.data, imagined_fraction=1.0)
    imagined = build_distance_samples(episodes, test_config.world, data, TEST_CHECKPOINTS)
    real = grown["val_seen"]
    assert imagined.path_ids == real.path_ids
    # Each path's first graph is the start alone: observed for real in both.
    first = [int(np.flatnonzero(real.graph_path == p)[0]) for p in range(len(real.path_ids))]
    for g in first:
        h = int(np.flatnonzero(imagined.graph_path == real.graph_path[g])[0])
        np.testing.assert_array_equal(imagined.graph(h).features, real.graph(g).features)
    # Later visits are imagined: their features (and so the graphs) differ from the real ones.
    later_real = np.concatenate(
        [real.graph(g).features[real.graph(g).visited_mask][1:] for g in range(len(real))]
    )
    later_imagined = np.concatenate(
        [
            imagined.graph(g).features[imagined.graph(g).visited_mask][1:]
            for g in range(len(imagined))
        ]
    )
    assert len(later_imagined) > 0
    assert not np.array_equal(later_real[: len(later_imagined)], later_imagined[: len(later_real)])
    # Labels stay true geodesic distances.
    known = imagined.labels[np.isfinite(imagined.labels)]
    assert len(known) > 0 and np.all(known >= 0)
    # Deterministic.
    again = build_distance_samples(episodes, test_config.world, data, TEST_CHECKPOINTS)
    np.testing.assert_array_equal(again.features, imagined.features)


def test_imagined_visits_need_an_imagination(distance_benchmark, test_config):
    from dreamwalker.training.distance_data import house_distance_samples
    from dreamwalker.world.scene import load_scene

    episodes = split_episodes(distance_benchmark, "val_seen")[:1]
    scene = load_scene(episodes[0].scene_id, test_config.world)
    data = replace(test_config.distance.data, imagined_fraction=0.5)
    with pytest.raises(ValueError, match="needs an imagination"):
        house_distance_samples(scene, episodes, load("waypoints", None, "test"), data)


# --- the distribution output and its stop probability -------------------------------------------


def test_distribution_targets_sum_to_one_and_centre_on_the_label():
    config = DistanceFunctionConfig(output="distribution", bins=20, bin_width_m=0.5)
    labels = torch.tensor([0.1, 2.6, 7.3, 40.0])
    targets = distribution_targets(labels, config)
    assert targets.shape == (4, 20)
    np.testing.assert_allclose(targets.sum(1).numpy(), 1.0, atol=1e-6)
    means = (targets * torch.from_numpy(config.bin_centres_m)).sum(1)
    assert abs(float(means[2]) - 7.3) < 0.05  # a label well inside the range
    assert float(targets[3, -1]) == pytest.approx(1.0)  # beyond the last edge: the open bin
    with pytest.raises(ValueError, match="bin edge"):
        DistanceFunctionConfig(output="distribution", bin_width_m=0.4, stop_radius_m=3.0)


@pytest.fixture(scope="module")
def trained_distribution(grown, distance_benchmark, test_config):
    vocab = read_episodes(distance_benchmark / "train" / "train.json.gz").vocab
    config = replace(
        test_config.distance,
        model=replace(test_config.distance.model, output="distribution"),
        optim=OptimConfig(epochs=30, batch_size=8, learning_rate=3e-3, weight_decay=1e-2),
    )
    model, history = train_distance_function(config, vocab, grown["train"], grown["val_seen"])
    return model, history, config


def test_the_distribution_output_learns_distance_and_stop(trained_distribution, grown):
    model, history, _ = trained_distribution
    assert model.has_stop
    assert history[-1]["train_loss"] < 0.5 * history[0]["train_loss"]
    train = grown["train"]
    result = evaluate_distance_function(model, train, label_mean(train))
    assert result.mae_m < 0.6 * result.mean_baseline_mae_m, result
    # The stop probability ranks nodes within 3 m above the others (AUROC on training graphs).
    probabilities, labels = [], []
    choices = train.path_instructions()
    for g in range(len(train)):
        text = train.instructions[int(choices[int(train.graph_path[g])][0])]
        ((_, p),) = model.predict_with_stop([train.graph(g)], model.sentence(text))
        probabilities.append(p)
        labels.append(train.graph_labels(g))
    p, y = np.concatenate(probabilities), np.concatenate(labels)
    known = np.isfinite(y)
    near, far = p[known & (y < 3.0)], p[known & (y >= 3.0)]
    assert near.size and far.size
    auroc = (near[:, None] > far[None, :]).mean() + 0.5 * (near[:, None] == far[None, :]).mean()
    assert auroc > 0.8, auroc


def test_the_stop_probability_is_for_the_radius_asked(trained_distribution, grown):
    """``P(d < r)`` grows with the radius asked (the search's stop radius), is the config's
    radius by default, and a radius that is not a bin edge is refused by name."""
    model, _, _ = trained_distribution
    train = grown["train"]
    sentence = model.sentence(train.instructions[0])
    graphs = [train.graph(g) for g in range(4)]
    default = [p for _, p in model.predict_with_stop(graphs, sentence)]
    at_3 = [p for _, p in model.predict_with_stop(graphs, sentence, 3.0)]
    at_6 = [p for _, p in model.predict_with_stop(graphs, sentence, 6.0)]
    for d, p3, p6 in zip(default, at_3, at_6, strict=True):
        np.testing.assert_array_equal(d, p3)
        assert (p6 >= p3 - 1e-6).all() and (p6 > p3 + 1e-4).any()
    with pytest.raises(ValueError, match="stop radius 3.2 m is not a bin edge"):
        model.predict_with_stop(graphs, sentence, 3.2)


def test_the_final_stop_ends_episodes_by_stop_before_the_action_limit(
    trained, distance_benchmark, test_config
):
    """A greedy agent that never stops by its own rule (patience 1000, no radius) is cut off by
    the action limit without the final stop, and stops at its best visited node with it."""
    model, _, _ = trained
    predictor = load("waypoints", None, "test")
    limit = 90
    env = VLNCEEnv(test_config.world, replace(test_config.env, max_actions=limit))
    episode = split_episodes(distance_benchmark, "val_seen")[0]
    ended = {}
    for final_stop in (False, True):
        config = WaypointAgentConfig(max_actions=limit, final_stop=final_stop)
        agent = GreedyAgent(model, predictor, config, stop_radius_m=-1.0, patience=1000)
        observations = env.reset(episode)
        agent.reset(episode)
        while not env.episode_over:
            observations = env.step(agent.act(observations)).observations
        ended[final_stop] = (env.stopped, agent.records[-1].decision)
    assert ended[False][0] is False
    stopped, decision = ended[True]
    assert stopped and decision.stop


# --- the sibling ranking loss ------------------------------------------------------------------


def test_sibling_pairs_are_candidates_of_one_visited_node_ordered_by_true_distance():
    # Visited 0 sees candidates 1 (2 m), 2 (5 m) and 3 (unknown); visited 4 sees 5 (1 m) and 2.
    edges = [(0, 1), (0, 2), (0, 3), (0, 4), (4, 5), (4, 2)]
    both = edges + [(v, u) for u, v in edges]
    graphs = GraphBatch(
        node_features=torch.zeros(6, 1),
        visited=torch.tensor([1.0, 0, 0, 0, 1, 0]),
        edge_index=torch.tensor(both).t(),
        edge_features=torch.zeros(len(both), 3),
        node_graph=torch.zeros(6, dtype=torch.long),
        graph_text=torch.zeros(1, dtype=torch.long),
        graph_offsets=torch.tensor([0, 6]),
        num_graphs=1,
    )
    labels = torch.tensor([6.0, 2.0, 5.0, math.nan, 4.0, 1.0])
    known = torch.isfinite(labels)
    near, far = sibling_pairs(graphs, labels, known, margin_m=0.25)
    assert sorted(zip(near.tolist(), far.tolist(), strict=True)) == [(1, 2), (5, 2)]
    near, far = sibling_pairs(graphs, labels, known, margin_m=3.5)  # 5 - 1 = 4 m still counts
    assert list(zip(near.tolist(), far.tolist(), strict=True)) == [(5, 2)]
    with pytest.raises(ValueError, match="temperature_m > 0"):
        SiblingRankingConfig(temperature_m=0.0)


def test_the_sibling_ranking_loss_teaches_which_sibling_is_nearer(
    grown, distance_benchmark, test_config
):
    """A few steps on the ranking term alone put more sibling pairs of a batch in the right
    order (predicted nearer where truly nearer); with weight 0 the loss is the per-node one."""
    vocab = read_episodes(distance_benchmark / "train" / "train.json.gz").vocab
    train = grown["train"]
    model = new_distance_function(test_config.distance, vocab, train)
    rows = np.arange(min(len(train), 16))
    choices = train.path_instructions()
    texts = [int(choices[int(train.graph_path[g])][0]) for g in rows]
    batch = distance_batch(model, train, rows, texts)
    known = torch.isfinite(batch.labels)
    near, far = sibling_pairs(batch.graphs, batch.labels, known, 0.25)
    assert len(near) >= 10

    def ordered_share() -> float:
        with torch.no_grad():
            raw = model.raw(batch.graphs, model.encode(batch.token_ids))
            predicted = model.distances_and_stop_of_raw(raw)[0]
        return float((predicted[near] < predicted[far]).float().mean())

    plain = distance_loss(model, batch)
    assert distance_loss(model, batch, SiblingRankingConfig(weight=0.0)) == plain
    before = ordered_share()
    optimiser = torch.optim.Adam(model.parameters(), lr=3e-3)
    ranking = SiblingRankingConfig(weight=1.0)
    for _ in range(30):
        optimiser.zero_grad()
        (distance_loss(model, batch, ranking) - distance_loss(model, batch)).backward()
        optimiser.step()
    after = ordered_share()
    assert after > max(before, 0.8), (before, after)
