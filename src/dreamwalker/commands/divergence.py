"""``dreamwalker divergence RUN_A RUN_B``: where two agents part, as a page and JSON
(``evaluation.divergence``, ``experiments.divergence_page``)."""

from __future__ import annotations

import json
import shlex
import sys
from pathlib import Path

from ..evaluation.divergence import parting_json, partings, summarise
from ..evaluation.results_file import load_results
from ..experiments.divergence_page import divergence_markdown
from ..paths import atomic_write_bytes, ensure_output_dirs


def run_divergence(*, run_a: Path, run_b: Path, out: Path) -> str:
    """Write the page ``out`` and its JSON beside it; return a one-line summary."""
    ensure_output_dirs(out.parent)
    records_a, records_b = load_results(run_a), load_results(run_b)
    found = partings(records_a, records_b)
    summary = summarise(found)
    command = "dreamwalker divergence " + " ".join(shlex.quote(a) for a in sys.argv[2:])
    page = divergence_markdown(found, summary, run_a, run_b, len(records_a), command)
    atomic_write_bytes(out, page.encode("utf-8"))
    stored = {
        "run_a": str(run_a),
        "run_b": str(run_b),
        "episodes": len(records_a),
        "summary": summary,
        "partings": parting_json(found),
    }
    atomic_write_bytes(
        out.with_suffix(".json"), (json.dumps(stored, indent=1) + "\n").encode("utf-8")
    )
    return (
        f"{len(found)} of {len(records_a)} episodes solved by one run only: "
        f"{summary['A']['episodes']} by {run_a.name}, {summary['B']['episodes']} by {run_b.name}"
    )


__all__ = ["run_divergence"]
