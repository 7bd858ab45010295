"""``dreamwalker experiments semantics``: what the renderer's ground-truth semantics are worth.

The adapter: the runs, the sweep and the page are ``experiments.semantics``; the command runs
it reporting on the terminal. ``AGENTS`` (the default of ``--agents``) is re-exported for the
command line.
"""

from __future__ import annotations

from functools import partial

from rich.console import Console

from ..experiments import semantics
from ..experiments.semantics import AGENTS
from .progress import RichProgress

run_semantics_experiment = partial(
    semantics.run_semantics_experiment, progress=RichProgress(Console())
)
"""``experiments.semantics.run_semantics_experiment`` (the same keyword arguments), reporting on the
terminal."""

__all__ = ["AGENTS", "run_semantics_experiment"]
