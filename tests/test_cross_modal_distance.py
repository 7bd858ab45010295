"""The cross-modal transformer F_d (planning/cross_modal_distance.py): batching and padding,
node relabelling, what it reads (token states, order of the tokens, geometry), the config's
refusals, a whole DistanceFunction with it, and that it learns what the pooled graph network
cannot: which candidate the instruction's *last* landmark names."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from dreamwalker.perception.text import TextEncoding
from dreamwalker.planning.cross_modal_distance import (
    CrossModalDistanceNetwork,
    sinusoidal_positions,
)
from dreamwalker.planning.distance import (
    DistanceNetConfig,
    DistanceNetwork,
    collate_graphs,
    predict_distances,
)
from test_distance_function import D, T, _encoding, _row, make_arrays, random_arrays

TORCH_THREADS = 1
"""One torch thread for the whole module (``conftest.module_torch_threads``)."""

SMALL = DistanceNetConfig(
    hidden_dim=32, heads=4, num_layers=2, mlp_hidden=64, architecture="transformer"
)


def network(config: DistanceNetConfig = SMALL, seed: int = 0) -> CrossModalDistanceNetwork:
    torch.manual_seed(seed)
    return CrossModalDistanceNetwork(D, T, config).eval()


def test_batch_of_graphs_and_instructions_equals_each_alone():
    rng = np.random.default_rng(0)
    net = network()
    graphs = [random_arrays(rng, n) for n in (1, 7, 12, 3)]
    text = _encoding(rng, [7, 3, 0])  # the last instruction is empty
    rows = [1, 0, 2, 1]
    batched = predict_distances(net, graphs, text, rows)
    for g, row, b in zip(graphs, rows, batched, strict=True):
        assert b.shape == (g.features.shape[0],) and np.isfinite(b).all()
        np.testing.assert_allclose(b, predict_distances(net, [g], _row(text, row))[0], atol=1e-5)
    # One instruction for every graph (the planner's call) equals the same row given per graph.
    shared = predict_distances(net, graphs, _row(text, 0))
    each = predict_distances(net, graphs, TextEncoding(*(p[[0, 0, 0, 0]] for p in text)), rows)
    for a, b in zip(shared, each, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-5)


def test_relabelling_nodes_permutes_outputs_apart_from_their_order_input():
    """The node index is an input (how early the walk found the node), so a relabelling
    permutes the outputs only when that input is kept: swap the index input back by giving
    the relabelled graph to a network whose order weight is zero."""
    rng = np.random.default_rng(1)
    net = network()
    with torch.no_grad():
        net.node_in.weight[:, -1] = 0.0  # the order input's column
    g = random_arrays(rng, 9)
    perm = rng.permutation(9)
    inverse = np.argsort(perm)
    relabelled = make_arrays(
        g.positions[perm],
        g.visited_mask[perm],
        g.features[perm],
        [(int(inverse[u]), int(inverse[v])) for u, v in g.edge_index.T[0::2]],
    )
    text = _encoding(rng, [5])
    out = predict_distances(net, [g], text)[0]
    np.testing.assert_allclose(predict_distances(net, [relabelled], text)[0], out[perm], atol=1e-5)


def test_reads_every_real_token_their_order_and_the_geometry():
    rng = np.random.default_rng(2)
    net = network()
    g = random_arrays(rng, 6)
    text = _encoding(rng, [5])
    base = predict_distances(net, [g], text)[0]
    padded = TextEncoding(text.tokens.clone(), text.mask, text.sentence)
    padded.tokens[0, 6] += 3.0  # padding: read by nothing
    np.testing.assert_allclose(predict_distances(net, [g], padded)[0], base, atol=1e-6)
    changed = TextEncoding(text.tokens.clone(), text.mask, text.sentence)
    changed.tokens[0, 2] += 3.0
    assert not np.allclose(predict_distances(net, [g], changed)[0], base, atol=1e-4)
    swapped = TextEncoding(text.tokens[:, [1, 0, 2, 3, 4, 5, 6]], text.mask, text.sentence)
    assert not np.allclose(predict_distances(net, [g], swapped)[0], base, atol=1e-4)
    moved = make_arrays(
        g.positions * 1.5, g.visited_mask, g.features, g.edge_index.T[0::2].tolist()
    )
    assert not np.allclose(predict_distances(net, [moved], text)[0], base, atol=1e-4)
    with pytest.raises(ValueError, match="TextEncoding"):
        predict_distances(net, [g], text.sentence)


def test_positions_are_distinct_and_bounded():
    table = sinusoidal_positions(40, 16)
    assert table.shape == (40, 16) and float(table.abs().max()) <= 1.0
    assert torch.cdist(table, table).add(torch.eye(40)).min() > 0.1


def test_config_refuses_the_graph_networks_switches():
    with pytest.raises(ValueError, match="progress_inputs"):
        DistanceNetConfig(architecture="transformer", progress_inputs=True)
    with pytest.raises(ValueError, match="architecture"):
        DistanceNetConfig(architecture="lstm")
    assert DistanceNetConfig(architecture="transformer").reads_tokens
    assert not DistanceNetConfig().reads_tokens


def test_a_whole_distance_function_with_it_predicts_and_round_trips(tmp_path):
    from dreamwalker.data.schema import Vocabulary
    from dreamwalker.perception.text import InstructionEncoderConfig
    from dreamwalker.planning.distance_model import DistanceFunction, DistanceFunctionConfig

    config = DistanceFunctionConfig(
        text=InstructionEncoderConfig(embedding_dim=8, hidden_dim=5, use_glove=False),
        network=SMALL,
        output="distribution",
        bins=12,
    )
    vocab = Vocabulary(word_list=("<pad>", "<unk>", "walk", "to", "the", "sofa"))
    torch.manual_seed(0)
    f = DistanceFunction(config, vocab, D)
    assert isinstance(f.network, CrossModalDistanceNetwork)
    rng = np.random.default_rng(3)
    graphs = [random_arrays(rng, 5), random_arrays(rng, 8)]
    sentence = f.sentence("walk to the sofa")
    assert isinstance(sentence, TextEncoding)
    (d0, p0), (d1, p1) = f.predict_with_stop(graphs, sentence)
    assert d0.shape == (5,) and p1.shape == (8,) and ((p0 >= 0) & (p0 <= 1)).all()
    other = f.predict_with_stop(graphs, f.sentence("the sofa"))[0][0]
    assert not np.allclose(other, d0, atol=1e-5)


def test_learns_which_candidate_the_last_landmark_names():
    """A visited node with four candidates, each looking at one of four objects (one-hot
    features). The instruction names two objects, the first passed, the second the goal, by
    two tokens among noise; the sentence vector is zero. The goal is the candidate that sees
    the object named *last*: the transformer reads the tokens with their positions; the
    paper's network reads only the (zero) sentence vector."""
    objects, width = 4, 6
    rng = np.random.default_rng(4)
    words = rng.standard_normal((objects, T)).astype(np.float32)

    def episode(rng):
        first, target = rng.choice(objects, 2, replace=False)
        order = rng.permutation(objects)
        features = np.zeros((1 + objects, D), np.float32)
        features[1 + np.arange(objects), order] = 1.0
        positions = [[0.0, 0.0], [2.0, 0.0], [0.0, 2.0], [-2.0, 0.0], [0.0, -2.0]]
        arrays = make_arrays(positions, [True] + [False] * objects, features,
                             [(0, k) for k in range(1, 1 + objects)])  # fmt: skip
        tokens = rng.standard_normal((width, T)).astype(np.float32) * 0.3
        a, b = sorted(rng.choice(width, 2, replace=False))
        tokens[a], tokens[b] = words[first], words[target]
        labels = np.where(order == target, 1.0, 5.0).astype(np.float32)
        return arrays, tokens, np.concatenate([[3.0], labels]).astype(np.float32)

    def ranked(net, steps: int = 400) -> float:
        optim = torch.optim.Adam(net.parameters(), lr=2e-3)
        data_rng = np.random.default_rng(5)
        for _ in range(steps):
            batch = [episode(data_rng) for _ in range(16)]
            text = TextEncoding(
                torch.tensor(np.stack([b[1] for b in batch])),
                torch.ones(16, width, dtype=torch.bool),
                torch.zeros(16, T),
            )
            graphs = collate_graphs([b[0] for b in batch], list(range(16)))
            labels = torch.tensor(np.concatenate([b[2] for b in batch]))
            given = text if isinstance(net, CrossModalDistanceNetwork) else text.sentence
            loss = torch.nn.functional.mse_loss(net(graphs, given), labels)
            optim.zero_grad()
            loss.backward()
            optim.step()
        right, test_rng = 0, np.random.default_rng(6)
        for _ in range(100):
            arrays, tokens, labels = episode(test_rng)
            text = TextEncoding(torch.tensor(tokens[None]), torch.ones(1, width, dtype=torch.bool),
                                torch.zeros(1, T))  # fmt: skip
            given = text if isinstance(net, CrossModalDistanceNetwork) else text.sentence
            out = predict_distances(net, [arrays], given)[0]
            right += int(np.argmin(out[1:]) == np.argmin(labels[1:]))
        return right / 100

    torch.manual_seed(0)
    assert ranked(CrossModalDistanceNetwork(D, T, SMALL)) >= 0.85
    torch.manual_seed(0)
    paper = DistanceNetConfig(hidden_dim=32, heads=4, num_layers=2, mlp_hidden=64)
    assert ranked(DistanceNetwork(D, T, paper)) <= 0.45  # chance is 0.25


