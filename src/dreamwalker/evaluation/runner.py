"""Run an agent over episodes: resumable JSONL results, parallel workers, summary tables.

Output folder layout:

- ``episodes.jsonl``: one JSON object per finished episode, appended and flushed as it finishes
  (``episode_id, scene_id, stopped, metrics, trajectory`` (positions in metres rounded to mm),
  ``actions, seconds``, and the agent's ``agent_info`` if it has one). The parent process is
  its only writer; with several workers the lines come in completion order.
  Every record carries the folder's ``run_id``.
- ``config.json``: the split, agent, ``run_id``, the run's identity (``run_identity``), where
  the episodes came from and the whole resolved config (``results_file.recorded_config``).
- ``summary.json``: aggregate metrics over the requested episodes, their count, split, agent,
  identity and the digest of their actions (``results_file.actions_digest``).
- ``summary.md``: the same as a markdown table (NE, TL, SR, OR, SPL, nDTW, SDTW, steps).

A folder holding another run (any field of its identity differs) is refused before an episode
runs, and so is one with records of another run.

A killed run resumes where it stopped: the lines already in ``episodes.jsonl`` are kept, a last
line without its newline (a process killed mid-write) is cut off, and only the episodes not yet
there are run, so none is lost or repeated. Agents and environments are deterministic per
episode, so resumed, parallel and serial runs give the same lines (``seconds`` and the
timings in ``agent_info`` aside).

Workers are ``multiprocessing`` processes started with "spawn": ``make_env`` and ``make_agent``
must be picklable (top-level functions or ``functools.partial`` of them). Each worker builds its
environment and agent once and reuses them for all its episodes. With ``backend="ray"`` the
workers are Ray actors on a cluster (``address``) or a local Ray instance (``ray_backend``);
the parent still writes every line, so resuming works the same.

This module is the entry point (``run_evaluation``, ``run_from_config``; a benchmark split is
evaluated through ``session.evaluate``) and shows progress;
one episode is driven in ``episode_run``, the folder's files are read and written in
``results_file`` and the serial and worker execution is in ``workers``.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ..data.schema import Episode, GroundTruth
from ..execution import ExecutionConfig
from ..metrics import EpisodeMetrics, aggregate
from ..parallel import torch_threads
from ..ray_backend import check_backend
from .episode_run import reference_path, run_episode
from .errors import EvaluationError
from .results_file import (
    CONFIG_JSON,
    EPISODES_FILE,
    _JsonlWriter,
    _make_output_dir,
    _prepare_results_file,
    _write_json,
    _write_summary,
    actions_digest,
    load_results,
    recorded_config,
    resumed_run_id,
)
from .run_config import EvalConfig, EvalSummary
from .workers import MakeAgent, MakeEnv, Task, _run_parallel, _run_serial

PLAIN_PROGRESS_S = 30.0
"""Seconds between plain progress lines when the output is not a terminal."""


# --- progress -------------------------------------------------------------------------------


class _Tally:
    """Running success count for the progress bar."""

    def __init__(self, records: Sequence[Mapping[str, Any]]):
        self.done = 0
        self.successes = 0.0
        for record in records:
            self.add(record)

    def add(self, record: Mapping[str, Any]) -> None:
        self.done += 1
        metrics = record.get("metrics")
        self.successes += float(metrics["sr"]) if metrics else 0.0

    @property
    def success_rate(self) -> float:
        return self.successes / self.done if self.done else math.nan


def _progress_bar(enabled: bool):
    """A rich progress bar showing done/total, SR so far and episodes per second."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("SR {task.fields[sr]}"),
        TextColumn("{task.fields[rate]} ep/s"),
        TimeElapsedColumn(),
        disable=not enabled,
    )


def _format_rate(episodes: int, seconds: float) -> str:
    return f"{episodes / seconds:.2f}" if seconds > 0 else "–"


# --- summary --------------------------------------------------------------------------------


def _summarise(records: Sequence[Mapping[str, Any]], wanted: Sequence[Episode]) -> dict[str, float]:
    """``aggregate`` over the records of the ``wanted`` episodes that have metrics."""
    ids = {str(e.episode_id) for e in wanted}
    metrics = [
        EpisodeMetrics.from_dict(r["metrics"])
        for r in records
        if str(r["episode_id"]) in ids and r.get("metrics")
    ]
    return aggregate(metrics)


# --- entry points ---------------------------------------------------------------------------


def _pending_tasks(
    episodes: Sequence[Episode],
    done: set[str],
    ground_truth: Mapping[str, GroundTruth] | None,
) -> list[Task]:
    return [(e, reference_path(e, ground_truth)) for e in episodes if str(e.episode_id) not in done]


def _check_unique(episodes: Sequence[Episode]) -> None:
    ids = [str(e.episode_id) for e in episodes]
    if len(set(ids)) != len(ids):
        raise ValueError("episode ids must be unique: results are matched to episodes by id")


