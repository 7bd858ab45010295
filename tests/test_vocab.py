"""Tests for dreamwalker.data.vocab: the R2R-CE tokeniser and vocabulary."""

from __future__ import annotations

from pathlib import Path

import pytest

from data_helpers import read_raw
from dreamwalker.data.io import read_episodes
from dreamwalker.data.schema import Vocabulary
from dreamwalker.data.vocab import (
    build_vocabulary,
    decode,
    encode,
    is_word,
    tokenize,
    vocabulary_from_dict,
    vocabulary_to_dict,
)
from dreamwalker.errors import EpisodeFormatError


@pytest.fixture(scope="module")
def sample_file(sample_dir: Path) -> Path:
    return sample_dir / "val_seen.json.gz"


@pytest.fixture(scope="module")
def raw_vocab(sample_file: Path) -> dict:
    return read_raw(sample_file)["instruction_vocab"]


def test_tokenize_rules() -> None:
    text = "Walk past the built-in shelf, then STOP. Is it the kid's room?  Wait..."
    assert tokenize(text) == [
        "walk", "past", "the", "built-in", "shelf", "then", "stop", ".",
        "is", "it", "the", "kid", "'", "s", "room", "wait", "...",
    ]  # fmt: skip


def test_is_word() -> None:
    assert is_word("room") and is_word("2nd") and is_word("t-intersection")
    assert not is_word(".") and not is_word("...") and not is_word("'")


def test_tokenize_matches_real_tokens(sample_file: Path) -> None:
    episodes = read_episodes(sample_file)
    assert episodes.vocab is not None
    for episode in episodes.episodes:
        tokens = encode(episode.instruction.instruction_text, episodes.vocab)
        assert tokens == episode.instruction.instruction_tokens, episode.episode_id


def test_tokenize_matches_whole_train_split(shared_data: Path) -> None:
    """The only test that loads the 10,819-episode train split (about 1.5 s)."""
    src = shared_data / "r2r_ce_train" / "train.json.gz"
    if not src.is_file():
        pytest.skip(f"{src} not found")
    episodes = read_episodes(src)
    assert episodes.vocab is not None and len(episodes.episodes) == 10819
    mismatched = [
        ep.episode_id
        for ep in episodes.episodes
        if encode(ep.instruction.instruction_text, episodes.vocab)
        != ep.instruction.instruction_tokens
    ]
    assert mismatched == []


def test_vocabulary_dict_round_trip(raw_vocab: dict) -> None:
    vocab = vocabulary_from_dict(raw_vocab)
    assert vocab.word_list[:2] == ("<pad>", "<unk>")
    assert vocab.extra == {}
    assert vocabulary_to_dict(vocab) == raw_vocab


def test_vocabulary_dict_keys_and_copies() -> None:
    d = vocabulary_to_dict(Vocabulary(("<pad>", "<unk>", "a", "b")))
    assert list(d) == [
        "word_list", "word2idx_dict", "stoi", "itos", "num_vocab", "UNK_INDEX", "PAD_INDEX",
    ]  # fmt: skip
    assert d["word2idx_dict"] == d["stoi"] == {"<pad>": 0, "<unk>": 1, "a": 2, "b": 3}
    assert d["itos"] == d["word_list"] and d["num_vocab"] == 4
    assert (d["PAD_INDEX"], d["UNK_INDEX"]) == (0, 1)


def test_vocabulary_extra_keys_kept() -> None:
    d = vocabulary_to_dict(Vocabulary(("<pad>", "<unk>", "a")))
    d["built_from"] = "train"
    vocab = vocabulary_from_dict(d)
    assert vocab.extra == {"built_from": "train"}
    assert vocabulary_to_dict(vocab) == d


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("stoi", {"<pad>": 0, "<unk>": 1, "a": 5}),
        ("itos", ["<pad>", "<unk>"]),
        ("num_vocab", 9),
        ("UNK_INDEX", 2),
        ("word_list", ["<unk>", "<pad>", "a"]),
        ("word_list", ["<pad>", "<unk>", "a", "a"]),
        ("word_list", "abc"),
    ],
)
def test_inconsistent_vocabulary_is_refused(key: str, value: object) -> None:
    d = vocabulary_to_dict(Vocabulary(("<pad>", "<unk>", "a")))
    d[key] = value
    with pytest.raises(EpisodeFormatError) as info:
        vocabulary_from_dict(d, "v.json")
    assert info.value.field == f"instruction_vocab.{key}" and info.value.path == "v.json"


def test_build_vocabulary_sorted_with_specials_first() -> None:
    vocab = build_vocabulary(["Turn left, then go up.", "go down the stairs"])
    assert vocab.word_list == (
        "<pad>", "<unk>", ".", "down", "go", "left", "stairs", "the", "then", "turn", "up",
    )  # fmt: skip


def test_build_vocabulary_min_count() -> None:
    vocab = build_vocabulary(["go left", "go right", "go"], min_count=2)
    assert vocab.word_list == ("<pad>", "<unk>", "go")
    with pytest.raises(ValueError):
        build_vocabulary([], min_count=0)


def test_build_vocabulary_order_matches_real_file(raw_vocab: dict) -> None:
    words = raw_vocab["word_list"][2:]
    rebuilt = build_vocabulary(words)
    assert rebuilt.word_list == tuple(raw_vocab["word_list"])


def test_encode_pads_truncates_and_marks_unknown() -> None:
    vocab = Vocabulary(("<pad>", "<unk>", "go", "left"))
    assert encode("Go LEFT now", vocab, length=5) == (2, 3, 1, 0, 0)
    assert encode("go " * 300, vocab) == (2,) * 200
    assert len(encode("", vocab)) == 200 and set(encode("", vocab)) == {0}


def test_decode_inverts_encode_for_known_words() -> None:
    vocab = build_vocabulary(["walk into the kitchen ."])
    assert decode(encode("Walk into the kitchen.", vocab), vocab) == "walk into the kitchen ."
    assert decode(encode("walk to the pool", vocab), vocab) == "walk <unk> the <unk>"
    with pytest.raises(ValueError):
        decode([99], vocab)
