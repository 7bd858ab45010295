"""The Ray backend (``dreamwalker.ray_backend``): the same records as the local process pool,
generic jobs for ``parallel.run_jobs``, a killed Ray worker losing and repeating nothing, and a
one-line error without ray.

Ray runs with 2 CPUs at most: one local instance for the module (``ray_instance``), except in the
first two tests, which come before it: one lets ``run_jobs`` start and stop its own.
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections import Counter
from functools import partial
from pathlib import Path

import pytest
from typer.testing import CliRunner

from dreamwalker.cli import app
from dreamwalker.evaluation.agents import agent_factory, make_eval_env
from dreamwalker.evaluation.ray_workers import run_episode_tasks
from dreamwalker.evaluation.runner import load_results, run_evaluation
from dreamwalker.evaluation.session import EvalRequest, evaluate, split_episodes
from dreamwalker.execution import ExecutionConfig
from dreamwalker.parallel import run_jobs
from dreamwalker.ray_backend import INSTALL_HINT, RayNotInstalledError, check_backend

RAY_CPUS = 2
RUNNING_WORKER = "ray::DreamwalkerWorker.run"
"""How a Ray worker of this backend running a job shows in its process's command line (its
title; a worker still building its env and agent shows ``...DreamwalkerWorker.__init__``)."""


def square(x: int) -> int:
    return x * x


def fail_on_three(x: int) -> int:
    if x == 3:
        raise ValueError("three is not allowed")
    return x


def mark_worker() -> None:
    os.environ["DREAMWALKER_TEST_RAY_WORKER"] = "yes"


def read_mark(_: int) -> str:
    return os.environ.get("DREAMWALKER_TEST_RAY_WORKER", "no")


@pytest.fixture(scope="module")
def ray_module(tmp_path_factory):
    """``ray``, with this module's functions pickled by value: Ray's workers cannot import
    the tests folder. Held under a lock shared by the test session's xdist workers, so that two
    workers never run local Ray instances at the same time (they compete for the same ports
    and session folders, and for the 2 CPUs each instance claims)."""
    import fcntl

    ray = pytest.importorskip("ray")
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    shared = tmp_path_factory.getbasetemp().parent  # the same for every xdist worker
    with open(shared / "ray_tests.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield ray
        finally:
            if ray.is_initialized():
                ray.shutdown()
            fcntl.flock(lock, fcntl.LOCK_UN)


@pytest.fixture(scope="module")
def ray_instance(ray_module):
    """A local Ray instance with 2 CPUs for the module's tests (the backend uses it as it is)."""
    if not ray_module.is_initialized():
        ray_module.init(num_cpus=RAY_CPUS, include_dashboard=False)
    yield ray_module
    ray_module.shutdown()


def without_timings(record: dict) -> dict:
    """``record`` without its wall-clock fields, at any depth: ``seconds`` (the episode's time)
    and every ``*_seconds`` (``agent_info.search_seconds``, the agent's decision time). They are
    timings, which differ from run to run; every other field is deterministic per episode."""
    return {
        key: without_timings(value) if isinstance(value, dict) else value
        for key, value in record.items()
        if key != "seconds" and not key.endswith("_seconds")
    }


def keyed(records: list[dict]) -> dict:
    """Records by episode id, timings dropped; fails when an episode appears twice."""
    counts = Counter(str(record["episode_id"]) for record in records)
    assert max(counts.values()) == 1, f"episodes written twice: {counts.most_common(3)}"
    return {str(record["episode_id"]): without_timings(record) for record in records}


# --- generic jobs ----------------------------------------------------------------------------


def test_run_jobs_on_ray_starts_its_own_instance_runs_initializers_and_stops(ray_module):
    was_running = ray_module.is_initialized()
    results, marks = {}, []
    run_jobs(square, list(range(7)), 2, results.__setitem__, backend="ray")
    assert results == {x: x * x for x in range(7)}
    run_jobs(read_mark, [0, 1, 2], 2, lambda _, mark: marks.append(mark), mark_worker, "ray")
    assert marks == ["yes", "yes", "yes"]
    assert os.environ.get("DREAMWALKER_TEST_RAY_WORKER") is None  # not in this process
    assert ray_module.is_initialized() == was_running  # what it started, it shut down


