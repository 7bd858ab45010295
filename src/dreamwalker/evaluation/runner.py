"""Run an agent over episodes: resumable JSONL results, parallel workers, summary tables.

Output folder layout:

- ``episodes.jsonl``: one JSON object per finished episode, appended and flushed as it finishes
  (``episode_id, scene_id, stopped, metrics, trajectory`` (positions in metres rounded to mm),
  ``actions, seconds``). The parent process is its only writer; with several workers the lines
  come in completion order.
- ``config.json``: the resolved ``EvalConfig``.
- ``summary.json``: aggregate metrics over the requested episodes, their count, split, agent
  and config.
- ``summary.md``: the same as a markdown table (NE, TL, SR, OR, SPL, nDTW, SDTW, steps).

A killed run resumes where it stopped: the lines already in ``episodes.jsonl`` are kept, a last
line without its newline (a process killed mid-write) is cut off, and only the episodes not yet
there are run, so none is lost or repeated. Agents and environments are deterministic per
episode, so resumed, parallel and serial runs give the same lines (``seconds`` aside).

Workers are ``multiprocessing`` processes started with "spawn": ``make_env`` and ``make_agent``
must be picklable (top-level functions or ``functools.partial`` of them). Each worker builds its
environment and agent once and reuses them for all its episodes.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import queue
import time
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..actions import MAX_EPISODE_ACTIONS, Action
from ..data.schema import Episode, GroundTruth
from ..errors import DreamwalkerError, OutputFolderError
from ..metrics import EpisodeMetrics, aggregate, compute_episode_metrics
from ..protocols import Agent, NavigationEnv
from .tables import results_table_markdown

EPISODES_FILE = "episodes.jsonl"
SUMMARY_JSON = "summary.json"
SUMMARY_MD = "summary.md"
CONFIG_JSON = "config.json"

MakeEnv = Callable[[], NavigationEnv]
MakeAgent = Callable[[NavigationEnv], Agent]

_POLL_S = 0.5
"""How often (seconds) the parent checks its workers and a worker its parent while waiting."""


class EvaluationError(DreamwalkerError):
    """An evaluation run could not finish: a worker died or an episode raised. The episodes
    already written stay in ``episodes.jsonl``; run again with resume to finish."""


@dataclass(frozen=True)
class EvalConfig:
    """One evaluation run.

    split: name of the episode split (recorded, e.g. "val_unseen"). agent: agent name and
    agent_kwargs: its keyword arguments (recorded; the caller builds ``make_agent`` from them).
    output_dir: results folder. workers: worker processes (1 = run in this process).
    resume: keep and skip the episodes already in ``episodes.jsonl`` (False starts afresh).
    max_episodes: evaluate only the first this many episodes (``None``: all).
    """

    split: str = "val_unseen"
    agent: str = "random"
    agent_kwargs: dict[str, Any] = field(default_factory=dict)
    output_dir: str = "runs/eval"
    workers: int = 1
    resume: bool = True
    max_episodes: int | None = None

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


# --- one episode ----------------------------------------------------------------------------


def _reference_path(
    episode: Episode, ground_truth: Mapping[str, GroundTruth] | None
) -> np.ndarray | None:
    """nDTW reference ``[R, 3]``: the ground truth's dense locations when given (as VLN-CE),
    else the episode's ``reference_path``, else ``None``."""
    if ground_truth is not None:
        gt = ground_truth.get(str(episode.episode_id))
        if gt is not None and gt.locations:
            return np.asarray(gt.locations, dtype=np.float64)
    if episode.reference_path:
        return np.asarray(episode.reference_path, dtype=np.float64)
    return None


