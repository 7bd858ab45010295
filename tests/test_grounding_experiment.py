"""``dreamwalker experiments grounding`` on the tiny benchmark: its rows, its pairs, the page."""

from __future__ import annotations

import json

import pytest

from dreamwalker.experiments.grounding import (
    AGENTS,
    TRAINED_VARIANTS,
    GroundingVariant,
    claimed_pairs,
    default_variants,
    plan_rows,
    run_grounding_experiment,
)


def test_every_variant_is_paired_with_the_variant_it_adds_a_lever_to():
    variants = default_variants("cpu")
    assert variants[0].checkpoint == "distance_cpu_imagined"
    assert set(TRAINED_VARIANTS) <= set(variants)
    rows = plan_rows(variants)
    assert len(rows) == len(AGENTS) * len(variants)
    pairs = claimed_pairs(rows)
    labels = {(row.variant.key, row.agent_key): row.label for row in rows}
    assert {p.metric for p in pairs} == {"sr", "spl"}
    # The first phase against both phases; a first-phase lever against the first phase;
    # hard negatives against what they are added to. The swapped runs are not paired.
    for variant, reference in (
        ("phase1", "both_phases"),
        ("colours_open", "phase1"),
        ("colours_open_neg", "colours_open"),
        ("transformer", "phase1"),
        ("data10x", "phase1"),
        ("data10x_imagined", "data10x"),
    ):
        for agent in ("tuned", "dw", "dw_h0"):
            found = [p for p in pairs if p.row == labels[(variant, agent)]]
            assert {p.reference for p in found} == {labels[(reference, agent)]}
    assert not any("swapped" in p.row or "stop probability 0." in p.row for p in pairs)
    for row in rows:
        assert row.assignments()[0] == f"agent.checkpoints.distance={row.variant.checkpoint}"


def test_the_page_shows_finished_rows_and_names_untrained_variants(tiny_benchmark, tmp_path):
    missing = GroundingVariant("later", "a later F_d", str(tmp_path / "none.safetensors"), "x")
    variants = (*default_variants("test"), missing)
    out = tmp_path / "grounding.md"
    markdown = run_grounding_experiment(
        data=tiny_benchmark,
        preset="test",
        runs=tmp_path / "runs",
        out=out,
        workers=1,
        only=["shipped_tuned", "shipped_tuned_swapped"],
        variants=variants,
    )
    assert "Not trained yet: a later F_d" in markdown
    assert "tuned greedy, shipped F_d (distance_test)" in markdown
    stored = json.loads(out.with_suffix(".json").read_text())
    run = stored["runs"]["shipped_tuned"]
    assert 0.0 <= run["sibling_right"] <= 1.0 or run["sibling_right"] != run["sibling_right"]
    assert 0.0 <= run["never_within"] <= 1.0
    assert stored["untrained"] == ["later"]
    assert "shipped_dw" in stored["missing"]
    swapped = stored["runs"]["shipped_tuned_swapped"]
    if run["sr"] > 0:
        assert stored["swapped_sr_cost"]["shipped"] == pytest.approx(1 - swapped["sr"] / run["sr"])
    # The swapped run really read other instructions: its folder says so.
    config = json.loads((tmp_path / "runs" / "shipped_tuned_swapped" / "config.json").read_text())
    assert config["identity"]["swap_instructions"] is True
