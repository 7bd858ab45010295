"""``dreamwalker experiments paper``: the paper's Tables 1-4 and Fig. 3 on our benchmark.

The adapter: the plan, the sweep and the page are ``experiments.paper`` (and its
``paper_plan``, ``paper_tables``, ``paper_findings``, ``paper_plots``); the command runs it
reporting on the terminal.
"""

from __future__ import annotations

from functools import partial

from rich.console import Console

from ..experiments import paper
from .progress import RichProgress

run_paper_experiments = partial(paper.run_paper_experiments, progress=RichProgress(Console()))
"""``experiments.paper.run_paper_experiments`` (the same keyword arguments), reporting on the
terminal."""

__all__ = ["run_paper_experiments"]
