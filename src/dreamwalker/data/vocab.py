"""Instruction tokenisation and the R2R-CE vocabulary (DESIGN.md, "Episode files").

The tokeniser reproduces the one R2R-CE's ``instruction_tokens`` were made with: lower-case the
text, put a space before every ``'s``, delete commas and question marks, then split on runs of
characters that are neither word characters nor ``-``. The runs themselves are tokens too (after
stripping spaces), so ``.`` is a token, ``. .`` one token and ``built-in`` stays one word. On the
whole R2R-CE ``train`` split this gives exactly the file's tokens for every episode.

A vocabulary is ``<pad>`` (id 0), ``<unk>`` (id 1), then the words in Python's string order, as in
R2R-CE's ``instruction_vocab``. In that dict ``word2idx_dict`` and ``stoi`` are the same mapping and
``itos`` is the same list as ``word_list``; all of them are derived from ``word_list`` here.
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from dreamwalker.data.schema import INSTRUCTION_TOKENS_LENGTH, PAD_INDEX, UNK_INDEX, Vocabulary
from dreamwalker.errors import EpisodeFormatError

PAD_TOKEN = "<pad>"
UNK_TOKEN = "<unk>"
_SPECIAL = frozenset((PAD_TOKEN, UNK_TOKEN))

_SPLIT = re.compile(r"([^\w-]+)")
_KEEP = ("'s",)
_REMOVE = (",", "?")

VOCAB_KEYS = (
    "word_list",
    "word2idx_dict",
    "stoi",
    "itos",
    "num_vocab",
    "UNK_INDEX",
    "PAD_INDEX",
)


def tokenize(text: str) -> list[str]:
    """Split an instruction into R2R-CE tokens (lower-case words and punctuation runs)."""
    text = text.lower()
    for kept in _KEEP:
        text = text.replace(kept, " " + kept)
    for removed in _REMOVE:
        text = text.replace(removed, "")
    pieces = (piece.strip() for piece in _SPLIT.split(text))
    return [piece for piece in pieces if piece]


def is_word(token: str) -> bool:
    """Whether a token is a word (has a letter or digit) rather than punctuation."""
    return any(ch.isalnum() or ch == "_" for ch in token)


def build_vocabulary(texts: Iterable[str], min_count: int = 1) -> Vocabulary:
    """Build a vocabulary from instruction texts: PAD, UNK, then every token seen at least
    ``min_count`` times, sorted."""
    if min_count < 1:
        raise ValueError(f"min_count must be at least 1, got {min_count}")
    counts = Counter(token for text in texts for token in tokenize(text))
    words = sorted(w for w, n in counts.items() if n >= min_count and w not in _SPECIAL)
    return Vocabulary(word_list=(PAD_TOKEN, UNK_TOKEN, *words))


def encode(
    text: str, vocab: Vocabulary, length: int = INSTRUCTION_TOKENS_LENGTH
) -> tuple[int, ...]:
    """Token ids of ``text``: UNK for unknown words, truncated or PAD-padded to ``length``."""
    if length < 0:
        raise ValueError(f"length must be non-negative, got {length}")
    stoi = vocab.stoi
    ids = [stoi.get(token, UNK_INDEX) for token in tokenize(text)][:length]
    return tuple(ids + [PAD_INDEX] * (length - len(ids)))


def decode(tokens: Iterable[int], vocab: Vocabulary) -> str:
    """The tokens as space-separated words, PAD ids left out (UNK shows as ``<unk>``)."""
    words = vocab.word_list
    out = []
    for token in tokens:
        if token == PAD_INDEX:
            continue
        if not 0 <= token < len(words):
            raise ValueError(f"token id {token} is outside the vocabulary (size {len(words)})")
        out.append(words[token])
    return " ".join(out)


def vocabulary_to_dict(vocab: Vocabulary) -> dict[str, Any]:
    """R2R-CE's ``instruction_vocab`` dict for ``vocab`` (its ``extra`` keys appended)."""
    words = list(vocab.word_list)
    stoi = {w: i for i, w in enumerate(words)}
    clash = sorted(set(vocab.extra) & set(VOCAB_KEYS))
    if clash:
        raise ValueError(f"Vocabulary.extra repeats schema keys: {', '.join(clash)}")
    return {
        "word_list": words,
        "word2idx_dict": stoi,
        "stoi": dict(stoi),
        "itos": list(words),
        "num_vocab": len(words),
        "UNK_INDEX": UNK_INDEX,
        "PAD_INDEX": PAD_INDEX,
        **vocab.extra,
    }


def vocabulary_from_dict(d: Any, path: str = "<instruction_vocab>") -> Vocabulary:
    """Read an ``instruction_vocab`` dict, checking that its derived keys agree with
    ``word_list``. Only ``word_list`` is required; unknown keys go to ``Vocabulary.extra``.

    Raises EpisodeFormatError (record None, field ``instruction_vocab.<key>``) on a bad dict.
    """
    if not isinstance(d, Mapping):
        raise _vocab_error(path, None, "must be an object")
    if "word_list" not in d:
        raise _vocab_error(path, "word_list", "is missing")
    words = _check_word_list(d["word_list"], path)
    _check_derived(d, words, path)
    extra = {k: v for k, v in d.items() if k not in VOCAB_KEYS}
    return Vocabulary(word_list=tuple(words), extra=extra)


def _vocab_error(path: str, key: str | None, problem: str) -> EpisodeFormatError:
    """An EpisodeFormatError for the vocabulary's ``key``."""
    field = "instruction_vocab" if key is None else f"instruction_vocab.{key}"
    return EpisodeFormatError(str(path), None, field, problem)


def _check_word_list(words: Any, path: str) -> list[str]:
    """Check ``word_list``: unique strings starting with ``<pad>``, ``<unk>``."""
    if not isinstance(words, list) or not all(isinstance(w, str) for w in words):
        raise _vocab_error(path, "word_list", "must be a list of strings")
    if words[:2] != [PAD_TOKEN, UNK_TOKEN]:
        raise _vocab_error(
            path, "word_list", f"must start with {PAD_TOKEN!r} (id 0) and {UNK_TOKEN!r} (id 1)"
        )
    if len(set(words)) != len(words):
        dup = next(w for w, n in Counter(words).items() if n > 1)
        raise _vocab_error(path, "word_list", f"repeats the word {dup!r}")
    return words


def _check_derived(d: Mapping, words: Sequence[str], path: str) -> None:
    """Check that the keys R2R-CE derives from ``word_list`` agree with it where present."""
    expected: dict[str, Any] = {
        "word2idx_dict": {w: i for i, w in enumerate(words)},
        "itos": list(words),
        "num_vocab": len(words),
        "UNK_INDEX": UNK_INDEX,
        "PAD_INDEX": PAD_INDEX,
    }
    expected["stoi"] = expected["word2idx_dict"]
    for key, want in expected.items():
        if key not in d:
            continue
        got = d[key]
        if isinstance(got, bool) or got != want:
            raise _vocab_error(path, key, f"does not agree with word_list ({_describe(want)})")


def _describe(value: Any) -> str:
    """A short description of an expected value for an error message."""
    if isinstance(value, dict):
        return f"expected word -> index for {len(value)} words"
    if isinstance(value, list):
        return f"expected the {len(value)} words of word_list"
    return f"expected {value!r}"
