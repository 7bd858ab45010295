"""How the instruction generator names rooms and landmarks (``data/instructions.py``).

A ``Namer`` serves one instruction: it picks a synonym once per name, so the instruction keeps
calling a thing the same, and now and then adds a grounded descriptor taken from the
description's ``RoomDetail`` / ``LandmarkDetail`` ("the tiled kitchen", "the larger bedroom",
"the blue couch", "the wooden table", "the plant in the corner"). It only ever words what the
detail holds, so a colour said is the thing's colour name and a size said is true of it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .color_names import color_words
from .instruction_config import InstructionConfig
from .instruction_phrases import (
    CLASS_SIZE_WORDS,
    CORNER_SUFFIXES,
    FLOOR_PREFIXES,
    FLOOR_SUFFIXES,
    LANDMARK_SYNONYMS,
    MATERIAL_WORDS,
    ROOM_SHAPE_WORDS,
    ROOM_SIZE_WORDS,
    ROOM_SYNONYMS,
    SIZE_WORDS,
    WALL_SUFFIXES,
    WINDOW_SUFFIXES,
)
from .path_events import METAL, LandmarkDetail, RoomDetail

# Size words that sit right before the noun, after colours and materials ("white table lamp").
NOUN_ADJUNCTS: tuple[str, ...] = ("table", "floor", "single", "double")
GREYS: tuple[str, ...] = ("grey", "light grey", "dark grey")


@dataclass(frozen=True)
class Detail:
    """Detail switches for one rendering attempt: ``level`` 1 is verbose, 0 normal, -1 terse,
    -2 minimal."""

    level: int

    def scale(self, p: float) -> float:
        """A detail probability at this level."""
        if self.level > 0:
            return 1.0
        if self.level < 0:
            return 0.0
        return p

    def boost(self, p: float) -> float:
        """A grounded-descriptor probability at this level: doubled when verbose (not forced,
        so short walks do not pile up every adjective), zero when terse."""
        if self.level > 0:
            return min(1.0, 2.0 * p)
        return self.scale(p)


def choice(rng: np.random.Generator, options: Sequence[str]) -> str:
    """One of ``options``, uniformly."""
    return options[int(rng.integers(len(options)))]


def chance(rng: np.random.Generator, p: float) -> bool:
    """True with probability ``p`` (always draws, so the stream does not depend on ``p``)."""
    return bool(rng.random() < p)


def room_names(room: str) -> tuple[str, ...]:
    """Every word the generator may use for a room type (canonical name first)."""
    return tuple(dict.fromkeys(ROOM_SYNONYMS.get(room, (room,))))


def landmark_names(name: str) -> tuple[str, ...]:
    """Every word the generator may use for a landmark class, singular and plural."""
    names = LANDMARK_SYNONYMS.get(name, (name,))
    return tuple(dict.fromkeys([*names, *(plural(n) for n in names)]))


def landmark_color_words(color: str, material: str | None = None) -> tuple[str, ...]:
    """The words the generator may use for a landmark's colour name ("silver" for grey
    metal)."""
    words = color_words(color)
    return (*words, "silver") if material == METAL and color in GREYS else words


def plural(noun: str) -> str:
    """English plural of a furniture noun ("chests of drawers", "bookshelves")."""
    if " of " in noun:
        head, rest = noun.split(" of ", 1)
        return plural(head) + " of " + rest
    if noun.endswith("shelf"):
        return noun[:-1] + "ves"
    if noun.endswith(("ch", "sh", "s")):
        return noun + "es"
    return noun + "s"


class Namer:
    """Chooses names and descriptors once per thing, so one instruction stays consistent."""

    def __init__(self, rng: np.random.Generator, config: InstructionConfig, detail: Detail) -> None:
        self._rng = rng
        self._config = config
        self._detail = detail
        self._chosen: dict[str, str] = {}
        self._described: set[tuple[str, RoomDetail]] = set()
        self._landmark_words: dict[tuple[str, LandmarkDetail], tuple[list[str], str]] = {}

    def room(self, name: str) -> str:
        """The room type's synonym chosen for this instruction."""
        return self._pick("room:" + name, ROOM_SYNONYMS.get(name, (name,)))

    def landmark(self, name: str) -> str:
        """The landmark class's synonym chosen for this instruction."""
        return self._pick("landmark:" + name, LANDMARK_SYNONYMS.get(name, (name,)))

    def _pick(self, key: str, options: tuple[str, ...]) -> str:
        if key not in self._chosen:
            self._chosen[key] = choice(self._rng, options)
        return self._chosen[key]

    # ----------------------------------------------------------------------------------------
    # Rooms
    # ----------------------------------------------------------------------------------------

    def room_phrase(self, name: str, detail: RoomDetail | None) -> str:
        """The room's name, with a descriptor at its first mention now and then ("small
        bathroom", "kitchen with the tiled floor", "larger bedroom")."""
        noun = self.room(name)
        if detail is None or (name, detail) in self._described:
            return noun
        self._described.add((name, detail))
        rng, config = self._rng, self._config
        relative = chance(rng, self._detail.boost(config.p_relative_room_size))
        if detail.relative_size is not None and relative:
            return f"{choice(rng, ROOM_SIZE_WORDS[detail.relative_size])} {noun}"
        if not chance(rng, self._detail.boost(config.p_room_detail)):
            return noun
        forms: list[str] = []
        if detail.size is not None:
            forms.append(f"{choice(rng, ROOM_SIZE_WORDS[detail.size])} {noun}")
        if detail.shape is not None:
            forms += [f"{choice(rng, ROOM_SHAPE_WORDS[detail.shape])} {noun}"] * 2
        if chance(rng, 0.5):
            forms.append(f"{choice(rng, FLOOR_PREFIXES[detail.floor])} {noun}")
        else:
            forms.append(noun + choice(rng, FLOOR_SUFFIXES[detail.floor]))
        if detail.windows in WINDOW_SUFFIXES:
            forms.append(noun + choice(rng, WINDOW_SUFFIXES[detail.windows]))
        if detail.wall_color is not None:
            color = choice(rng, color_words(detail.wall_color))
            if chance(rng, 0.5):
                forms.append(f"{color} {noun}")
            else:
                forms.append(noun + choice(rng, WALL_SUFFIXES).format(c=color))
        return choice(rng, forms)

    # ----------------------------------------------------------------------------------------
    # Landmarks
    # ----------------------------------------------------------------------------------------

    def landmark_phrase(
        self,
        name: str,
        detail: LandmarkDetail | None,
        plural_form: bool = False,
        corner: bool = True,
    ) -> str:
        """The landmark's noun, plural when asked; singular ones now and then get true
        adjectives ("tall plant", "red striped rug") and "in the corner"."""
        noun = self.landmark(name)
        if plural_form:
            return plural(noun)
        if detail is None:
            return noun
        key = (name, detail)
        if key not in self._landmark_words:
            self._landmark_words[key] = self._landmark_adjectives(name, detail)
        adjectives, suffix = self._landmark_words[key]
        return " ".join([*adjectives, noun]) + (suffix if corner else "")

    def _landmark_adjectives(self, name: str, detail: LandmarkDetail) -> tuple[list[str], str]:
        """Adjectives (in English order, at most ``max_landmark_adjectives``) and a corner
        suffix for one landmark."""
        rng, config, scale = self._rng, self._config, self._detail.boost
        size = color = material = None
        if chance(rng, scale(config.p_landmark_size)) and detail.size is not None:
            size = choice(rng, CLASS_SIZE_WORDS.get((name, detail.size), SIZE_WORDS[detail.size]))
        if chance(rng, scale(config.p_landmark_color)) and detail.color is not None:
            color = choice(rng, landmark_color_words(detail.color, detail.material))
        if chance(rng, scale(config.p_landmark_material)) and detail.material is not None:
            words = MATERIAL_WORDS[detail.material]
            if detail.material == METAL and (color is not None or detail.color not in GREYS):
                words = ("metal",)  # "stainless steel" suits grey metal only
            material = choice(rng, words)
        if color in ("silver",) and material is not None:
            material = None
        corner = chance(rng, scale(config.p_corner)) and detail.in_corner
        chosen = [w for w in (size, color, material) if w is not None]
        chosen = chosen[: max(0, config.max_landmark_adjectives)]
        adjectives = [w for w in chosen if w not in NOUN_ADJUNCTS]
        adjectives += [w for w in chosen if w in NOUN_ADJUNCTS]
        return adjectives, choice(rng, CORNER_SUFFIXES) if corner else ""
