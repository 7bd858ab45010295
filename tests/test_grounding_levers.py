"""Issue 27's grounding levers: node features with the colours of each class in view, and an
instruction encoder that reads every word GloVe knows (the open vocabulary and its bridge)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from dreamwalker.checkpoint_kinds import load
from dreamwalker.cli import app
from dreamwalker.data.coverage import vocabulary_coverage
from dreamwalker.data.hard_negatives import hard_negative, swap_last_mention
from dreamwalker.data.io import read_episodes
from dreamwalker.data.vocab import build_vocabulary
from dreamwalker.evaluation.results_file import load_results
from dreamwalker.evaluation.session import split_episodes
from dreamwalker.perception.node_features import (
    NodeFeatureConfig,
    class_colours,
    observed_node_features,
    view_descriptors,
)
from dreamwalker.perception.text import (
    GloveWords,
    InstructionEncoder,
    InstructionEncoderConfig,
    encode_open_instructions,
    load_glove,
    open_row,
)
from dreamwalker.planning.distance_model import DistanceFunction, DistanceFunctionConfig
from dreamwalker.training.distance import (
    distance_loss,
    evaluate_distance_function,
    hard_negative_texts,
    label_mean,
    new_distance_function,
    train_distance_function,
    training_batches,
    write_distance_checkpoint,
)
from dreamwalker.training.distance_data import build_distance_samples
from dreamwalker.training.loop import OptimConfig
from dreamwalker.training.run_options import Checkpoints
from dreamwalker.training_configs import HardNegativeConfig

# --- class colours ---------------------------------------------------------------------------


def test_class_colours_are_the_mean_colour_of_each_class_per_view():
    semantic = np.zeros((12, 2, 2), dtype=np.int64)
    rgb = np.zeros((12, 2, 2, 3), dtype=np.uint8)
    semantic[0] = [[1, 1], [2, 0]]
    rgb[0, 0, 0] = (255, 0, 0)
    rgb[0, 0, 1] = (0, 0, 255)  # class 1: red and blue, mean (0.5, 0, 0.5)
    rgb[0, 1, 0] = (0, 255, 0)  # class 2: green
    colours = class_colours(rgb, semantic, num_classes=4)
    assert colours.shape == (12, 12)
    np.testing.assert_allclose(colours[0, 3:6], [0.5, 0.0, 0.5])
    np.testing.assert_allclose(colours[0, 6:9], [0.0, 1.0, 0.0])
    np.testing.assert_allclose(colours[0, 9:12], 0.0)  # class 3 is not in view
    np.testing.assert_allclose(colours[1], 0.0)  # all class 0, black


def test_the_descriptor_carries_the_colours_only_when_asked():
    config = NodeFeatureConfig(num_classes=4, use_colours=True)
    features = np.ones((12, 5), np.float32)
    semantic = np.ones((12, 2, 2), np.int64)
    rgb = np.full((12, 2, 2, 3), 51, np.uint8)
    views = view_descriptors(features, semantic, config, rgb)
    assert views.shape == (12, config.feature_dim(5)) == (12, 5 + 4 + 12)
    np.testing.assert_allclose(views[:, 5 + 4 + 3 : 5 + 4 + 6], 0.2)  # class 1 at 51/255
    with pytest.raises(ValueError, match="rgb"):
        view_descriptors(features, semantic, config)
    plain = view_descriptors(features, semantic, replace(config, use_colours=False), rgb)
    np.testing.assert_array_equal(plain, views[:, : 5 + 4])
    visited, _ = observed_node_features(features, semantic, [], config, rgb)
    assert visited.shape == (config.feature_dim(5),)


# --- the open vocabulary ---------------------------------------------------------------------

TEXTS = ["walk past the brown table into the kitchen", "turn left at the sofa and stop"]


@pytest.fixture(scope="module")
def glove():
    return load_glove()


def test_unknown_words_glove_knows_get_their_own_ids(glove):
    vocab = build_vocabulary(TEXTS)
    (ids,) = encode_open_instructions(["walk past the crimson armchair zzqqxx"], vocab, glove)
    assert ids[:3].tolist() == [vocab.stoi["walk"], vocab.stoi["past"], vocab.stoi["the"]]
    assert int(ids[3]) == vocab.num_vocab + glove.row("crimson")
    assert int(ids[4]) == vocab.num_vocab + glove.row("armchair")
    assert int(ids[5]) == 1  # GloVe lacks it too: <unk>


def test_with_frozen_embeddings_the_bridge_is_the_identity(glove):
    vocab = build_vocabulary(TEXTS)
    config = InstructionEncoderConfig(open_vocabulary=True, freeze_embeddings=True, dropout=0.0)
    encoder = InstructionEncoder.from_vocabulary(vocab, config, glove)
    ids = encode_open_instructions(["the crimson armchair"], vocab, glove)
    embedded = encoder.embed(ids)[0]
    np.testing.assert_allclose(embedded[1].numpy(), glove.vector("crimson"), atol=1e-5)
    np.testing.assert_allclose(embedded[2].numpy(), glove.vector("armchair"), atol=1e-5)


def test_the_bridge_carries_the_trained_drift_over_to_unseen_words(glove):
    vocab = build_vocabulary(TEXTS)
    config = InstructionEncoderConfig(open_vocabulary=True, dropout=0.0)
    encoder = InstructionEncoder.from_vocabulary(vocab, config, glove)
    # "Training" moved every known word by the same linear map; the bridge learns it from the
    # vocabulary's words and applies it to an unseen one.
    drift = torch.linalg.qr(torch.randn(50, 50, generator=torch.Generator().manual_seed(0)))[0]
    with torch.no_grad():
        encoder.embedding.weight[2:] = encoder.embedding.weight[2:] @ drift
    # The toy vocabulary has fewer words than dimensions, so the fit is underdetermined; check
    # on the known words (which it must reproduce closely) and that the unseen word moved.
    known = encode_open_instructions(["kitchen sofa"], vocab, glove)
    for word, vector in zip(["kitchen", "sofa"], encoder.embed(known)[0], strict=True):
        expected = encoder.embedding.weight[vocab.stoi[word]]
        assert torch.allclose(vector, expected)
    bridge = encoder.bridge()
    g = torch.from_numpy(glove.vectors[[glove.row(w) for w in ("kitchen", "sofa", "table")]].copy())
    mapped = g @ bridge[:-1] + bridge[-1]
    target = g @ drift
    assert (mapped - target).norm() < 0.5 * (g - target).norm()
    # The fit is cached until the table changes.
    assert encoder.bridge() is bridge
    with torch.no_grad():
        encoder.embedding.weight[2] += 1.0
    assert encoder.bridge() is not bridge


def test_a_closed_encoder_refuses_ids_past_its_vocabulary():
    encoder = InstructionEncoder(5, InstructionEncoderConfig(use_glove=False))
    with pytest.raises(ValueError, match="outside the vocabulary"):
        encoder(torch.tensor([[2, 9]]))


# --- a tiny F_d with both levers learns and round-trips ---------------------------------------


@pytest.fixture(scope="module")
def both_levers(tiny_benchmark, test_config):
    node_features = replace(test_config.distance.data.node_features, use_colours=True)
    data = replace(test_config.distance.data, node_features=node_features)
    model_config = replace(
        test_config.distance.model,
        output="distribution",
        node_features=node_features,
        text=replace(test_config.distance.model.text, open_vocabulary=True),
    )
    config = replace(
        test_config.distance,
        data=data,
        model=model_config,
        optim=OptimConfig(epochs=20, batch_size=8, learning_rate=3e-3, weight_decay=1e-2),
    )
    checkpoints = Checkpoints("test")
    grown = {
        split: build_distance_samples(
            split_episodes(tiny_benchmark, split), test_config.world, data, checkpoints
        )
        for split in ("train", "val_seen")
    }
    vocab = read_episodes(tiny_benchmark / "train" / "train.json.gz").vocab
    model, history = train_distance_function(config, vocab, grown["train"], grown["val_seen"])
    return model, history, config, grown


def test_an_f_d_with_colours_and_the_open_vocabulary_learns(both_levers):
    model, history, _, grown = both_levers
    assert model.feature_dim == grown["train"].feature_dim
    assert history[-1]["train_loss"] < 0.6 * history[0]["train_loss"]
    result = evaluate_distance_function(model, grown["train"], label_mean(grown["train"]))
    assert result.mae_m < 0.7 * result.mean_baseline_mae_m, result


@pytest.fixture(scope="module")
def saved(both_levers, tmp_path_factory):
    model, history, config, grown = both_levers
    weights = tmp_path_factory.mktemp("levers") / "distance.safetensors"
    evaluation = evaluate_distance_function(model, grown["val_seen"], 0.0)
    write_distance_checkpoint(weights, model, config, evaluation, history, {}, "test")
    return weights


def test_the_open_vocabulary_survives_the_checkpoint(both_levers, saved):
    model, _, _, grown = both_levers
    back = load("distance", saved)
    assert isinstance(back, DistanceFunction) and back.text.glove is not None
    text = grown["val_seen"].instructions[0] + " by the crimson armchair"
    ids = back.tokens([text])
    assert int(ids.max()) >= back.vocab.num_vocab  # read through the bridge, not as <unk>
    graphs = [grown["val_seen"].graph(g) for g in range(2)]
    for a, b in zip(
        model.predict(graphs, model.sentence(text)),
        back.predict(graphs, back.sentence(text)),
        strict=True,
    ):
        np.testing.assert_allclose(a, b, atol=1e-4)


def test_a_closed_f_d_reads_unseen_words_as_unknown(tiny_benchmark):
    vocab = read_episodes(tiny_benchmark / "train" / "train.json.gz").vocab
    model = DistanceFunction(DistanceFunctionConfig(), vocab, feature_dim=8, glove=False)
    assert model.text.glove is None
    ids = model.tokens(["the crimson armchair"])
    assert int(ids.max()) < vocab.num_vocab


def test_greedy_walks_with_the_colour_features(saved, tiny_benchmark, tmp_path):
    """The agent reads the colours from its own RGB views (the F_d's node features decide)."""
    out = tmp_path / "run"
    result = CliRunner().invoke(
        app,
        [
            "eval", "--data", str(tiny_benchmark), "--split", "val_unseen", "--agent",
            "tuned-greedy", "--distance", str(saved), "--preset", "test", "--max-episodes", "1",
            "--workers", "1", "--out", str(out),
        ],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    (record,) = load_results(out)
    first = record["distance_probe"][0]
    assert len(first["fd"]) >= 1 and record["metrics"] is not None


def test_compounds_and_punctuation_runs_are_read_by_their_head(glove):
    assert open_row(glove, "armchair") == glove.row("armchair")
    assert open_row(glove, "mini-fridge") == glove.row("fridge")
    assert open_row(glove, "..") == glove.row(".")
    assert open_row(glove, '").') == glove.row('"')
    assert open_row(glove, "zzqqxx") is None
    words = GloveWords(glove)
    assert "double-doors" in words and "zzqqxx" not in words and 3 not in words


def test_coverage_counts_the_glove_words_of_an_open_f_d(glove):
    vocab = build_vocabulary(TEXTS)
    texts = ["walk past the crimson armchair", "stop by the zzqqxx"]
    closed = vocabulary_coverage(texts, vocab, "closed")
    opened = vocabulary_coverage(texts, vocab, "open", open_words=GloveWords(glove))
    assert closed.unknown_types == 4  # crimson, armchair, by, zzqqxx
    assert opened.unknown_types == 1 and opened.top_unknown == (("zzqqxx", 1),)
    assert opened.covered_instructions == 1


# --- hard negatives --------------------------------------------------------------------------


def test_a_hard_negative_changes_only_the_last_landmark_or_room():
    rng = np.random.default_rng(0)
    text = "Leave the kitchen, pass the sofa and go into the bedroom. Stop next to the bed."
    landmark = swap_last_mention(text, "landmark", rng)
    assert landmark.startswith("Leave the kitchen, pass the sofa and go into the bedroom.")
    assert not landmark.endswith("the bed.") and landmark != text
    room = swap_last_mention(text, "room", rng)
    assert room.startswith("Leave the kitchen, pass the sofa and go into the ")
    assert room.endswith(". Stop next to the bed.") and "bedroom" not in room
    assert swap_last_mention("Turn left and walk on.", "landmark", rng) is None
    assert hard_negative("Turn left and walk on.", rng) is None
    # A plural stays plural; a capital stays a capital.
    plural_swap = swap_last_mention("Stop between the two chairs.", "landmark", rng)
    assert plural_swap.endswith("s.") and "chairs" not in plural_swap
    assert swap_last_mention("Kitchen first.", "room", rng)[0].isupper()


def test_hard_negatives_need_the_stop_head(tiny_benchmark, test_config):
    config = replace(
        test_config.distance,
        model=replace(test_config.distance.model, output="regression"),
        negatives=HardNegativeConfig(weight=1.0),
    )
    with pytest.raises(ValueError, match="distribution"):
        config.check_negatives()


def test_a_negative_batch_trains_the_stop_down_at_the_goal_only(tiny_benchmark, test_config):
    """Graphs paired with a hard negative leave the distance loss, and the negative term alone
    lowers the stop probability of their nodes within 3 m under that instruction."""
    train = build_distance_samples(
        split_episodes(tiny_benchmark, "train"),
        test_config.world,
        test_config.distance.data,
        Checkpoints("test"),
    )
    vocab = read_episodes(tiny_benchmark / "train" / "train.json.gz").vocab
    config = replace(
        test_config.distance,
        model=replace(test_config.distance.model, output="distribution"),
        negatives=HardNegativeConfig(weight=1.0, fraction=1.0),
    )
    model = new_distance_function(config, vocab, train)
    negatives = hard_negative_texts(train, config.negatives)
    batches = list(
        training_batches(model, train, 64, torch.Generator().manual_seed(0), negatives, 1.0)
    )
    (batch,) = batches
    assert batch.negative is not None
    near_goal = batch.negative & (batch.labels < 3.0)
    assert near_goal.any()
    # Every graph with a node within 3 m got its negative; the others kept their instruction.
    for g in range(batch.graphs.num_graphs):
        nodes = batch.graphs.node_graph == g
        assert bool(batch.negative[nodes].all()) == bool((batch.labels[nodes] < 3.0).any())

    def stop_near_goal() -> float:
        with torch.no_grad():
            raw = model.raw(batch.graphs, model.encode(batch.token_ids))
            _, p = model.distances_and_stop_of_raw(raw)
        return float(p[near_goal].mean())

    before = stop_near_goal()
    only_negative = replace(batch, labels=torch.where(batch.negative, batch.labels, torch.nan))
    optimiser = torch.optim.Adam(model.parameters(), lr=0.01)
    for _ in range(20):
        optimiser.zero_grad()
        distance_loss(model, only_negative, negatives=config.negatives).backward()
        optimiser.step()
    assert stop_near_goal() < 0.5 * before


def test_text_gating_starts_as_no_gate():
    from dreamwalker.planning.distance import DistanceNetConfig, DistanceNetwork, collate_graphs

    torch.manual_seed(0)
    plain = DistanceNetwork(6, 8, DistanceNetConfig(hidden_dim=8, heads=2, mlp_hidden=16))
    gated = DistanceNetwork(
        6, 8, DistanceNetConfig(hidden_dim=8, heads=2, mlp_hidden=16, text_gating=True)
    )
    gated.load_state_dict(plain.state_dict(), strict=False)
    from dreamwalker.world_model.graph_arrays import GraphArrays

    rng = np.random.default_rng(0)
    graph = GraphArrays(
        positions=rng.standard_normal((3, 2)),
        visited_mask=np.array([True, False, False]),
        features=rng.standard_normal((3, 6)).astype(np.float32),
        edge_index=np.array([[0, 0, 1, 2], [1, 2, 0, 0]]),
        edge_features=rng.standard_normal((4, 3)).astype(np.float32),
    )
    batch = collate_graphs([graph])
    sentence = torch.randn(1, 8)
    torch.testing.assert_close(plain(batch, sentence), gated(batch, sentence))
    with torch.no_grad():
        gated.gate_out.bias.fill_(1.0)
    assert not torch.allclose(plain(batch, sentence), gated(batch, sentence))


def test_a_closed_f_d_opened_keeps_its_words_and_reads_glove_ones(both_levers, tmp_path):
    """``agent.open_vocabulary``: a checkpoint trained without the open vocabulary reads the
    words it knows exactly as before, and the others through the bridge."""
    model, history, config, grown = both_levers
    closed_config = replace(
        config, model=replace(config.model, text=replace(config.model.text, open_vocabulary=False))
    )
    closed = DistanceFunction(closed_config.model, model.vocab, model.feature_dim, glove=False)
    state = {k: v for k, v in model.state_dict().items()}
    closed.load_state_dict(state)
    opened = DistanceFunction(closed_config.model, model.vocab, model.feature_dim, glove=False)
    opened.load_state_dict(state)
    opened.open_vocabulary()
    known = grown["train"].instructions[0]  # every word of it is in the vocabulary
    graphs = [grown["train"].graph(0)]
    np.testing.assert_allclose(
        closed.predict(graphs, closed.sentence(known))[0],
        opened.predict(graphs, opened.sentence(known))[0],
        atol=1e-6,
    )
    text = known + " by the crimson armchair"
    assert int(opened.tokens([text]).max()) >= opened.vocab.num_vocab
    assert int(closed.tokens([text]).max()) < closed.vocab.num_vocab


def test_data_check_counts_the_glove_words_for_an_open_reader():
    from dreamwalker.commands.data_check import reader_vocabulary

    closed = reader_vocabulary(None, "cpu", open_vocabulary=False)
    opened = reader_vocabulary(None, "cpu", open_vocabulary=True)
    assert closed.open_words is None and "open vocabulary" in opened.source
    texts = ["walk up the stairs past the fireplace and stop by the glass doors"]
    before = vocabulary_coverage(texts, closed.vocabulary, closed.source)
    after = vocabulary_coverage(
        texts, opened.vocabulary, opened.source, open_words=opened.open_words
    )
    assert before.unknown_types >= 4 and after.unknown_types == 0
