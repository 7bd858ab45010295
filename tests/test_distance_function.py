"""The distance function F_d (planning/distance.py): batching, equivariance, what the output
depends on (edge geometry, text), collation of many graphs, and that it learns a distance that
needs the neighbourhood and the text."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import torch

from dreamwalker.perception.heatmap import Waypoint
from dreamwalker.perception.text import TextEncoding
from dreamwalker.planning.distance import (
    DistanceNetConfig,
    DistanceNetwork,
    GraphBatch,
    collate_graphs,
    edge_sourced_gatv2,
    predict_distances,
)
from dreamwalker.world_model.graph import EnvironmentGraph, GraphArrays, StartFrame

D, T = 6, 10
SMALL = DistanceNetConfig(hidden_dim=32, heads=4, num_layers=2, mlp_hidden=64)


TORCH_THREADS = 1
"""One torch thread for the whole module (``conftest.module_torch_threads``)."""


def edge_features(positions: np.ndarray, edge_index: np.ndarray) -> np.ndarray:
    """``(cos theta, sin theta, distance_m)`` as ``world_model.graph`` defines them."""
    d = positions[edge_index[1]] - positions[edge_index[0]]
    theta = np.arctan2(-d[:, 0], -d[:, 1])
    return np.stack([np.cos(theta), np.sin(theta), np.hypot(d[:, 0], d[:, 1])], 1).astype(
        np.float32
    )


def make_arrays(positions, visited, features, pairs) -> GraphArrays:
    """GraphArrays from undirected ``pairs`` [(u, v), ...] (both directions, like the graph)."""
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    index = np.empty((2, 2 * len(pairs)), dtype=np.int64)
    index[:, 0::2], index[:, 1::2] = pairs.T, pairs[:, ::-1].T
    return GraphArrays(
        positions,
        np.asarray(visited, dtype=bool),
        np.asarray(features, dtype=np.float32).reshape(len(positions), -1),
        index,
        edge_features(positions, index),
    )


def random_arrays(rng: np.random.Generator, n: int, extra_edges: int = 3) -> GraphArrays:
    """A connected random graph of ``n`` nodes (a random tree plus a few extra edges), about a
    quarter visited; candidates have zero features."""
    positions = rng.uniform(-5, 5, (n, 2))
    visited = rng.random(n) < 0.25
    visited[0] = True
    features = rng.standard_normal((n, D)) * visited[:, None]
    pairs = {(int(rng.integers(0, v)), v) for v in range(1, n)}
    for _ in range(extra_edges if n > 2 else 0):
        u, v = sorted(rng.choice(n, 2, replace=False).tolist())
        pairs.add((u, v))
    return make_arrays(positions, visited, features, sorted(pairs))


def model(config: DistanceNetConfig = SMALL, seed: int = 0) -> DistanceNetwork:
    torch.manual_seed(seed)
    return DistanceNetwork(D, T, config).eval()


# ---- batching -------------------------------------------------------------------------------


def test_batch_equals_per_graph_calls():
    rng = np.random.default_rng(0)
    lone = make_arrays([[0.0, 0.0]], [True], rng.standard_normal((1, D)), [])
    no_edges = make_arrays(rng.uniform(-3, 3, (3, 2)), [True, False, True], np.ones((3, D)), [])
    graphs = [random_arrays(rng, 7), lone, random_arrays(rng, 15), no_edges, random_arrays(rng, 2)]
    net = model()
    sentences = torch.randn(3, T)
    rows = [2, 0, 1, 2, 0]
    batched = predict_distances(net, graphs, sentences, rows)
    shared = predict_distances(net, graphs, sentences[1])  # one instruction for all
    assert [b.shape for b in batched] == [(len(g.positions),) for g in graphs]
    for g, row, b, s in zip(graphs, rows, batched, shared, strict=True):
        np.testing.assert_allclose(b, predict_distances(net, [g], sentences[row])[0], atol=1e-5)
        np.testing.assert_allclose(s, predict_distances(net, [g], sentences[1:2])[0], atol=1e-5)
        assert b.dtype == np.float32 and np.isfinite(b).all()
    # the forward itself, with split, gives the same pieces
    batch = collate_graphs(graphs, rows)
    with torch.no_grad():
        pieces = batch.split(net(batch, sentences))
    for piece, b in zip(pieces, batched, strict=True):
        np.testing.assert_allclose(piece.numpy(), b, atol=1e-6)


def test_edge_sourced_attention_equals_torch_geometrics_gatv2_bit_for_bit():
    """The layer's own GATv2 arithmetic gives exactly what ``GATv2Conv.forward`` gives on the
    bipartite edge-to-node index, forward and backward, with nodes that no edge enters."""
    net = model(DistanceNetConfig(hidden_dim=32, heads=4, num_layers=1, mlp_hidden=64, dropout=0.0))
    conv = net.layers[0].conv
    generator = torch.Generator().manual_seed(3)
    for edges, nodes in [(0, 3), (1, 2), (24, 11), (300, 60)]:
        target = torch.randint(
            0, max(nodes - 1, 1), (edges,), generator=generator
        )  # last node: none
        s = torch.randn(edges, 32, generator=generator, requires_grad=True)
        h = torch.randn(nodes, 32, generator=generator, requires_grad=True)
        ours = edge_sourced_gatv2(conv, s, h, target)
        theirs = conv((s, h), torch.stack([torch.arange(edges), target]))
        assert ours.shape == (nodes, 32) and torch.equal(ours, theirs)
        (grad_s, grad_h), (ref_s, ref_h) = (
            torch.autograd.grad(out.square().sum(), (s, h)) for out in (ours, theirs)
        )
        torch.testing.assert_close(grad_s, ref_s, rtol=1e-5, atol=1e-6)
        torch.testing.assert_close(grad_h, ref_h, rtol=1e-5, atol=1e-6)
        assert torch.equal(ours[-1], conv.bias)  # a node with no edge gets the bias alone


def test_node_relabelling_permutes_outputs():
    rng = np.random.default_rng(1)
    g = random_arrays(rng, 12, extra_edges=5)
    perm = rng.permutation(12)  # new node i is old node perm[i]
    inverse = np.argsort(perm)
    order = rng.permutation(g.edge_index.shape[1])  # edge order shuffled too
    relabelled = GraphArrays(
        g.positions[perm],
        g.visited_mask[perm],
        g.features[perm],
        inverse[g.edge_index[:, order]],
        g.edge_features[order],
    )
    net, sentence = model(), torch.randn(T)
    (before,) = predict_distances(net, [g], sentence)
    (after,) = predict_distances(net, [relabelled], sentence)
    np.testing.assert_allclose(after, before[perm], atol=1e-5)


# ---- what the output depends on -----------------------------------------------------------


def test_candidate_direction_is_visible():
    """Two candidates with identical (zero) features seen from the same visited node in
    different directions get different distances: edge geometry enters the messages."""
    g = make_arrays(
        [[0, 0], [0, -2], [0, 2]],
        [True, False, False],
        [[1.0] * D, [0.0] * D, [0.0] * D],
        [(0, 1), (0, 2)],
    )
    (out,) = predict_distances(model(), [g], torch.randn(T))
    assert abs(out[1] - out[2]) > 1e-4


def test_edge_features_change_only_the_nodes_they_touch():
    rng = np.random.default_rng(2)
    chain = make_arrays(
        rng.uniform(-4, 4, (6, 2)),
        [True] * 6,
        rng.standard_normal((6, D)),
        [(k, k + 1) for k in range(5)],
    )
    changed_features = chain.edge_features.copy()
    changed_features[0:2] = [[0.0, 1.0, 3.0], [0.0, -1.0, 3.0]]  # edge 0-1, both directions
    changed = chain._replace(edge_features=changed_features)
    sentence = torch.randn(T)
    one_layer = model(DistanceNetConfig(hidden_dim=32, heads=2, num_layers=1, mlp_hidden=64))
    (a,), (b,) = (predict_distances(one_layer, [x], sentence) for x in (chain, changed))
    assert (np.abs(a - b)[:2] > 1e-5).all(), "the endpoints of the changed edge must change"
    np.testing.assert_array_equal(a[2:], b[2:])  # one layer: nodes two hops away cannot see it
    net = model()
    (a,), (b,) = (predict_distances(net, [x], sentence) for x in (chain, changed))
    assert (np.abs(a - b)[:3] > 1e-5).all()  # two layers reach node 2
    np.testing.assert_array_equal(a[3:], b[3:])


@pytest.mark.parametrize("text_in_head", [True, False])
def test_the_text_matters(text_in_head):
    rng = np.random.default_rng(3)
    graphs = [random_arrays(rng, 9), make_arrays([[0, 0]], [True], np.ones((1, D)), [])]
    config = DistanceNetConfig(hidden_dim=32, heads=2, mlp_hidden=64, text_in_head=text_in_head)
    net = model(config)
    a = np.concatenate(predict_distances(net, graphs, torch.randn(T)))
    b = np.concatenate(predict_distances(net, graphs, torch.randn(T)))
    assert (np.abs(a - b) > 1e-5).all()


# ---- collation ------------------------------------------------------------------------------


def test_collate_256_graphs():
    rng = np.random.default_rng(4)
    graphs = [random_arrays(rng, int(n)) for n in rng.integers(1, 40, 256)]
    rows = rng.integers(0, 7, 256)
    collate_graphs(graphs, rows)  # warm up
    started = time.perf_counter()
    batch = collate_graphs(graphs, rows)
    elapsed = time.perf_counter() - started
    sizes = np.array([len(g.positions) for g in graphs])
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    assert isinstance(batch, GraphBatch) and batch.num_graphs == 256
    assert batch.num_nodes == sizes.sum() and batch.num_edges == sum(
        g.edge_index.shape[1] for g in graphs
    )
    np.testing.assert_array_equal(batch.graph_offsets.numpy(), offsets)
    np.testing.assert_array_equal(batch.node_graph.numpy(), np.repeat(np.arange(256), sizes))
    np.testing.assert_array_equal(batch.graph_text.numpy(), rows)
    assert batch.node_features.dtype == torch.float32 and batch.edge_features.dtype == torch.float32
    assert batch.edge_index.dtype == torch.long and batch.visited.dtype == torch.float32
    edge_start = 0
    for g, (lo, hi) in enumerate(zip(offsets[:-1], offsets[1:], strict=True)):
        graph = graphs[g]
        e = graph.edge_index.shape[1]
        np.testing.assert_array_equal(
            batch.edge_index[:, edge_start : edge_start + e].numpy() - lo, graph.edge_index
        )
        np.testing.assert_array_equal(
            batch.edge_features[edge_start : edge_start + e], graph.edge_features
        )
        np.testing.assert_array_equal(batch.node_features[lo:hi].numpy(), graph.features)
        np.testing.assert_array_equal(batch.visited[lo:hi].numpy(), graph.visited_mask)
        edge_start += e
    assert [p.shape[0] for p in batch.split(torch.zeros(batch.num_nodes))] == sizes.tolist()
    assert elapsed < 0.5, f"collating 256 graphs took {elapsed:.3f} s"
    assert collate_graphs(graphs).graph_text.eq(0).all()


def test_bad_inputs_are_rejected():
    rng = np.random.default_rng(5)
    g = random_arrays(rng, 4)
    net = model()
    with pytest.raises(ValueError, match="sentence"):
        predict_distances(net, [g], torch.randn(T + 1))
    with pytest.raises(ValueError, match="row"):
        predict_distances(net, [g], torch.randn(2, T), [2])
    with pytest.raises(ValueError, match="text_index"):
        collate_graphs([g, g], [0])
    with pytest.raises(ValueError, match="feature width"):
        collate_graphs([g, g._replace(features=np.zeros((4, D + 1), np.float32))])
    with pytest.raises(ValueError, match="divisible"):
        DistanceNetConfig(hidden_dim=30, heads=4)
    assert predict_distances(net, [], torch.randn(T)) == []


def test_predict_restores_training_mode():
    net = model(DistanceNetConfig(hidden_dim=16, heads=2, mlp_hidden=32, dropout=0.5)).train()
    g = random_arrays(np.random.default_rng(6), 5)
    sentence = torch.randn(T)
    a, b = (predict_distances(net, [g], sentence)[0] for _ in range(2))
    np.testing.assert_array_equal(a, b)  # eval mode inside: no dropout
    assert net.training


# ---- learning -------------------------------------------------------------------------------

FRAME = StartFrame((0.0, 0.0), 0.0)  # local = world


def _waypoints(rng: np.random.Generator, count: int = 4) -> list[Waypoint]:
    angles = (rng.uniform(0, 2 * math.pi) + np.arange(count) * 2 * math.pi / count) % (2 * math.pi)
    return [
        Waypoint(float(a), float(d))
        for a, d in zip(angles, rng.uniform(1, 2.5, count), strict=True)
    ]


def _position_feature(rng: np.random.Generator, xz: np.ndarray) -> np.ndarray:
    """A visited node's feature: its position (+ noise) and two noise channels."""
    return np.concatenate([xz + rng.normal(0, 0.05, 2), rng.normal(0, 1, 2)]).astype(np.float32)


