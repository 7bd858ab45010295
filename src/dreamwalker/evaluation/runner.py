"""Run an agent over episodes: resumable JSONL results, parallel workers, summary tables.

Output folder layout:

- ``episodes.jsonl``: one JSON object per finished episode, appended and flushed as it finishes
  (``episode_id, scene_id, stopped, metrics, trajectory`` (positions in metres rounded to mm),
  ``actions, seconds``, and the agent's ``agent_info`` if it has one). The parent process is
  its only writer; with several workers the lines come in completion order.
- ``config.json``: the resolved ``EvalConfig``.
- ``summary.json``: aggregate metrics over the requested episodes, their count, split, agent
  and config.
- ``summary.md``: the same as a markdown table (NE, TL, SR, OR, SPL, nDTW, SDTW, steps).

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

This module is the entry point (``run_evaluation``, ``run_from_config``) and shows progress;
one episode is driven in ``episode_run``, the folder's files are read and written in
``results_file`` and the serial and worker execution is in ``workers``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from ..data.schema import Episode, GroundTruth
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
    check_same_run,
    load_results,
)
from .workers import MakeAgent, MakeEnv, Task, _run_parallel, _run_serial


@dataclass(frozen=True)
class EvalConfig:
    """One evaluation run.

    split: name of the episode split (recorded, e.g. "val_unseen"). agent: agent name and
    agent_kwargs: its keyword arguments (recorded; the caller builds ``make_agent`` from them).
    output_dir: results folder. workers: worker processes (1 = run in this process).
    resume: keep and skip the episodes already in ``episodes.jsonl`` (False starts afresh).
    max_episodes: evaluate only the first this many episodes (``None``: all).
    benchmark: where the episodes came from (recorded, e.g. ``{"data": folder, "digest": ...,
    "preset": "cpu", "scene_dir": None, "swap_instructions": False}`` from ``dreamwalker
    eval``), so a run can be rebuilt (``commands.evaluate.load_run``).
    config: the whole resolved ``Config`` of the run as a dict (recorded; ``dreamwalker eval``
    gives it), so a results folder says every setting it was made with.
    """

    split: str = "val_unseen"
    agent: str = "random"
    agent_kwargs: dict[str, Any] = field(default_factory=dict)
    output_dir: str = "runs/eval"
    workers: int = 1
    resume: bool = True
    max_episodes: int | None = None
    benchmark: dict[str, Any] = field(default_factory=dict)
    config: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise ValueError(f"workers must be >= 1, got {self.workers}")
        if self.max_episodes is not None and self.max_episodes < 0:
            raise ValueError(f"max_episodes must be >= 0, got {self.max_episodes}")


@dataclass(frozen=True)
class EvalSummary:
    """What a run returns: aggregate ``metrics`` (``metrics.aggregate`` over the requested
    episodes that have a goal), their ``count``, the ``split`` and ``agent``, the
    ``output_dir``, episodes run now vs. found done (``resumed``) and wall ``seconds``."""

    split: str
    agent: str
    count: int
    metrics: dict[str, float]
    output_dir: Path
    run: int
    resumed: int
    seconds: float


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
    episodes: Sequence[Episode],
    make_env: MakeEnv,
    make_agent: MakeAgent,
    output_dir: str | Path,
    *,
    workers: int = 1,
    resume: bool = True,
    progress: bool = True,
    max_episodes: int | None = None,
    split: str = "unknown",
    agent: str = "agent",
    agent_kwargs: Mapping[str, Any] | None = None,
    benchmark: Mapping[str, Any] | None = None,
    ground_truth: Mapping[str, GroundTruth] | None = None,
    resolved_config: Mapping[str, Any] | None = None,
    backend: str = "local",
    address: str | None = None,
) -> EvalSummary:
    """Evaluate an agent on ``episodes`` and write the results folder (see the module doc).

    Args:
        episodes: the split's episodes (ids unique); with ``max_episodes`` only the first ones.
        make_env: builds an environment (once per worker); picklable when ``workers > 1``.
        make_agent: builds the agent for an environment (once per worker); picklable likewise.
        output_dir: results folder, created if needed.
        workers: worker processes; 1 runs everything in this process.
        resume: keep the episodes already in ``episodes.jsonl`` and run only the others.
        progress: show a rich progress bar.
        split, agent, agent_kwargs, benchmark: recorded in ``config.json`` and the summaries.
        ground_truth: ``{str(episode_id): GroundTruth}``; its dense ``locations`` are then the
            nDTW reference (as VLN-CE), else the episode's ``reference_path`` is.
        resolved_config: the run's whole ``Config`` as a dict, recorded in ``config.json``.
        backend: ``local`` (this process or a local process pool) or ``ray`` (``workers`` Ray
            workers; see ``ray_backend``).
        address: the Ray cluster to run on (``ray`` only; ``None``: a local Ray instance).
    """
    check_backend(backend, address)
    config = EvalConfig(
        split=split,
        agent=agent,
        agent_kwargs=dict(agent_kwargs or {}),
        output_dir=str(output_dir),
        workers=workers,
        resume=resume,
        max_episodes=max_episodes,
        benchmark=dict(benchmark or {}),
        config=dict(resolved_config or {}),
    )
    wanted = list(episodes if max_episodes is None else episodes[:max_episodes])
    _check_unique(wanted)
    folder = Path(output_dir)
    _make_output_dir(folder)
    if resume:
        check_same_run(folder, split=split, agent=agent, agent_kwargs=config.agent_kwargs)
    _write_json(folder / CONFIG_JSON, asdict(config))
    records = _prepare_results_file(folder / EPISODES_FILE, resume)
    wanted_ids = {str(e.episode_id) for e in wanted}
    kept = [r for r in records if str(r["episode_id"]) in wanted_ids]
    tasks = _pending_tasks(wanted, {str(r["episode_id"]) for r in records}, ground_truth)
    start = time.perf_counter()
    source = _source(tasks, make_env, make_agent, workers, backend, address)
    records += _execute(source, len(tasks), folder, progress, len(wanted), kept)
    metrics = _summarise(records, wanted)
    _write_summary(folder, config, metrics)
    return EvalSummary(
        split=split,
        agent=agent,
        count=int(metrics["count"]),
        metrics=metrics,
        output_dir=folder,
        run=len(tasks),
        resumed=len(kept),
        seconds=time.perf_counter() - start,
    )


def _source(
    tasks: Sequence[Task],
    make_env: MakeEnv,
    make_agent: MakeAgent,
    workers: int,
    backend: str,
    address: str | None,
) -> Iterator[dict[str, Any]]:
    """The records of ``tasks`` as they finish: serial, a local process pool or Ray workers.
    Nothing starts before the first record is asked for."""
    if backend == "ray":
        from .ray_workers import run_episode_tasks

        return run_episode_tasks(tasks, make_env, make_agent, workers, address)
    if workers == 1:
        return _run_serial(tasks, make_env, make_agent)
    return _run_parallel(tasks, make_env, make_agent, workers)


def _execute(
    source: Iterator[dict[str, Any]],
    count: int,
    folder: Path,
    progress: bool,
    total: int,
    previous: Sequence[Mapping[str, Any]],
) -> list[dict[str, Any]]:
    """Take the ``count`` records of ``source``, appending each to the JSONL as it arrives;
    return the new ones."""
    if not count:
        return []
    tally = _Tally(previous)
    writer = _JsonlWriter(folder / EPISODES_FILE)
    new: list[dict[str, Any]] = []
    start = time.perf_counter()
    # One torch thread, as in every worker: the same numbers whatever ``workers`` is, and no
    # oversubscription when other work shares the cores (two threads on a shared core ran a
    # Dreamwalker decision about five times slower here).
    try:
        with torch_threads(1), _progress_bar(progress) as bar:
            job = bar.add_task("eval", total=total, completed=total - count, sr="–", rate="–")
            for record in source:
                writer.write(record)
                new.append(record)
                tally.add(record)
                bar.update(
                    job,
                    advance=1,
                    sr=f"{100.0 * tally.success_rate:.1f}%",
                    rate=_format_rate(len(new), time.perf_counter() - start),
                )
    finally:
        writer.close()
        if hasattr(source, "close"):
            source.close()
    return new


def run_from_config(
    config: EvalConfig,
    episodes: Sequence[Episode],
    make_env: MakeEnv,
    make_agent: MakeAgent,
    *,
    progress: bool = True,
    ground_truth: Mapping[str, GroundTruth] | None = None,
    resolved_config: Mapping[str, Any] | None = None,
) -> EvalSummary:
    """``run_evaluation`` with the settings of ``config``."""
    return run_evaluation(
        episodes,
        make_env,
        make_agent,
        config.output_dir,
        workers=config.workers,
        resume=config.resume,
        progress=progress,
        max_episodes=config.max_episodes,
        split=config.split,
        agent=config.agent,
        agent_kwargs=config.agent_kwargs,
        benchmark=config.benchmark,
        ground_truth=ground_truth,
    )


__all__ = [
    "EvalConfig",
    "EvalSummary",
    "EvaluationError",
    "load_results",
    "run_episode",
    "run_evaluation",
    "run_from_config",
]
