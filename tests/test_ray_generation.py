"""Episode generation and F_d's training graphs on the Ray backend: the same files as the local
process pool, a generation resumed across backends, and an unknown backend refused in one line.

Ray runs with 2 CPUs: one local instance for the module (``ray_instance``), held under the same
lock as ``test_ray_backend.py`` so that two xdist workers never run local Ray instances at the
same time. The jobs are the package's own functions, which Ray's workers import.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from data_helpers import generate_two_houses_then_stop
from dreamwalker.cli import app
from dreamwalker.data.digest import digest_benchmark, split_files
from dreamwalker.data.generate import write_benchmark
from dreamwalker.evaluation.session import split_episodes
from dreamwalker.execution import ExecutionConfig
from dreamwalker.training.distance_data import build_distance_samples
from dreamwalker.training.run_options import Checkpoints

RAY_CPUS = 2
TORCH_THREADS = 1


@pytest.fixture(scope="module")
def ray_instance(tmp_path_factory):
    """A local Ray instance with 2 CPUs for the module's tests (the backend uses it as it is),
    under the lock file that ``test_ray_backend.py`` takes too."""
    import fcntl

    ray = pytest.importorskip("ray")
    shared = tmp_path_factory.getbasetemp().parent  # the same for every xdist worker
    with open(shared / "ray_tests.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if not ray.is_initialized():
                ray.init(num_cpus=RAY_CPUS, include_dashboard=False)
            yield ray
        finally:
            if ray.is_initialized():
                ray.shutdown()
            fcntl.flock(lock, fcntl.LOCK_UN)


@pytest.fixture
def ray_jobs(monkeypatch):
    """``[(job function's name, jobs, workers, initializer's name)]`` of every ``run_jobs`` call
    that went to Ray, so a test knows the work did run there."""
    from dreamwalker import ray_backend

    calls = []
    run_on_ray = ray_backend.run_jobs_on_ray

    def recorded(fn, jobs, workers, on_result, initializer=None, address=None):
        name = getattr(initializer, "__name__", None)
        calls.append((fn.__name__, len(jobs), workers, name))
        return run_on_ray(fn, jobs, workers, on_result, initializer, address)

    monkeypatch.setattr(ray_backend, "run_jobs_on_ray", recorded)
    return calls


def assert_same_benchmark(ours: Path, theirs: Path) -> None:
    """The same manifest (digests included), digests and split files, byte for byte."""
    manifest = json.loads((ours / "benchmark.json").read_text())
    assert manifest == json.loads((theirs / "benchmark.json").read_text())
    assert digest_benchmark(ours) == digest_benchmark(theirs)
    assert manifest["digest"]["benchmark"] == digest_benchmark(ours).benchmark
    names = [p.relative_to(theirs) for p in split_files(theirs)]
    assert [p.relative_to(ours) for p in split_files(ours)] == names and names
    for name in names:
        assert (ours / name).read_bytes() == (theirs / name).read_bytes(), name


def assert_same_npz(ours: Path, theirs: Path) -> None:
    """The same ``.npz`` files under both folders, holding equal arrays (their bytes differ:
    ``np.savez`` writes the time into each zip entry)."""
    names = sorted(p.relative_to(theirs) for p in theirs.rglob("*.npz"))
    assert sorted(p.relative_to(ours) for p in ours.rglob("*.npz")) == names and names
    for name in names:
        with np.load(ours / name) as mine, np.load(theirs / name) as other:
            assert mine.files == other.files, name
            for key in other.files:
                np.testing.assert_array_equal(mine[key], other[key], err_msg=f"{name}: {key}")


# --- episode generation ----------------------------------------------------------------------


def test_episodes_on_ray_are_the_files_of_the_local_pool(
    ray_instance, ray_jobs, test_config, tmp_path
):
    local = tmp_path / "local"
    write_benchmark(local, test_config.benchmark, test_config.world, workers=2)
    on_ray = tmp_path / "ray"
    result = CliRunner().invoke(
        app, ["episodes", str(on_ray), "--preset", "test", "--workers", "2", "--backend", "ray"]
    )
    assert result.exit_code == 0, result.output
    assert ray_jobs == [("_run_job", 4, 2, None)]  # the 4 houses, on 2 Ray workers
    assert_same_benchmark(on_ray, local)


def test_a_local_generation_resumes_on_ray_with_the_same_files(
    ray_instance, ray_jobs, tiny_benchmark, test_config, tmp_path
):
    generate_two_houses_then_stop(tmp_path, test_config)
    assert len(list((tmp_path / ".generation").glob("*.json"))) == 2
    progress: list[int] = []
    write_benchmark(
        tmp_path, test_config.benchmark, test_config.world, workers=2,
        on_house=lambda done, total: progress.append(done), backend="ray",
    )  # fmt: skip
    assert progress[0] == 2, "the two saved houses were loaded, not generated again"
    assert progress[-1] == 4 and ray_jobs == [("_run_job", 2, 2, None)]
    assert not (tmp_path / ".generation").exists()
    assert_same_benchmark(tmp_path, tiny_benchmark)


# --- F_d's training graphs -------------------------------------------------------------------


def test_distance_graphs_grown_on_ray_are_those_of_the_local_pool(
    ray_instance, ray_jobs, tiny_benchmark, test_config, tmp_path
):
    episodes = split_episodes(tiny_benchmark, "train")
    assert len({e.scene_id for e in episodes}) == 2
    grown = {}
    for backend in ("local", "ray"):
        grown[backend] = build_distance_samples(
            episodes, test_config.world, test_config.distance.data, Checkpoints("test"),
            cache_dir=tmp_path / backend, where=ExecutionConfig(2, backend),
        )  # fmt: skip
    assert ray_jobs == [("_job", 2, 2, "_worker_init")]  # one torch thread per Ray worker
    assert len(list((tmp_path / "ray").glob("*.npz"))) == 2  # one file per house
    assert_same_npz(tmp_path / "ray", tmp_path / "local")
    local, on_ray = grown["local"], grown["ray"]
    assert len(on_ray) == len(local) > 2
    assert on_ray.path_ids == local.path_ids and on_ray.instructions == local.instructions
    for key in ("labels", "features", "edge_index"):
        np.testing.assert_array_equal(getattr(on_ray, key), getattr(local, key))


@pytest.mark.slow
def test_train_distance_on_ray_grows_walks_and_trains_as_the_local_pool(
    ray_instance, ray_jobs, tiny_benchmark, tmp_path
):
    """The whole command (graphs, the DAgger round's walks, training) with each backend."""
    from safetensors.numpy import load_file

    runs = {}
    for backend in ("local", "ray"):
        runs[backend] = tmp_path / backend
        result = CliRunner().invoke(
            app,
            ["train", "distance", "--preset", "test", "--data", str(tiny_benchmark),
             "--run-dir", str(runs[backend]), "--epochs", "2", "--workers", "2",
             "--backend", backend],
        )  # fmt: skip
        assert result.exit_code == 0, result.output
    local, on_ray = runs["local"], runs["ray"]
    # train and val_unseen graphs, then the DAgger round's walks (val_unseen, train, val_unseen)
    assert [(name, init) for name, _, _, init in ray_jobs] == [("_job", "_worker_init")] * 5
    assert_same_npz(on_ray / "graphs", local / "graphs")
    assert_same_npz(on_ray / "rollouts", local / "rollouts")
    local_metrics, ray_metrics = (
        json.loads((r / "metrics.json").read_text()) for r in runs.values()
    )
    assert ray_metrics.pop("seconds") > 0 and local_metrics.pop("seconds") > 0  # timings differ
    assert ray_metrics == local_metrics
    for name in ("distance_test.safetensors", "round_0.safetensors", "round_1.safetensors"):
        mine, other = load_file(on_ray / name), load_file(local / name)
        assert mine.keys() == other.keys(), name
        for key in other:
            np.testing.assert_array_equal(mine[key], other[key], err_msg=f"{name}: {key}")


# --- an unknown backend ----------------------------------------------------------------------


@pytest.mark.parametrize("command", ["episodes", "train distance"])
def test_an_unknown_backend_is_one_line_naming_the_choices(command, tmp_path):
    out = tmp_path / "out"
    where = [str(out)] if command == "episodes" else ["--run-dir", str(out)]
    args = [*command.split(), *where, "--preset", "test", "--backend", "dask"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2, result.output
    assert result.output.strip() == "error: backend must be one of local, ray; got 'dask'"
    assert not out.exists()  # refused before any work