# --- trained through the real pipeline, saved, loaded and walked with ------------------------


@pytest.fixture(scope="module")
def trained_transformer(tiny_benchmark, test_config):
    from dataclasses import replace

    from dreamwalker.data.io import read_episodes
    from dreamwalker.evaluation.session import split_episodes
    from dreamwalker.training.distance import train_distance_function
    from dreamwalker.training.distance_data import build_distance_samples
    from dreamwalker.training.loop import OptimConfig
    from dreamwalker.training.run_options import Checkpoints

    network = replace(
        test_config.distance.model.network, architecture="transformer", hidden_dim=32, heads=4
    )
    config = replace(
        test_config.distance,
        model=replace(test_config.distance.model, output="distribution", network=network),
        optim=OptimConfig(epochs=20, batch_size=8, learning_rate=2e-3, weight_decay=1e-2),
    )
    grown = {
        split: build_distance_samples(
            split_episodes(tiny_benchmark, split),
            test_config.world,
            config.data,
            Checkpoints("test"),
        )
        for split in ("train", "val_seen")
    }
    vocab = read_episodes(tiny_benchmark / "train" / "train.json.gz").vocab
    model, history = train_distance_function(config, vocab, grown["train"], grown["val_seen"])
    return model, history, config, grown


def test_the_transformer_learns_through_the_training_pipeline(trained_transformer):
    from dreamwalker.training.distance import evaluate_distance_function, label_mean

    model, history, _, grown = trained_transformer
    assert isinstance(model.network, CrossModalDistanceNetwork)
    assert history[-1]["train_loss"] < 0.6 * history[0]["train_loss"]
    result = evaluate_distance_function(model, grown["train"], label_mean(grown["train"]))
    assert result.mae_m < 0.7 * result.mean_baseline_mae_m, result


