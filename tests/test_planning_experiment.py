"""`dreamwalker experiments planning`: the ablation's rows, their pairs, and a real run of its
cheap rows on the test preset with the page written from what finished."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from dreamwalker.checkpoint_kinds import KINDS
from dreamwalker.experiments.planning import run_planning_experiment
from dreamwalker.experiments.planning_plan import (
    DistanceLever,
    PlanningDistances,
    checkpoint_paths,
    planning_rows,
)
from page_digests import assert_page_digests


def test_each_lever_is_paired_with_the_row_before():
    rows = planning_rows(2)
    keys = [row.key for row in rows]
    assert keys[:6] == ["dw_paper", "dw_search", "dw_final", "dw_round_0", "dw_round_1",
                        "dw_round_2"]  # fmt: skip
    by_key = {row.key: row for row in rows}
    assert all(by_key[k].versus == keys[i] for i, k in enumerate(keys[1:6]))
    assert "agent.search.literal=true" in by_key["dw_paper"].settings
    assert "agent.search.horizon=0" in by_key["dw_horizon_0"].settings
    assert by_key["dw_horizon_0"].distance == "round_2"


def test_the_presets_step_cost_is_the_last_lever_and_the_rows_before_run_without_it():
    rows = planning_rows(2, 0.1)
    by_key = {row.key: row for row in rows}
    keys = [row.key for row in rows]
    assert keys.index("dw_step_cost") == keys.index("dw_round_2") + 1
    assert by_key["dw_step_cost"].versus == "dw_round_2"
    assert "agent.search.step_cost_per_m=0.1" in by_key["dw_step_cost"].settings
    for key in ("dw_paper", "dw_search", "dw_final", "dw_round_0", "dw_round_2"):
        assert "agent.search.step_cost_per_m=0" in by_key[key].settings
    horizon_0 = by_key["dw_horizon_0"]
    assert horizon_0.versus == "dw_step_cost"
    assert "agent.search.step_cost_per_m=0.1" in horizon_0.settings
    assert by_key["greedy_round_2"].versus == "dw_step_cost"
    # Without a step cost in the preset there is no such row.
    assert "dw_step_cost" not in {row.key for row in planning_rows(2)}


def test_a_preset_horizon_other_than_the_papers_comes_after_the_step_cost():
    rows = planning_rows(2, 0.1, 2)
    by_key = {row.key: row for row in rows}
    keys = [row.key for row in rows]
    assert keys.index("dw_horizon_2") == keys.index("dw_step_cost") + 1
    assert by_key["dw_horizon_2"].versus == "dw_step_cost"
    assert "agent.search.horizon=2" in by_key["dw_horizon_2"].settings
    assert "agent.search.step_cost_per_m=0.1" in by_key["dw_horizon_2"].settings
    for key in ("dw_paper", "dw_final", "dw_round_2", "dw_step_cost"):
        assert "agent.search.horizon=4" in by_key[key].settings  # the paper's
    assert by_key["dw_horizon_0"].versus == "dw_horizon_2"
    assert by_key["greedy_round_2"].versus == "dw_horizon_2"
    assert [s for s in by_key["dw_horizon_0"].settings if "horizon" in s] == [
        "agent.search.horizon=0"
    ]


def test_f_d_levers_follow_the_presets_agent_each_with_greedy_beside_it(tmp_path):
    levers = [
        DistanceLever.parse("progress inputs=/x/progress.safetensors"),
        DistanceLever.parse("sibling ranking loss = /x/ranking.safetensors"),
    ]
    assert levers[1] == DistanceLever(
        "sibling_ranking_loss", "sibling ranking loss", Path("/x/ranking.safetensors")
    )
    rows = planning_rows(2, 0.1, 2, levers)
    by_key = {row.key: row for row in rows}
    keys = [row.key for row in rows]
    assert keys[-4:] == ["dw_progress_inputs", "greedy_progress_inputs",
                         "dw_sibling_ranking_loss", "greedy_sibling_ranking_loss"]  # fmt: skip
    assert by_key["dw_progress_inputs"].versus == "dw_horizon_2"  # the preset's agent
    assert by_key["dw_sibling_ranking_loss"].versus == "dw_progress_inputs"
    assert by_key["greedy_sibling_ranking_loss"].versus == "dw_sibling_ranking_loss"
    assert by_key["dw_progress_inputs"].settings == by_key["dw_horizon_2"].settings
    assert by_key["dw_horizon_0"].versus == "dw_horizon_2"  # unchanged by the levers
    paths = checkpoint_paths(tmp_path, tmp_path / "r.safetensors", 2, [], levers)
    assert paths["sibling_ranking_loss"] == Path("/x/ranking.safetensors")
    for bad in ("no checkpoint", "=/x/a.safetensors", "label="):
        with pytest.raises(ValueError, match="LABEL=CHECKPOINT"):
            DistanceLever.parse(bad)
    with pytest.raises(ValueError, match="is taken"):
        checkpoint_paths(tmp_path, tmp_path, 2, [], [DistanceLever.parse("round 1=/x")])


def test_missing_checkpoints_are_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="round_0"):
        checkpoint_paths(tmp_path, KINDS["distance"].shipped_path("test"), 1)
    # Only the checkpoints of the rows to run must exist.
    paths = checkpoint_paths(tmp_path, KINDS["distance"].shipped_path("test"), 1, ["regression"])
    assert paths["round_1"] == tmp_path / "round_1.safetensors"


def test_greedy_rows_run_and_the_page_says_what_is_missing(tiny_benchmark, tmp_path):
    distance_run = tmp_path / "distance"
    distance_run.mkdir()
    for k in (0, 1):
        for suffix in (".safetensors", ".json"):
            source = KINDS["distance"].shipped_path("test").with_suffix(suffix)
            shutil.copy(source, distance_run / f"round_{k}{suffix}")
    out = tmp_path / "planning.md"
    markdown = run_planning_experiment(
        data=tiny_benchmark,
        preset="test",
        runs=tmp_path / "runs",
        out=out,
        distances=PlanningDistances(distance_run, KINDS["distance"].shipped_path("test"), 1),
        workers=1,
        only=("greedy_regression", "greedy_round_1"),
    )
    assert out.read_text() == markdown
    assert "2 of 9 runs are done" in markdown  # the test preset has no step cost
    assert "Dreamwalker, the paper's agent" in markdown.split("not run yet:")[1]
    stored = json.loads(out.with_suffix(".json").read_text())
    assert set(stored["runs"]) == {"greedy_regression", "greedy_round_1"}
    probe = stored["runs"]["greedy_regression"]["probe"]
    assert probe["decisions"] > 0 and probe["nodes"] > 0
    digests = {key: run["actions_digest"] for key, run in stored["runs"].items()}
    assert_page_digests(markdown, digests, {key: tmp_path / "runs" / key for key in digests})