def _drive(env: NavigationEnv, agent: Agent, episode: Episode) -> list[int]:
    """Run ``episode`` to its end; return the actions taken.

    The agent sees the episode without its goal and reference path unless it declares itself
    ``privileged`` (the oracle); the environment always gets the whole episode, for measures.
    """
    agent.reset(episode if getattr(agent, "privileged", False) else episode.public())
    observations = env.reset(episode)
    actions: list[int] = []
    while not env.episode_over:
        if len(actions) > MAX_EPISODE_ACTIONS:
            raise EvaluationError(
                f"episode {episode.episode_id}: the environment did not end the episode "
                f"after {len(actions)} actions"
            )
        action = int(agent.act(observations))
        actions.append(action)
        result = env.step(action)
        observations = result.observations
        if result.done:
            break
    return actions


def _episode_metrics(
    env: NavigationEnv,
    episode: Episode,
    positions: np.ndarray,
    actions: Sequence[int],
    reference: np.ndarray | None,
) -> EpisodeMetrics | None:
    """Metrics of a finished episode, or ``None`` on a split without goals."""
    if episode.goal_position is None:
        return None
    goal = np.asarray(episode.goal_position, dtype=np.float64)
    start_geodesic = episode.geodesic_distance
    if start_geodesic is None:
        start_geodesic = env.geodesic_distance(positions[0], goal)
    return compute_episode_metrics(
        positions,
        stopped=bool(actions) and actions[-1] == Action.STOP,
        goal=goal,
        reference_path=reference,
        start_geodesic_m=float(start_geodesic),
        geodesic_fn=env.geodesic_distance,
        steps=len(actions),
    )


def run_episode(
    env: NavigationEnv, agent: Agent, episode: Episode, reference: np.ndarray | None
) -> dict[str, Any]:
    """Run one episode and return its JSONL record (plain JSON types)."""
    start = time.perf_counter()
    actions = _drive(env, agent, episode)
    positions = np.asarray(env.trajectory(), dtype=np.float64)
    metrics = _episode_metrics(env, episode, positions, actions, reference)
    return {
        "episode_id": episode.episode_id,
        "scene_id": episode.scene_id,
        "stopped": bool(actions) and actions[-1] == Action.STOP,
        "metrics": None if metrics is None else metrics.to_dict(),
        "trajectory": np.round(positions, 3).tolist(),
        "actions": [int(a) for a in actions],
        "seconds": round(time.perf_counter() - start, 4),
    }


# --- results file ---------------------------------------------------------------------------


def _cut_truncated_tail(path: Path) -> None:
    """Cut a last line that lacks its newline (a write interrupted by a kill) off ``path``."""
    with open(path, "rb+") as handle:
        data = handle.read()
        if not data or data.endswith(b"\n"):
            return
        handle.truncate(data.rfind(b"\n") + 1)


