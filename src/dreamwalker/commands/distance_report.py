"""``dreamwalker experiments distance``: how good ``F_d`` is, and what greedy selection with it
achieves (``docs/results/distance.md`` with a plot).

The adapter: the graphs, the runs and the page are ``experiments.distance_page``; this shows
the progress on the terminal.
"""

from __future__ import annotations

from pathlib import Path

from rich.console import Console

from ..experiments import distance_page
from .progress import RichProgress


def run_distance_report(
    *,
    data: Path,
    preset: str,
    distance: Path | None,
    out: Path,
    images: Path,
    runs: Path,
    workers: int,
) -> str:
    """``experiments.distance_page.run_distance_report`` with progress bars; return the
    markdown."""
    return distance_page.run_distance_report(
        data=data,
        preset=preset,
        distance=distance,
        out=out,
        images=images,
        runs=runs,
        workers=workers,
        progress=RichProgress(Console()),
    )


__all__ = ["run_distance_report"]
