"""Hard negatives for ``F_d``: the same instruction with where it ends changed.

An instruction's last mention of a landmark is almost always its stop clause ("... and stop
next to the brown dining table"), and its last mention of a room the room the goal is in. A
**hard negative** swaps exactly that mention for a name of another landmark class (or room
type) that the generator uses (``instruction_names``), leaving every other word as it was:
the walk it describes is the same up to its end, and its end is no longer where the goal is.
Trained to give the goal's nodes a low stop probability under such an instruction, ``F_d``
must read the end of the instruction, not only its beginning (``training.distance``).

Language only: nothing here reads a house.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Mapping

import numpy as np

from ..world.semantics import SEMANTIC_CLASSES
from .instruction_names import landmark_names, plural, room_names
from .instruction_phrases import LANDMARK_SYNONYMS, ROOM_SYNONYMS

KINDS = ("landmark", "room")


@functools.lru_cache(maxsize=2)
def _names(kind: str) -> Mapping[str, tuple[str, ...]]:
    """Per class of ``kind``, every name the generator may use for it (plurals included)."""
    if kind == "landmark":
        classes = [c.name for c in SEMANTIC_CLASSES if c.landmark]
        return {c: landmark_names(c) for c in classes}
    return {r: room_names(r) for r in ROOM_SYNONYMS}


@functools.lru_cache(maxsize=2)
def _pattern(kind: str) -> tuple[re.Pattern, dict[str, frozenset[str]]]:
    """The pattern of every name of ``kind`` (longest first, whole words) and, per name, the
    classes it may name."""
    names = _names(kind)
    owners: dict[str, set[str]] = {}
    for cls, words in names.items():
        for word in words:
            owners.setdefault(word.lower(), set()).add(cls)
    ordered = sorted(owners, key=len, reverse=True)
    pattern = re.compile(r"\b(" + "|".join(re.escape(w) for w in ordered) + r")\b", re.IGNORECASE)
    return pattern, {w: frozenset(c) for w, c in owners.items()}


def swap_last_mention(text: str, kind: str, rng: np.random.Generator) -> str | None:
    """``text`` with its last mention of a landmark (``kind`` ``"landmark"``) or a room
    (``"room"``) replaced by a name of another class of that kind, drawn by ``rng``; ``None``
    when the text mentions none. The first letter keeps its case."""
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")
    pattern, owners = _pattern(kind)
    matches = list(pattern.finditer(text))
    if not matches:
        return None
    last = matches[-1]
    said = last.group(0)
    mine = owners[said.lower()]
    others = sorted(c for c in _names(kind) if c not in mine)
    cls = others[int(rng.integers(len(others)))]
    options = set(_names(kind)[cls]) - owners_of_classes(kind, mine)
    if kind == "landmark":
        # Keep the number: a plural said is replaced by a plural.
        plurals = {plural(n) for n in LANDMARK_SYNONYMS.get(cls, (cls,))}
        said_plural = said.lower() in {plural(n) for c in mine for n in _singular(c)}
        options = {w for w in options if (w in plurals) == said_plural} or options
    ordered = sorted(options)
    word = ordered[int(rng.integers(len(ordered)))]
    if said[:1].isupper():
        word = word[:1].upper() + word[1:]
    return text[: last.start()] + word + text[last.end() :]


def _singular(cls: str) -> tuple[str, ...]:
    return LANDMARK_SYNONYMS.get(cls, (cls,))


def owners_of_classes(kind: str, classes: frozenset[str]) -> set[str]:
    """Every name any of ``classes`` (of ``kind``) goes by, lower-cased."""
    return {w.lower() for c in classes for w in _names(kind)[c]}


def hard_negative(text: str, rng: np.random.Generator, landmark_share: float = 0.5) -> str | None:
    """A hard negative of ``text``: its last landmark swapped (with probability
    ``landmark_share``) or its last room, falling back to the other kind when the text
    mentions none of the first; ``None`` when it mentions neither."""
    first = "landmark" if rng.random() < landmark_share else "room"
    second = "room" if first == "landmark" else "landmark"
    return swap_last_mention(text, first, rng) or swap_last_mention(text, second, rng)


__all__ = ["KINDS", "hard_negative", "owners_of_classes", "swap_last_mention"]
