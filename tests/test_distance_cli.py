"""`dreamwalker train distance`, `eval --agent greedy` (with and without swapped instructions)
and their one-line errors, on the tiny `test` preset."""

from __future__ import annotations

import json
import subprocess
import sys

import torch

from dreamwalker.checkpoint_kinds import load
from dreamwalker.evaluation.language_check import swap_instructions
from dreamwalker.evaluation.runner import load_results
from dreamwalker.evaluation.session import split_episodes
from test_cli import invoke, one_line_error


def test_train_distance_writes_a_checkpoint_with_its_command(tmp_path, tiny_benchmark):
    run = tmp_path / "run"
    result = invoke(
        "train",
        "distance",
        "--preset",
        "test",
        "--data",
        tiny_benchmark,
        "--run-dir",
        run,
        "--epochs",
        "2",
        "--workers",
        "1",
    )
    assert result.exit_code == 0, result.output
    card = json.loads((run / "distance_test.json").read_text())
    assert card["kind"] == "distance_function"
    assert card["command"].startswith("dreamwalker train distance --preset test")
    assert "--epochs 2" in card["command"]
    assert len(card["history"]) == 2
    assert card["metrics"]["val_unseen"]["nodes"] > 0
    # The test preset's one DAgger round walked training episodes and added their graphs, and
    # each round is scored on the graphs the plain greedy agent builds on val_unseen.
    rounds = card["data"]["dagger_rounds"]
    assert [r["round"] for r in rounds] == [0, 1]
    assert rounds[0]["added_graphs"] == 0 and rounds[1]["added_graphs"] > 0
    assert all(r["own_graphs"]["graphs"] > 0 for r in rounds)
    assert (run / "round_1.safetensors").is_file()
    # A rerun resumes from the finished state instead of training again.
    again = invoke(
        "train",
        "distance",
        "--preset",
        "test",
        "--data",
        tiny_benchmark,
        "--run-dir",
        run,
        "--epochs",
        "2",
        "--workers",
        "1",
    )
    assert again.exit_code == 0, again.output


def test_the_card_records_the_command_line_as_typed(tmp_path, tiny_benchmark):
    """The installed script's real argument vector, not a rebuilt one: every flag given (and
    only those), in the order given, paths as typed."""
    run = tmp_path / "run"
    args = ["train", "distance", "--workers", "1", "--preset", "test", "--data",
            str(tiny_benchmark), "--run-dir", str(run), "--epochs", "1",
            "--set", "distance.dagger.rounds=0"]  # fmt: skip
    code = "from dreamwalker.cli import app; app()"
    subprocess.run([sys.executable, "-c", code, *args], check=True, capture_output=True)
    card = json.loads((run / "distance_test.json").read_text())
    assert card["command"] == "dreamwalker " + " ".join(args)
    assert len(card["history"]) == 1 and "dagger_rounds" not in card["data"]


def test_second_phase_goes_on_from_a_checkpoint_with_imagined_visits(tmp_path, tiny_benchmark):
    first = tmp_path / "first"
    common = ("--preset", "test", "--data", tiny_benchmark, "--workers", "1")
    result = invoke("train", "distance", *common, "--run-dir", first, "--epochs", "1")
    assert result.exit_code == 0, result.output
    # --init trains a model of its own: the first checkpoint, as loaded and shared in this
    # process, is the same object with the same weights after the second phase trained.
    shared = load("distance", first / "distance_test.safetensors")
    before = {k: v.clone() for k, v in shared.state_dict().items()}
    second = tmp_path / "second"
    result = invoke(
        "train", "distance", *common, "--run-dir", second, "--epochs", "1",
        "--init", first / "distance_test.safetensors", "--imagined-fraction", "0.5",
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    card = json.loads((second / "distance_test.json").read_text())
    assert "--init" in card["command"] and "--imagined-fraction 0.5" in card["command"]
    assert load("distance", first / "distance_test.safetensors") is shared
    for name, tensor in shared.state_dict().items():
        assert torch.equal(tensor, before[name]), name
    phase = card["data"]["phase_two"]
    for when in ("before", "after"):
        for kind in ("real", "imagined"):
            assert phase[when][kind]["nodes"] > 0
    # "before" is the first checkpoint itself, scored on the same real graphs the first run
    # never saw differently: its real-graph error equals the first card's val_unseen error.
    first_card = json.loads((first / "distance_test.json").read_text())
    assert (
        abs(phase["before"]["real"]["mae_m"] - first_card["metrics"]["val_unseen"]["mae_m"]) < 1e-4
    )
    bad = invoke(
        "train", "distance", *common, "--run-dir", tmp_path / "bad",
        "--imagined-fraction", "1.5",
    )  # fmt: skip
    assert bad.exit_code != 0 and "imagined-fraction" in bad.output


def test_greedy_evaluates_and_swaps_instructions(tmp_path, tiny_benchmark):
    common = ("--data", tiny_benchmark, "--agent", "greedy", "--preset", "test", "--workers", "1")
    result = invoke("eval", *common, "--split", "val_unseen", "--out", tmp_path / "own")
    assert result.exit_code == 0, result.output
    assert "greedy" in result.output
    swapped = invoke(
        "eval", *common, "--split", "val_unseen", "--out", tmp_path / "swap", "--swap-instructions"
    )
    assert swapped.exit_code == 0, swapped.output
    assert len(load_results(tmp_path / "own")) == len(load_results(tmp_path / "swap")) > 0


def test_swap_gives_every_episode_another_paths_instruction(tiny_benchmark):
    episodes = split_episodes(tiny_benchmark, "train")
    swapped = swap_instructions(episodes)
    assert [e.episode_id for e in swapped] == [e.episode_id for e in episodes]
    texts = {e.instruction.instruction_text: e.trajectory_id for e in episodes}
    for before, after in zip(episodes, swapped, strict=True):
        assert texts[after.instruction.instruction_text] != before.trajectory_id
        assert after.goal_position == before.goal_position
    assert swap_instructions(episodes) == swapped  # deterministic


def test_corrupt_or_missing_distance_checkpoint_is_one_line(tmp_path, tiny_benchmark):
    bad = tmp_path / "fd.safetensors"
    bad.write_bytes(b"not a checkpoint at all")
    (tmp_path / "fd.json").write_text('{"kind": "distance_function", "config": {}}')
    common = ("--data", tiny_benchmark, "--agent", "greedy", "--out", tmp_path / "r")
    result = invoke("eval", *common, "--preset", "test", "--distance", bad)
    one_line_error(result, "fd.safetensors")
    result = invoke("eval", *common, "--preset", "paper")
    one_line_error(result, "not found")
