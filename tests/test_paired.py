"""Paired comparisons (``evaluation.paired``): matching by episode, the house bootstrap, the
verdict, and the ``compare`` command."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from dreamwalker.cli import app
from dreamwalker.evaluation.paired import (
    FAILS,
    HOLDS,
    UNDECIDED,
    PairingError,
    bootstrap_interval,
    combined_verdict,
    compare_records,
    compare_runs,
    signed,
    verdict,
)


def record(episode_id, house: str, sr: float, ne: float = 2.0) -> dict:
    """One ``episodes.jsonl`` line with only what a comparison reads."""
    metrics = {"sr": sr, "osr": sr, "spl": 0.5 * sr, "ne": ne}
    return {"episode_id": episode_id, "scene_id": house, "metrics": metrics}


def runs_of(successes_a, successes_b, houses) -> tuple[list[dict], list[dict]]:
    a = [record(i, h, s) for i, (h, s) in enumerate(zip(houses, successes_a, strict=True))]
    b = [record(i, h, s) for i, (h, s) in enumerate(zip(houses, successes_b, strict=True))]
    return a, b


def write_run(folder, records) -> None:
    folder.mkdir(parents=True)
    (folder / "episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))


def test_a_constant_difference_gives_a_zero_width_interval_at_that_value():
    houses = [f"house/{i % 7}" for i in range(60)]
    a, b = runs_of([1.0] * 30 + [0.0] * 30, [0.0] * 30 + [-1.0] * 30, houses)
    # Every episode: A − B = 1 (SR values here need not be 0/1 for the statistics).
    result = compare_records(a, b)
    assert result.difference == pytest.approx(1.0)
    assert result.low == pytest.approx(1.0, abs=1e-12)
    assert result.high == pytest.approx(1.0, abs=1e-12)
    assert (result.episodes, result.houses, result.verdict) == (60, 7, HOLDS)
    assert result.mean_a == pytest.approx(0.5) and result.mean_b == pytest.approx(-0.5)
    assert compare_records(a, b, claim="less").verdict == FAILS


def test_a_single_house_decides_nothing():
    # The same constant difference in one house: the interval is [1, 1], but every draw is
    # that house, so nothing is known of other houses.
    a, b = runs_of([1.0] * 20, [0.0] * 20, ["house/1"] * 20)
    result = compare_records(a, b)
    assert (result.low, result.high, result.houses) == (1.0, 1.0, 1)
    assert result.verdict == UNDECIDED


def test_clustered_data_gives_a_wider_interval_than_the_episode_bootstrap():
    # 20 houses of 15 episodes; within a house every episode has the same difference, so
    # there are only 20 independent values, not 300.
    rng = np.random.default_rng(1)
    house_effect = rng.choice([-1.0, 0.0, 1.0], size=20)
    differences = np.repeat(house_effect, 15)
    houses = np.repeat(np.arange(20), 15)
    cluster = bootstrap_interval(differences, houses)
    naive = bootstrap_interval(differences, np.arange(len(differences)))
    assert cluster[1] - cluster[0] > 3.0 * (naive[1] - naive[0])
    mean = differences.mean()
    assert cluster[0] < mean < cluster[1] and naive[0] < mean < naive[1]


def test_each_draw_keeps_whole_houses():
    # Two houses: all-ones (3 episodes) and all-zeros (1 episode). A draw of houses gives a mean
    # of 0, 3/4 or 1 only (never e.g. 1/2, as drawing episodes could).
    from dreamwalker.evaluation.paired import bootstrap_means

    means = bootstrap_means([1.0, 1.0, 1.0, 0.0], ["h1", "h1", "h1", "h2"], draws=500)
    assert set(np.round(means, 6)) == {0.0, 0.75, 1.0}


def test_verdict_reads_the_interval_in_the_claimed_direction():
    assert verdict(0.01, 0.2, "greater") == HOLDS
    assert verdict(0.01, 0.2, "less") == FAILS
    assert verdict(-0.2, -0.01, "less") == HOLDS
    assert verdict(-0.2, -0.01, "greater") == FAILS
    assert verdict(-0.1, 0.3, "greater") == UNDECIDED
    assert verdict(0.0, 0.3, "greater") == UNDECIDED  # touching zero excludes nothing
    assert verdict(-0.3, 0.0, "less") == UNDECIDED
    with pytest.raises(ValueError, match="claim"):
        verdict(0.1, 0.2, "bigger")
    assert combined_verdict([HOLDS, HOLDS]) == HOLDS
    assert combined_verdict([HOLDS, UNDECIDED]) == UNDECIDED
    assert combined_verdict([HOLDS, UNDECIDED, FAILS]) == FAILS


def test_the_bootstrap_is_deterministic_with_its_seed():
    rng = np.random.default_rng(5)
    houses = [f"house/{i % 12}" for i in range(120)]
    a, b = runs_of(rng.integers(0, 2, 120) * 1.0, rng.integers(0, 2, 120) * 1.0, houses)
    first, again = compare_records(a, b), compare_records(a, b)
    assert (first.low, first.high) == (again.low, again.high)
    # Record order does not matter: episodes are matched and sorted by id.
    shuffled = compare_records(a[::-1], b[30:] + b[:30])
    assert (shuffled.low, shuffled.high) == (first.low, first.high)
    other = compare_records(a, b, seed=1)
    assert (other.low, other.high) != (first.low, first.high)
    assert first.draws == 4000 and first.seed == 0


def test_mismatched_episode_sets_raise_naming_both_runs():
    houses = ["house/1"] * 4
    a, b = runs_of([1, 0, 1, 0], [0, 0, 1, 1], houses)
    with pytest.raises(PairingError, match=r"only in runs/a: 3; only in runs/b: none"):
        compare_records(a, b[:3], names=("runs/a", "runs/b"))
    moved = [dict(r) for r in b]
    moved[0]["scene_id"] = "house/2"
    with pytest.raises(PairingError, match="different benchmarks"):
        compare_records(a, moved)
    with pytest.raises(PairingError, match="twice"):
        compare_records(a + a[:1], b)
    no_goal = [dict(r, metrics=None) for r in b]
    with pytest.raises(PairingError, match="held-back goals"):
        compare_records(a, no_goal)


def test_paired_section_lists_each_claim_with_its_number(tmp_path):
    from dreamwalker.experiments.paired_section import ClaimedPair, paired_section

    houses = [f"house/{i % 4}" for i in range(24)]
    a, b = runs_of([1.0] * 24, [0.0] * 24, houses)
    write_run(tmp_path / "a", a)
    write_run(tmp_path / "b", b)
    folders = {"greedy": tmp_path / "a", "random": tmp_path / "b"}
    pairs = [ClaimedPair("greedy", "random"), ClaimedPair("greedy", "oracle")]
    markdown, records = paired_section(pairs, folders)
    assert markdown == (
        "- greedy \u2212 random (claimed higher): +100.0 SR [+100.0, +100.0] over 24 episodes "
        "in 4 houses: holds.\n"
    )  # the pair without a run is left out
    assert [(r["row"], r["reference"], r["verdict"]) for r in records] == [
        ("greedy", "random", "holds")
    ]


def test_other_metrics_and_the_sentence():
    houses = ["house/1", "house/2", "house/3"] * 10
    a = [record(i, h, 1.0, ne=1.0) for i, h in enumerate(houses)]
    b = [record(i, h, 0.0, ne=4.0) for i, h in enumerate(houses)]
    ne = compare_records(a, b, metric="ne", claim="less")
    assert ne.metric == "ne" and ne.difference == pytest.approx(-3.0) and ne.verdict == HOLDS
    spl = compare_records(a, b, metric="spl")
    assert spl.difference == pytest.approx(0.5)
    assert compare_records(a, b, metric="or").metric == "osr"
    with pytest.raises(ValueError, match="unknown metric"):
        compare_records(a, b, metric="speed")
    sentence = compare_records(a, b).describe("Dreamwalker", "greedy")
    assert sentence == (
        "Dreamwalker \u2212 greedy: +100.0 SR [+100.0, +100.0] over 30 episodes in 3 houses: holds"
    )
    assert signed(-2.04) == "\u22122.0" and signed(-0.01) == "+0.0" and signed(3.06) == "+3.1"


def test_compare_runs_reads_folders_and_names_them(tmp_path):
    houses = [f"house/{i % 5}" for i in range(40)]
    a, b = runs_of([1.0] * 40, [float(i % 2) for i in range(40)], houses)
    write_run(tmp_path / "a", a)
    write_run(tmp_path / "b", b)
    result = compare_runs(tmp_path / "a", tmp_path / "b")
    assert result.difference == pytest.approx(0.5) and result.episodes == 40
    write_run(tmp_path / "short", b[:39])
    with pytest.raises(PairingError, match="short"):
        compare_runs(tmp_path / "a", tmp_path / "short")
    with pytest.raises(PairingError, match="no finished episodes"):
        compare_runs(tmp_path / "a", tmp_path / "missing")


def test_the_compare_command_prints_and_writes_compare_json(tmp_path):
    houses = [f"house/{i % 5}" for i in range(40)]
    a, b = runs_of([1.0] * 40, [float(i % 2) for i in range(40)], houses)
    write_run(tmp_path / "a", a)
    write_run(tmp_path / "b", b)
    out = tmp_path / "compare.json"
    runner = CliRunner()
    args = ["compare", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(out)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "+50.0 SR" in result.output and "40 episodes in 5 houses" in result.output
    assert "holds" in result.output
    stored = json.loads(out.read_text())
    assert stored["difference"] == pytest.approx(0.5) and stored["verdict"] == "holds"
    assert stored["run_a"] == str(tmp_path / "a") and stored["houses"] == 5
    result = runner.invoke(app, [*args, "--claim", "less", "--metric", "ne"])
    assert result.exit_code == 0 and json.loads(out.read_text())["metric"] == "ne"
    write_run(tmp_path / "short", b[:39])
    result = runner.invoke(app, ["compare", str(tmp_path / "a"), str(tmp_path / "short")])
    assert result.exit_code == 2 and "ran different episodes" in result.output
