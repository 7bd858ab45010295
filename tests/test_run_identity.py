"""A results folder is one sealed run: resume refuses anything that would change its records,
readers refuse records that do not belong to its ``config.json``, and bad input fails at the
edge before any folder is made."""

from __future__ import annotations

import gzip
import json
import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from dreamwalker.cli import app
from dreamwalker.evaluation.errors import EvaluationError
from dreamwalker.evaluation.paired import compare_runs
from dreamwalker.evaluation.results_file import load_results
from dreamwalker.evaluation.run_identity import EpisodeSelection
from dreamwalker.evaluation.session import (
    EvalRequest,
    check_finished_run,
    eval_config,
    evaluate,
    load_run,
)
from dreamwalker.execution import ExecutionConfig

QUIET = ExecutionConfig(progress=False)


def forward(data: Path, out: Path, count: int = 2, **fields) -> EvalRequest:
    return EvalRequest(
        data,
        "val_unseen",
        "forward",
        out,
        eval_config("test", {}),
        selection=EpisodeSelection(count=count),
        **fields,
    )


@pytest.fixture()
def benchmark_copy(tiny_benchmark, tmp_path) -> Path:
    """A copy of the tiny benchmark that a test may change."""
    return Path(shutil.copytree(tiny_benchmark, tmp_path / "bench"))


def rewrite_episodes(path: Path, change) -> None:
    """Apply ``change`` to the decoded episodes file at ``path`` and write it back."""
    data = json.loads(gzip.decompress(path.read_bytes()))
    change(data)
    path.write_bytes(gzip.compress(json.dumps(data).encode()))


def test_another_benchmark_in_the_same_folder_is_refused(benchmark_copy, tiny_benchmark, tmp_path):
    out = tmp_path / "run"
    evaluate(forward(tiny_benchmark, out), QUIET)
    manifest = benchmark_copy / "benchmark.json"
    recorded = json.loads(manifest.read_text())
    recorded["digest"]["benchmark"] = "0" * 64
    manifest.write_text(json.dumps(recorded))
    before = (out / "config.json").read_text()
    with pytest.raises(EvaluationError, match=r"another run \(identity\.benchmark is"):
        evaluate(forward(benchmark_copy, out), QUIET)
    assert (out / "config.json").read_text() == before  # nothing rewritten


def test_a_changed_episodes_file_under_the_same_manifest_is_refused(benchmark_copy, tmp_path):
    out = tmp_path / "run"
    evaluate(forward(benchmark_copy, out), QUIET)
    episodes = benchmark_copy / "val_unseen" / "val_unseen.json.gz"

    def reword(data):
        data["episodes"][0]["instruction"]["instruction_text"] = "walk somewhere else"

    rewrite_episodes(episodes, reword)
    with pytest.raises(EvaluationError, match=r"identity\.episodes_file is"):
        evaluate(forward(benchmark_copy, out), QUIET)


def test_a_changed_ground_truth_file_is_refused(benchmark_copy, tmp_path):
    out = tmp_path / "run"
    evaluate(forward(benchmark_copy, out), QUIET)
    truth = benchmark_copy / "val_unseen" / "val_unseen_gt.json.gz"
    rewrite_episodes(truth, lambda data: data.pop(next(iter(data))))
    with pytest.raises(EvaluationError, match=r"identity\.ground_truth_file is"):
        check_finished_run(forward(benchmark_copy, out))


def test_swapped_instructions_and_another_selection_are_other_runs(tiny_benchmark, tmp_path):
    out = tmp_path / "run"
    evaluate(forward(tiny_benchmark, out), QUIET)
    with pytest.raises(EvaluationError, match=r"identity\.swap_instructions is False there"):
        evaluate(forward(tiny_benchmark, out, swap_instructions=True), QUIET)
    with pytest.raises(EvaluationError, match=r"identity\.selection\.count is 2 there, 3 here"):
        evaluate(forward(tiny_benchmark, out, count=3), QUIET)
    spread = EvalRequest(
        tiny_benchmark,
        "val_unseen",
        "forward",
        out,
        eval_config("test", {}),
        selection=EpisodeSelection(count=2, spread=True),
    )
    with pytest.raises(EvaluationError, match=r"identity\.selection\.spread is False there"):
        evaluate(spread, QUIET)
    assert len(load_results(out)) == 2  # the refused runs added nothing


def test_another_split_and_a_changed_agent_setting_are_other_runs(tiny_benchmark, tmp_path):
    out = tmp_path / "run"
    evaluate(forward(tiny_benchmark, out), QUIET)
    longer = EvalRequest(
        tiny_benchmark,
        "val_unseen",
        "forward",
        out,
        eval_config("test", {"agent.forward_steps": 3}),
        selection=EpisodeSelection(count=2),
    )
    with pytest.raises(EvaluationError, match=r"identity\.setting\.forward_steps is 40 there"):
        evaluate(longer, QUIET)
    other_split = EvalRequest(
        tiny_benchmark, "val_seen", "forward", out, eval_config("test", {}),
        selection=EpisodeSelection(count=2),
    )  # fmt: skip
    with pytest.raises(EvaluationError, match=r"identity\.split is 'val_unseen' there"):
        evaluate(other_split, QUIET)


