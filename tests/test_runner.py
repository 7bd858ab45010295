"""The evaluation runner on a tiny real world: an open plane with VLN-CE's actions.

The plane world (``PlaneEnv``, ``PlaneFollower``, ``plane_episodes``) is in ``plane_world.py``.
Kill tests run the runner in a child Python process and SIGKILL it (or one of its workers).
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from dreamwalker.data.schema import GroundTruth
from dreamwalker.evaluation.baselines import oracle_agent_factory, random_agent_factory
from dreamwalker.evaluation.run_identity import RunIdentity
from dreamwalker.evaluation.runner import (
    EvalConfig,
    EvaluationError,
    load_results,
    run_evaluation,
    run_from_config,
)
from dreamwalker.evaluation.tables import Column, results_table_markdown
from dreamwalker.execution import ExecutionConfig
from dreamwalker.protocols import NavigationEnv
from plane_world import PlaneEnv, make_plane_follower, plane_episodes

TESTS_DIR = Path(__file__).resolve().parent

EPISODES = plane_episodes(12)
RANDOM = random_agent_factory(seed=3, max_actions=200)
ORACLE = oracle_agent_factory(make_plane_follower)


def plane_run(
    episodes,
    make_agent,
    out,
    *,
    make_env=PlaneEnv,
    workers: int = 1,
    resume: bool = True,
    progress: bool = False,
    agent: str = "random",
    ground_truth=None,
):
    """``run_evaluation`` of ``episodes`` on the plane world into ``out``."""
    config = EvalConfig(RunIdentity(split="plane", agent=agent), str(out), resume)
    execution = ExecutionConfig(workers=workers, progress=progress)
    return run_evaluation(config, execution, episodes, make_env, make_agent, ground_truth)


def without_seconds(records: list[dict]) -> dict:
    """Records keyed by episode id, with the (timing-dependent) seconds removed."""
    keyed = {}
    for record in records:
        assert record["episode_id"] not in keyed, "an episode appears twice"
        keyed[record["episode_id"]] = {k: v for k, v in record.items() if k != "seconds"}
    return keyed


def subprocess_main(argv: list[str]) -> None:
    """Entry point of the child process in the kill tests."""
    output_dir, workers, delay, pid_dir = argv[0], int(argv[1]), float(argv[2]), argv[3]
    make_env = functools.partial(PlaneEnv, step_delay_s=delay, pid_dir=pid_dir or None)
    plane_run(EPISODES, RANDOM, output_dir, make_env=make_env, workers=workers)


def start_child(
    output_dir: Path, workers: int, delay: float, pid_dir: str = ""
) -> subprocess.Popen:
    code = (
        f"import sys; sys.path.insert(0, {str(TESTS_DIR)!r}); "
        "import test_runner; test_runner.subprocess_main(sys.argv[1:])"
    )
    return subprocess.Popen(
        [sys.executable, "-c", code, str(output_dir), str(workers), str(delay), pid_dir],
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )


def start_killable_run(tmp_path: Path) -> tuple[subprocess.Popen, Path, Path]:
    """A child run of ``EPISODES`` on two slowed-down workers that write their pid files:
    ``(child, its output folder, the pid folder)``."""
    pid_dir = tmp_path / "pids"
    pid_dir.mkdir()
    out = tmp_path / "out"
    child = start_child(out, workers=2, delay=0.002, pid_dir=str(pid_dir))
    return child, out, pid_dir


def count_lines(path: Path) -> int:
    return path.read_bytes().count(b"\n") if path.exists() else 0


def wait_for(predicate, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise TimeoutError("condition not reached")
        time.sleep(0.01)


def kill_group(process: subprocess.Popen) -> None:
    """SIGKILL the child and every process in its session (its workers)."""
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    process.wait(timeout=30)


@pytest.fixture(scope="module")
def serial_random(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("serial_random")
    plane_run(EPISODES, RANDOM, out, agent="random")
    return without_seconds(load_results(out))


def test_plane_env_satisfies_protocol():
    assert isinstance(PlaneEnv(), NavigationEnv)


def test_progress_in_a_log_file_is_plain_lines(tmp_path, capsys):
    plane_run(EPISODES[:3], RANDOM, tmp_path, progress=True)
    lines = capsys.readouterr().err.splitlines()
    assert lines[0].startswith("eval 0/3 episodes") and lines[-1].startswith("eval 3/3 episodes")
    assert all("\x1b" not in line for line in lines)  # no terminal control codes


def test_serial_run_writes_every_file(tmp_path, serial_random):
    summary = plane_run(EPISODES, RANDOM, tmp_path, progress=True, agent="random")
    assert summary.count == len(EPISODES) and summary.run == len(EPISODES)
    assert without_seconds(load_results(tmp_path)) == serial_random
    stored = json.loads((tmp_path / "summary.json").read_text())
    assert stored["split"] == "plane" and stored["agent"] == "random"
    assert stored["count"] == len(EPISODES)
    assert stored["metrics"]["sr"] == pytest.approx(summary.metrics["sr"])
    config = json.loads((tmp_path / "config.json").read_text())
    assert config["identity"] == {**RunIdentity("plane", "random").as_dict()}
    record = load_results(tmp_path)[0]
    assert record["run_id"] == config["run_id"] == RunIdentity("plane", "random").run_id
    assert len(stored["actions_digest"]) == 16
    assert set(record) >= {"episode_id", "scene_id", "metrics", "trajectory", "actions", "seconds"}
    assert len(record["trajectory"]) == len(record["actions"]) + 1
    assert record["metrics"]["steps"] == len(record["actions"])
    assert all(round(v, 3) == v for point in record["trajectory"] for v in point)


def test_two_workers_match_serial(tmp_path, serial_random):
    plane_run(EPISODES, RANDOM, tmp_path, workers=2)
    assert without_seconds(load_results(tmp_path)) == serial_random


def test_summary_markdown_columns_in_paper_order(tmp_path):
    plane_run(EPISODES[:3], ORACLE, tmp_path, agent="oracle")
    text = (tmp_path / "summary.md").read_text()
    header = next(line for line in text.splitlines() if line.startswith("| Agent"))
    cells = [c.strip().rstrip("↑↓") for c in header.strip("|").split("|")]
    assert cells == ["Agent", "NE", "TL", "SR", "OR", "SPL", "nDTW", "SDTW", "Steps"]
    row = next(line for line in text.splitlines() if line.startswith("| oracle"))
    values = [c.strip() for c in row.strip("|").split("|")]
    assert values[3] == "100.0" and values[4] == "100.0"  # SR and OR in percent


def test_oracle_succeeds_everywhere_and_random_does_not(tmp_path, serial_random):
    summary = plane_run(EPISODES, ORACLE, tmp_path)
    assert summary.metrics["sr"] == 1.0 and summary.metrics["osr"] == 1.0
    assert summary.metrics["ne"] < 0.5
    assert 0.8 < summary.metrics["spl"] <= 1.0
    assert summary.metrics["ndtw"] > 0.8
    random_sr = np.mean([r["metrics"]["sr"] for r in serial_random.values()])
    assert random_sr < 0.5


def test_truncated_last_line_is_dropped_and_redone(tmp_path, serial_random):
    plane_run(EPISODES, RANDOM, tmp_path)
    path = tmp_path / "episodes.jsonl"
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:-2]) + lines[-1][: len(lines[-1]) // 2])
    assert len(load_results(tmp_path)) == len(EPISODES) - 2
    summary = plane_run(EPISODES, RANDOM, tmp_path)
    assert summary.run == 2 and summary.resumed == len(EPISODES) - 2
    assert count_lines(path) == len(EPISODES)
    assert without_seconds(load_results(tmp_path)) == serial_random


def test_resume_false_starts_afresh_and_resume_true_skips(tmp_path):
    plane_run(EPISODES[:4], RANDOM, tmp_path)
    again = plane_run(EPISODES[:4], RANDOM, tmp_path)
    assert again.run == 0 and again.resumed == 4 and again.count == 4
    fresh = plane_run(EPISODES[:2], RANDOM, tmp_path, resume=False)
    assert fresh.run == 2 and len(load_results(tmp_path)) == 2


def test_config_entry_point(tmp_path):
    config = EvalConfig(RunIdentity("plane", "random"), output_dir=str(tmp_path))
    summary = run_from_config(config, EPISODES[:3], PlaneEnv, RANDOM)
    assert summary.count == 3
    assert [r["episode_id"] for r in load_results(tmp_path)] == [100, 101, 102]


def test_resuming_a_folder_of_another_agent_is_refused(tmp_path):
    plane_run(EPISODES[:2], RANDOM, tmp_path, agent="random")
    with pytest.raises(EvaluationError, match="agent"):
        plane_run(EPISODES[:2], ORACLE, tmp_path, agent="oracle")


def process_ended(pid: int) -> bool:
    """Whether ``pid`` has exited (a zombie waiting to be reaped counts as ended)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return True
    return "State:\tZ" in status