def _walk(rng: np.random.Generator) -> EnvironmentGraph:
    graph = EnvironmentGraph.start(FRAME, _position_feature(rng, np.zeros(2)), _waypoints(rng), 0.0)
    for _ in range(int(rng.integers(1, 5))):
        c = int(rng.choice(graph.candidate_ids))
        xz = graph.positions[c]
        graph, _ = graph.visit(
            c, xz, float(rng.uniform(-3, 3)), _position_feature(rng, xz), _waypoints(rng)
        )
    return graph


def test_learns_a_distance_that_needs_neighbours_and_text():
    """Real environment graphs (random walks); visited nodes' features are their positions,
    candidates have zero features (so their position is only known through an edge from a
    visited node), the goal is only in the text. Label: Euclidean distance node -> goal."""
    rng = np.random.default_rng(7)
    torch.manual_seed(7)
    graphs = [_walk(rng) for _ in range(200)]
    goals = rng.uniform(-4, 4, (200, 2))
    embed = rng.normal(size=(2, 8))
    text = torch.tensor(np.concatenate([goals, goals @ embed], 1), dtype=torch.float32)
    labels = [np.linalg.norm(g.positions - goals[i], axis=1) for i, g in enumerate(graphs)]
    arrays = [g.arrays() for g in graphs]
    train, test = slice(0, 160), slice(160, 200)
    train_batch = collate_graphs(arrays[train], range(160))
    y_train = torch.tensor(np.concatenate(labels[train]), dtype=torch.float32)
    net = DistanceNetwork(4, 10, DistanceNetConfig(hidden_dim=32, heads=2, mlp_hidden=64))
    optimiser = torch.optim.AdamW(net.parameters(), lr=1e-2, weight_decay=1e-4)
    for _ in range(150):
        loss = torch.nn.functional.smooth_l1_loss(net(train_batch, text[train]), y_train)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    predicted = np.concatenate(predict_distances(net, arrays[test], text[test], range(40)))
    truth = np.concatenate(labels[test])
    candidate = ~np.concatenate([a.visited_mask for a in arrays[test]])
    error = np.abs(predicted - truth)
    baseline = np.abs(truth - y_train.mean().item())
    assert candidate.mean() > 0.5
    assert error.mean() < 0.5 * baseline.mean()
    assert error[candidate].mean() < 0.5 * baseline[candidate].mean()


