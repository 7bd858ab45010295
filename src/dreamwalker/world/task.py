"""What the VLN-CE task hands an environment, and what a step hands back.

``world.env.VLNCEEnv`` runs episodes, but the episode schema (``data.schema.Episode``, the
R2R-CE format with its JSON round trip) lives a layer above the world. The environment needs only
a few of an episode's fields, so it asks for them structurally: ``TaskEpisode`` is a protocol
that ``data.schema.Episode`` satisfies as it is, and so does anything else with those fields (an
episode read from Habitat's own loader, a test's stand-in).

``INSTRUCTION_TOKENS_LENGTH`` is the R2R-CE token padding length, here because the observations
carry tokens of that length; ``data.schema`` takes it from here.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

INSTRUCTION_TOKENS_LENGTH = 200
"""Instruction tokens per episode in R2R-CE files (padded with ``PAD_INDEX``)."""


class TaskInstruction(Protocol):
    """An instruction as the environment passes it on to the agent."""

    @property
    def instruction_text(self) -> str: ...

    @property
    def instruction_tokens(self) -> Sequence[int]:
        """Vocabulary ids, ``[INSTRUCTION_TOKENS_LENGTH]`` in R2R-CE files."""
        ...


class TaskEpisode(Protocol):
    """The fields of an episode that the environment reads."""

    @property
    def episode_id(self) -> int | str:
        """Names the episode in error messages."""
        ...

    @property
    def scene_id(self) -> str:
        """The scene to load (``house/00042`` or a .glb path)."""
        ...

    @property
    def start_position(self) -> Sequence[float]:
        """``[3]`` (x, y, z) metres."""
        ...

    @property
    def start_rotation(self) -> Sequence[float]:
        """Quaternion ``[x, y, z, w]``."""
        ...

    @property
    def goal_position(self) -> Sequence[float] | None:
        """``[3]`` metres, or ``None`` on a split without goals."""
        ...

    @property
    def instruction(self) -> TaskInstruction: ...


@dataclass(frozen=True)
class StepResult:
    """What ``step`` returns: the new ``observations``, whether the episode is ``done``, and the
    live ``measures`` (``distance_to_goal``, ``path_length``, ``success``, ``oracle_success``,
    ``steps``, ...) as plain floats."""

    observations: Mapping[str, Any]
    done: bool
    measures: dict[str, float] = field(default_factory=dict)


__all__ = ["INSTRUCTION_TOKENS_LENGTH", "StepResult", "TaskEpisode", "TaskInstruction"]
