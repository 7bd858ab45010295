"""Evaluation throughput of the local and Ray backends on the tiny ``test`` benchmark.

The ``test`` preset's benchmark is generated in a temporary folder and the greedy agent (the
``test`` preset's checkpoints) runs over its val_unseen episodes, each repeated ``REPEATS``
times under new ids, with each backend and worker count of ``SETUPS``. For each:

- ``wall_s``: the whole ``run_evaluation`` call, start-up included (spawning workers, for Ray
  also starting a local Ray instance with that many CPUs, building envs and agents);
- ``episodes_per_s``: the steady rate, (episodes - 1) / (time of the last record - time of the
  first), from the line count of ``episodes.jsonl`` polled every 10 ms.

``--overhead`` measures instead what the parent can take: ``parallel.run_jobs`` with the
trivial job ``abs`` over ``OVERHEAD_JOBS`` integers on a local Ray instance with 2 CPUs, with 1
and 2 workers (``jobs_per_s``, the workers' start-up included).

Run as ``python benchmarks/bench_ray.py [--repeats N] [--overhead]``; prints one JSON object
per setup.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
import threading
import time
from functools import partial
from pathlib import Path

from dreamwalker.config import preset
from dreamwalker.data.generate import write_benchmark
from dreamwalker.evaluation.agents import agent_factory, make_eval_env
from dreamwalker.evaluation.run_identity import RunIdentity
from dreamwalker.evaluation.runner import EvalConfig, run_evaluation
from dreamwalker.evaluation.session import benchmark_config, split_episodes
from dreamwalker.execution import ExecutionConfig
from dreamwalker.parallel import run_jobs
from dreamwalker.ray_backend import ray_session

REPEATS = 10
OVERHEAD_JOBS = 3000
SETUPS = (("local", 1), ("local", 2), ("ray", 1), ("ray", 2))
"""(backend, workers) pairs; local with 1 worker runs in this process."""


class _LineClock:
    """Polls a file's line count and records when the first and the last line appeared."""

    def __init__(self, path: Path, expected: int):
        self.path, self.expected = path, expected
        self.first: float | None = None
        self.last: float | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._poll, daemon=True)

    def _poll(self) -> None:
        while not self._stop.is_set():
            lines = self.path.read_bytes().count(b"\n") if self.path.exists() else 0
            now = time.perf_counter()
            if lines >= 1 and self.first is None:
                self.first = now
            if lines >= self.expected:
                self.last = now
                return
            time.sleep(0.01)

    def __enter__(self) -> _LineClock:
        self._thread.start()
        return self

    def __exit__(self, *_) -> None:
        self._thread.join(timeout=5.0)
        self._stop.set()


def measure(data: Path, out: Path, backend: str, workers: int, repeats: int) -> dict:
    """One evaluation of the repeated val_unseen episodes; its wall time and steady rate."""
    config = benchmark_config(data, "test")
    settings = config.agent
    episodes = [
        dataclasses.replace(e, episode_id=f"{e.episode_id}-{i}")
        for i in range(repeats)
        for e in split_episodes(data, "val_unseen")
    ]
    make_env = partial(make_eval_env, config.world, config.env, None, settings.semantics,
                       settings.checkpoints.segmenter, "test")  # fmt: skip
    make_agent = agent_factory("greedy", settings, "test")
    start = time.perf_counter()
    with _LineClock(out / "episodes.jsonl", len(episodes)) as clock:
        config = EvalConfig(RunIdentity("val_unseen", "greedy"), str(out))
        execution = ExecutionConfig(workers=workers, backend=backend, progress=False)
        summary = run_evaluation(config, execution, episodes, make_env, make_agent)
    wall = time.perf_counter() - start
    steady = (len(episodes) - 1) / (clock.last - clock.first)
    return {"backend": backend, "workers": workers, "episodes": summary.run,
            "wall_s": round(wall, 1), "episodes_per_s": round(steady, 2)}  # fmt: skip


def overhead() -> None:
    """Print the trivial-job rate of the Ray backend with 1 and 2 workers."""
    with ray_session(None, num_cpus=2):
        for workers in (1, 2):
            jobs = list(range(OVERHEAD_JOBS))
            start = time.perf_counter()
            run_jobs(abs, jobs, workers, lambda job, result: None, backend="ray")
            rate = len(jobs) / (time.perf_counter() - start)
            print(json.dumps({"backend": "ray", "job": "abs", "workers": workers,
                              "jobs_per_s": round(rate)}), flush=True)  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=REPEATS)
    parser.add_argument("--overhead", action="store_true", help="time trivial jobs instead")
    args = parser.parse_args()
    if args.overhead:
        overhead()
        return
    test = preset("test")
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "benchmark"
        write_benchmark(data, test.benchmark, test.world, workers=1)
        for backend, workers in SETUPS:
            out = Path(tmp) / f"{backend}_{workers}"
            print(json.dumps(measure(data, out, backend, workers, args.repeats)), flush=True)


if __name__ == "__main__":
    main()