# ---- progress inputs and the graph readout ------------------------------------------------------


def test_progress_inputs_and_readout_see_what_two_hops_cannot():
    """A chain of 8 nodes: moving the far end changes node 0's output only with the readout
    (two layers see two hops); moving the whole graph away from the start changes it with the
    progress inputs (positions reach F_d); batched still equals per graph."""
    rng = np.random.default_rng(1)
    n = 8
    positions = np.stack([np.arange(n, dtype=float), np.zeros(n)], 1)
    features = rng.standard_normal((n, D))
    visited = [True] * 4 + [False] * 4
    pairs = [(i, i + 1) for i in range(n - 1)]
    base = make_arrays(positions, visited, features, pairs)
    far = features.copy()
    far[-1] += 1.0
    far_changed = make_arrays(positions, visited, far, pairs)
    shifted = make_arrays(positions + [3.0, 0.0], visited, features, pairs)
    sentence = torch.randn(1, T)
    plain = model()
    readout = model(DistanceNetConfig(**{**vars(SMALL), "graph_readout": True}))
    progress = model(DistanceNetConfig(**{**vars(SMALL), "progress_inputs": True}))

    def node0(net, arrays):
        return predict_distances(net, [arrays], sentence)[0][0]

    assert node0(plain, base) == pytest.approx(node0(plain, far_changed), abs=1e-6)
    assert node0(readout, base) != pytest.approx(node0(readout, far_changed), abs=1e-6)
    assert node0(plain, base) == pytest.approx(node0(plain, shifted), abs=1e-5)
    assert node0(progress, base) != pytest.approx(node0(progress, shifted), abs=1e-6)
    graphs = [base, random_arrays(rng, 5), shifted]
    for net in (readout, progress):
        batched = predict_distances(net, graphs, sentence)
        for g, b in zip(graphs, batched, strict=True):
            np.testing.assert_allclose(b, predict_distances(net, [g], sentence)[0], atol=1e-5)


