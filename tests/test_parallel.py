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


ORPHAN_SCRIPT = """
import sys, time
from dreamwalker.parallel import run_jobs

def report_and_sleep(path):
    import os
    with open(path, "w") as f:
        f.write(str(os.getpid()))
    time.sleep(600)

if __name__ == "__main__":
    run_jobs(report_and_sleep, sys.argv[1:], 2, lambda job, result: None)
"""


def _running(pid: int) -> bool:
    """Whether ``pid`` is a live process (a zombie waiting to be reaped is not)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_pool_workers_exit_when_their_parent_is_killed(tmp_path):
    """A command killed with SIGKILL leaves no worker going on with its job."""
    import signal
    import subprocess
    import sys
    import time

    script = tmp_path / "orphans.py"
    script.write_text(ORPHAN_SCRIPT)
    marks = [tmp_path / "a", tmp_path / "b"]
    parent = subprocess.Popen([sys.executable, str(script), *map(str, marks)])
    try:
        deadline = time.monotonic() + 60
        while not all(m.is_file() and m.read_text() for m in marks):
            assert time.monotonic() < deadline, "the workers never started their jobs"
            time.sleep(0.1)
        workers = [int(m.read_text()) for m in marks]
        assert all(_running(pid) for pid in workers)  # both are inside their 600 s job
        parent.send_signal(signal.SIGKILL)
        parent.wait()
        deadline = time.monotonic() + 15
        while any(_running(pid) for pid in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(_running(pid) for pid in workers)
    finally:
        parent.kill()
