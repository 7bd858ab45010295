"""``dreamwalker report RUN EPISODE``: an HTML page that shows how Dreamwalker planned one
episode of an evaluation run (the paper's Fig. 6).

The page is built by ``visualization.episode_report``; this module is the command's adapter.
"""

from __future__ import annotations

from pathlib import Path

from rich.console import Console

from ..visualization.episode_report import report_trees, write_episode_report


def run_report(run: Path, episode: str, out: Path | None, progress: bool = True) -> Path:
    """Write the report of ``episode`` of the results folder ``run`` (to ``out``, default
    ``RUN/report/episode_ID.html``), print where it went and return the page's path."""
    page = write_episode_report(run, episode, out, progress=progress)
    trees = report_trees(page)
    Console().print(f"wrote {page} ({len(trees)} search trees beside it)", highlight=False)
    return page


__all__ = ["run_report"]