def _read_records(path: Path) -> list[dict[str, Any]]:
    """The complete records of a JSONL file (a last line without newline is not complete)."""
    if not path.exists():
        return []
    text = path.read_bytes().decode("utf-8")
    complete = text[: text.rfind("\n") + 1] if "\n" in text else ""
    records = []
    for number, line in enumerate(complete.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError as error:
            raise EvaluationError(f"{path}, line {number}: not valid JSON ({error})") from None
    return records


def load_results(output_dir: str | Path) -> list[dict[str, Any]]:
    """The episode records of a results folder, in file order (an unfinished last line is
    skipped)."""
    return _read_records(Path(output_dir) / EPISODES_FILE)


def _prepare_results_file(path: Path, resume: bool) -> list[dict[str, Any]]:
    """Make ``path`` ready to append to; return the records kept from an earlier run."""
    if not resume or not path.exists():
        path.write_text("")
        return []
    _cut_truncated_tail(path)
    return _read_records(path)


class _JsonlWriter:
    """Appends one record per line to a file, flushing after each."""

    def __init__(self, path: Path):
        self._handle = open(path, "a", encoding="utf-8")

    def write(self, record: Mapping[str, Any]) -> None:
        self._handle.write(json.dumps(record) + "\n")
        self._handle.flush()

    def close(self) -> None:
        self._handle.close()


# --- serial and parallel execution ----------------------------------------------------------

Task = tuple[Episode, "np.ndarray | None"]


def _run_serial(tasks: Sequence[Task], make_env: MakeEnv, make_agent: MakeAgent) -> Iterator[dict]:
    """Records of ``tasks`` run in this process with one environment and agent."""
    env = make_env()
    agent = make_agent(env)
    for episode, reference in tasks:
        yield run_episode(env, agent, episode, reference)


def _worker_main(make_env: MakeEnv, make_agent: MakeAgent, tasks: Any, results: Any) -> None:
    """Worker process: build env and agent once, then run tasks until the ``None`` sentinel.

    Sends ``("ok", record)``, ``("error", message)`` per task, or ``("fatal", message)`` if the
    env or agent cannot be built. Stops by itself, before its next task, when its parent has
    died (a killed run leaves no orphan working on).
    """
    parent = multiprocessing.parent_process()
    try:
        env = make_env()
        agent = make_agent(env)
    except Exception:
        results.put(("fatal", traceback.format_exc()))
        return
    while parent is None or parent.is_alive():
        try:
            task = tasks.get(timeout=_POLL_S)
        except queue.Empty:
            continue
        if task is None:
            return
        episode, reference = task
        try:
            results.put(("ok", run_episode(env, agent, episode, reference)))
        except Exception:
            message = f"episode {episode.episode_id}:\n{traceback.format_exc()}"
            results.put(("error", message))
    results.cancel_join_thread()  # nobody will read what is left in the pipe


def _check_workers(processes: Sequence[Any]) -> None:
    """Raise if a worker ended abnormally (killed, crashed)."""
    for process in processes:
        if process.exitcode not in (None, 0):
            raise EvaluationError(
                f"worker process {process.pid} died (exit code {process.exitcode}); "
                "the finished episodes are saved: run again with resume to complete"
            )
    if all(p.exitcode is not None for p in processes):
        raise EvaluationError("all workers exited before every episode was done")


def _stop_workers(processes: Sequence[Any]) -> None:
    """Terminate any worker still running and wait for all of them."""
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(timeout=5.0)


def _run_parallel(
    tasks: Sequence[Task], make_env: MakeEnv, make_agent: MakeAgent, workers: int
) -> Iterator[dict]:
    """Records of ``tasks`` from ``workers`` spawned processes, in completion order."""
    context = multiprocessing.get_context("spawn")
    task_queue, result_queue = context.Queue(), context.Queue()
    count = min(workers, len(tasks))
    processes = [
        context.Process(
            target=_worker_main,
            args=(make_env, make_agent, task_queue, result_queue),
            daemon=True,
        )
        for _ in range(count)
    ]
    for process in processes:
        process.start()
    try:
        for task in tasks:
            task_queue.put(task)
        for _ in processes:
            task_queue.put(None)
        for _ in range(len(tasks)):
            yield _next_result(result_queue, processes)
    finally:
        _stop_workers(processes)
        task_queue.cancel_join_thread()  # tasks left unsent after a failure are dropped


def _next_result(result_queue: Any, processes: Sequence[Any]) -> dict:
    """The next ``ok`` record from the workers; raise on an error or a dead worker."""
    while True:
        try:
            kind, payload = result_queue.get(timeout=_POLL_S)
        except queue.Empty:
            _check_workers(processes)
            continue
        if kind == "ok":
            return payload
        raise EvaluationError(f"worker failed: {payload}")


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


def _write_json(path: Path, value: Any) -> None:
    """Write ``value`` as indented JSON; values JSON cannot hold are written as their repr."""
    path.write_text(_to_json(value, indent=2) + "\n", encoding="utf-8")


def _to_json(value: Any, indent: int | None = None) -> str:
    return json.dumps(value, indent=indent, default=repr)


def _write_summary(output_dir: Path, config: EvalConfig, metrics: dict[str, float]) -> None:
    """``summary.json`` and ``summary.md``."""
    summary = {
        "split": config.split,
        "agent": config.agent,
        "count": metrics["count"],
        "metrics": metrics,
        "config": asdict(config),
    }
    _write_json(output_dir / SUMMARY_JSON, summary)
    title = f"# {config.agent} on {config.split} ({metrics['count']} episodes)\n\n"
    table = results_table_markdown({config.agent: metrics})
    (output_dir / SUMMARY_MD).write_text(title + table, encoding="utf-8")


def _check_same_run(output_dir: Path, config: EvalConfig) -> None:
    """Refuse to resume a folder written for another split, agent or agent arguments."""
    path = output_dir / CONFIG_JSON
    if not path.exists():
        return
    previous = json.loads(path.read_text(encoding="utf-8"))
    for key in ("split", "agent", "agent_kwargs"):
        if key in previous and previous[key] != json.loads(_to_json(getattr(config, key))):
            raise EvaluationError(
                f"{output_dir} holds results for {key}={previous[key]!r}, not "
                f"{getattr(config, key)!r}: use another output folder or resume=False"
            )


def _make_output_dir(output_dir: Path) -> None:
    try:
        output_dir.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise OutputFolderError(f"cannot create {output_dir}: {error}") from None


# --- entry points ---------------------------------------------------------------------------


def _pending_tasks(
    episodes: Sequence[Episode],
    done: set[str],
    ground_truth: Mapping[str, GroundTruth] | None,
) -> list[Task]:
    return [
        (e, _reference_path(e, ground_truth)) for e in episodes if str(e.episode_id) not in done
    ]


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
    ground_truth: Mapping[str, GroundTruth] | None = None,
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
        split, agent, agent_kwargs: recorded in ``config.json`` and the summaries.
        ground_truth: ``{str(episode_id): GroundTruth}``; its dense ``locations`` are then the
            nDTW reference (as VLN-CE), else the episode's ``reference_path`` is.
    """
    config = EvalConfig(
        split=split,
        agent=agent,
        agent_kwargs=dict(agent_kwargs or {}),
        output_dir=str(output_dir),
        workers=workers,
        resume=resume,
        max_episodes=max_episodes,
    )
    wanted = list(episodes if max_episodes is None else episodes[:max_episodes])
    _check_unique(wanted)
    folder = Path(output_dir)
    _make_output_dir(folder)
    if resume:
        _check_same_run(folder, config)
    _write_json(folder / CONFIG_JSON, asdict(config))
    records = _prepare_results_file(folder / EPISODES_FILE, resume)
    wanted_ids = {str(e.episode_id) for e in wanted}
    kept = [r for r in records if str(r["episode_id"]) in wanted_ids]
    tasks = _pending_tasks(wanted, {str(r["episode_id"]) for r in records}, ground_truth)
    start = time.perf_counter()
    records += _execute(tasks, make_env, make_agent, folder, workers, progress, len(wanted), kept)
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


def _execute(
    tasks: Sequence[Task],
    make_env: MakeEnv,
    make_agent: MakeAgent,
    folder: Path,
    workers: int,
    progress: bool,
    total: int,
    previous: Sequence[Mapping[str, Any]],
) -> list[dict[str, Any]]:
    """Run ``tasks``, appending each record to the JSONL as it arrives; return the new ones."""
    if not tasks:
        return []
    source = (
        _run_serial(tasks, make_env, make_agent)
        if workers == 1
        else _run_parallel(tasks, make_env, make_agent, workers)
    )
    tally = _Tally(previous)
    writer = _JsonlWriter(folder / EPISODES_FILE)
    new: list[dict[str, Any]] = []
    start = time.perf_counter()
    try:
        with _progress_bar(progress) as bar:
            job = bar.add_task("eval", total=total, completed=total - len(tasks), sr="–", rate="–")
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
