"""``dreamwalker diagnose RUN --data DIR``: where a run's failed episodes end, against the
house's rooms and the reference path, and what ``F_d`` read at the stop, as a page and JSON
(``evaluation.failure_diagnosis``, ``experiments.diagnosis_page``). Scorer-side: it reads the
goals, ground truth and house layouts after the run."""

from __future__ import annotations

import json
import shlex
import sys
from pathlib import Path

from ..data.digest import recorded_digest
from ..errors import DreamwalkerError
from ..evaluation.failure_diagnosis import (
    FailureClassifier,
    failure_json,
    never_within_share,
    summarise_failures,
)
from ..evaluation.results_file import CONFIG_JSON, load_results
from ..experiments.diagnosis_page import diagnosis_markdown
from ..paths import atomic_write_bytes, ensure_output_dirs


class DiagnosisError(DreamwalkerError):
    """A run cannot be diagnosed against this benchmark (the message names the file)."""


def _run_config(run: Path) -> dict:
    path = run / CONFIG_JSON
    if not path.is_file():
        raise DiagnosisError(f"{path}: no such file (is {run} a `dreamwalker eval` folder?)")
    return json.loads(path.read_text(encoding="utf-8"))


def run_diagnose(*, run: Path, data: Path, out: Path, preset: str = "cpu") -> str:
    """Write the page ``out`` and its JSON beside it; return a one-line summary."""
    config = _run_config(run)
    split, agent = str(config["split"]), str(config["agent"])
    ran_on = (config.get("identity") or {}).get("benchmark")
    here = recorded_digest(data)
    if ran_on is not None and here is not None and ran_on != here:
        raise DiagnosisError(
            f"{run / CONFIG_JSON}: field 'identity.benchmark' is {ran_on[:12]}, but {data} is "
            f"benchmark {here[:12]}"
        )
    records = load_results(run)
    try:
        failures = FailureClassifier(data, split, preset).failures(records)
    except ValueError as error:
        raise DiagnosisError(f"{run}: {error}") from None
    summary = summarise_failures(failures, len(records))
    summary["never_within_m"] = never_within_share(records)
    command = "dreamwalker diagnose " + " ".join(shlex.quote(a) for a in sys.argv[2:])
    ensure_output_dirs(out.parent)
    page = diagnosis_markdown(summary, str(run), agent, split, ran_on, command)
    atomic_write_bytes(out, page.encode("utf-8"))
    stored = {
        "run": str(run),
        "agent": agent,
        "split": split,
        "benchmark": ran_on,
        "summary": summary,
        "failures": failure_json(failures),
    }
    atomic_write_bytes(
        out.with_suffix(".json"), (json.dumps(stored, indent=1) + "\n").encode("utf-8")
    )
    top = max(summary["classes"].items(), key=lambda kv: kv[1]["episodes"])
    return (
        f"{len(failures)} of {len(records)} episodes failed; the most common class: {top[0]} "
        f"({top[1]['episodes']})"
    )


__all__ = ["DiagnosisError", "run_diagnose"]
