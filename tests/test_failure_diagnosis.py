"""Where failed episodes end (``evaluation.failure_diagnosis``): the classes on a toy house of
known rooms, the reading of ``F_d`` at the stop, and ``dreamwalker diagnose`` on a real run of
the tiny benchmark."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from typer.testing import CliRunner

from dreamwalker.cli import app
from dreamwalker.evaluation.failure_diagnosis import (
    CLASSES,
    classify_failure,
    path_projection,
    room_near,
    stop_reading,
    summarise_failures,
)
from dreamwalker.evaluation.results_file import load_results
from dreamwalker.evaluation.run_identity import EpisodeSelection
from dreamwalker.evaluation.session import EvalRequest, eval_config, evaluate
from dreamwalker.world.toy_scenes import grid_house_layout


@pytest.fixture(scope="module")
def house():
    """A 3 x 3 grid of 4 m rooms: room k covers x in [4r, 4r+4], z in [4q, 4q+4] with
    k = 3r + q. Rooms 7 (the goal's) and 8 have type 1, room 0 type 2, the rest type 0."""
    layout = grid_house_layout(rooms=3, size=4.0)
    types = {7: 1, 8: 1, 0: 2}
    rooms = tuple(replace(r, type_id=types.get(r.index, 0)) for r in layout.rooms)
    return replace(layout, rooms=rooms)


# The reference path walks from room 1 (x 0-4, z 4-8) through room 4 (the middle) to room 7
# (x 8-12, z 4-8), the goal at (10, 6) in room 7.
PATH = np.array([[2.0, 6.0], [6.0, 6.0], [10.0, 6.0]])
GOAL = np.array([10.0, 6.0])


def _record(end_xz, sr=0.0, osr=0.0, probe=None):
    return {
        "episode_id": "e1",
        "scene_id": "house/00001",
        "stopped": True,
        "metrics": {"sr": sr, "osr": osr, "ne": 5.0, "tl": 9.0},
        "trajectory": [[2.0, 0.0, 6.0], [float(end_xz[0]), 0.0, float(end_xz[1])]],
        "distance_probe": probe,
    }


def test_projection_measures_distance_and_arc_along_the_path():
    off, arc, length = path_projection(PATH, np.array([5.0, 7.0]))
    assert off == pytest.approx(1.0)
    assert arc == pytest.approx(3.0)
    assert length == pytest.approx(8.0)


def test_a_point_in_a_door_gap_belongs_to_the_nearer_room(house):
    assert room_near(house, 2.0, 6.0).index == 1
    gap = house.wall_thickness_m / 2
    assert room_near(house, 4.0 + 0.4 * gap, 6.0, reach_m=gap) is not None
    assert room_near(house, 30.0, 30.0) is None


def test_a_success_is_no_failure(house):
    assert classify_failure(_record(GOAL, sr=1.0, osr=1.0), house, GOAL, PATH) is None


@pytest.mark.parametrize(
    ("end", "osr", "expected"),
    [
        ((9.0, 7.5), 1.0, "passed_goal"),  # came within 3 m, stopped elsewhere
        ((9.0, 4.5), 0.0, "goal_room"),  # the goal's room, not by the goal
        ((5.5, 6.5), 0.0, "short_on_path"),  # on the path in room 4, short of the goal
        ((10.0, 10.0), 0.0, "same_type_room"),  # room 8, the goal room's type
        ((2.0, 2.0), 0.0, "other_type_room"),  # room 0, another type
        ((6.0, 1.0), 0.0, "other_type_room"),  # room 3, off the path
    ],
)
def test_each_class_is_the_first_that_fits(house, end, osr, expected):
    failure = classify_failure(_record(end, osr=osr), house, GOAL, PATH)
    assert failure.failure == expected


def test_the_room_view_ignores_the_path(house):
    failure = classify_failure(_record((5.5, 6.5)), house, GOAL, PATH)
    assert failure.failure == "short_on_path"
    assert failure.room_view == "other_type_room"  # room 4, type 0
    assert failure.path_fraction == pytest.approx(3.5 / 8.0)


def _probe_row(stop_at_chosen: bool):
    # Three nodes: 0 visited (the agent), 1 and 2 candidates; node 2 is truly nearest the goal
    # but F_d ranks it second.
    return {
        "xz": [[0, 0], [1, 0], [2, 0]],
        "visited": [1, 0, 0],
        "fd": [5.0, 2.0, 3.0],
        "stop": [0.2, 0.7, 0.6],
        "true": [6.0, 4.0, 1.5],
        "current": 0,
        "siblings": [1, 2],
        "chosen": 1,
        "chosen_stop": stop_at_chosen,
    }


def test_the_reading_is_taken_where_the_agent_stopped():
    reading = stop_reading([_probe_row(stop_at_chosen=True)])
    assert reading.stop_p == pytest.approx(0.7)
    assert reading.true_m == pytest.approx(4.0)
    assert reading.goal_true_m == pytest.approx(1.5)
    assert reading.goal_rank == 2
    assert reading.goal_visited is False
    walked = stop_reading([_probe_row(stop_at_chosen=False)])
    assert walked.stop_p == pytest.approx(0.2)  # the budget ran out where it stood
    assert stop_reading(None) is None


def test_the_summary_counts_each_class_once(house):
    ends = [((9.0, 7.5), 1.0), ((9.0, 4.5), 0.0), ((5.5, 6.5), 0.0), ((2.0, 2.0), 0.0)]
    failures = [
        classify_failure(_record(e, osr=o, probe=[_probe_row(True)]), house, GOAL, PATH)
        for e, o in ends
    ]
    summary = summarise_failures(failures, episodes=10)
    assert sum(summary["classes"][c]["episodes"] for c in CLASSES) == 4
    assert summary["all"]["of_all"] == pytest.approx(0.4)
    assert summary["classes"]["goal_room"]["of_failures"] == pytest.approx(0.25)
    assert summary["all"]["goal_in_graph"] == pytest.approx(1.0)
    assert summary["all"]["goal_rank_first"] == pytest.approx(0.0)


def test_the_command_diagnoses_a_real_run(tiny_benchmark, tmp_path):
    out_run = tmp_path / "greedy"
    config = eval_config("test", {})
    evaluate(
        EvalRequest(
            tiny_benchmark, "val_unseen", "greedy", out_run, config, EpisodeSelection(count=4)
        )
    )
    records = load_results(out_run)
    page = tmp_path / "diag.md"
    result = CliRunner().invoke(
        app, ["diagnose", str(out_run), "--data", str(tiny_benchmark), "--out", str(page)]
    )
    assert result.exit_code == 0, result.output
    stored = json.loads(page.with_suffix(".json").read_text())
    failed = sum(1 for r in records if r["metrics"]["sr"] < 0.5)
    assert stored["summary"]["failures"] == failed == len(stored["failures"])
    assert stored["summary"]["episodes"] == len(records)
    assert "# Where greedy fails on val_unseen" in page.read_text()
    for row in stored["failures"]:
        assert row["failure"] in CLASSES
        assert row["reading"]["nodes"] > 0  # greedy traces F_d at every decision


def test_a_run_on_another_benchmark_is_refused(tiny_benchmark, tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text(
        json.dumps({"split": "val_unseen", "agent": "greedy", "identity": {"benchmark": "0" * 64}})
    )
    (run / "episodes.jsonl").write_text("")
    result = CliRunner().invoke(
        app, ["diagnose", str(run), "--data", str(tiny_benchmark), "--out", str(tmp_path / "d.md")]
    )
    assert result.exit_code != 0
    assert "identity.benchmark" in result.output


def test_the_goal_node_is_the_best_ranked_node_within_the_radius():
    row = _probe_row(stop_at_chosen=True)
    row["true"] = [2.0, 4.0, 1.5]  # node 0 is within 3 m too, and F_d ranks it below node 2
    row["fd"] = [1.0, 2.0, 3.0]
    reading = stop_reading([row])
    assert reading.goal_rank == 1
    assert reading.goal_true_m == pytest.approx(2.0)
    assert reading.goal_visited is True


def test_a_goal_on_a_shared_wall_line_belongs_to_the_room_the_path_entered_last(house):
    from dreamwalker.evaluation.failure_diagnosis import room_reached

    # Rooms 4 (x 4-8) and 7 (x 8-12) share the line x = 8; the walk comes from room 4.
    walk = np.array([[6.0, 6.0], [7.5, 6.0], [8.0, 6.0]])
    assert room_reached(house, walk).index == 4
    walk_in = np.array([[10.0, 6.0], [8.5, 6.0], [8.0, 6.0]])
    assert room_reached(house, walk_in).index == 7
