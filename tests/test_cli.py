"""The `dreamwalker` command end to end, with the tiny `test` preset; and its one-line errors."""

from __future__ import annotations

import gzip
import json
import sys
from unittest.mock import patch

import pytest
from typer.testing import CliRunner

from dreamwalker.cli import app
from dreamwalker.evaluation.runner import load_results
from page_digests import assert_page_digests

runner = CliRunner()


def invoke(*args: str):
    """Run ``dreamwalker ARGS`` in this process, with ``sys.argv`` as the installed script has
    it (training commands record their command line from it)."""
    argv = [str(a) for a in args]
    with patch.object(sys, "argv", ["/usr/local/bin/dreamwalker", *argv]):
        return runner.invoke(app, argv, catch_exceptions=False)


def one_line_error(result, *fragments: str) -> None:
    assert result.exit_code == 2, result.output
    text = " ".join(result.output.split())
    assert text.startswith("error:"), result.output
    assert "Traceback" not in result.output
    for fragment in fragments:
        assert fragment in text, (fragment, text)


def test_world_writes_pictures_and_reloads_its_glb(tmp_path):
    result = invoke(
        "world", "--seed", 5, "--out", tmp_path / "w", "--preset", "test", "--export-glb"
    )
    assert result.exit_code == 0, result.output
    for name in ("topdown.png", "panorama.png", "scene.glb"):
        assert (tmp_path / "w" / name).stat().st_size > 1000
    again = invoke(
        "world", "--glb", tmp_path / "w" / "scene.glb", "--out", tmp_path / "g", "--preset", "test"
    )
    assert again.exit_code == 0, again.output
    assert (tmp_path / "g" / "topdown.png").is_file()


def test_episodes_then_check_then_eval_with_resume(tmp_path):
    data = tmp_path / "bench"
    assert invoke("episodes", data, "--preset", "test", "--workers", 1).exit_code == 0
    check = invoke("data", "check", data / "val_unseen" / "val_unseen.json.gz")
    assert check.exit_code == 0 and "OK" in check.output
    check_gt = invoke("data", "check", data / "val_unseen" / "val_unseen_gt.json.gz")
    assert check_gt.exit_code == 0
    out = tmp_path / "run"
    args = (
        "eval",
        "--data",
        data,
        "--split",
        "val_unseen",
        "--agent",
        "oracle",
        "--out",
        out,
        "--workers",
        1,
        "--preset",
        "test",
    )
    first = invoke(*args, "--max-episodes", 2)
    assert first.exit_code == 0, first.output
    assert len(load_results(out)) == 2
    lines = (out / "episodes.jsonl").read_text().splitlines(keepends=True)
    (out / "episodes.jsonl").write_text(lines[0])  # as if killed after one episode
    second = invoke(*args, "--max-episodes", 2)
    assert second.exit_code == 0 and "oracle" in second.output
    assert len(load_results(out)) == 2
    # Every episode is another selection, so another run: refused in one line.
    refused = invoke(*args)
    assert refused.exit_code == 2 and "identity.selection.count is 2 there" in refused.output
    everything = invoke(*args[:-6], "--out", tmp_path / "all", "--workers", 1, "--preset", "test")
    assert everything.exit_code == 0, everything.output
    ids = [row["episode_id"] for row in load_results(tmp_path / "all")]
    assert len(ids) == len(set(ids)) == 6
    summary = json.loads((tmp_path / "all" / "summary.json").read_text())
    assert summary["metrics"]["sr"] >= 0.99


def test_data_check_reports_the_file_episode_and_field(tmp_path, tiny_benchmark):
    raw = json.loads(gzip.decompress((tiny_benchmark / "train" / "train.json.gz").read_bytes()))
    del raw["episodes"][1]["scene_id"]
    bad = tmp_path / "bad.json.gz"
    bad.write_bytes(gzip.compress(json.dumps(raw).encode()))
    result = invoke("data", "check", bad)
    assert result.exit_code == 1
    episode_id = str(raw["episodes"][1]["episode_id"])
    text = " ".join(result.output.split())
    assert "bad.json.gz" in text and episode_id in text and "scene_id" in text


def test_eval_on_a_malformed_episode_file_is_one_line(tmp_path, tiny_benchmark):
    raw = json.loads(gzip.decompress((tiny_benchmark / "train" / "train.json.gz").read_bytes()))
    raw["episodes"][0]["start_position"] = [1.0, 2.0]
    (tmp_path / "val_unseen").mkdir()
    (tmp_path / "val_unseen" / "val_unseen.json.gz").write_bytes(
        gzip.compress(json.dumps(raw).encode())
    )
    result = invoke("eval", "--data", tmp_path, "--split", "val_unseen", "--out", tmp_path / "r")
    one_line_error(
        result, "val_unseen.json.gz", str(raw["episodes"][0]["episode_id"]), "start_position"
    )


