"""The R2R-CE episode schema as typed dataclasses (DESIGN.md, "Episode files").

Field names follow ``R2R_VLNCE_v1-3_preprocessed/{split}/{split}.json.gz`` exactly. Test splits
carry no ``goals``, ``reference_path`` or ``info``: those fields are ``None`` here and absent in the
file. Reading, writing and validation live in ``data/io.py``. ``Episode`` satisfies
``world.task.TaskEpisode``, the fields the environment reads; ``INSTRUCTION_TOKENS_LENGTH`` comes
from there.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from ..world.task import INSTRUCTION_TOKENS_LENGTH as INSTRUCTION_TOKENS_LENGTH

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

PAD_INDEX = 0
UNK_INDEX = 1


@dataclass(frozen=True)
class Instruction:
    """``instruction_text`` as written, and ``instruction_tokens``: vocabulary ids, padded with
    ``PAD_INDEX`` to ``INSTRUCTION_TOKENS_LENGTH``."""

    instruction_text: str
    instruction_tokens: tuple[int, ...]


@dataclass(frozen=True)
class Goal:
    """A goal ``position`` (x, y, z) metres and its success ``radius`` (3.0 m in R2R-CE)."""

    position: Vec3
    radius: float = 3.0


@dataclass(frozen=True)
class Episode:
    """One R2R-CE episode.

    ``episode_id`` is an int in R2R-CE (kept as read); ``scene_id`` a path such as
    ``mp3d/2azQ1b91cZZ/2azQ1b91cZZ.glb`` or a procedural id ``house/00042``; ``start_rotation``
    a quaternion ``[x, y, z, w]``. ``extra`` keeps any other top-level keys a file had, so a
    round trip loses nothing.
    """

    episode_id: int | str
    trajectory_id: int
    scene_id: str
    start_position: Vec3
    start_rotation: Quat
    instruction: Instruction
    goals: tuple[Goal, ...] | None = None
    reference_path: tuple[Vec3, ...] | None = None
    info: dict | None = None
    extra: dict = field(default_factory=dict)

    @property
    def goal_position(self) -> Vec3 | None:
        return self.goals[0].position if self.goals else None

    @property
    def geodesic_distance(self) -> float | None:
        return None if self.info is None else self.info.get("geodesic_distance")

    def public(self) -> Episode:
        """The episode as an agent may see it, and as a test split publishes it: no goals,
        reference path or distances."""
        return replace(self, goals=None, reference_path=None, info=None)


@dataclass(frozen=True)
class GroundTruth:
    """Ground truth of one episode from ``{split}_gt.json.gz``.

    locations: the start plus one point after each forward step, ``[forward_steps + 1]`` of
    (x, y, z). actions: low-level action ids ending with 0 (STOP). forward_steps: the number of
    MOVE_FORWARD actions.
    """

    locations: tuple[Vec3, ...]
    actions: tuple[int, ...]
    forward_steps: int


@dataclass(frozen=True)
class Vocabulary:
    """R2R-CE's ``instruction_vocab``: ``word_list`` in id order; ids 0 and 1 are PAD and UNK.

    ``extra`` keeps any other keys a file had.
    """

    word_list: tuple[str, ...]
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_stoi", {w: i for i, w in enumerate(self.word_list)})

    @property
    def stoi(self) -> dict[str, int]:
        return self._stoi  # type: ignore[attr-defined]

    @property
    def num_vocab(self) -> int:
        return len(self.word_list)


@dataclass(frozen=True)
class EpisodeSet:
    """A whole split file: its episodes (in file order) and vocabulary (if the file had one)."""

    episodes: tuple[Episode, ...]
    vocab: Vocabulary | None
