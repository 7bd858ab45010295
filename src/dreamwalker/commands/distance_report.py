"""``dreamwalker experiments distance``: how good ``F_d`` is, and what greedy selection with it
achieves (``docs/results/distance.md`` with a plot).

The adapter: the graphs, the runs and the page are ``experiments.distance_page``; the command
runs it with progress bars on the terminal.
"""

from __future__ import annotations

from functools import partial

from rich.console import Console

from ..experiments import distance_page
from .progress import RichProgress

run_distance_report = partial(distance_page.run_distance_report, progress=RichProgress(Console()))
"""``experiments.distance_page.run_distance_report`` (the same keyword arguments), reporting on the
terminal."""

__all__ = ["run_distance_report"]
