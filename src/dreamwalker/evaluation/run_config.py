"""What one evaluation run is and what it returns: ``EvalConfig`` and ``EvalSummary``.

Kept apart from the runner so that the results folder's reader and writer
(``results_file``) and the runner can both use them without importing each other.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .run_identity import RunIdentity


@dataclass(frozen=True)
class EvalConfig:
    """One evaluation run: what it is and where it goes (how it runs is ``ExecutionConfig``).

    identity: everything that decides the records (``run_identity.RunIdentity``; its split
    and agent name the run). output_dir: results folder. resume: keep and skip the episodes
    already in ``episodes.jsonl`` (False starts afresh). source: where the episodes came from
    (recorded, e.g. ``{"data": folder, "scene_dir": None}`` from ``dreamwalker eval``), so a
    run can be rebuilt (``evaluation.session.load_run``). config: the whole resolved
    ``Config`` of the run as a dict (recorded), so a results folder says every setting it was
    made with.
    """

    identity: RunIdentity
    output_dir: str = "runs/eval"
    resume: bool = True
    source: dict[str, Any] = field(default_factory=dict)
    config: dict[str, Any] = field(default_factory=dict)

    @property
    def split(self) -> str:
        return self.identity.split

    @property
    def agent(self) -> str:
        return self.identity.agent


@dataclass(frozen=True)
class EvalSummary:
    """What a run returns: aggregate ``metrics`` (``metrics.aggregate`` over the requested
    episodes that have a goal), their ``count``, the ``split`` and ``agent``, the
    ``output_dir``, episodes run now vs. found done (``resumed``) and wall ``seconds``."""

    split: str
    agent: str
    count: int
    metrics: dict[str, float]
    output_dir: Path
    run: int
    resumed: int
    seconds: float


__all__ = ["EvalConfig", "EvalSummary"]