def test_the_same_run_resumes_and_a_rerun_is_the_same_run_id(tiny_benchmark, tmp_path):
    out = tmp_path / "run"
    first = evaluate(forward(tiny_benchmark, out), QUIET)
    again = evaluate(forward(tiny_benchmark, out), QUIET)
    assert first.run == 2 and again.run == 0 and again.resumed == 2
    other = evaluate(forward(tiny_benchmark, tmp_path / "other"), QUIET)
    assert other.metrics == first.metrics
    ids = {r["run_id"] for folder in (out, tmp_path / "other") for r in load_results(folder)}
    assert len(ids) == 1  # the run id is the identity's digest, the same on a rerun
    summary = json.loads((out / "summary.json").read_text())
    other_summary = json.loads((tmp_path / "other" / "summary.json").read_text())
    assert summary["actions_digest"] == other_summary["actions_digest"]


def test_readers_refuse_records_of_another_run(tiny_benchmark, tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    evaluate(forward(tiny_benchmark, a), QUIET)
    evaluate(forward(tiny_benchmark, b), QUIET)
    compare_runs(a, b)  # the same episodes pair up
    path = a / "episodes.jsonl"
    lines = path.read_text().splitlines()
    mixed = json.loads(lines[1])
    mixed["run_id"] = "feedfacefeedface"
    path.write_text("\n".join([lines[0], json.dumps(mixed)]) + "\n")
    with pytest.raises(EvaluationError, match=r"episodes\.jsonl, line 2 .*field 'run_id'"):
        load_results(a)
    with pytest.raises(EvaluationError, match="mixes runs"):
        compare_runs(a, b)
    with pytest.raises(EvaluationError, match="mixes runs"):
        evaluate(forward(tiny_benchmark, a), QUIET)  # nor is it resumed


def test_a_folder_from_before_run_identities_is_refused(tiny_benchmark, tmp_path):
    out = tmp_path / "run"
    evaluate(forward(tiny_benchmark, out), QUIET)
    config = json.loads((out / "config.json").read_text())
    del config["run_id"], config["identity"]
    (out / "config.json").write_text(json.dumps(config))
    with pytest.raises(EvaluationError, match="predates run identities"):
        load_results(out)
    with pytest.raises(EvaluationError, match="predates run identities"):
        evaluate(forward(tiny_benchmark, out), QUIET)


def test_load_run_rebuilds_the_selection(tiny_benchmark, tmp_path):
    out = tmp_path / "run"
    evaluate(forward(tiny_benchmark, out, count=2), QUIET)
    setup = load_run(out)
    assert [str(e.episode_id) for e in setup.episodes] == [
        str(r["episode_id"]) for r in load_results(out)
    ]


@pytest.mark.parametrize(
    ("flag", "value", "message"),
    [
        ("--max-episodes", "-2", "--max-episodes must be at least 1, got -2"),
        ("--max-episodes", "0", "--max-episodes must be at least 1, got 0"),
        ("--workers", "0", "--workers must be at least 1, got 0"),
    ],
)
def test_bad_counts_fail_in_one_line_before_any_folder(
    tiny_benchmark, tmp_path, flag, value, message
):
    out = tmp_path / "never"
    args = ["eval", "--data", str(tiny_benchmark), "--agent", "forward", "--preset", "test",
            "--out", str(out), flag, value]  # fmt: skip
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2
    assert message in result.output and "Traceback" not in result.output
    assert len(result.output.strip().splitlines()) == 1
    assert not out.exists()


def test_an_unwritable_results_folder_fails_before_any_episode(tiny_benchmark, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    result = CliRunner().invoke(
        app,
        ["eval", "--data", str(tiny_benchmark), "--agent", "forward", "--preset", "test",
         "--out", str(blocker / "run"), "--max-episodes", "1"],
    )  # fmt: skip
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert "file" in result.output


def test_verify_recomputes_the_golden_actions(tiny_benchmark, tmp_path):
    out = tmp_path / "run"
    evaluate(forward(tiny_benchmark, out, count=3), QUIET)
    result = CliRunner().invoke(app, ["verify", str(out), "--episodes", "2", "--workers", "1"])
    assert result.exit_code == 0, result.output
    assert "2 episodes recomputed, the same actions" in result.output
    path = out / "episodes.jsonl"
    records = [json.loads(line) for line in path.read_text().splitlines()]
    records[0]["actions"] = records[0]["actions"][:-1] + [2, 0]  # as if a decision moved
    path.write_text("".join(json.dumps(r) + "\n" for r in records))
    moved = CliRunner().invoke(app, ["verify", str(out), "--workers", "1"])
    assert moved.exit_code == 1
    assert "DIFFERENT actions" in moved.output and str(records[0]["episode_id"]) in moved.output
