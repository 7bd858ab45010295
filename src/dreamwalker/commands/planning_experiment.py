"""``dreamwalker experiments planning``: what each lever of planning buys, one added at a time.

The adapter: the rows are ``experiments.planning_plan``, the sweep and the page
``experiments.planning``; this bundles the command's ``F_d`` options and runs it reporting on
the terminal. ``DistanceLever`` (what ``--lever`` parses into) is re-exported for the command
line.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from rich.console import Console

from ..experiments import planning
from ..experiments.planning_plan import DistanceLever, PlanningDistances
from .progress import RichProgress


def run_planning_experiment(
    *,
    data: Path,
    preset: str,
    runs: Path,
    out: Path,
    distance_run: Path,
    regression: Path,
    rounds: int,
    workers: int,
    only: Sequence[str] = (),
    levers: Sequence[DistanceLever] = (),
) -> str:
    """``experiments.planning.run_planning_experiment`` with the ``F_d`` of ``distance_run``'s
    ``rounds`` DAgger rounds, ``regression`` and ``levers``, reporting on the terminal; return
    the markdown."""
    distances = PlanningDistances(distance_run, regression, rounds, tuple(levers))
    return planning.run_planning_experiment(
        data=data,
        preset=preset,
        runs=runs,
        out=out,
        distances=distances,
        workers=workers,
        only=only,
        progress=RichProgress(Console()),
    )


__all__ = ["DistanceLever", "run_planning_experiment"]