def test_killed_run_resumes_without_loss_or_repeat(tmp_path, serial_random):
    child, out, pid_dir = start_killable_run(tmp_path)
    path = out / "episodes.jsonl"
    try:
        wait_for(lambda: count_lines(path) >= 3 or child.poll() is not None)
        os.kill(child.pid, signal.SIGKILL)  # the parent, the only writer, dies
        child.wait(timeout=30)
        workers = [int(f.stem) for f in pid_dir.iterdir()]
        if sys.platform.startswith("linux"):  # orphaned workers stop by themselves
            wait_for(lambda: all(process_ended(pid) for pid in workers), timeout_s=20)
    finally:
        kill_group(child)
    assert 3 <= count_lines(path) < len(EPISODES), "the kill came too late to test anything"
    summary = plane_run(EPISODES, RANDOM, out, workers=2)
    assert summary.resumed + summary.run == len(EPISODES)
    assert without_seconds(load_results(out)) == serial_random


def test_killed_worker_fails_the_run_and_resume_completes_it(tmp_path, serial_random):
    child, out, pid_dir = start_killable_run(tmp_path)
    path = out / "episodes.jsonl"
    try:
        wait_for(lambda: count_lines(path) >= 2 and len(list(pid_dir.iterdir())) == 2)
        os.kill(int(sorted(pid_dir.iterdir())[0].stem), signal.SIGKILL)
        child.wait(timeout=30)
        error = child.stderr.read().decode()
    finally:
        kill_group(child)
    assert child.returncode != 0 and "died" in error
    assert count_lines(path) < len(EPISODES)
    plane_run(EPISODES, RANDOM, out, workers=2)
    assert without_seconds(load_results(out)) == serial_random


