"""``dreamwalker experiments levers``: a planner against a greedy tuned as hard as itself.

The adapter: the rows, the sweep and the page are ``experiments.levers``; the command runs it
reporting on the terminal.
"""

from __future__ import annotations

from functools import partial

from rich.console import Console

from ..experiments import levers
from .progress import RichProgress

run_levers_experiment = partial(levers.run_levers_experiment, progress=RichProgress(Console()))
"""``experiments.levers.run_levers_experiment`` (the same keyword arguments), reporting on the
terminal."""

__all__ = ["run_levers_experiment"]
