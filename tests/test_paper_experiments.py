"""``experiments paper`` (Tables 1-4 and Fig. 3) on the tiny benchmark with the test preset: the
plan, the page and its findings, resuming, the Fig. 3 probe and the episode spread."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from typer.testing import CliRunner

from dreamwalker.cli import app
from dreamwalker.config import preset
from dreamwalker.evaluation.errors import EvaluationError
from dreamwalker.evaluation.paired import PairingError
from dreamwalker.evaluation.session import load_run, split_episodes, spread_episodes
from dreamwalker.experiments.paper import run_paper_experiments
from dreamwalker.experiments.paper_comparisons import judged, plan_comparisons
from dreamwalker.experiments.paper_findings import findings
from dreamwalker.experiments.paper_plan import (
    PAPER_EXPERIMENTS,
    PaperExperimentsConfig,
    plan_runs,
    run_order,
)
from dreamwalker.planning.true_distance_mix import TrueDistanceMix
from page_digests import assert_page_digests

TORCH_THREADS = 1
"""One torch thread for the whole module (``conftest.module_torch_threads``)."""


def test_the_plan_shares_runs_between_tables_and_horizon_zero_is_dreamwalker():
    cpu = PAPER_EXPERIMENTS["cpu"]
    plan = plan_runs(cpu, 288)
    order = run_order(plan)
    keys = [s.key for s in order]
    assert len(keys) == len(set(keys))  # each run once
    default = plan["table2"][0]
    # The cpu preset's agent: the paper's 50 iterations, the horizon chosen on val_unseen.
    assert (default.iterations, default.horizon, default.imagination) == (50, 2, "learned")
    assert default.horizon == preset("cpu").agent.search.horizon
    # The default Dreamwalker row is the same run in Tables 2, 3, 4 and Fig. 3, and (while the
    # ablation subset is the whole split) in Table 1.
    for table in ("table3", "table4", "fig3"):
        assert default.key in {s.key for s in plan[table]}
    assert default.key in {s.key for s in plan["table1"]}
    # Horizon 0 is Dreamwalker without look-ahead, not the greedy agent; while the ablation
    # subset is the whole split it is Table 1's val_unseen horizon-0 run.
    (h0,) = [s for s in plan["table4"] if s.horizon == 0]
    assert h0 == replace(default, horizon=0) and h0.agent == "dreamwalker"
    assert "greedy" not in {s.agent for s in plan["table4"]}
    assert h0.key in {s.key for s in plan["table1"]}
    assert order[0].key == default.key  # the ablations' Dreamwalker comes first
    assert {s.split for s in plan["table1"]} == {"val_seen", "val_unseen", "test"}
    for split in ("val_seen", "val_unseen", "test"):
        rows = [s for s in plan["table1"] if s.split == split]
        assert [(s.agent, s.horizon) for s in rows] == [
            ("random", None), ("forward", None), ("greedy", None), ("tuned-greedy", None),
            ("dreamwalker", 0), ("dreamwalker", 2),
        ]  # fmt: skip
    # The old rows keep their folders; tuned greedy's is a plain folder name.
    assert {"greedy_test_all", "dreamwalker_learned_it50_h2_test_all"} <= set(keys)
    assert "tuned-greedy_val_unseen_all" in keys
    assert "dreamwalker_learned_it50_h0_val_unseen_all" in keys
    # Table 1's held-out runs are its last, after the ablations; the probes come after.
    table1 = [s for s in order if s.key in {t.key for t in plan["table1"]}]
    first_test = next(i for i, s in enumerate(table1) if s.split == "test")
    assert {s.split for s in table1[first_test:]} == {"test"} and len(table1[first_test:]) == 6
    assert run_order(plan) == order  # deterministic
    # Table 2 keeps the greedy agent as shipped.
    assert [s.agent for s in plan["table2"]][-1] == "greedy"
    with pytest.raises(ValueError, match="default"):
        PaperExperimentsConfig(iterations=(10, 30))
    with pytest.raises(ValueError, match="development split"):
        PaperExperimentsConfig(ablation_split="test")


def test_episode_selection_follows_the_protocol():
    """Table 1: every episode of every split; ablations: a spread subset of val_unseen of at
    least 300 episodes (or all of it), written in terms of the split; no knob probe on test."""
    cpu = PAPER_EXPERIMENTS["cpu"]
    assert cpu.ablation_episodes(288) is None  # smaller than 300: the whole split
    assert cpu.ablation_episodes(500) == 300
    assert cpu.ablation_episodes(1000) == 600  # the share grows with the split
    assert PAPER_EXPERIMENTS["paper"].ablation_episodes(1839) is None
    plan = plan_runs(cpu, 500)
    assert all(s.episodes is None for s in plan["table1"])
    for table in ("table2", "table3", "table4", "fig3", "stop", "rollout"):
        assert {(s.split, s.episodes) for s in plan[table]} == {("val_unseen", 300)}
    assert {s.split for s in plan["patience"]} == {"val_seen", "val_unseen"}
    assert "test" not in {s.split for s in plan["patience"]}
    # A subset of val_unseen is not Table 1's val_unseen run.
    assert plan["table2"][0].key not in {s.key for s in plan["table1"]}


def synthetic_records(plan, successes) -> dict[str, list[dict]]:
    """Episode records for every run of ``plan``: 60 episodes per split in 12 houses, with
    ``successes(spec, i)`` (0/1) as SR and 0.8 of it as SPL."""
    records = {}
    for spec in {s.key: s for specs in plan.values() for s in specs}.values():
        records[spec.key] = [
            {
                "episode_id": f"{spec.split}-{i}",
                "scene_id": f"house/{spec.split}-{i % 12}",
                "metrics": {
                    "sr": float(successes(spec, i)),
                    "osr": 0.0,
                    "spl": 0.8 * successes(spec, i),
                    "ne": 1.0,
                },
            }
            for i in range(60)
        ]
    return records


def judge(plan, successes) -> str:
    comparisons = plan_comparisons(plan, 50, 4)
    return "\n".join(findings(comparisons, judged(comparisons, synthetic_records(plan, successes))))


def table1_keys(plan, agent, horizon=None) -> set[str]:
    return {
        s.key
        for s in plan["table1"]
        if s.agent == agent and (horizon is None or s.horizon == horizon)
    }


def test_findings_judge_claims_by_paired_house_intervals():
    plan = plan_runs(PAPER_EXPERIMENTS["cpu"], 288)
    table1_dw = table1_keys(plan, "dreamwalker", horizon=2)

    def planning_wins(spec, i):  # Dreamwalker succeeds everywhere, the rest in odd houses
        return 1 if spec.key in table1_dw else i % 2

    lines = judge(plan, planning_wins)
    test_lines = [line for line in lines.splitlines() if "test (held out)" in line]
    assert len(test_lines) == 6  # three references, SR and SPL each
    # The difference is +1 in the 6 even houses, 0 in the odd ones: a draw's mean is the share
    # of even houses drawn, whose 2.5th / 97.5th percentiles are 3 / 12 and 9 / 12.
    for reference in ("tuned greedy", "Dreamwalker at horizon 0", "greedy selection as shipped"):
        sr_line, spl_line = (line for line in test_lines if f"\u2212 {reference} (" in line)
        assert sr_line == (
            f"  - test (held out): Dreamwalker \u2212 {reference} (claimed higher): +50.0 SR "
            "[+25.0, +75.0] over 60 episodes in 12 houses: holds."
        )
        assert spl_line == (  # SPL is 0.8 of SR in these records: 0.8 of each number
            f"  - test (held out): Dreamwalker \u2212 {reference} (claimed higher): +40.0 SPL "
            "[+20.0, +60.0] over 60 episodes in 12 houses: holds."
        )
        assert f"claimed SR and SPL Dreamwalker > {reference} on each split" in lines
    # The headline pair comes first; the paper's one greedy number is its greedy selection.
    heads = [line for line in lines.splitlines() if line.startswith("- **Table 1")]
    assert heads[0].startswith("- **Table 1, Dreamwalker against tuned greedy (the headline pair)")
    assert "the paper has no tuned greedy" in heads[0]
    assert "against itself at horizon 0" in heads[1] and "has no horizon-0 row" in heads[1]
    assert heads[2].endswith(
        "(the paper, val_unseen SR: Dreamwalker 49 against its greedy selection 42)."
    )
    assert "val_seen (development): Dreamwalker" in lines
    # The sentence order puts the held-out split first.
    assert lines.index("test (held out)") < lines.index("val_seen (development)")

    perfect = plan["table2"][1]
    assert perfect.imagination == "perfect"

    def perfect_below(spec, i):  # perfect imagination fails where learned succeeds
        return 0 if spec.key == perfect.key else 1

    lines = judge(plan, perfect_below)
    assert "Perfect Imagination" not in lines  # names come from the comparisons
    assert "perfect \u2212 learned (claimed higher): \u2212100.0 SR" in lines
    table2 = next(line for line in lines.splitlines() if "imagination variants" in line)
    assert table2.endswith("parts together: fails.")

    def one_house_apart(spec, i):  # Dreamwalker wins in one house of 12 only: undecided
        if spec.key in table1_dw:
            return 1 if i % 12 == 0 else i % 2
        return i % 2

    lines = judge(plan, one_house_apart)
    test_line = next(line for line in lines.splitlines() if "test (held out)" in line)
    assert "tuned greedy" in test_line
    assert test_line.endswith(": undecided.") and "+8.3 SR [+0.0, " in test_line  # touches 0
    comparisons = plan_comparisons(plan, 50, 4)
    assert findings(comparisons, {}) == []  # nothing judged before its runs are done


def test_table1_pairs_dreamwalker_with_tuned_greedy_horizon_zero_and_shipped_greedy():
    """Each pair is judged on its own numbers: Dreamwalker succeeds everywhere; tuned greedy
    fails in half the houses, Dreamwalker at horizon 0 nowhere, greedy as shipped everywhere."""
    plan = plan_runs(PAPER_EXPERIMENTS["cpu"], 288)
    tuned, h0 = table1_keys(plan, "tuned-greedy"), table1_keys(plan, "dreamwalker", horizon=0)
    shipped = table1_keys(plan, "greedy")

    def successes(spec, i):
        if spec.key in tuned:
            return i % 2  # fails in the 6 even houses of 12
        return 0 if spec.key in shipped else 1

    table1 = plan_comparisons(plan, 50, 2)["table1"]
    assert [(c.reference_name, c.metric) for c in table1 if c.row.split == "test"] == [
        ("tuned greedy", "sr"), ("tuned greedy", "spl"),
        ("Dreamwalker at horizon 0", "sr"), ("Dreamwalker at horizon 0", "spl"),
        ("greedy selection as shipped", "sr"), ("greedy selection as shipped", "spl"),
    ]  # fmt: skip
    assert all(c.claim == "greater" and c.row.horizon == 2 for c in table1)
    assert {c.reference.key for c in table1 if c.reference.agent == "dreamwalker"} == h0
    lines = judge(plan, successes).splitlines()
    val_unseen = [line for line in lines if line.startswith("  - val_unseen")]
    assert val_unseen[0] == (
        "  - val_unseen (development): Dreamwalker \u2212 tuned greedy (claimed higher): +50.0 SR "
        "[+25.0, +75.0] over 60 episodes in 12 houses: holds."
    )
    assert val_unseen[2] == (
        "  - val_unseen (development): Dreamwalker \u2212 Dreamwalker at horizon 0 (claimed "
        "higher): +0.0 SR [+0.0, +0.0] over 60 episodes in 12 houses: undecided."
    )
    assert val_unseen[4] == (
        "  - val_unseen (development): Dreamwalker \u2212 greedy selection as shipped (claimed "
        "higher): +100.0 SR [+100.0, +100.0] over 60 episodes in 12 houses: holds."
    )


def test_the_page_names_tuned_greedy_and_horizon_zero(tmp_path):
    """Table 1's rows and paired columns, the paper's one greedy row, and Table 4's horizon 0
    as Dreamwalker without look-ahead (from synthetic records)."""
    from dreamwalker.experiments.paper_tables import paper_markdown

    plan = plan_runs(PAPER_EXPERIMENTS["cpu"], 288)
    table1_dw = table1_keys(plan, "dreamwalker", horizon=2)
    records = synthetic_records(plan, lambda spec, i: 1 if spec.key in table1_dw else i % 2)
    comparisons = plan_comparisons(plan, 50, 2)
    metrics = {"ne": 1.0, "tl": 9.0, "sr": 0.5, "osr": 0.5, "spl": 0.4}
    done = {key: {**metrics, "stopped": 1.0, "out_of_actions": 0.0} for key in records}
    markdown = paper_markdown(
        plan, done, comparisons, judged(comparisons, records), data=tmp_path / "bench",
        preset="cpu", images=tmp_path / "images", out=tmp_path / "paper.md",
    )  # fmt: skip
    table1 = markdown[markdown.index("## Table 1: val_unseen") : markdown.index("## Table 1: test")]
    assert "| Dreamwalker − row, SR [95 % CI] | Dreamwalker − row, SPL [95 % CI] |" in table1
    cells = {
        line.split(" | ")[0][2:]: line for line in table1.splitlines() if line.startswith("| ")
    }
    assert cells["tuned greedy"].endswith("| +50.0 [+25.0, +75.0] | +40.0 [+20.0, +60.0] |")
    assert cells["Dreamwalker at horizon 0"].endswith(
        "| +50.0 [+25.0, +75.0] | +40.0 [+20.0, +60.0] |"
    )
    assert cells["greedy selection as shipped"].endswith(
        "| +50.0 [+25.0, +75.0] | +40.0 [+20.0, +60.0] |"
    )
    assert cells["Dreamwalker"].endswith("| — | — |")
    assert cells["random"].endswith("|  |  |")
    assert "| *paper: greedy selection (R2R-CE)* |  |  | *42* |" in table1
    assert "| *paper: Dreamwalker (R2R-CE)* |  |  | *49* |" in table1
    test = markdown[markdown.index("## Table 1: test") : markdown.index("## Table 2")]
    assert "paper: greedy selection" not in test  # the paper's greedy row is val_unseen only
    assert "tuned greedy" in test and "Dreamwalker at horizon 0" in test
    table4 = markdown[markdown.index("## Table 4") :]
    assert "| 0 (no look-ahead) |" in table4 and "0 (greedy selection)" not in table4


def test_mismatched_runs_are_not_compared(tmp_path):
    plan = plan_runs(PAPER_EXPERIMENTS["cpu"], 288)
    comparisons = plan_comparisons(plan, 50, 4)
    records = synthetic_records(plan, lambda spec, i: i % 2)
    greedy = next(s for s in plan["table1"] if s.agent == "greedy" and s.split == "test")
    records[greedy.key] = records[greedy.key][:-1]
    with pytest.raises(PairingError, match="ran different episodes"):
        judged(comparisons, records)


def test_paper_experiments_write_the_page_and_resume(tiny_benchmark, tmp_path):
    out = tmp_path / "docs" / "results" / "paper.md"
    images = tmp_path / "docs" / "images"
    runs = tmp_path / "runs"
    kwargs = dict(data=tiny_benchmark, preset="test", runs=runs, out=out, images=images, workers=1)
    markdown = run_paper_experiments(**kwargs)
    plan = plan_runs(PAPER_EXPERIMENTS["test"], len(split_episodes(tiny_benchmark, "val_unseen")))
    total = len(run_order(plan))
    assert f"{total} of {total} runs are done" in markdown
    assert "leaves out" not in markdown  # every table is on the page
    for title in ("Table 1: val_unseen", "Table 2", "Table 3", "Table 4", "Fig. 3", "Fig. 5"):
        assert title in markdown
    assert "not run yet" not in markdown
    assert "±" not in markdown and "standard error" not in markdown
    assert "Dreamwalker − row, SR [95 % CI]" in markdown and "| reference |" in markdown
    assert "Dreamwalker − row, SPL [95 % CI]" in markdown
    for name in ("tuned greedy", "Dreamwalker at horizon 0", "greedy selection as shipped"):
        assert f"| {name} |" in markdown  # Table 1's rows
    assert "| 0 (no look-ahead) |" in markdown and "(greedy selection)" not in markdown
    assert (images / "paper_search.png").stat().st_size > 0
    assert (images / "paper_fig3.png").stat().st_size > 0
    stored = json.loads(out.with_suffix(".json").read_text())
    assert len(stored["runs"]) == total
    default = plan["table2"][0]
    assert stored["runs"][default.key]["s_per_step"] > 0  # planning time was recorded
    # Golden actions: every run's digest, on the page and in its JSON, is its summary's.
    digests = {key: run["actions_digest"] for key, run in stored["runs"].items()}
    assert_page_digests(markdown, digests, {key: runs / key for key in stored["runs"]})
    # Every claimed comparison is judged and stored, and its sentence is on the page.
    claimed = plan_comparisons(plan, 4, 2)
    assert len(stored["comparisons"]) == sum(len(cs) for cs in claimed.values())
    for comparison in stored["comparisons"]:
        assert comparison["verdict"] in {"holds", "fails", "undecided"}
        assert comparison["low"] <= comparison["difference"] <= comparison["high"]
        assert comparison["episodes"] == 1 and comparison["houses"] == 1
        assert comparison["sentence"].split(": ")[1] in markdown
    # Every run can be rebuilt (the report's entry point) from what it recorded.
    setup = load_run(runs / default.key)
    assert setup.agent == "dreamwalker" and setup.config.agent.search.iterations == 4
    # True distances (Fig. 3, p = 1) do not plan worse than the learned F_d here.
    fig3 = {s.true_distance_fraction: stored["runs"][s.key]["sr"] for s in plan["fig3"]}
    assert fig3[1.0] >= fig3[0.0]
    # A second call runs nothing: the episode files stay as they were.
    files = {p: p.stat().st_mtime_ns for p in runs.glob("*/episodes.jsonl")}
    assert len(files) == total
    assert run_paper_experiments(**kwargs) == markdown
    assert files == {p: p.stat().st_mtime_ns for p in runs.glob("*/episodes.jsonl")}
    # A finished folder made with another setting is refused, never reused for this one.
    recorded_path = runs / default.key / "config.json"
    recorded = json.loads(recorded_path.read_text())
    recorded["identity"]["setting"]["search"]["horizon"] = 7
    recorded_path.write_text(json.dumps(recorded))
    with pytest.raises(EvaluationError, match=r"identity\.setting\.search\.horizon is 7 there"):
        run_paper_experiments(**kwargs)


def test_write_only_runs_nothing_and_says_what_is_missing(tiny_benchmark, tmp_path):
    runs = tmp_path / "runs"
    markdown = run_paper_experiments(
        data=tiny_benchmark, preset="test", runs=runs, out=tmp_path / "paper.md",
        images=tmp_path / "images", workers=1, only=["table1"], write_only=True,
    )  # fmt: skip
    assert not list(runs.glob("*/episodes.jsonl"))
    assert "0 of" in markdown and "not run yet" in markdown
    # The page says which tables it leaves out, and how to write it again as it is.
    assert "`dreamwalker experiments paper --preset test --only table1`" in markdown
    assert "it leaves out table2, table3, table4, fig3" in markdown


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


def test_table2_runs_the_phase_of_f_d_the_agent_does_not_use_and_claims_the_second_better():
    """An agent on F_d after both training phases (a shipped name, not a path) gets the first
    phase alone in Table 2, claimed lower; an agent on the first phase gets the second, claimed
    higher. The cpu agent plans with F_d trained on ten times the houses, which has no second
    phase, so its Table 2 has no phase row."""
    from dreamwalker.checkpoint_io import SHIPPED_DIR, checkpoint_path
    from dreamwalker.experiments.paper_plan import other_phase_distance

    assert preset("cpu").agent.checkpoints.distance == "distance_cpu_data10x"
    assert (
        checkpoint_path("distance_cpu_data10x") == SHIPPED_DIR / "distance_cpu_data10x.safetensors"
    )
    assert checkpoint_path("runs/x/round_2.safetensors").parts[:2] == ("runs", "x")
    assert other_phase_distance("cpu") is None  # another checkpoint than either phase's
    assert other_phase_distance("test") is None  # the test preset ships one phase only

    for other, claim, row in (
        ("distance_cpu", "less", "first-phase F_d"),
        ("distance_cpu_imagined", "greater", "second-phase F_d"),
    ):
        plan = plan_runs(PAPER_EXPERIMENTS["cpu"], 288, other)
        extra = [s for s in plan["table2"] if s.distance is not None]
        assert [s.distance for s in extra] == [other]
        (phase,) = [c for c in plan_comparisons(plan, 50, 2)["table2"] if c.row.distance]
        assert (phase.claim, phase.row_name, phase.reference.distance) == (claim, row, None)
        assert f"_{other}_val_unseen_" in extra[0].key  # its own folder