def test_ground_truth_locations_are_the_ndtw_reference(tmp_path):
    episode = EPISODES[0]
    far = tuple((x + 50.0, y, z) for x, y, z in episode.reference_path)
    truth = {str(episode.episode_id): GroundTruth(locations=far, actions=(1, 0), forward_steps=1)}
    plain = plane_run([episode], ORACLE, tmp_path / "a")
    with_gt = plane_run([episode], ORACLE, tmp_path / "b", ground_truth=truth)
    assert plain.metrics["ndtw"] > 0.8 and with_gt.metrics["ndtw"] < 0.01
    assert plain.metrics["sr"] == with_gt.metrics["sr"] == 1.0


def test_episodes_without_goals_are_run_but_not_scored(tmp_path):
    goalless = [dataclasses.replace(e, goals=None, reference_path=None) for e in EPISODES[:3]]
    summary = plane_run(goalless, RANDOM, tmp_path)
    records = load_results(tmp_path)
    assert len(records) == 3 and all(r["metrics"] is None for r in records)
    assert summary.count == 0 and math.isnan(summary.metrics["sr"])


def test_multi_agent_table_keeps_row_order_and_marks_missing_values():
    rows = {
        "oracle": {"ne": 0.31, "tl": 7.0, "sr": 1.0, "osr": 1.0, "spl": 0.955},
        "random": {"ne": 6.2, "tl": 12.5, "sr": 0.125, "osr": 0.25, "spl": 0.1, "ndtw": math.nan},
    }
    lines = results_table_markdown(rows).splitlines()
    assert lines[2].split("|")[1:7] == [
        " oracle ",
        " 0.31 ",
        " 7.00 ",
        " 100.0 ",
        " 100.0 ",
        " 95.5 ",
    ]
    assert lines[3].startswith("| random | 6.20 | 12.50 | 12.5 | 25.0 | 10.0 | – |")
    custom = results_table_markdown(rows, columns=[Column("sr", "SR", percent=True, digits=0)])
    assert custom.splitlines()[2] == "| oracle | 100 |"


