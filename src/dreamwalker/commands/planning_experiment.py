"""``dreamwalker experiments planning``: what each lever of planning buys, one added at a time.

The adapter: the rows are ``experiments.planning_plan``, the sweep and the page
``experiments.planning``; this prints what runs and what was written. ``DistanceLever`` (what
``--lever`` parses into) is re-exported for the command line.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from rich.console import Console

from ..experiments import planning
from ..experiments.planning_plan import DistanceLever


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
    """``experiments.planning.run_planning_experiment``, saying each run started and what was
    written; return the markdown."""
    console = Console()
    markdown = planning.run_planning_experiment(
        data=data,
        preset=preset,
        runs=runs,
        out=out,
        distance_run=distance_run,
        regression=regression,
        rounds=rounds,
        workers=workers,
        only=only,
        levers=levers,
        say=console.print,
    )
    console.print(f"wrote {out} and {out.with_suffix('.json')}")
    return markdown


__all__ = ["DistanceLever", "run_planning_experiment"]