# ---- per-token grounding --------------------------------------------------------------------


def _encoding(rng: np.random.Generator, lengths: list[int], width: int = 7) -> TextEncoding:
    """Random token states ``[len(lengths), width, T]``, zero past each row's length."""
    mask = np.arange(width)[None, :] < np.asarray(lengths)[:, None]
    tokens = rng.standard_normal((len(lengths), width, T)) * mask[..., None]
    sentence = rng.standard_normal((len(lengths), T))
    return TextEncoding(
        torch.tensor(tokens, dtype=torch.float32),
        torch.tensor(mask),
        torch.tensor(sentence, dtype=torch.float32),
    )


def _row(text: TextEncoding, i: int) -> TextEncoding:
    return TextEncoding(*(part[i : i + 1] for part in text))


def test_token_grounding_batches_masks_padding_and_needs_the_tokens():
    rng = np.random.default_rng(2)
    net = model(DistanceNetConfig(**{**vars(SMALL), "token_grounding": True}))
    graphs = [random_arrays(rng, 6), random_arrays(rng, 9), random_arrays(rng, 4)]
    text = _encoding(rng, [7, 3, 0])  # the last instruction is empty
    rows = [1, 2, 0]
    batched = predict_distances(net, graphs, text, rows)
    for g, row, b in zip(graphs, rows, batched, strict=True):
        alone = predict_distances(net, [g], _row(text, row))[0]
        np.testing.assert_allclose(b, alone, atol=1e-5)
        assert np.isfinite(b).all()
    padded = TextEncoding(text.tokens.clone(), text.mask, text.sentence)
    padded.tokens[1, 5] += 3.0  # past row 1's three tokens
    np.testing.assert_allclose(
        predict_distances(net, graphs, padded, rows)[0], batched[0], atol=1e-6
    )
    padded.tokens[1, 1] += 3.0  # a real token of row 1
    assert not np.allclose(predict_distances(net, graphs, padded, rows)[0], batched[0], atol=1e-4)
    with pytest.raises(ValueError, match="TextEncoding"):
        predict_distances(net, graphs, text.sentence, rows)


