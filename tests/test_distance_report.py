"""``experiments distance`` on the tiny benchmark: the benchmark's claims come as paired SR
differences with house-bootstrap intervals (about 12 s: it grows graphs and runs five agents
on two splits)."""

from __future__ import annotations

import json

from dreamwalker.config import preset
from dreamwalker.experiments.distance_page import (
    AGENT_RUNS,
    CLAIMS,
    agents_distance,
    run_distance_report,
)
from page_digests import assert_page_digests

TORCH_THREADS = 1
"""One torch thread for the whole module (``conftest.module_torch_threads``)."""


def test_distance_report_judges_the_benchmark_claims(tiny_benchmark, tmp_path):
    out = tmp_path / "distance.md"
    markdown = run_distance_report(
        data=tiny_benchmark,
        preset="test",
        distance=None,
        out=out,
        images=tmp_path / "images",
        runs=tmp_path / "runs",
        workers=1,
    )
    stored = json.loads(out.with_suffix(".json").read_text())
    for split in ("val_seen", "val_unseen"):
        records = stored["comparisons"][split]
        assert [(r["row"], r["reference"]) for r in records] == [
            (c.row, c.reference) for c in CLAIMS
        ]
        for r in records:
            assert r["verdict"] in {"holds", "fails", "undecided"}
            assert r["low"] <= r["difference"] <= r["high"]
    assert markdown.count("(claimed higher)") == 2 * len(CLAIMS)
    assert "greedy \u2212 greedy, swapped instructions (claimed higher)" in markdown
    # Golden actions: each agent row records its run's digest, listed at the page's end.
    digests, folders = {}, {}
    for split in ("val_seen", "val_unseen"):
        for label, agent, swap in AGENT_RUNS:
            key = f"{agent}_swapped_{split}" if swap else f"{agent}_{split}"
            digests[key] = stored["agents"][split][label]["actions_digest"]
            folders[key] = tmp_path / "runs" / key
    assert_page_digests(markdown, digests, folders)


def test_the_page_scores_the_f_d_the_agents_plan_with(tmp_path):
    # The cpu agents plan with a checkpoint other than the preset's first F_d (distance_cpu):
    # the page follows the agents, and a given checkpoint wins.
    named = preset("cpu").agent.checkpoints.distance
    assert named and named != "distance_cpu"
    assert agents_distance("cpu", None).stem == named
    assert agents_distance("test", None).stem == "distance_test"
    given = tmp_path / "mine.safetensors"
    assert agents_distance("cpu", given) == given
