"""Where two agents part (``evaluation.divergence``), on real runs of the tiny benchmark, and the
planner's new switches (candidate scope, root choice, stops at the root, the probe's true stop).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from dreamwalker.cli import app
from dreamwalker.evaluation.divergence import parting, partings
from dreamwalker.evaluation.paired import PairingError
from dreamwalker.evaluation.results_file import load_results
from dreamwalker.evaluation.run_identity import EpisodeSelection
from dreamwalker.evaluation.session import EvalRequest, eval_config, evaluate
from dreamwalker.planning.mcts import SearchConfig, search


def _run(data, out, agent, settings):
    config = eval_config("test", settings)
    request = EvalRequest(data, "val_unseen", agent, out, config, EpisodeSelection(count=2))
    evaluate(request)
    return load_results(out)


@pytest.fixture(scope="module")
def two_runs(tiny_benchmark, tmp_path_factory):
    root = tmp_path_factory.mktemp("divergence")
    shipped = _run(tiny_benchmark, root / "greedy", "greedy", {})
    wide = _run(
        tiny_benchmark,
        root / "tuned",
        "tuned-greedy",
        {"agent.tuned_greedy.patience": None, "agent.tuned_greedy.scope": "frontier"},
    )
    return root, shipped, wide


def test_every_traced_decision_records_what_it_chose(two_runs):
    _, shipped, wide = two_runs
    for record in shipped + wide:
        rows = record["distance_probe"]
        assert rows, "a waypoint agent with F_d traces its decisions"
        for row in rows:
            assert 0 <= row["chosen"] < len(row["xz"])
            # A stop goes to a visited node; a move to a candidate.
            assert bool(row["visited"][row["chosen"]]) == row["chosen_stop"]


def test_the_parting_is_the_first_decision_whose_choice_differs(two_runs):
    _, shipped, wide = two_runs
    for a, b in zip(shipped, wide, strict=True):
        found = parting(a, b, "A")
        rows_a, rows_b = a["distance_probe"], b["distance_probe"]
        for k in range(found.decision):
            assert rows_a[k]["chosen"] == rows_b[k]["chosen"]
            assert rows_a[k]["fd"] == rows_b[k]["fd"]  # the same graph, the same F_d
        k = found.decision
        if k < min(len(rows_a), len(rows_b)):
            ra, rb = rows_a[k], rows_b[k]
            assert (ra["chosen"], ra["chosen_stop"]) != (rb["chosen"], rb["chosen_stop"])
            assert found.a.true_m == ra["true"][ra["chosen"]]
            assert found.b.node == rb["chosen"]
        else:
            assert "ended" in found.kind


def test_partings_keep_only_episodes_one_run_solves(two_runs):
    _, shipped, wide = two_runs
    solved = {str(r["episode_id"]): r["metrics"]["sr"] for r in shipped}
    for p in partings(shipped, wide):
        assert (solved[p.episode_id] > 0.5) == (p.winner == "A")
    with pytest.raises(PairingError, match="different episodes"):
        partings(shipped[:1], wide)


def test_the_command_writes_a_page_and_json(two_runs, tmp_path):
    root, shipped, _ = two_runs
    out = tmp_path / "div.md"
    result = CliRunner().invoke(
        app, ["divergence", str(root / "greedy"), str(root / "tuned"), "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    assert "# Where greedy and tuned part" in out.read_text()
    stored = json.loads(out.with_suffix(".json").read_text())
    assert stored["episodes"] == len(shipped)


class LineWorld:
    """A toy search model: nodes on a line, the goal at x = 10; node 0 visited (the agent), 1
    and 2 its candidates (1 adjacent at x = 4, 2 far at x = 6, reachable only through the
    frontier); a move reveals nothing."""

    positions_x = np.array([0.0, 4.0, 6.0])

    def actions(self, state):
        return [0, 1, 2]

    def is_visited(self, state, action):
        return action in state

    def distances(self, state):
        return 10.0 - self.positions_x

    def visited_nodes(self, state):
        return sorted(state)

    def transition(self, state, action):
        return frozenset(state | {action})


def test_a_search_without_root_stops_answers_a_move():
    world = LineWorld()
    config = SearchConfig(iterations=8, horizon=1, root_stops=False)
    result = search(frozenset({0}), world, config)
    assert result.action in (1, 2)
    # At horizon 0 too, a move rather than the (losing) stop.
    result = search(frozenset({0}), world, SearchConfig(horizon=0, root_stops=False))
    assert result.action == 2


@pytest.mark.parametrize("choice", ["visits", "q", "lcb"])
def test_every_root_choice_picks_the_move_that_gets_nearer(choice):
    result = search(frozenset({0}), LineWorld(), SearchConfig(iterations=20, root_choice=choice))
    assert result.action == 2


def test_unknown_root_choice_is_refused():
    with pytest.raises(ValueError, match="root_choice"):
        SearchConfig(root_choice="best")