def test_an_unreachable_cluster_is_one_line_at_once(ray_module):
    from dreamwalker.ray_backend import RayWorkerError

    if ray_module.is_initialized():
        pytest.skip("Ray is initialised in this process: the backend would use it")
    start = time.monotonic()
    with pytest.raises(RayWorkerError, match="cannot reach the Ray cluster at 127.0.0.1:1: "):
        run_jobs(square, [1, 2], 2, lambda job, result: None, backend="ray", address="127.0.0.1:1")
    assert time.monotonic() - start < 30


def test_a_job_that_raises_raises_its_error_on_ray(ray_instance):
    with pytest.raises(ValueError, match="three is not allowed"):
        run_jobs(fail_on_three, list(range(6)), 2, lambda job, result: None, backend="ray")


# --- evaluation ------------------------------------------------------------------------------


@pytest.mark.parametrize("agent", ["greedy", "forward"])
def test_ray_backend_gives_the_records_of_the_local_pool(
    agent, ray_instance, tiny_benchmark, test_config, tmp_path
):
    runs = {}
    for backend in ("local", "ray"):
        request = EvalRequest(tiny_benchmark, "val_unseen", agent, tmp_path / backend, test_config)
        summary = evaluate(request, ExecutionConfig(workers=2, backend=backend))
        runs[backend] = (summary, keyed(load_results(tmp_path / backend)))
    (local, local_records), (ray_run, ray_records) = runs["local"], runs["ray"]
    episodes = split_episodes(tiny_benchmark, "val_unseen")
    assert len(ray_records) == len(episodes) == ray_run.run > 1
    assert ray_records == local_records
    assert ray_run.metrics == local.metrics


def test_eval_command_runs_on_ray_and_resumes_with_the_local_backend(
    ray_instance, tiny_benchmark, tmp_path
):
    out = tmp_path / "run"
    args = ["eval", "--data", str(tiny_benchmark), "--agent", "forward", "--preset", "test",
            "--out", str(out), "--max-episodes", "3"]  # fmt: skip
    result = CliRunner().invoke(app, [*args, "--backend", "ray", "--workers", "1"])
    assert result.exit_code == 0, result.output
    assert len(load_results(out)) == 3
    lines = (out / "episodes.jsonl").read_text().splitlines(keepends=True)
    (out / "episodes.jsonl").write_text(lines[0])  # as if killed after the first episode
    more = CliRunner().invoke(app, [*args, "--workers", "1"])  # the other two, locally
    assert more.exit_code == 0, more.output
    assert sorted(r["episode_id"] for r in load_results(out)) == sorted(
        e.episode_id for e in split_episodes(tiny_benchmark, "val_unseen")[:3]
    )


def test_an_episode_that_raises_fails_the_ray_run_naming_it(ray_instance, tiny_benchmark):
    from dreamwalker.evaluation.errors import EvaluationError

    episode = split_episodes(tiny_benchmark, "val_unseen")[0]
    broken = dataclasses.replace(episode, scene_id="house/not-a-house")
    make_env = partial(make_eval_env, *_env_args(tiny_benchmark))
    make_agent = agent_factory("forward", _test_settings(), "test")
    with pytest.raises(EvaluationError, match=f"episode {episode.episode_id}"):
        list(run_episode_tasks([(broken, None)], make_env, make_agent, workers=1))


def _test_settings():
    from dreamwalker.config import preset

    return preset("test").agent


def _env_args(data: Path) -> tuple:
    """``make_eval_env``'s arguments for the benchmark in ``data`` (as ``session.evaluate``)."""
    from dreamwalker.evaluation.session import benchmark_config

    config = benchmark_config(data, "test")
    settings = config.agent
    return (config.world, config.env, None, settings.semantics, settings.checkpoints.segmenter,
            "test")  # fmt: skip


# --- a worker killed mid-run -----------------------------------------------------------------


def _running_worker_pids(root: int) -> list[int]:
    """Pids of this backend's Ray workers running a job, among the descendants of ``root``."""
    children: dict[int, list[int]] = {}
    titles: dict[int, str] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
            titles[int(entry.name)] = (entry / "cmdline").read_bytes().decode(errors="replace")
        except OSError:
            continue
        parent = int(stat.rsplit(")", 1)[1].split()[1])
        children.setdefault(parent, []).append(int(entry.name))
    found, stack = [], [root]
    while stack:
        for child in children.get(stack.pop(), []):
            stack.append(child)
            if titles.get(child, "").startswith(RUNNING_WORKER):
                found.append(child)
    return found


