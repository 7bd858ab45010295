"""Golden actions: rerun a finished run and say whether every decision is still the same.

A results folder's ``summary.json`` (and the results pages built from it) records the digest
of its episodes' actions (``results_file.actions_digest``). ``verify_run`` rebuilds the run
from its ``config.json`` (``session.load_run``), evaluates its episodes again, or only the
first ``count`` of them, into a fresh folder, and compares each episode's actions with the
recorded ones, so a refactor or an engine change shows at once whether any decision moved.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

from ..execution import ExecutionConfig
from .results_file import actions_digest, load_results
from .session import evaluate, load_run


@dataclass(frozen=True)
class GoldenCheck:
    """The outcome of ``verify_run``: how many ``episodes`` were recomputed, the actions digest
    of the recorded and of the recomputed ones, and the ids of the episodes whose actions
    differ (empty when all match)."""

    run_dir: Path
    episodes: int
    recorded: str
    recomputed: str
    differing: tuple[str, ...]

    @property
    def matches(self) -> bool:
        return not self.differing and self.recorded == self.recomputed

    def describe(self) -> str:
        """One line for people."""
        verdict = "the same actions" if self.matches else "DIFFERENT actions"
        text = (
            f"{self.run_dir}: {self.episodes} episodes recomputed, {verdict} (digest "
            f"{self.recomputed}, recorded {self.recorded})"
        )
        if self.differing:
            shown = ", ".join(self.differing[:10])
            more = f" and {len(self.differing) - 10} more" if len(self.differing) > 10 else ""
            text += f"; episodes that moved: {shown}{more}"
        return text


def verify_run(
    run_dir: Path, count: int | None = None, execution: ExecutionConfig | None = None
) -> GoldenCheck:
    """Rerun the run in ``run_dir`` (its first ``count`` episodes; all when None) and compare
    its actions with the recorded ones. The run must have recorded every episode compared:
    a ``ValueError`` says which are missing."""
    run_dir = Path(run_dir)
    setup = load_run(run_dir)
    recorded = {str(r["episode_id"]): r for r in load_results(run_dir)}
    wanted = [str(e.episode_id) for e in setup.episodes[:count]]
    missing = [key for key in wanted if key not in recorded]
    if missing:
        raise ValueError(
            f"{run_dir}: the run has not recorded episode(s) {', '.join(missing[:5])}; finish "
            "it (dreamwalker eval resumes it) before verifying"
        )
    with tempfile.TemporaryDirectory(prefix="dreamwalker-verify-") as scratch:
        request = setup.request(Path(scratch) / "rerun", count)
        evaluate(request, execution or ExecutionConfig(progress=False))
        rerun = {str(r["episode_id"]): r for r in load_results(request.out)}
    before = [recorded[key] for key in rerun]
    differing = tuple(
        key
        for key in sorted(rerun)
        if list(rerun[key]["actions"]) != list(recorded[key]["actions"])
    )
    return GoldenCheck(
        run_dir=run_dir,
        episodes=len(rerun),
        recorded=actions_digest(before),
        recomputed=actions_digest(rerun.values()),
        differing=differing,
    )


__all__ = ["GoldenCheck", "verify_run"]
