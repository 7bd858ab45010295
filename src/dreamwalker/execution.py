"""Where and how work runs: one typed setting shared by evaluation, generation and training.

``ExecutionConfig`` says how many workers, on which backend (``local`` processes or ``ray``
actors), on which cluster and with how many torch threads each. It changes how fast a run
goes, never what it computes, so it is not part of a results folder's identity
(``evaluation.run_identity``). This module imports nothing heavy: it is configuration only.
"""

from __future__ import annotations

from dataclasses import dataclass

BACKENDS = ("local", "ray")
"""Where jobs can run: ``local`` (this process or a local process pool) or ``ray``."""


@dataclass(frozen=True)
class ExecutionConfig:
    """workers: worker processes (1 runs everything in this process; with ``ray``, Ray
    workers of one CPU each). backend: ``local`` or ``ray``. address: the Ray cluster (e.g.
    ``HEAD:6379``; ``None``: a local Ray instance; only with ``ray``). threads: torch threads
    per worker (1 gives the same numbers whatever ``workers`` is, and no oversubscription).
    progress: show a progress bar (plain lines when the output is not a terminal)."""

    workers: int = 1
    backend: str = "local"
    address: str | None = None
    threads: int = 1
    progress: bool = True

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise ValueError(f"--workers must be at least 1, got {self.workers}")
        if self.threads < 1:
            raise ValueError(f"threads must be at least 1, got {self.threads}")
        if self.backend not in BACKENDS:
            raise ValueError(f"backend must be one of {', '.join(BACKENDS)}; got {self.backend!r}")
        if self.address is not None and self.backend != "ray":
            raise ValueError(f"address {self.address!r} is only used with backend 'ray'")


__all__ = ["BACKENDS", "ExecutionConfig"]
