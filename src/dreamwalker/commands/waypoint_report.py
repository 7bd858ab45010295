"""``dreamwalker experiments waypoints``: score a waypoint checkpoint on the val_unseen houses
against the graph's true neighbours, beside the depth baseline, and draw what it predicts.

The adapter: the scoring, the pictures and the page are ``experiments.waypoint_page``; this
shows the progress, the scores and what was written.
"""

from __future__ import annotations

from pathlib import Path

from rich.console import Console

from ..experiments import waypoint_page
from .progress import RichProgress


def run_waypoint_report(
    *, preset: str, weights: Path | None, out: Path, images: Path, workers: int
) -> dict:
    """``experiments.waypoint_page.run_waypoint_report`` on the terminal; return the
    metrics."""
    return waypoint_page.run_waypoint_report(
        preset=preset,
        weights=weights,
        out=out,
        images=images,
        workers=workers,
        progress=RichProgress(Console()),
    )


__all__ = ["run_waypoint_report"]
