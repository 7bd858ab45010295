"""VLN-CE metrics on hand-made trajectories with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dreamwalker.metrics import (
    EpisodeMetrics,
    aggregate,
    compute_episode_metrics,
    dtw_cost,
    euclidean_distance,
    navigation_error,
    ndtw,
    oracle_success,
    sdtw,
    spl,
    success,
    trajectory_length,
)


def straight_walk(length_m: float, step_m: float = 0.25, x_m: float = 0.0) -> np.ndarray:
    """Positions ``[T, 3]`` of a walk from (x, 0, 0) along -z, one point per step."""
    z = -np.arange(0.0, length_m + 1e-9, step_m)
    return np.stack([np.full_like(z, x_m), np.zeros_like(z), z], axis=1)


def brute_force_dtw(cost: np.ndarray) -> float:
    """Textbook row-by-row DTW, to check the vectorised one."""
    n, m = cost.shape
    table = np.full((n + 1, m + 1), math.inf)
    table[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            table[i, j] = cost[i - 1, j - 1] + min(
                table[i - 1, j], table[i, j - 1], table[i - 1, j - 1]
            )
    return float(table[n, m])


GOAL_5M = np.array([0.0, 0.0, -5.0])


def test_straight_walk_stopping_one_metre_short():
    walk = straight_walk(4.0)
    m = compute_episode_metrics(walk, True, GOAL_5M, walk, 5.0, euclidean_distance)
    assert m.ne == pytest.approx(1.0)
    assert m.tl == pytest.approx(4.0)
    assert m.sr == 1.0 and m.osr == 1.0
    assert m.spl == pytest.approx(5.0 / max(5.0, 4.0))  # = 1: p shorter than l is capped
    assert m.ndtw == pytest.approx(1.0) and m.sdtw == pytest.approx(1.0)
    assert m.steps == len(walk) - 1 == 16


def test_spl_of_a_detour():
    # 1 m sideways, 5 m ahead, 1 m back: 7 m walked for a 5 m geodesic.
    path = np.array([[0, 0, 0], [1, 0, 0], [1, 0, -5], [0, 0, -5]], dtype=float)
    m = compute_episode_metrics(path, True, GOAL_5M, None, 5.0, euclidean_distance)
    assert m.tl == pytest.approx(7.0)
    assert m.spl == pytest.approx(5.0 / 7.0)
    assert math.isnan(m.ndtw) and math.isnan(m.sdtw)


def test_navigation_error_uses_the_geodesic_not_the_straight_line():
    def around_a_wall(a, b):
        return 2.0 * euclidean_distance(a, b)

    assert navigation_error(np.zeros(3), [0, 0, -1.0], around_a_wall) == pytest.approx(2.0)
    walk = straight_walk(3.0)
    # 2 m straight-line but 4 m geodesic from the goal: not a success.
    m = compute_episode_metrics(walk, True, GOAL_5M, None, 10.0, around_a_wall)
    assert m.ne == pytest.approx(4.0) and m.sr == 0.0


def test_success_threshold_is_strict():
    assert not success(True, 3.0)
    assert success(True, 2.999)
    walk = straight_walk(2.0)
    at_three = compute_episode_metrics(walk, True, GOAL_5M, None, 5.0, euclidean_distance)
    assert at_three.ne == pytest.approx(3.0) and at_three.sr == 0.0 and at_three.osr == 0.0


def test_not_stopping_at_the_action_limit_is_no_success():
    # 500 actions (turns in place) standing right on the goal, never calling STOP.
    positions = np.zeros((501, 3))
    goal = np.array([0.0, 0.0, -0.5])
    m = compute_episode_metrics(positions, False, goal, None, 0.5, euclidean_distance)
    assert m.ne == pytest.approx(0.5)
    assert m.sr == 0.0 and m.spl == 0.0
    assert m.osr == 1.0
    assert m.steps == 500


def test_passing_the_goal_then_walking_away_is_oracle_success_only():
    out_and_back = np.concatenate([straight_walk(5.0), straight_walk(5.0)[::-1][1:]])
    m = compute_episode_metrics(out_and_back, True, GOAL_5M, None, 5.0, euclidean_distance)
    assert m.ne == pytest.approx(5.0)
    assert m.tl == pytest.approx(10.0)
    assert m.osr == 1.0 and m.sr == 0.0 and m.spl == 0.0
    assert oracle_success(out_and_back, GOAL_5M, euclidean_distance)
    assert not oracle_success(straight_walk(1.0), GOAL_5M, euclidean_distance)


def test_trajectory_length_sums_euclidean_steps():
    assert trajectory_length(np.zeros((1, 3))) == 0.0
    square = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1], [0, 0, 0]], dtype=float)
    assert trajectory_length(square) == pytest.approx(4.0)
    with pytest.raises(ValueError):
        trajectory_length(np.zeros((0, 3)))


def test_spl_formula():
    assert spl(True, 5.0, 10.0) == pytest.approx(0.5)
    assert spl(False, 5.0, 5.0) == 0.0
    assert spl(True, 0.0, 0.0) == 1.0


def test_ndtw_is_one_on_the_reference_and_falls_with_offset():
    reference = straight_walk(6.0)
    assert ndtw(reference, reference) == pytest.approx(1.0)
    values = [ndtw(straight_walk(6.0, x_m=offset), reference) for offset in (0.5, 1.0, 2.0, 4.0)]
    assert all(a > b for a, b in zip(values, values[1:], strict=False))
    # A parallel copy 1 m aside matches point for point: DTW = |R| * 1 m.
    assert values[1] == pytest.approx(math.exp(-1.0 / 3.0))


def test_ndtw_ignores_repeated_positions_from_turns():
    reference = straight_walk(3.0)
    with_turns = np.repeat(straight_walk(3.0, x_m=0.5), 3, axis=0)
    assert ndtw(with_turns, reference) == pytest.approx(
        ndtw(straight_walk(3.0, x_m=0.5), reference)
    )


def test_ndtw_accepts_a_geodesic_point_distance():
    reference = straight_walk(2.0)
    shifted = straight_walk(2.0, x_m=1.0)
    doubled = ndtw(shifted, reference, distance=lambda a, b: 2.0 * euclidean_distance(a, b))
    assert doubled == pytest.approx(math.exp(-2.0 / 3.0))


def test_dtw_matches_the_textbook_recursion():
    rng = np.random.default_rng(0)
    for shape in [(1, 1), (1, 5), (6, 1), (7, 4), (13, 20)]:
        cost = rng.uniform(0.0, 2.0, size=shape)
        assert dtw_cost(cost) == pytest.approx(brute_force_dtw(cost))


def test_sdtw_is_zero_without_success():
    assert sdtw(False, 0.9) == 0.0
    assert sdtw(True, 0.9) == pytest.approx(0.9)


def test_spl_and_sdtw_never_exceed_sr_on_random_walks():
    rng = np.random.default_rng(1)
    reference = straight_walk(5.0)
    for _ in range(50):
        steps = rng.normal(0.0, 0.4, size=(30, 3)) * np.array([1, 0, 1])
        walk = np.concatenate([np.zeros((1, 3)), np.cumsum(steps, axis=0)])
        goal = np.array([rng.uniform(-3, 3), 0.0, rng.uniform(-3, 3)])
        start_geodesic = euclidean_distance(walk[0], goal)
        m = compute_episode_metrics(
            walk, bool(rng.integers(2)), goal, reference, start_geodesic, euclidean_distance
        )
        assert 0.0 <= m.spl <= m.sr <= m.osr
        assert 0.0 <= m.sdtw <= m.sr and 0.0 < m.ndtw <= 1.0


def test_aggregate_means_count_and_nan_handling():
    a = EpisodeMetrics(ne=1.0, tl=4.0, sr=1.0, osr=1.0, spl=0.8, ndtw=0.9, sdtw=0.9, steps=20)
    b = EpisodeMetrics(
        ne=5.0, tl=8.0, sr=0.0, osr=1.0, spl=0.0, ndtw=math.nan, sdtw=math.nan, steps=40
    )
    result = aggregate([a, b])
    assert result["count"] == 2
    assert result["ne"] == pytest.approx(3.0) and result["tl"] == pytest.approx(6.0)
    assert result["sr"] == pytest.approx(0.5) and result["osr"] == pytest.approx(1.0)
    assert result["spl"] == pytest.approx(0.4) and result["steps"] == pytest.approx(30.0)
    assert result["ndtw"] == pytest.approx(0.9)  # NaN left out
    empty = aggregate([])
    assert empty["count"] == 0 and math.isnan(empty["sr"])


def test_episode_metrics_round_trip_through_a_dict():
    m = EpisodeMetrics(ne=1.5, tl=4.0, sr=1.0, osr=1.0, spl=0.8, ndtw=0.9, sdtw=0.9, steps=20)
    assert EpisodeMetrics.from_dict(m.to_dict()) == m


def test_aggregate_gives_the_same_means_in_any_order_of_episodes():
    # Workers finish in any order; a summary must not change in its last digit because of it.
    rng = np.random.default_rng(3)
    episodes = [
        EpisodeMetrics(
            ne=float(rng.uniform(0, 20)),
            tl=float(rng.uniform(0, 30)),
            sr=float(rng.integers(2)),
            osr=1.0,
            spl=float(rng.uniform()),
            ndtw=float(rng.uniform()),
            sdtw=float(rng.uniform()),
            steps=int(rng.integers(1, 100)),
        )  # fmt: skip
        for _ in range(200)
    ]
    first = aggregate(episodes)
    for seed in range(20):
        order = np.random.default_rng(seed).permutation(len(episodes))
        assert aggregate([episodes[i] for i in order]) == first
