"""``dreamwalker experiments grounding`` on the tiny benchmark: its rows, its pairs, the page."""

from __future__ import annotations

import json

import pytest

from dreamwalker.experiments.grounding import (
    TRAINED_VARIANTS,
    GroundingVariant,
    claimed_pairs,
    default_variants,
    plan_rows,
    run_grounding_experiment,
)


def test_every_variant_is_paired_with_the_preset_agents_own_f_d():
    variants = default_variants("cpu")
    assert variants[0].checkpoint == "distance_cpu_imagined"
    assert set(TRAINED_VARIANTS) <= set(variants)
    rows = plan_rows(variants)
    assert len(rows) == 4 * len(variants)
    pairs = claimed_pairs(rows)
    references = {p.reference for p in pairs}
    assert all(r.startswith(("tuned greedy, shipped", "Dreamwalker")) for r in references)
    assert {p.metric for p in pairs} == {"sr", "spl"}
    assert len(pairs) == 2 * 3 * (len(variants) - 1)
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
