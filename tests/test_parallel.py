"""The shared process pool: same results serially and in workers, loud failure when a worker
dies, the worker initializer."""

from __future__ import annotations

import os
from concurrent.futures.process import BrokenProcessPool

import pytest

from dreamwalker.parallel import run_jobs


def square(x: int) -> int:
    return x * x


def die_on_three(x: int) -> int:
    if x == 3:
        os._exit(1)  # a worker killed mid-job (out of memory, a segfault, ...)
    return x


def mark_worker() -> None:
    os.environ["DREAMWALKER_TEST_WORKER"] = "yes"


def read_mark(_: int) -> str:
    return os.environ.get("DREAMWALKER_TEST_WORKER", "no")


def test_serial_and_parallel_agree():
    serial, parallel = {}, {}
    run_jobs(square, list(range(6)), 1, serial.__setitem__)
    run_jobs(square, list(range(6)), 2, parallel.__setitem__)
    assert serial == parallel == {x: x * x for x in range(6)}


def test_a_dying_worker_raises_instead_of_hanging():
    with pytest.raises(BrokenProcessPool):
        run_jobs(die_on_three, list(range(6)), 2, lambda job, result: None)


def test_initializer_runs_in_workers_only():
    seen = []
    run_jobs(read_mark, [0, 1], 2, lambda job, mark: seen.append(mark))
    assert seen == ["no", "no"]
    seen.clear()
    run_jobs(read_mark, [0, 1], 2, lambda job, mark: seen.append(mark), mark_worker)
    assert seen == ["yes", "yes"]
    assert os.environ.get("DREAMWALKER_TEST_WORKER") is None
