"""``dreamwalker experiments semantics``: what the renderer's ground-truth semantics are worth.

The adapter: the runs, the sweep and the page are ``experiments.semantics``; this prints what
runs and what was written. ``AGENTS`` (the default of ``--agents``) is re-exported for the
command line.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from rich.console import Console

from ..experiments import semantics
from ..experiments.semantics import AGENTS


def run_semantics_experiment(
    *,
    data: Path,
    preset: str,
    runs: Path,
    out: Path,
    workers: int,
    agents: Sequence[str] = AGENTS,
    assignments: Sequence[str] = (),
) -> str:
    """``experiments.semantics.run_semantics_experiment``, saying each run started and what
    was written; return the markdown."""
    console = Console()
    markdown = semantics.run_semantics_experiment(
        data=data,
        preset=preset,
        runs=runs,
        out=out,
        workers=workers,
        agents=agents,
        assignments=assignments,
        say=console.print,
    )
    console.print(f"wrote {out} and {out.with_suffix('.json')}")
    return markdown


__all__ = ["AGENTS", "run_semantics_experiment"]
