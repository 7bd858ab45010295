"""The runs of one results page as a resumable sweep, and the page's two files.

``experiments paper``, ``planning`` and ``semantics`` are the same loop (``evaluation.sweep``):
plan the runs (``PageRun``: a key, an agent, a split, a spread episode count and a config), write
the page from the runs already finished, run the rest one by one and rewrite the page after
each. ``PageSweep`` holds that plan: it makes the sweep's requests, tells the finished runs
(every episode done, the folder checked to be its request's run) and reads their metrics
(``finished_summary``); ``write_page`` writes the markdown and its JSON.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..actions import MAX_EPISODE_ACTIONS
from ..config import Config
from ..evaluation.results_file import SUMMARY_JSON, load_results
from ..evaluation.run_identity import EpisodeSelection
from ..evaluation.session import EvalRequest
from ..evaluation.sweep import FinishedRuns, SweepRun, run_sweep
from ..execution import ExecutionConfig


def finished_summary(folder: Path, episodes: int | None, split_size: int) -> dict | None:
    """The run's aggregate metrics, if all its episodes are done (``episodes`` spread over a
    split of ``split_size``; ``None``: all of them), with the shares that ran out of actions
    (``out_of_actions``) and that stopped (``stopped``), and for a planning agent its search
    seconds (``s_per_step``) and freshly imagined panoramas (``imagined_per_step``) per
    decision; ``None`` while it is not finished."""
    path = folder / SUMMARY_JSON
    if not path.is_file():
        return None
    summary = json.loads(path.read_text(encoding="utf-8"))
    wanted = split_size if episodes is None else min(episodes, split_size)
    if summary.get("count") != wanted:
        return None
    metrics = dict(summary["metrics"])
    records = load_results(folder)
    metrics["out_of_actions"] = sum(
        len(r["actions"]) >= MAX_EPISODE_ACTIONS for r in records
    ) / max(len(records), 1)
    metrics["stopped"] = sum(bool(r["stopped"]) for r in records) / max(len(records), 1)
    infos = [r["agent_info"] for r in records if r.get("agent_info")]
    decisions = sum(i["decisions"] for i in infos)
    if decisions:
        metrics["s_per_step"] = sum(i["search_seconds"] for i in infos) / decisions
        metrics["imagined_per_step"] = sum(i["imagined"] for i in infos) / decisions
    return metrics


@dataclass(frozen=True)
class PageRun:
    """One run of a page: ``agent`` on ``episodes`` episodes spread over ``split`` (``None``:
    all of them) with ``config``; ``key`` names its results folder."""

    key: str
    agent: str
    split: str
    episodes: int | None
    config: Config
    swap_instructions: bool = False
    """Give every episode another path's instruction (the language check)."""


class PageSweep:
    """The runs of one page, each in ``runs / key``, on the benchmark ``data`` whose splits
    have ``split_sizes`` episodes (by split name)."""

    def __init__(
        self,
        data: Path,
        runs: Path,
        planned: Sequence[PageRun],
        split_sizes: Mapping[str, int],
    ):
        self.runs = Path(runs)
        self._planned = {run.key: run for run in planned}
        self._sizes = dict(split_sizes)
        self.sweep = [
            SweepRun(
                run.key,
                EvalRequest(
                    data=data,
                    split=run.split,
                    agent=run.agent,
                    out=self.runs / run.key,
                    config=run.config,
                    selection=EpisodeSelection(count=run.episodes, spread=True),
                    swap_instructions=run.swap_instructions,
                ),
            )
            for run in self._planned.values()
        ]
        # A finished folder made with another setting or other weights is refused, not reused.
        self.is_finished = FinishedRuns(lambda run: self._summary(run.key) is not None)

    def _summary(self, key: str) -> dict | None:
        run = self._planned[key]
        return finished_summary(self.runs / key, run.episodes, self._sizes[run.split])

    def finished(self) -> dict[str, dict[str, Any]]:
        """The metrics (``finished_summary``) of every finished run, by key, in plan order."""
        return {run.key: self._summary(run.key) for run in self.sweep if self.is_finished(run)}

    def run(
        self,
        rewrite: Callable[[], str],
        workers: int,
        keys: Sequence[str] | None = None,
        say: Callable[[str], None] = print,
    ) -> str:
        """``evaluation.sweep.run_sweep`` over the runs (those of ``keys`` only, when given)
        with ``workers`` processes, rewriting the page (``rewrite``) before and after each;
        return the last page. ``say`` reports each run started."""
        wanted = None if keys is None else set(keys)
        todo = [run for run in self.sweep if wanted is None or run.key in wanted]
        return run_sweep(todo, ExecutionConfig(workers=workers), self.is_finished, rewrite, say)


def write_page(out: Path, markdown: str, stored: Mapping[str, Any]) -> None:
    """Write ``markdown`` to ``out`` and ``stored`` as indented JSON beside it
    (``out.with_suffix(".json")``), making the folder."""
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(markdown, encoding="utf-8")
    out.with_suffix(".json").write_text(json.dumps(stored, indent=1) + "\n", "utf-8")


__all__ = ["PageRun", "PageSweep", "finished_summary", "write_page"]