def test_unknown_scene_and_corrupt_glb_are_one_line(tmp_path):
    one_line_error(
        invoke("world", "--glb", tmp_path / "missing.glb", "--out", tmp_path / "o"), "missing.glb"
    )
    corrupt = tmp_path / "corrupt.glb"
    corrupt.write_bytes(b"glTF" + bytes(range(200)))
    one_line_error(invoke("world", "--glb", corrupt, "--out", tmp_path / "o"), "corrupt.glb")


def test_unwritable_output_folder_is_one_line(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    one_line_error(invoke("world", "--out", blocker / "sub", "--preset", "test"), "sub")
    one_line_error(invoke("episodes", blocker, "--preset", "test"), str(blocker))


def test_unknown_preset_and_agent_are_one_line(tmp_path, tiny_benchmark):
    one_line_error(invoke("world", "--preset", "huge", "--out", tmp_path), "huge", "cpu")
    result = invoke("eval", "--data", tiny_benchmark, "--agent", "genius", "--out", tmp_path)
    one_line_error(result, "genius", "oracle")


def test_experiments_baselines_writes_a_table_per_split(tmp_path, tiny_benchmark):
    out = tmp_path / "baselines.md"
    args = (
        "experiments",
        "baselines",
        "--data",
        tiny_benchmark,
        "--out",
        out,
        "--runs",
        tmp_path / "runs",
        "--workers",
        1,
        "--preset",
        "test",
    )
    assert invoke(*args).exit_code == 0
    text = out.read_text()
    for split in ("val_seen", "val_unseen", "test"):
        assert f"## {split}" in text
    assert text.count("| oracle | ") == 3 and text.count("| random | ") == 3
    stored = json.loads(out.with_suffix(".json").read_text())
    assert len(stored["runs"]) == 12 and stored["runs"]["oracle_test"]["agent"] == "oracle"
    digests = {key: run["actions_digest"] for key, run in stored["runs"].items()}
    assert_page_digests(text, digests, {key: tmp_path / "runs" / key for key in digests})
    assert invoke(*args).exit_code == 0, "a second run resumes from the saved runs"
    assert out.read_text() == text


def test_demo_help_names_the_agents_it_runs():
    from dreamwalker.commands.demo import DEMO_AGENTS

    text = " ".join(invoke("demo", "--help").output.split()).lower()
    for agent in DEMO_AGENTS:
        assert agent in text, f"`demo --help` does not name {agent}"
    assert "the oracle, forward and random agents" not in text


@pytest.mark.slow
def test_demo_runs_from_nothing(tmp_path):
    result = invoke("demo", "--out", tmp_path, "--episodes", 3, "--workers", 1)
    assert result.exit_code == 0, result.output
    for agent in ("dreamwalker", "greedy", "oracle", "random"):
        assert f"| {agent} |" in (tmp_path / "results.md").read_text()
    for name in ("results.md", "episode_map.png", "panorama.png", "report.html", "search_tree.svg"):
        assert (tmp_path / name).is_file()
    assert 'data-decision="1"' in (tmp_path / "search_tree.svg").read_text()
    assert "Decision 1" in (tmp_path / "report.html").read_text()


def test_eval_on_real_r2r_ce_episodes_without_their_scenes_is_one_line(tmp_path, sample_dir):
    """The real sample loads; its Matterport scenes are not here, and the error says so and
    how to point at them."""
    data = tmp_path / "r2r"
    (data / "val_seen").mkdir(parents=True)
    for name in ("val_seen.json.gz", "val_seen_gt.json.gz"):
        (data / "val_seen" / name).write_bytes((sample_dir / name).read_bytes())
    result = invoke(
        "eval",
        "--data",
        data,
        "--split",
        "val_seen",
        "--agent",
        "random",
        "--out",
        tmp_path / "run",
        "--workers",
        1,
    )
    one_line_error(result, "mp3d/", ".glb", "--scene-dir")


def test_corrupt_or_missing_waypoint_checkpoint_is_one_line(tmp_path, tiny_benchmark):
    bad = tmp_path / "wp.safetensors"
    bad.write_bytes(b"not a checkpoint at all")
    (tmp_path / "wp.json").write_text('{"kind": "waypoint_predictor", "config": {}}')
    common = ("--data", tiny_benchmark, "--agent", "perfect-distance", "--out", tmp_path / "r")
    result = invoke("eval", *common, "--preset", "test", "--waypoints", bad)
    one_line_error(result, "wp.safetensors", "not a readable safetensors file")
    result = invoke("eval", *common, "--preset", "paper")
    one_line_error(
        result, "waypoints_paper.safetensors", "not found", "dreamwalker train waypoints"
    )