def run_evaluation(
    config: EvalConfig,
    execution: ExecutionConfig,
    episodes: Sequence[Episode],
    make_env: MakeEnv,
    make_agent: MakeAgent,
    ground_truth: Mapping[str, GroundTruth] | None = None,
) -> EvalSummary:
    """Evaluate an agent on ``episodes`` and write the results folder (see the module doc).

    Args:
        config: what the run is (its identity) and where its folder is.
        execution: workers, backend, threads and progress display.
        episodes: the selected episodes of the split (ids unique), in the order to run them.
        make_env: builds an environment (once per worker); picklable when ``workers > 1``.
        make_agent: builds the agent for an environment (once per worker); picklable likewise.
        ground_truth: ``{str(episode_id): GroundTruth}``; its dense ``locations`` are then the
            nDTW reference (as VLN-CE), else the episode's ``reference_path`` is.

    Raises ``EvaluationError`` naming the field when the folder holds another run's results
    (or records that do not belong to its ``config.json``), before any episode runs.
    """
    if execution.backend == "ray":
        check_backend(execution.backend, execution.address)
    wanted = list(episodes)
    _check_unique(wanted)
    folder = Path(config.output_dir)
    _make_output_dir(folder)
    run_id = resumed_run_id(folder, config.identity) if config.resume else None
    run_id = run_id or config.identity.run_id
    records = _prepare_results_file(folder / EPISODES_FILE, config.resume, run_id)
    _write_json(folder / CONFIG_JSON, recorded_config(config, run_id))
    wanted_ids = {str(e.episode_id) for e in wanted}
    kept = [r for r in records if str(r["episode_id"]) in wanted_ids]
    tasks = _pending_tasks(wanted, {str(r["episode_id"]) for r in records}, ground_truth)
    start = time.perf_counter()
    source = _source(tasks, make_env, make_agent, execution)
    records += _execute(source, folder, run_id, execution, (len(tasks), len(wanted), kept))
    metrics = _summarise(records, wanted)
    _write_summary(
        folder,
        config,
        metrics,
        actions_digest(r for r in records if str(r["episode_id"]) in wanted_ids),
    )
    return EvalSummary(
        split=config.split,
        agent=config.agent,
        count=int(metrics["count"]),
        metrics=metrics,
        output_dir=folder,
        run=len(tasks),
        resumed=len(kept),
        seconds=time.perf_counter() - start,
    )


def _source(
    tasks: Sequence[Task], make_env: MakeEnv, make_agent: MakeAgent, execution: ExecutionConfig
) -> Iterator[dict[str, Any]]:
    """The records of ``tasks`` as they finish: serial, a local process pool or Ray workers.
    Nothing starts before the first record is asked for."""
    if execution.backend == "ray":
        from .ray_workers import run_episode_tasks

        return run_episode_tasks(tasks, make_env, make_agent, execution.workers, execution.address)
    if execution.workers == 1:
        return _run_serial(tasks, make_env, make_agent)
    return _run_parallel(tasks, make_env, make_agent, execution.workers, execution.threads)


def _execute(
    source: Iterator[dict[str, Any]],
    folder: Path,
    run_id: str,
    execution: ExecutionConfig,
    counts: tuple[int, int, Sequence[Mapping[str, Any]]],
) -> list[dict[str, Any]]:
    """Take the records of ``source`` (``counts``: how many, the run's total, the records kept
    from before), stamping each with ``run_id`` and appending it to the JSONL as it arrives;
    return the new ones."""
    count, total, previous = counts
    if not count:
        return []
    tally = _Tally(previous)
    writer = _JsonlWriter(folder / EPISODES_FILE)
    new: list[dict[str, Any]] = []
    start = time.perf_counter()
    # One torch thread by default, as in every worker: the same numbers whatever ``workers``
    # is, and no oversubscription when other work shares the cores (two threads on a shared
    # core ran a Dreamwalker decision about five times slower here).
    try:
        with torch_threads(execution.threads), _progress(execution.progress, total) as show:
            show(total - count, tally, new, start)
            for record in source:
                record = {**record, "run_id": run_id}
                writer.write(record)
                new.append(record)
                tally.add(record)
                show(total - count + len(new), tally, new, start)
    finally:
        writer.close()
        if hasattr(source, "close"):
            source.close()
    return new


@contextmanager
def _progress(enabled: bool, total: int):
    """Yield ``show(done, tally, new, start)``: a rich bar when the output is a terminal, else
    a plain line on stderr at the start, every ``PLAIN_PROGRESS_S`` seconds and at the end
    (for log files)."""
    if not enabled:
        yield lambda *args: None
        return
    if sys.stdout.isatty():
        with _progress_bar(True) as bar:
            job = bar.add_task("eval", total=total, completed=0, sr="–", rate="–")

            def update(done, tally, new, start):
                rate = _format_rate(len(new), time.perf_counter() - start)
                sr = f"{100.0 * tally.success_rate:.1f}%" if tally.done else "–"
                bar.update(job, completed=done, sr=sr, rate=rate)

            yield update
        return
    last = [-math.inf]

    def line(done, tally, new, start):
        now = time.perf_counter()
        if done < total and now - last[0] < PLAIN_PROGRESS_S:
            return
        last[0] = now
        sr = f"{100.0 * tally.success_rate:.1f}%" if tally.done else "-"
        rate = _format_rate(len(new), now - start)
        print(f"eval {done}/{total} episodes, SR {sr}, {rate} ep/s", file=sys.stderr, flush=True)

    yield line


def run_from_config(
    config: EvalConfig,
    episodes: Sequence[Episode],
    make_env: MakeEnv,
    make_agent: MakeAgent,
    ground_truth: Mapping[str, GroundTruth] | None = None,
) -> EvalSummary:
    """``run_evaluation`` in this process, without a progress bar."""
    return run_evaluation(
        config, ExecutionConfig(progress=False), episodes, make_env, make_agent, ground_truth
    )


__all__ = [
    "EvalConfig",
    "EvalSummary",
    "EvaluationError",
    "ExecutionConfig",
    "actions_digest",
    "load_results",
    "run_episode",
    "run_evaluation",
    "run_from_config",
]
