"""A resumable sweep of evaluations that rewrites its results page after every run.

Every ``dreamwalker experiments`` command is the same loop: plan its runs, write the page
from the runs already finished, then run each one not finished yet and rewrite the page
after it, so a killed command resumes where it stopped and the page always shows what is
done. ``run_sweep`` is that loop; the commands give it their runs, how to tell a finished
one and how to write their page. A finished folder is checked to be its request's run
(``session.check_finished_run``) before its numbers are used, so a folder made with another
setting or other weights is refused, never shown.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from ..execution import ExecutionConfig
from .session import EvalRequest, check_finished_run, evaluate


@dataclass(frozen=True)
class SweepRun:
    """One run of a sweep: its ``key`` (the folder name under the sweep's runs folder) and
    the ``request`` that makes it."""

    key: str
    request: EvalRequest


class FinishedRuns:
    """Which runs of a sweep are finished, each checked once to be its request's run.

    ``is_done(run)`` says whether the run's folder holds all its episodes (the command's own
    test, e.g. its summary's count)."""

    def __init__(self, is_done: Callable[[SweepRun], bool]):
        self._is_done = is_done
        self._checked: set[str] = set()

    def __call__(self, run: SweepRun) -> bool:
        if not self._is_done(run):
            return False
        if run.key not in self._checked:
            check_finished_run(run.request)
            self._checked.add(run.key)
        return True


def run_sweep(
    runs: Sequence[SweepRun],
    execution: ExecutionConfig,
    finished: Callable[[SweepRun], bool],
    rewrite: Callable[[], str],
    say: Callable[[str], None] = print,
) -> str:
    """Write the page (``rewrite``), then run every run ``finished`` does not count as done,
    rewriting the page after each; return the last page. ``say`` reports each run started."""
    markdown = rewrite()
    for number, run in enumerate(runs, 1):
        if finished(run):
            continue
        say(f"run {number}/{len(runs)}: {run.key}")
        evaluate(run.request, execution)
        markdown = rewrite()
    return markdown


__all__ = ["FinishedRuns", "SweepRun", "run_sweep"]
