"""``dreamwalker experiments grounding``: which ``F_d`` knows where the instruction ends.

The adapter: the rows, the sweep and the page are ``experiments.grounding``; the command runs it
reporting on the terminal.
"""

from __future__ import annotations

from functools import partial

from rich.console import Console

from ..experiments import grounding
from .progress import RichProgress

run_grounding_experiment = partial(
    grounding.run_grounding_experiment, progress=RichProgress(Console())
)
"""``experiments.grounding.run_grounding_experiment`` (the same keyword arguments), reporting
on the terminal."""

__all__ = ["run_grounding_experiment"]
