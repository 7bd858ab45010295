"""``dreamwalker experiments baselines``: the baseline agents on every split, resumable.

The adapter: the runs and the page are ``experiments.baselines``; this says which run goes.
"""

from __future__ import annotations

from pathlib import Path

from rich.console import Console

from ..experiments import baselines


def run_baselines(*, data: Path, out: Path, runs: Path, workers: int, preset: str) -> str:
    """``experiments.baselines.run_baselines``, naming each run as it goes; return the
    markdown (``baselines.json`` is written beside ``out``)."""
    console = Console()
    return baselines.run_baselines(
        data=data, out=out, runs=runs, workers=workers, preset=preset, say=console.print
    )


__all__ = ["run_baselines"]
