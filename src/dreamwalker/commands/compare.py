"""``dreamwalker compare RUN_A RUN_B``: the paired difference of two results folders.

Episodes are matched by id; the difference ``A − B`` of the metric, its 95 % house-bootstrap
interval and the verdict of the claim come from ``evaluation.paired`` (docs/protocol.md).
The result is printed and written as JSON (``compare.json`` by default).
"""

from __future__ import annotations

import json
from pathlib import Path

from ..evaluation.paired import PairedDifference, compare_runs
from ..paths import atomic_write_bytes


def run_compare(
    *, run_a: Path, run_b: Path, metric: str, claim: str, out: Path
) -> tuple[PairedDifference, str]:
    """Compare two runs, write ``out``; return the result and its one-line description."""
    result = compare_runs(run_a, run_b, metric=metric, claim=claim)
    stored = {"run_a": str(run_a), "run_b": str(run_b), **result.to_dict()}
    atomic_write_bytes(Path(out), (json.dumps(stored, indent=2) + "\n").encode("utf-8"))
    claimed = ">" if claim == "greater" else "<"
    line = (
        f"{result.describe(Path(run_a).name, Path(run_b).name)} "
        f"(claim: A {claimed} B; {result.draws} house-bootstrap draws, seed {result.seed})"
    )
    return result, line


__all__ = ["run_compare"]
