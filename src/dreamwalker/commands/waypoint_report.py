"""``dreamwalker experiments waypoints``: score a waypoint checkpoint on the val_unseen houses
against the graph's true neighbours, beside the depth baseline, and draw what it predicts.

The adapter: the scoring, the pictures and the page are ``experiments.waypoint_page``; the
command runs it with progress bars on the terminal.
"""

from __future__ import annotations

from functools import partial

from rich.console import Console

from ..experiments import waypoint_page
from .progress import RichProgress

run_waypoint_report = partial(waypoint_page.run_waypoint_report, progress=RichProgress(Console()))
"""``experiments.waypoint_page.run_waypoint_report`` (the same keyword arguments), reporting on the
terminal."""

__all__ = ["run_waypoint_report"]
