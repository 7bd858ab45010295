"""``dreamwalker experiments paper``: the paper's Tables 1-4 and Fig. 3 on our benchmark.

The adapter: the plan, the sweep and the page are ``experiments.paper`` (and its
``paper_plan``, ``paper_tables``, ``paper_findings``, ``paper_plots``); this prints what runs
and what was written.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from rich.console import Console

from ..experiments import paper
from ..experiments.paper_plan import PaperExperimentsConfig


def run_paper_experiments(
    *,
    data: Path,
    preset: str,
    runs: Path,
    out: Path,
    images: Path,
    workers: int,
    experiments: PaperExperimentsConfig | None = None,
    only: Sequence[str] | None = None,
    write_only: bool = False,
) -> str:
    """``experiments.paper.run_paper_experiments``, saying each run started and what was
    written; return the markdown."""
    console = Console()
    markdown = paper.run_paper_experiments(
        data=data,
        preset=preset,
        runs=runs,
        out=out,
        images=images,
        workers=workers,
        experiments=experiments,
        only=only,
        write_only=write_only,
        say=console.print,
    )
    if write_only:
        console.print(f"wrote {out} from the finished runs (ran nothing)")
    else:
        console.print(f"wrote {out}, {out.with_suffix('.json')} and the plots in {images}")
    return markdown


__all__ = ["run_paper_experiments"]
