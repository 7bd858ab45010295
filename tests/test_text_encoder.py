"""Tests of the instruction encoder (perception/text.py): GloVe start, real R2R-CE instructions,
padding and order, gradients, and a small learning check."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from dreamwalker.data.instruction_phrases import LANDMARK_SYNONYMS, ROOM_SYNONYMS
from dreamwalker.data.io import read_episodes, read_json
from dreamwalker.data.schema import PAD_INDEX, UNK_INDEX
from dreamwalker.data.vocab import build_vocabulary, is_word, tokenize
from dreamwalker.perception.text import (
    GloveTable,
    InstructionEncoder,
    InstructionEncoderConfig,
    TextEncoding,
    encode_instructions,
    glove_matrix,
    load_glove,
)

PROCEDURAL_INSTRUCTIONS = (
    "Walk out of the bedroom and turn left into the hallway.",
    "Go straight past the sofa, then turn right into the kitchen and stop by the fridge.",
    "Exit the bathroom, walk down the corridor and wait in front of the wooden dresser.",
    "Turn around, go through the door on your left and stop next to the potted plant.",
    "Enter the living room, pass the coffee table and stop at the foot of the bed.",
)
SMALL = InstructionEncoderConfig(hidden_dim=16, dropout=0.0, use_glove=False)


@pytest.fixture(scope="module")
def glove() -> GloveTable:
    return load_glove()


@pytest.fixture(scope="module")
def procedural_vocab():
    """A vocabulary from procedural-style instructions and the generator's room and landmark
    names."""
    names = [n for table in (ROOM_SYNONYMS, LANDMARK_SYNONYMS) for v in table.values() for n in v]
    return build_vocabulary([*PROCEDURAL_INSTRUCTIONS, *names])


@pytest.fixture(scope="module")
def train_texts(shared_data: Path) -> list[str]:
    """Every instruction of the real R2R-CE train split."""
    raw = read_json(shared_data / "r2r_ce_train" / "train.json.gz")
    return [ep["instruction"]["instruction_text"] for ep in raw["episodes"]]


@pytest.fixture(scope="module")
def train_vocab(train_texts):
    """The vocabulary built from the real R2R-CE train split."""
    return build_vocabulary(train_texts)


# ----------------------------------------------------------------------------- GloVe


def test_glove_loads_and_is_cached(glove):
    assert len(glove) == 400_000
    assert glove.vectors.shape == (400_000, 50)
    assert glove.vectors.dtype == np.float32
    assert "kitchen" in glove and "Kitchen" in glove and "qwxzv-nope" not in glove
    assert load_glove() is glove


def test_glove_matrix_rows(glove, procedural_vocab):
    matrix, found = glove_matrix(procedural_vocab, glove)
    assert matrix.shape == (procedural_vocab.num_vocab, 50) and matrix.dtype == np.float32
    assert found.shape == (procedural_vocab.num_vocab,) and found.dtype == bool
    for word in ("kitchen", "bedroom", "left", "right", "sofa"):
        i = procedural_vocab.stoi[word]
        assert found[i]
        np.testing.assert_array_equal(matrix[i], glove.vectors[glove.index[word]])
    assert not found[PAD_INDEX] and not found[UNK_INDEX]
    assert not matrix[PAD_INDEX].any()
    assert np.linalg.norm(matrix[UNK_INDEX]) > 0.1
    assert not np.allclose(matrix[UNK_INDEX], matrix[procedural_vocab.stoi["kitchen"]])
    # Deterministic: the same call gives the same table, random rows included.
    np.testing.assert_array_equal(glove_matrix(procedural_vocab, glove).matrix, matrix)


def test_glove_covers_procedural_words(glove, procedural_vocab):
    start = glove_matrix(procedural_vocab, glove)
    words = [w for w in procedural_vocab.word_list[2:] if is_word(w)]
    missing = [w for w in words if w not in glove]
    assert len(missing) / len(words) < 0.05, missing
    assert start.coverage > 0.95


def test_glove_covers_train_vocabulary(glove, train_vocab, train_texts):
    # About 7% of the distinct train words are typos ("staright") or glued words ("hallturn");
    # by occurrence GloVe has nearly every token.
    assert glove_matrix(train_vocab, glove).coverage > 0.9
    tokens = [t for text in train_texts for t in tokenize(text)]
    assert sum(t in glove for t in tokens) / len(tokens) > 0.99


def test_unknown_words_get_distinct_random_rows(glove):
    vocab = build_vocabulary(["walk zzqxvword yyqxvword to the kitchen"])
    matrix, found = glove_matrix(vocab, glove)
    a, b = vocab.stoi["zzqxvword"], vocab.stoi["yyqxvword"]
    assert not found[a] and not found[b]
    assert not np.allclose(matrix[a], matrix[b])
    assert not np.allclose(matrix[a], matrix[UNK_INDEX])


# ----------------------------------------------------------------------------- real instructions


def test_sample_instructions_encode(sample_dir: Path, train_vocab, glove):
    episodes = read_episodes(sample_dir / "val_seen.json.gz")
    texts = [ep.instruction.instruction_text for ep in episodes.episodes]
    config = InstructionEncoderConfig(hidden_dim=32, max_tokens=80)
    ids = encode_instructions(texts, train_vocab, config.max_tokens)
    lengths = [min(len(tokenize(t)), config.max_tokens) for t in texts]
    assert ids.dtype == torch.long and ids.shape == (len(texts), max(lengths))
    for row, text, n in zip(ids.tolist(), texts, lengths, strict=True):
        tokens = tokenize(text)[:n]
        want = [train_vocab.stoi.get(t, UNK_INDEX) for t in tokens]
        assert row[:n] == want and all(i == PAD_INDEX for i in row[n:])
        assert all(i > PAD_INDEX for i in row[:n])
    # With the file's own vocabulary the ids are the file's instruction_tokens.
    file_ids = encode_instructions(texts, episodes.vocab, 200)
    for row, ep in zip(file_ids.tolist(), episodes.episodes, strict=True):
        assert row == list(ep.instruction.instruction_tokens[: len(row)])

    encoder = InstructionEncoder.from_vocabulary(train_vocab, config, glove).eval()
    with torch.no_grad():
        out = encoder(ids)
    assert isinstance(out, TextEncoding)
    assert out.tokens.shape == (len(texts), max(lengths), encoder.output_dim)
    assert out.sentence.shape == (len(texts), 64) and encoder.output_dim == 64
    assert out.mask.dtype == torch.bool
    assert out.mask.sum(dim=1).tolist() == lengths
    assert torch.isfinite(out.tokens).all() and torch.isfinite(out.sentence).all()
    assert not out.tokens[~out.mask].any()


def test_unknown_words_map_to_unk(procedural_vocab):
    ids = encode_instructions(["turn left past the xylophone", "stop"], procedural_vocab, 80)
    assert ids.shape == (2, 5)
    assert ids[0, 4] == UNK_INDEX and ids[0, 1] == procedural_vocab.stoi["left"]
    assert ids[1].tolist() == [procedural_vocab.stoi["stop"]] + [PAD_INDEX] * 4


def test_truncation_and_empty(procedural_vocab):
    long_text = " ".join(["walk"] * 30)
    ids = encode_instructions([long_text, ""], procedural_vocab, max_tokens=12)
    assert ids.shape == (2, 12) and not ids[1].any()
    assert encode_instructions([""], procedural_vocab, 5).shape == (1, 1)
    encoder = InstructionEncoder(procedural_vocab.num_vocab, SMALL).eval()
    out = encoder(ids)
    assert out.mask[1].sum() == 0 and not out.sentence[1].any() and not out.tokens[1].any()
    assert out.sentence[0].abs().sum() > 0
    # Columns past max_tokens are dropped by the encoder too.
    wide = encode_instructions([long_text], procedural_vocab, max_tokens=30)
    short = InstructionEncoder(procedural_vocab.num_vocab, replace(SMALL, max_tokens=7))
    assert short(wide).tokens.shape[1] == 7


def test_padding_in_the_middle_is_refused(procedural_vocab):
    encoder = InstructionEncoder(procedural_vocab.num_vocab, SMALL)
    with pytest.raises(ValueError, match="end"):
        encoder(torch.tensor([[5, PAD_INDEX, 6]]))


# ----------------------------------------------------------------------------- invariances


def test_padding_does_not_change_the_result(procedural_vocab, glove):
    torch.manual_seed(0)
    config = InstructionEncoderConfig(hidden_dim=24, num_layers=2)
    encoder = InstructionEncoder.from_vocabulary(procedural_vocab, config, glove).eval()
    short = "turn left into the kitchen"
    longer = PROCEDURAL_INSTRUCTIONS[1]
    alone_ids = encode_instructions([short], procedural_vocab)
    batch_ids = encode_instructions([longer, short], procedural_vocab)
    n = alone_ids.shape[1]
    assert batch_ids.shape[1] > n
    with torch.no_grad():
        alone = encoder(alone_ids)
        batch = encoder(batch_ids)
    torch.testing.assert_close(batch.sentence[1], alone.sentence[0], atol=1e-5, rtol=0)
    torch.testing.assert_close(batch.tokens[1, :n], alone.tokens[0], atol=1e-5, rtol=0)
    assert not batch.tokens[1, n:].any()
    # The sentence vector is the forward state at the last token, backward at the first.
    h = config.hidden_dim
    torch.testing.assert_close(batch.sentence[1, :h], batch.tokens[1, n - 1, :h])
    torch.testing.assert_close(batch.sentence[1, h:], batch.tokens[1, 0, h:])


def test_word_order_matters(procedural_vocab, glove):
    torch.manual_seed(0)
    encoder = InstructionEncoder.from_vocabulary(
        procedural_vocab, InstructionEncoderConfig(hidden_dim=16), glove
    ).eval()
    ids = encode_instructions(
        ["turn left into the kitchen", "turn kitchen into the left"], procedural_vocab
    )
    with torch.no_grad():
        out = encoder(ids)
    assert (out.sentence[0] - out.sentence[1]).abs().max() > 1e-3


# ----------------------------------------------------------------------------- training


@pytest.mark.parametrize("freeze", [False, True])
def test_gradient_reaches_embeddings_unless_frozen(procedural_vocab, glove, freeze):
    config = InstructionEncoderConfig(hidden_dim=8, freeze_embeddings=freeze)
    encoder = InstructionEncoder.from_vocabulary(procedural_vocab, config, glove)
    ids = encode_instructions(PROCEDURAL_INSTRUCTIONS[:2], procedural_vocab)
    out = encoder(ids)
    (out.sentence.sum() + out.tokens.sum()).backward()
    weight = encoder.embedding.weight
    lstm_grad = next(encoder.lstm.parameters()).grad
    assert lstm_grad is not None and lstm_grad.abs().sum() > 0
    if freeze:
        assert not weight.requires_grad and weight.grad is None
    else:
        assert weight.grad is not None
        used = ids[0, 0].item()
        assert weight.grad[used].abs().sum() > 0
        assert not weight.grad[PAD_INDEX].any()


def _left_right_data(rng: np.random.Generator, n: int) -> tuple[list[str], list[int]]:
    """Short instructions that say "left" (label 0) or "right" (label 1) among filler words."""
    verbs = ("turn", "go", "walk", "head", "veer", "bear")
    fillers = ("then", "and", "slowly", "now", "carefully", "please", "next", "quickly")
    rooms = ("kitchen", "bedroom", "hallway", "bathroom", "office", "lounge", "den")
    texts, labels = [], []
    for _ in range(n):
        label = int(rng.integers(2))
        side = ("left", "right")[label]
        before = [str(rng.choice(fillers)) for _ in range(int(rng.integers(0, 3)))]
        after = [str(rng.choice(fillers)) for _ in range(int(rng.integers(0, 3)))]
        words = [*before, str(rng.choice(verbs)), side, *after, "into the", str(rng.choice(rooms))]
        texts.append(" ".join(words))
        labels.append(label)
    return texts, labels


@pytest.fixture
def one_thread():
    """Run on one CPU thread (as fast for this tiny LSTM, and steady on a busy machine)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def test_learns_left_from_right(glove, one_thread):
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    train_texts, train_labels = _left_right_data(rng, 256)
    test_texts, test_labels = _left_right_data(rng, 200)
    vocab = build_vocabulary(train_texts)
    config = InstructionEncoderConfig(hidden_dim=16, dropout=0.0)
    encoder = InstructionEncoder.from_vocabulary(vocab, config, glove)
    head = torch.nn.Linear(encoder.output_dim, 2)
    params = [*encoder.parameters(), *head.parameters()]
    optimiser = torch.optim.Adam(params, lr=1e-2)
    ids = encode_instructions(train_texts, vocab)
    labels = torch.tensor(train_labels)
    for _ in range(100):
        batch = torch.randint(0, len(train_texts), (32,))
        loss = torch.nn.functional.cross_entropy(head(encoder(ids[batch]).sentence), labels[batch])
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    encoder.eval()
    with torch.no_grad():
        logits = head(encoder(encode_instructions(test_texts, vocab)).sentence)
    accuracy = (logits.argmax(dim=1) == torch.tensor(test_labels)).float().mean().item()
    assert accuracy > 0.9