def test_a_field_added_since_a_run_counts_as_the_same_only_at_its_default():
    from dreamwalker.evaluation.run_identity import settings_difference

    def same_settings(previous, current, defaults):
        return settings_difference(previous, current, defaults, "settings") is None

    defaults = {"agent": {"engine": "auto", "search": {"step_cost_per_m": 0.0, "horizon": 4}}}
    old = {"preset": "cpu", "agent": {"search": {"horizon": 4}}}
    new = {"preset": "cpu", "agent": {"engine": "auto", "search": {"horizon": 4,
                                                                  "step_cost_per_m": 0.0}}}  # fmt: skip
    assert same_settings(old, new, defaults)
    changed = {"preset": "cpu", "agent": {"engine": "auto", "search": {"horizon": 4,
                                                                      "step_cost_per_m": 0.5}}}  # fmt: skip
    assert not same_settings(old, changed, defaults)
    assert not same_settings(old, {"preset": "cpu", "agent": {"search": {"horizon": 2}}}, defaults)
    # A key the run had and the code no longer has is a difference too.
    assert not same_settings({"a": 1, "gone": 2}, {"a": 1}, {})
    assert not same_settings({"a": 1}, {"a": 1, "unknown": 3}, {})


def greedy_request(data, out, config, **fields):
    from dreamwalker.evaluation.run_identity import EpisodeSelection
    from dreamwalker.evaluation.session import EvalRequest

    return EvalRequest(
        data, "val_unseen", "greedy", out, config, selection=EpisodeSelection(count=1), **fields
    )


def test_a_folder_made_with_other_weights_at_the_same_path_is_not_resumed(tiny_benchmark, tmp_path):
    import shutil

    from safetensors.torch import load_file, save_file

    from dreamwalker.checkpoint_io import file_digest
    from dreamwalker.checkpoint_kinds import KINDS
    from dreamwalker.evaluation.errors import EvaluationError
    from dreamwalker.evaluation.session import eval_config, evaluate

    weights = tmp_path / "distance_test.safetensors"
    shipped = KINDS["distance"].shipped_path("test")
    shutil.copy(shipped, weights)
    shutil.copy(shipped.with_suffix(".json"), weights.with_suffix(".json"))
    config = eval_config("test", {"agent.checkpoints.distance": str(weights)})

    def run():
        return evaluate(greedy_request(tiny_benchmark, tmp_path / "run", config))

    run()
    recorded = json.loads((tmp_path / "run" / "config.json").read_text())
    assert set(recorded["identity"]["checkpoints"]) == {"waypoints", "segmenter", "distance"}
    run()  # the same weights: resumed
    tensors = load_file(weights)
    name = sorted(tensors)[0]
    tensors[name] = tensors[name] + 1e-3  # retrained in place, its card saved with it
    save_file(tensors, weights)
    card = json.loads(weights.with_suffix(".json").read_text())
    card["weights_sha256"] = file_digest(weights)
    weights.with_suffix(".json").write_text(json.dumps(card))
    wrong = r"another run \(identity\.checkpoints\.distance is"
    with pytest.raises(EvaluationError, match=wrong):
        run()


def test_only_the_fields_an_agent_reads_make_its_folder_another_run(tiny_benchmark, tmp_path):
    from dreamwalker.evaluation.agent_registry import fields_read_by
    from dreamwalker.evaluation.errors import EvaluationError
    from dreamwalker.evaluation.session import check_finished_run, eval_config, evaluate

    out = tmp_path / "greedy"
    evaluate(greedy_request(tiny_benchmark, out, eval_config("test", {})))
    assert "search" not in fields_read_by("greedy") and "greedy" in fields_read_by("greedy")
    # Dreamwalker's search is not greedy's: the folder is the same run after it changes ...
    searched = eval_config("test", {"agent.search.horizon": 7, "agent.patience": 3})
    check_finished_run(greedy_request(tiny_benchmark, out, searched))
    # ... but not after a change to greedy's own stop rule. Dreamwalker reads every field
    # but the greedy agents' rules and the forward baseline's steps.
    patient = eval_config("test", {"agent.greedy.patience": 5})
    with pytest.raises(EvaluationError, match=r"identity\.setting\.greedy\.patience is 2"):
        check_finished_run(greedy_request(tiny_benchmark, out, patient))
    assert fields_read_by("dreamwalker") >= {"search", "loop", "imagination", "scope"}
    assert not fields_read_by("dreamwalker") & {"greedy", "tuned_greedy", "forward_steps"}
    assert "tuned_greedy" in fields_read_by("tuned-greedy")
    assert "greedy" not in fields_read_by("tuned-greedy")
