"""DAgger graphs for F_d (training/distance_rollouts.py): the receptive-field weights, and walks
whose graphs are the agent's own, labelled by true distance, with the expert mixed in."""

from __future__ import annotations

import numpy as np

from dreamwalker.checkpoint_kinds import load
from dreamwalker.evaluation.session import split_episodes
from dreamwalker.training.distance_rollouts import (
    DaggerConfig,
    ExpertMixedGreedy,
    changed_weights,
    house_rollouts,
)
from dreamwalker.world.env import VLNCEEnv
from dreamwalker.world_model.graph import GraphArrays


def chain(n: int, features: np.ndarray | None = None) -> GraphArrays:
    """A path graph 0 - 1 - ... - n-1 with node i at (i, 0)."""
    edges = [(i, i + 1) for i in range(n - 1)]
    index = np.array([[a for a, b in edges] + [b for a, b in edges],
                      [b for a, b in edges] + [a for a, b in edges]], dtype=np.int64).reshape(2, -1)  # fmt: skip
    return GraphArrays(
        positions=np.stack([np.arange(n, dtype=float), np.zeros(n)], 1),
        visited_mask=np.zeros(n, bool),
        features=np.zeros((n, 2), np.float32) if features is None else features,
        edge_index=index,
        edge_features=np.zeros((index.shape[1], 3), np.float32),
    )


def test_only_nodes_that_can_see_a_change_count():
    before = chain(6)
    after = chain(7)  # node 6 is new, joined to 5
    w = changed_weights(before, after, hops=2)
    np.testing.assert_array_equal(w, [0, 0, 0, 0, 1, 1, 1])
    assert changed_weights(None, after, hops=2).sum() == 7
    visited = chain(6)
    mask = visited.visited_mask.copy()
    mask[0] = True
    w = changed_weights(before, visited._replace(visited_mask=mask), hops=1)
    np.testing.assert_array_equal(w, [1, 1, 0, 0, 0, 0])
    np.testing.assert_array_equal(changed_weights(before, before, hops=2), np.zeros(6))


def test_walks_record_labelled_graphs_and_the_expert_gets_its_share(tiny_benchmark, test_config):
    env = VLNCEEnv(test_config.world, test_config.env)
    distance = load("distance", None, "test")
    predictor = load("waypoints", None, "test")
    episodes = [e for e in split_episodes(tiny_benchmark, "train") if e.scene_id == "house/00001"]
    taken = {}
    for probability in (0.0, 1.0):
        agent = ExpertMixedGreedy(
            distance, predictor, expert_probability=probability, hops=2, patience=2
        )
        samples = house_rollouts(env, agent, episodes[:2], DaggerConfig(), "t")
        taken[probability] = samples
        assert len(samples.path_ids) == 2 and len(samples.instructions) == 2
        assert len(samples) >= 2 and samples.weights is not None
        for g in range(len(samples)):
            labels = samples.graph_labels(g)
            assert labels.shape == samples.graph(g).visited_mask.shape
            assert np.all(labels[np.isfinite(labels)] >= 0)
        # the first graph of each walk counts whole
        firsts = [int(np.flatnonzero(samples.graph_path == p)[0]) for p in range(2)]
        assert all(samples.graph_weights(g).min() == 1.0 for g in firsts)
    # The expert alone walks toward the goal: its last graphs end nearer than they started.
    expert = taken[1.0]
    for p in range(2):
        rows = np.flatnonzero(expert.graph_path == p)
        first, last = expert.graph_labels(rows[0]), expert.graph_labels(rows[-1])
        v0 = first[expert.graph(rows[0]).visited_mask]
        v1 = last[expert.graph(rows[-1]).visited_mask]
        assert np.nanmin(v1) <= np.nanmin(v0)
