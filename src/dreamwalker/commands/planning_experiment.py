"""``dreamwalker experiments planning``: what each lever of planning buys, one added at a time.

The adapter: the rows are ``experiments.planning_plan``, the sweep and the page
``experiments.planning``; the command runs it reporting on the terminal. ``DistanceLever``
(what ``--lever`` parses into) is re-exported for the command line.
"""

from __future__ import annotations

from functools import partial

from rich.console import Console

from ..experiments import planning
from ..experiments.planning_plan import DistanceLever
from .progress import RichProgress

run_planning_experiment = partial(
    planning.run_planning_experiment, progress=RichProgress(Console())
)
"""``experiments.planning.run_planning_experiment`` (the same keyword arguments), reporting on the
terminal."""

__all__ = ["DistanceLever", "run_planning_experiment"]