@pytest.fixture(scope="module")
def saved_transformer(trained_transformer, tmp_path_factory):
    from dreamwalker.training.distance import evaluate_distance_function, write_distance_checkpoint

    model, history, config, grown = trained_transformer
    weights = tmp_path_factory.mktemp("transformer") / "distance.safetensors"
    evaluation = evaluate_distance_function(model, grown["val_seen"], 0.0)
    write_distance_checkpoint(weights, model, config, evaluation, history, {}, "test")
    return weights


def test_the_transformer_survives_its_checkpoint(trained_transformer, saved_transformer):
    from dreamwalker.checkpoint_kinds import load

    model, _, _, grown = trained_transformer
    back = load("distance", saved_transformer)
    assert isinstance(back.network, CrossModalDistanceNetwork)
    text = grown["val_seen"].instructions[0]
    graphs = [grown["val_seen"].graph(g) for g in range(3)]
    for (a, p), (b, q) in zip(
        model.predict_with_stop(graphs, model.sentence(text)),
        back.predict_with_stop(graphs, back.sentence(text)),
        strict=True,
    ):
        np.testing.assert_allclose(a, b, atol=1e-4)
        np.testing.assert_allclose(p, q, atol=1e-5)


@pytest.mark.parametrize("agent", ["tuned-greedy", "dreamwalker"])
def test_agents_walk_with_the_transformer(saved_transformer, tiny_benchmark, tmp_path, agent):
    from typer.testing import CliRunner

    from dreamwalker.cli import app
    from dreamwalker.evaluation.results_file import load_results

    out = tmp_path / "run"
    result = CliRunner().invoke(
        app,
        [
            "eval", "--data", str(tiny_benchmark), "--split", "val_unseen", "--agent", agent,
            "--distance", str(saved_transformer), "--preset", "test", "--max-episodes", "1",
            "--workers", "1", "--out", str(out),
        ],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    (record,) = load_results(out)
    assert record["metrics"] is not None and record["metrics"]["tl"] >= 0