def test_token_grounding_learns_which_candidate_a_word_names():
    """A visited node with four candidates, each looking at one of four objects (one-hot
    features); the instruction names one object by one token among noise, and the sentence
    vector is zero. Only per-token grounding can tell which candidate is near."""
    objects, width = 4, 5
    rng = np.random.default_rng(3)
    words = rng.standard_normal((objects, T)).astype(np.float32)

    def episode(rng):
        target = int(rng.integers(objects))
        order = rng.permutation(objects)
        features = np.zeros((1 + objects, D), np.float32)
        features[1 + np.arange(objects), order] = 1.0
        positions = [[0.0, 0.0], [2.0, 0.0], [0.0, 2.0], [-2.0, 0.0], [0.0, -2.0]]
        arrays = make_arrays(positions, [True] + [False] * objects, features,
                             [(0, k) for k in range(1, 1 + objects)])  # fmt: skip
        tokens = rng.standard_normal((width, T)).astype(np.float32) * 0.5
        tokens[int(rng.integers(width))] = words[target]
        labels = np.where(order == target, 1.0, 5.0).astype(np.float32)
        return arrays, tokens, np.concatenate([[3.0], labels]).astype(np.float32)

    def ranked(config: DistanceNetConfig, steps: int = 150) -> float:
        torch.manual_seed(0)
        net = DistanceNetwork(D, T, config)
        optim = torch.optim.Adam(net.parameters(), lr=3e-3)
        data_rng = np.random.default_rng(4)
        for _ in range(steps):
            batch = [episode(data_rng) for _ in range(16)]
            text = TextEncoding(
                torch.tensor(np.stack([b[1] for b in batch])),
                torch.ones(16, width, dtype=torch.bool),
                torch.zeros(16, T),
            )
            graphs = collate_graphs([b[0] for b in batch], list(range(16)))
            labels = torch.tensor(np.concatenate([b[2] for b in batch]))
            given = text if config.token_grounding else text.sentence
            loss = torch.nn.functional.mse_loss(net(graphs, given), labels)
            optim.zero_grad()
            loss.backward()
            optim.step()
        right, test_rng = 0, np.random.default_rng(5)
        for _ in range(100):
            arrays, tokens, labels = episode(test_rng)
            text = TextEncoding(torch.tensor(tokens[None]), torch.ones(1, width, dtype=torch.bool),
                                torch.zeros(1, T))  # fmt: skip
            given = text if config.token_grounding else text.sentence
            out = predict_distances(net, [arrays], given)[0]
            right += int(np.argmin(out[1:]) == np.argmin(labels[1:]))
        return right / 100

    assert ranked(DistanceNetConfig(**{**vars(SMALL), "token_grounding": True})) >= 0.9
    assert ranked(SMALL) <= 0.45  # chance is 0.25: the pooled vector holds nothing here
