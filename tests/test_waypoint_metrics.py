"""Waypoint scores: hand example, sums over panoramas, undefined rates, one-panorama scoring."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from dreamwalker.perception.depth_baseline import depth_baseline_waypoints
from dreamwalker.perception.heatmap import Waypoint
from dreamwalker.perception.nms import non_max_suppression
from dreamwalker.perception.waypoint_metrics import WaypointScores, score_waypoints
from dreamwalker.perception.waypoint_targets import true_neighbours, waypoint_target
from dreamwalker.world.navigation import Navigator
from dreamwalker.world.scene import load_scene
from dreamwalker.world.toy_scenes import boxes_to_mesh, shell

TRUE = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 3.0]])
PREDICTED = np.array([[0.5, 0.0], [2.0, 1.5], [10.0, 10.0]])
ON_NAVIGABLE = np.array([True, True, False])


def test_hand_example():
    scores = WaypointScores().add(PREDICTED, TRUE, ON_NAVIGABLE)
    # Nearest true neighbour of each prediction: 0.5, 1.5 and sqrt(10^2 + 7^2).
    assert scores.mean_nearest_distance_m == pytest.approx((0.5 + 1.5 + math.sqrt(149.0)) / 3)
    # Only (0, 0) has a prediction within 1 m; (2, 0) is 1.5 m from both nearer predictions.
    assert scores.recall_within_1m == pytest.approx(1.0 / 3.0)
    assert scores.navigable_share == pytest.approx(2.0 / 3.0)
    assert (scores.num_true, scores.num_true_hit, scores.num_predictions) == (3, 1, 3)
    assert scores.num_panoramas == 1


def test_exactly_one_metre_is_a_hit():
    scores = WaypointScores().add(np.array([[1.0, 0.0]]), np.array([[0.0, 0.0]]), [True])
    assert scores.recall_within_1m == 1.0
    scores = WaypointScores().add(np.array([[1.001, 0.0]]), np.array([[0.0, 0.0]]), [True])
    assert scores.recall_within_1m == 0.0


def test_panoramas_without_neighbours_or_predictions():
    scores = WaypointScores()
    scores.add(np.array([[5.0, 5.0]]), np.zeros((0, 2)), [False])  # nothing to find
    assert math.isnan(scores.recall_within_1m) and math.isnan(scores.mean_nearest_distance_m)
    assert scores.navigable_share == 0.0
    scores.add(np.zeros((0, 2)), np.array([[1.0, 1.0]]), np.zeros(0, bool))  # found nothing
    assert scores.recall_within_1m == 0.0
    assert math.isnan(scores.mean_nearest_distance_m)  # the first panorama is skipped
    scores.add(np.array([[1.0, 1.5]]), np.array([[1.0, 1.0]]), [True])
    assert scores.mean_nearest_distance_m == pytest.approx(0.5)
    assert scores.recall_within_1m == pytest.approx(0.5)
    assert scores.navigable_share == pytest.approx(0.5)
    assert scores.num_panoramas == 3


def test_sums_equal_one_accumulator():
    parts = [
        WaypointScores().add(PREDICTED, TRUE, ON_NAVIGABLE),
        WaypointScores().add(np.array([[0.0, 0.2]]), np.array([[0.0, 0.0]]), [True]),
        WaypointScores().add(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, bool)),
    ]
    together = WaypointScores()
    together.add(PREDICTED, TRUE, ON_NAVIGABLE)
    together.add(np.array([[0.0, 0.2]]), np.array([[0.0, 0.0]]), [True])
    together.add(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, bool))
    assert parts[0] + parts[1] + parts[2] == together
    assert sum(parts, WaypointScores()) == together
    assert sum(parts) == together
    assert parts[0].num_panoramas == 1  # adding does not change the parts
    assert together.recall_within_1m == pytest.approx(2.0 / 4.0)


def test_to_dict_is_json_friendly():
    empty = WaypointScores().to_dict()
    assert empty["recall_within_1m"] is None and empty["num_panoramas"] == 0
    full = WaypointScores().add(PREDICTED, TRUE, ON_NAVIGABLE).to_dict()
    assert full["navigable_share"] == pytest.approx(2.0 / 3.0)
    assert json.loads(json.dumps(full)) == full


def test_bad_shapes_are_rejected():
    with pytest.raises(ValueError):
        WaypointScores().add(PREDICTED, TRUE, [True])
    with pytest.raises(ValueError):
        WaypointScores().add(np.zeros((2, 3)), TRUE, [True, True])


def test_score_one_panorama_in_a_box_room():
    nav = Navigator(boxes_to_mesh(shell(4.0, 4.0), "box"))
    position, heading = np.array([2.0, 0.0, 2.0]), 0.0
    waypoints = [
        Waypoint(0.0, 1.0),  # straight ahead (-z): (2, 1), on the floor
        Waypoint(math.pi / 2, 2.5),  # to the right (+x): (4.5, 2), outside the room
    ]
    true = np.array([[2.0, 1.2]])
    scores = score_waypoints(nav, position, heading, waypoints, true)
    assert scores.recall_within_1m == 1.0
    assert scores.navigable_share == 0.5
    expected = (0.2 + math.hypot(2.5, 0.8)) / 2
    assert scores.mean_nearest_distance_m == pytest.approx(expected)
    empty = score_waypoints(nav, position, heading, [], true)
    assert empty.num_predictions == 0 and empty.recall_within_1m == 0.0


def test_oracle_targets_beat_the_depth_baseline_on_a_house(test_config):
    scene = load_scene("house/00001", test_config.world)
    graph, nav = scene.viewpoint_graph, scene.navigator
    rng = np.random.default_rng(0)
    oracle, baseline = WaypointScores(), WaypointScores()
    for node in range(graph.num_nodes):
        position, heading = graph.positions[node], float(rng.uniform(-math.pi, math.pi))
        near = true_neighbours(graph, nav, position, node)
        target = waypoint_target(nav, position, heading, near)
        oracle += score_waypoints(nav, position, heading, non_max_suppression(target), near)
        depth = scene.renderer.render(position, heading).depth
        baseline += score_waypoints(nav, position, heading, depth_baseline_waypoints(depth), near)
    assert oracle.num_panoramas == graph.num_nodes
    assert oracle.navigable_share == 1.0
    assert oracle.recall_within_1m > 0.85
    assert oracle.mean_nearest_distance_m < 0.2
    assert baseline.recall_within_1m < oracle.recall_within_1m
    assert baseline.mean_nearest_distance_m > oracle.mean_nearest_distance_m