def _lines(path: Path) -> int:
    return path.read_bytes().count(b"\n") if path.exists() else 0


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="finds workers in /proc")
def test_a_killed_ray_worker_loses_and_repeats_no_episode(
    ray_instance, tiny_benchmark, tmp_path, caplog
):
    originals = split_episodes(tiny_benchmark, "val_unseen")
    copies = 6  # each episode under 6 ids: enough work that the run is busy when one dies
    episodes = [
        dataclasses.replace(e, episode_id=f"{e.episode_id}-{i}") for i in range(copies)
        for e in originals
    ]  # fmt: skip
    make_env = partial(make_eval_env, *_env_args(tiny_benchmark))
    make_agent = agent_factory("greedy", _test_settings(), "test")
    out = tmp_path / "run"
    outcome: dict = {}

    def evaluate() -> None:
        try:
            outcome["summary"] = run_evaluation(
                episodes, make_env, make_agent, out, workers=2, progress=False, backend="ray"
            )
        except BaseException as error:  # handed to the test's thread
            outcome["error"] = error

    thread = threading.Thread(target=evaluate)
    thread.start()
    deadline = time.monotonic() + 120
    pids: list[int] = []
    while not pids or _lines(out / "episodes.jsonl") < 1:  # a worker at work, a record written
        assert time.monotonic() < deadline and thread.is_alive(), "no record arrived"
        time.sleep(0.02)
        pids = _running_worker_pids(os.getpid())
    done_at_kill = _lines(out / "episodes.jsonl")
    assert done_at_kill < len(episodes) - 2, done_at_kill
    os.kill(pids[0], signal.SIGKILL)
    thread.join(timeout=180)
    assert not thread.is_alive() and "error" not in outcome, outcome
    assert any("a Ray worker died running job" in m for m in caplog.messages), caplog.messages
    records = keyed(load_results(out))  # fails on an episode written twice
    assert sorted(records) == sorted(str(e.episode_id) for e in episodes)
    assert outcome["summary"].run == len(episodes)
    # Every copy (the re-run one too) holds the full record of its original episode.
    for episode_id, record in records.items():
        first = records[f"{episode_id.rsplit('-', 1)[0]}-0"]
        assert {**record, "episode_id": None} == {**first, "episode_id": None}
    assert all(json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines())


# --- without ray -----------------------------------------------------------------------------


def test_asking_for_ray_without_it_is_one_line(monkeypatch, tiny_benchmark, tmp_path):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now raises ImportError
    with pytest.raises(RayNotInstalledError) as error:
        check_backend("ray")
    assert str(error.value).count("\n") == 0 and INSTALL_HINT in str(error.value)
    with pytest.raises(RayNotInstalledError):
        run_jobs(square, [1, 2], 2, lambda job, result: None, backend="ray")
    out = tmp_path / "run"
    result = CliRunner().invoke(
        app,
        ["eval", "--data", str(tiny_benchmark), "--agent", "forward", "--preset", "test",
         "--out", str(out), "--backend", "ray"],
    )  # fmt: skip
    assert result.exit_code == 2, result.output
    text = " ".join(result.output.split())
    assert text.startswith("error:") and INSTALL_HINT in text and "Traceback" not in text
    assert not (out / "episodes.jsonl").exists()  # refused before any work


def test_unknown_backend_and_address_without_ray_are_one_line():
    with pytest.raises(ValueError, match="backend must be one of local, ray; got 'dask'"):
        check_backend("dask")
    with pytest.raises(ValueError, match="only used with backend 'ray'"):
        run_jobs(square, [1, 2], 1, lambda job, result: None, address="head:6379")


def test_everything_else_imports_and_works_without_ray(tmp_path):
    code = (
        "import sys; sys.modules['ray'] = None\n"
        "import dreamwalker.cli, dreamwalker.ray_backend\n"
        "from dreamwalker.parallel import run_jobs\n"
        "out = {}; run_jobs(abs, [-1, -2], 1, out.__setitem__); assert out == {-1: 1, -2: 2}\n"
        "from dreamwalker.ray_backend import check_backend; check_backend('local')\n"
        "print('ok')\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr
