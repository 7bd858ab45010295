"""The error an evaluation run raises; its own module so every runner module can raise it."""

from __future__ import annotations

from ..errors import DreamwalkerError


class EvaluationError(DreamwalkerError):
    """An evaluation run could not finish: a worker died or an episode raised. The episodes
    already written stay in ``episodes.jsonl``; run again with resume to finish."""


__all__ = ["EvaluationError"]
