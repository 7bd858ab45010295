"""``dreamwalker experiments levers`` on the tiny benchmark: its rows, its pairs, the page."""

from __future__ import annotations

import json

import pytest

from dreamwalker.evaluation.session import eval_config
from dreamwalker.experiments.levers import (
    BASE_RULES,
    claimed_pairs,
    plan_rows,
    run_levers_experiment,
    tuned_row,
)


def test_every_row_spells_out_its_rules_so_it_means_the_same_whatever_the_defaults():
    rows = {row.key: row for row in plan_rows("cpu")}
    for key in ("dw", "dw_nb", "dw_nb_stop", "dw_h0", "dw_true1"):
        paths = [path for path, _ in rows[key].settings]
        assert all(path in paths for path, _ in BASE_RULES), key
    # Each lever row differs from the one before it in that lever alone.
    order = ["dw", "dw_nb", "dw_nb_stop", "dw_nb_stop_prog", "dw_nb_stop_prog_q"]
    changed = []
    for before, after in zip(order, order[1:], strict=False):
        a, b = dict(rows[before].settings), dict(rows[after].settings)
        changed.append(sorted(k for k in b if a.get(k) != b[k]))
    assert changed == [
        ["agent.scope"],
        ["agent.search.root_stops", "agent.stop_probability"],
        ["agent.search.reward"],
        ["agent.search.root_choice"],
    ]
    # The calibrated stop borrows tuned greedy's threshold.
    threshold = eval_config("cpu", {}).agent.tuned_greedy.stop_probability
    assert dict(rows["dw_nb_stop"].settings)["agent.stop_probability"] == threshold
    # The F_d the levers were chosen with, whatever the preset's F_d has become since; the
    # first-phase row keeps its own.
    for row in rows.values():
        distance = dict(row.settings)["agent.checkpoints.distance"]
        assert distance == (
            "distance_cpu" if row.key == "greedy_phase1" else "distance_cpu_imagined"
        )
        config = eval_config("cpu", {}, row.assignments())
        assert config.agent.checkpoints.distance == distance
    assert eval_config("cpu", {}).agent.checkpoints.distance != "distance_cpu_imagined"
    unpinned = [r for r in plan_rows("test") if r.key != "greedy_phase1"]
    assert all("agent.checkpoints.distance" not in dict(r.settings) for r in unpinned)


def test_the_preset_names_a_tuned_row_and_the_pairs_judge_against_it():
    tuned = tuned_row("cpu")
    assert tuned is not None and tuned.agent == "greedy"
    pairs = claimed_pairs("cpu", plan_rows("cpu"))
    against_tuned = [p for p in pairs if p.reference == tuned.label]
    assert {p.metric for p in against_tuned} == {"sr", "spl"}
    assert any(p.row.startswith("Dreamwalker, the cpu agent") for p in against_tuned)


def test_the_page_shows_finished_rows_and_names_the_rest(tiny_benchmark, tmp_path):
    out = tmp_path / "levers.md"
    markdown = run_levers_experiment(
        data=tiny_benchmark,
        preset="test",
        runs=tmp_path / "runs",
        out=out,
        workers=1,
        only=["greedy_shipped", "greedy_off_p70", "dw"],
    )
    assert "greedy as shipped (patience 2, stop at 0.5)" in markdown
    assert "not run yet: " in markdown and "+ neighbour scope" in markdown
    stored = json.loads(out.with_suffix(".json").read_text())
    assert set(stored["runs"]) == {"greedy_shipped", "greedy_off_p70", "dw"}
    assert stored["runs"]["greedy_off_p70"]["settings"] == [
        "agent.greedy.patience=none",
        "agent.greedy.stop_probability=0.7",
    ]


def test_an_unknown_row_is_one_line(tiny_benchmark, tmp_path):
    with pytest.raises(ValueError, match="unknown run 'dw_magic'"):
        run_levers_experiment(
            data=tiny_benchmark,
            preset="test",
            runs=tmp_path / "runs",
            out=tmp_path / "levers.md",
            workers=1,
            only=["dw_magic"],
        )
