"""``experiments paper`` (Tables 1-4 and Fig. 3) on the tiny benchmark with the test preset: the
plan, the page and its findings, resuming, the Fig. 3 probe and the episode spread."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from dreamwalker.cli import app
from dreamwalker.commands.evaluate import load_run, split_episodes, spread_episodes
from dreamwalker.commands.paper_experiments import (
    PAPER_EXPERIMENTS,
    PaperExperimentsConfig,
    plan_runs,
    run_order,
    run_paper_experiments,
)
from dreamwalker.commands.paper_tables import findings, standard_error
from dreamwalker.planning.true_distance_mix import TrueDistanceMix

TORCH_THREADS = 1
"""One torch thread for the whole module (``conftest.module_torch_threads``)."""


def test_the_plan_shares_runs_between_tables_and_horizon_zero_is_greedy():
    plan = plan_runs(PAPER_EXPERIMENTS["cpu"])
    order = run_order(plan)
    keys = [s.key for s in order]
    assert len(keys) == len(set(keys))  # each run once
    default = plan["table2"][0]
    assert (default.iterations, default.horizon, default.imagination) == (50, 4, "learned")
    # The default Dreamwalker row is the same run in Tables 1 (val_unseen), 2, 3, 4 and Fig. 3.
    for table in ("table3", "table4", "fig3"):
        assert default.key in {s.key for s in plan[table]}
    assert default.key in {s.key for s in plan["table1"]}
    assert plan["table4"][0].agent == "greedy"  # horizon 0
    assert order[0].key == default.key  # the ablations' Dreamwalker comes first
    assert {s.split for s in plan["table1"]} == {"val_seen", "val_unseen", "test"}
    with pytest.raises(ValueError, match="default"):
        PaperExperimentsConfig(iterations=(10, 30))


def test_standard_error_and_findings_judge_differences_against_noise():
    assert standard_error(0.5, 100) == pytest.approx(0.05)
    assert math.isnan(standard_error(0.5, 0))
    plan = plan_runs(PAPER_EXPERIMENTS["test"])

    def metrics(sr: float, count: int = 100) -> dict:
        return {"sr": sr, "count": count, "ne": 1.0, "tl": 1.0, "osr": sr, "spl": sr}

    done = {s.key: metrics(0.3) for specs in plan.values() for s in specs}
    for s in plan["table1"]:
        if s.agent == "dreamwalker":
            done[s.key] = metrics(0.6)
    lines = " ".join(findings(plan, done))
    assert "val_unseen 60.0 vs 30.0 (yes, by more than one standard error)" in lines
    done[plan["table2"][1].key] = metrics(0.1)  # perfect imagination below learned
    assert "does not hold" in " ".join(findings(plan, done))
    greedy = next(s for s in plan["table1"] if s.agent == "greedy")
    done[greedy.key] = metrics(0.58)  # two points: within one standard error (~4.9)
    assert "within noise" in " ".join(findings(plan, done))
    assert findings(plan, {}) == []  # nothing judged before its runs are done


def test_paper_experiments_write_the_page_and_resume(tiny_benchmark, tmp_path):
    out = tmp_path / "docs" / "results" / "paper.md"
    images = tmp_path / "docs" / "images"
    runs = tmp_path / "runs"
    kwargs = dict(data=tiny_benchmark, preset="test", runs=runs, out=out, images=images, workers=1)
    markdown = run_paper_experiments(**kwargs)
    plan = plan_runs(PAPER_EXPERIMENTS["test"])
    total = len(run_order(plan))
    assert f"{total} of {total} runs are done" in markdown
    for title in ("Table 1: val_unseen", "Table 2", "Table 3", "Table 4", "Fig. 3", "Fig. 5"):
        assert title in markdown
    assert "not run yet" not in markdown
    assert (images / "paper_search.png").stat().st_size > 0
    assert (images / "paper_fig3.png").stat().st_size > 0
    stored = json.loads(out.with_suffix(".json").read_text())
    assert len(stored["runs"]) == total
    default = plan["table2"][0]
    assert stored["runs"][default.key]["s_per_step"] > 0  # planning time was recorded
    # Every run can be rebuilt (the report's entry point) from what it recorded.
    setup = load_run(runs / default.key)
    assert setup.agent == "dreamwalker" and setup.agent_kwargs["search"]["iterations"] == 4
    # True distances (Fig. 3, p = 1) do not plan worse than the learned F_d here.
    fig3 = {s.true_distance_fraction: stored["runs"][s.key]["sr"] for s in plan["fig3"]}
    assert fig3[1.0] >= fig3[0.0]
    # A second call runs nothing: the episode files stay as they were.
    files = {p: p.stat().st_mtime_ns for p in runs.glob("*/episodes.jsonl")}
    assert len(files) == total
    assert run_paper_experiments(**kwargs) == markdown
    assert files == {p: p.stat().st_mtime_ns for p in runs.glob("*/episodes.jsonl")}


def test_unknown_table_is_one_line(tiny_benchmark, tmp_path):
    result = CliRunner().invoke(
        app,
        ["experiments", "paper", "--preset", "test", "--data", str(tiny_benchmark),
         "--runs", str(tmp_path / "runs"), "--out", str(tmp_path / "p.md"),
         "--images", str(tmp_path), "--only", "table9"],
    )  # fmt: skip
    assert result.exit_code == 2 and "unknown table 'table9'" in result.output


def test_spread_episodes_cover_the_split_evenly(tiny_benchmark):
    episodes = split_episodes(tiny_benchmark, "val_unseen")
    assert spread_episodes(episodes, None) == episodes
    assert spread_episodes(episodes, len(episodes) + 5) == episodes
    picked = spread_episodes(episodes, 3)
    assert len(picked) == 3 and picked[0] is episodes[0]
    positions = [episodes.index(e) for e in picked]
    assert positions == sorted(positions)
    assert max(np.diff(positions)) - min(np.diff(positions)) <= 1  # even gaps
    scenes = {e.scene_id for e in episodes}
    if len(scenes) > 1:
        assert {e.scene_id for e in spread_episodes(episodes, len(scenes) * 2)} == scenes


class LineGraph:
    """A stand-in graph: ``n`` nodes on a line at x = 0.5 m steps (only what the mix reads)."""

    def __init__(self, n: int):
        self.num_nodes = n

    def world_position(self, i: int) -> np.ndarray:
        return np.array([0.5 * i, 0.0])


def test_true_distance_mix_replaces_a_fixed_share_of_places():
    graph = LineGraph(400)
    estimates = np.full(400, 9.0)

    def true(g, i):
        return math.inf if i == 7 else float(i)

    assert np.array_equal(TrueDistanceMix(0.0, true)(graph, estimates), estimates)
    full = TrueDistanceMix(1.0, true)(graph, estimates)
    assert full[7] == 9.0  # off the navigable area: the estimate is kept
    assert full[8] == 8.0 and full[399] == 399.0
    half = TrueDistanceMix(0.5, true, seed=3)
    mixed = half(graph, estimates)
    share = np.mean(mixed != 9.0)
    assert 0.4 < share < 0.6
    assert np.array_equal(half(graph, estimates), mixed)  # the same places every call
    other = TrueDistanceMix(0.5, true, seed=4)(graph, estimates)
    assert not np.array_equal(other, mixed)  # the seed picks the places
    with pytest.raises(ValueError, match="fraction"):
        TrueDistanceMix(1.5, true)
