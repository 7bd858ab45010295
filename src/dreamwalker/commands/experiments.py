"""``dreamwalker experiments baselines``: the baseline agents on every split, resumable.

The adapter: the runs, the page and ``baselines.json`` are ``experiments.baselines``; the
command runs it naming each run on the terminal.
"""

from __future__ import annotations

from functools import partial

from rich.console import Console

from ..experiments import baselines
from .progress import RichProgress

run_baselines = partial(baselines.run_baselines, progress=RichProgress(Console()))
"""``experiments.baselines.run_baselines`` (the same keyword arguments), reporting on the
terminal."""

__all__ = ["run_baselines"]
