"""How much of a file's instructions a vocabulary knows: the one that reads them counts.

A file's own ``instruction_vocab`` covers its own words by construction (R2R-CE's val files
count a few dozen unknown tokens against theirs), but ``F_d`` reads instructions with the
vocabulary of the split it was trained on, and every word outside it becomes ``<unk>``.
``vocabulary_coverage`` tokenises each instruction exactly as ``F_d``'s instruction encoder does
(``data.vocab.tokenize``, the tokeniser ``data.vocab.encode`` and so
``perception.text.encode_instructions`` use: words and punctuation runs, lower-cased) and counts,
against a given vocabulary, the distinct tokens it lacks, the tokens it lacks and the
instructions it knows every token of. ``<pad>`` and ``<unk>`` are never known words. The whole
instruction is counted, including what ``F_d`` cuts off after its ``max_tokens``.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Container, Iterable
from dataclasses import dataclass

from dreamwalker.data.schema import Vocabulary
from dreamwalker.data.vocab import PAD_TOKEN, UNK_TOKEN, tokenize

TOP_UNKNOWN = 10
"""How many of the most frequent unknown words a coverage keeps."""


@dataclass(frozen=True)
class VocabularyCoverage:
    """What ``vocabulary`` (named ``source``, ``vocabulary_size`` entries with ``<pad>`` and
    ``<unk>``) knows of a set of instructions.

    Attributes:
        types: distinct tokens in the instructions; ``unknown_types`` of them are not in the
            vocabulary.
        tokens: tokens in the instructions (with repeats); ``unknown_tokens`` of them are read as
            ``<unk>``.
        instructions: instructions counted; ``covered_instructions`` have no unknown token.
        top_unknown: the most frequent unknown tokens with their counts, most frequent first
            (ties in string order), at most ``TOP_UNKNOWN``.
    """

    source: str
    vocabulary_size: int
    types: int
    unknown_types: int
    tokens: int
    unknown_tokens: int
    instructions: int
    covered_instructions: int
    top_unknown: tuple[tuple[str, int], ...]

    @property
    def unknown_type_share(self) -> float:
        """Share (0-1) of the distinct tokens the vocabulary lacks (0 when there are none)."""
        return self.unknown_types / self.types if self.types else 0.0

    @property
    def unknown_token_share(self) -> float:
        """Share (0-1) of the tokens read as ``<unk>`` (0 when there are none)."""
        return self.unknown_tokens / self.tokens if self.tokens else 0.0

    @property
    def covered_share(self) -> float:
        """Share (0-1) of the instructions with every token known (1 when there are none)."""
        return self.covered_instructions / self.instructions if self.instructions else 1.0


def vocabulary_coverage(
    texts: Iterable[str],
    vocabulary: Vocabulary,
    source: str,
    top: int = TOP_UNKNOWN,
    open_words: Container[str] | None = None,
) -> VocabularyCoverage:
    """The ``VocabularyCoverage`` of ``vocabulary`` (named ``source``) over instruction
    ``texts``, tokenised as ``F_d`` tokenises them; keeps the ``top`` most frequent unknown
    tokens. ``open_words`` (an ``F_d`` with the open vocabulary: the GloVe words) are known
    too."""
    words = set(vocabulary.word_list) - {PAD_TOKEN, UNK_TOKEN}
    if open_words is not None:
        known = _OpenWords(words, open_words)
    else:
        known = words
    counts: Counter[str] = Counter()
    instructions = covered = 0
    for text in texts:
        tokens = tokenize(text)
        counts.update(tokens)
        instructions += 1
        covered += all(token in known for token in tokens)
    unknown = Counter({token: n for token, n in counts.items() if token not in known})
    ranked = sorted(unknown.items(), key=lambda item: (-item[1], item[0]))[:top]
    return VocabularyCoverage(
        source=source,
        vocabulary_size=vocabulary.num_vocab,
        types=len(counts),
        unknown_types=len(unknown),
        tokens=sum(counts.values()),
        unknown_tokens=sum(unknown.values()),
        instructions=instructions,
        covered_instructions=covered,
        top_unknown=tuple(ranked),
    )


class _OpenWords:
    """Membership in a vocabulary's words or in ``open_words`` (``<pad>``/``<unk>`` never)."""

    def __init__(self, words: set[str], open_words: Container[str]):
        self.words, self.open_words = words, open_words

    def __contains__(self, token: object) -> bool:
        if token in (PAD_TOKEN, UNK_TOKEN):
            return False
        return token in self.words or token in self.open_words


def format_coverage(coverage: VocabularyCoverage, indent: str = "  ") -> list[str]:
    """Plain-text lines of ``coverage``: the three shares with their counts, then the most
    frequent unknown words."""
    c = coverage
    top = ", ".join(f"{word} ({n})" for word, n in c.top_unknown) or "none"
    return [
        f"{indent}against {c.source} ({c.vocabulary_size} words, tokenised as F_d reads them):",
        f"{indent}  unknown word types: {c.unknown_types} of {c.types} "
        f"({100 * c.unknown_type_share:.1f} %)",
        f"{indent}  unknown tokens: {c.unknown_tokens} of {c.tokens} "
        f"({100 * c.unknown_token_share:.1f} %)",
        f"{indent}  instructions fully covered: {c.covered_instructions} of {c.instructions} "
        f"({100 * c.covered_share:.1f} %)",
        f"{indent}  most frequent unknown: {top}",
    ]


__all__ = ["TOP_UNKNOWN", "VocabularyCoverage", "format_coverage", "vocabulary_coverage"]
