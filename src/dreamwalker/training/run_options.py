"""How and where a training run works, as opposed to what it computes (``training_configs``).

Nothing here changes a run's weights: the run folder and checkpoint paths, where per-house jobs run
(``execution.ExecutionConfig``), the checkpoints a run reads, the command line its card
records, and how it reports progress. The module imports no training code.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

from ..execution import ExecutionConfig


@dataclass(frozen=True)
class Checkpoints:
    """The checkpoints a run observes the world with; ``None`` is the shipped one of
    ``preset``."""

    preset: str = "cpu"
    waypoints: str | Path | None = None
    """The waypoint predictor."""
    synthesizer: str | Path | None = None
    """The scene synthesizer (imagined visits only)."""
    segmenter: str | Path | None = None
    """The segmenter (predicted semantics only)."""
    distance: str | Path | None = None
    """``F_d`` (the DAgger walks only)."""


@dataclass(frozen=True)
class RunOptions:
    """Where one ``dreamwalker train ...`` run writes and how it runs."""

    run_dir: Path | None = None
    """Rendered data, training state and ``metrics.json`` (default ``runs/train_PART_PRESET``);
    a rerun in the same folder resumes."""
    weights: Path | None = None
    """The checkpoint to write (default ``RUN_DIR/PART_PRESET.safetensors``)."""
    jobs: ExecutionConfig = field(default_factory=ExecutionConfig)
    """Where its per-house jobs (rendering, growing graphs, walking episodes) run; the
    results do not depend on it."""
    command: str = ""
    """The command line the checkpoint's card records (``commands.command_line``)."""
    threads: int | None = None
    """Torch threads for training (``None``: torch's own choice)."""


@dataclass(frozen=True)
class RunPaths:
    """A run's resolved folder and checkpoint file."""

    run_dir: Path
    weights: Path


class RunProgress(Protocol):
    """How a run reports: bars over houses and over training steps, and one-line notes."""

    def houses(self, label: str, total: int) -> AbstractContextManager[Callable[[int, int], None]]:
        """A bar over ``total`` houses; yields ``advance(done, total)``."""
        ...

    def steps(
        self, label: str, steps_per_epoch: int, epochs: int, loss_format: str
    ) -> AbstractContextManager[Callable[[int, int, float], None]]:
        """A bar over all training steps; yields ``on_step(epoch, step, loss)``
        (``training.loop.train``), showing the loss with ``loss_format``."""
        ...

    def note(self, text: str) -> None:
        """One line of news (counts, a DAgger round's scores)."""
        ...


class QuietProgress:
    """A ``RunProgress`` that reports nothing (library use and tests)."""

    @contextmanager
    def houses(self, label: str, total: int) -> Iterator[Callable[[int, int], None]]:
        yield lambda done, total: None

    @contextmanager
    def steps(
        self, label: str, steps_per_epoch: int, epochs: int, loss_format: str
    ) -> Iterator[Callable[[int, int, float], None]]:
        yield lambda epoch, step, loss: None

    def note(self, text: str) -> None:
        return None


__all__ = ["Checkpoints", "QuietProgress", "RunOptions", "RunPaths", "RunProgress"]
