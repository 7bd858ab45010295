"""``dreamwalker diagnose RUN --data DIR``: where a run's failed episodes end, against the
house's rooms and the reference path, and what ``F_d`` read at the stop, as a page and JSON
(``evaluation.failure_diagnosis``, ``experiments.diagnosis_page``). Scorer-side: it reads the
goals, ground truth and house layouts after the run."""

from __future__ import annotations

import json
import shlex
import sys
from pathlib import Path

import numpy as np

from ..data.digest import recorded_digest
from ..errors import DreamwalkerError
from ..evaluation.failure_diagnosis import classify_failure, failure_json, summarise_failures
from ..evaluation.results_file import CONFIG_JSON, load_results
from ..evaluation.session import benchmark_config, split_episodes, split_ground_truth
from ..experiments.diagnosis_page import diagnosis_markdown
from ..paths import atomic_write_bytes, ensure_output_dirs
from ..world.house import build_house
from ..world.scene import house_seed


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
    episodes = {str(e.episode_id): e for e in split_episodes(data, split)}
    truth = split_ground_truth(data, split) or {}
    house = benchmark_config(data, preset).world.house
    layouts: dict[str, object] = {}
    failures = []
    for number, record in enumerate(records, start=1):
        key = str(record["episode_id"])
        episode = episodes.get(key)
        if episode is None or episode.goal_position is None:
            raise DiagnosisError(
                f"{run}: record {number} (episode {key}): field 'episode_id' names no episode "
                f"with a goal in {data}'s {split} split"
            )
        scene = str(record["scene_id"])
        if scene not in layouts:
            seed = house_seed(scene)
            layouts[scene] = None if seed is None else build_house(seed, house)
        goal = np.asarray(episode.goal_position, dtype=np.float64)[[0, 2]]
        walk = truth[key].locations if key in truth else episode.reference_path
        path = np.asarray(walk if walk else [episode.goal_position], dtype=np.float64)[:, [0, 2]]
        failure = classify_failure(record, layouts[scene], goal, path)
        if failure is not None:
            failures.append(failure)
    summary = summarise_failures(failures, len(records))
    with_metrics = [r for r in records if r.get("metrics")]
    summary["never_within_m"] = (
        sum(1 for r in with_metrics if float(r["metrics"]["osr"]) < 0.5) / len(with_metrics)
        if with_metrics
        else None
    )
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
