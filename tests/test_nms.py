"""Non-maximum suppression of waypoint heatmaps: window, wrap-around, ties, limits, speed."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from dreamwalker.perception.heatmap import (
    Waypoint,
    angle_to_bin,
    bin_angle,
    bin_distance,
    distance_to_bin,
    waypoint_position,
)
from dreamwalker.perception.nms import (
    NMSConfig,
    batch_non_max_suppression,
    non_max_suppression,
    select_peaks,
)
from dreamwalker.perception.waypoint_targets import waypoint_target
from dreamwalker.world.navigation import Navigator
from dreamwalker.world.toy_scenes import boxes_to_mesh, shell


def bump(i: int, j: int, score: float = 1.0, sigma: float = 2.0) -> np.ndarray:
    """A ``[120, 12]`` Gaussian bump centred on cell ``(i, j)`` (wrapping in angle)."""
    da = (np.arange(120) - i + 60) % 120 - 60
    dd = np.arange(12) - j
    return score * np.exp(-0.5 * (da[:, None] / sigma) ** 2 - 0.5 * (dd[None, :] / 1.0) ** 2)


def cells(waypoints: list[Waypoint]) -> list[tuple[int, int]]:
    return [(angle_to_bin(w.angle_rad), distance_to_bin(w.distance_m)) for w in waypoints]


def circular_gap(a: int, b: int) -> int:
    d = abs(a - b) % 120
    return min(d, 120 - d)


def reference_nms(heatmap: np.ndarray, config: NMSConfig) -> list[tuple[int, int]]:
    """A plain-Python greedy NMS to compare against."""
    profile = [max(heatmap[i]) for i in range(120)]
    candidates = []
    for i in range(120):
        left, right = profile[(i - 1) % 120], profile[(i + 1) % 120]
        if profile[i] >= config.min_score and (
            not config.peaks_only or (profile[i] >= left and profile[i] >= right)
        ):
            candidates.append(i)
    kept: list[tuple[int, int]] = []
    while candidates and len(kept) < config.max_candidates:
        best = max(candidates, key=lambda i: (profile[i], -i))
        j = int(np.argmax(heatmap[best]))
        kept.append((best, j))
        candidates = [i for i in candidates if circular_gap(i, best) > config.angle_window_bins]
    return kept


def test_single_peak_position_and_score():
    heatmap = 0.7 * bump(40, 6)
    [w] = non_max_suppression(heatmap)
    assert w.angle_rad == pytest.approx(bin_angle(40))
    assert w.distance_m == pytest.approx(bin_distance(6))
    assert w.score == pytest.approx(0.7)


def test_wrap_around_bin_119_and_bin_0():
    # Peaks 5 bins apart across the wrap: only the stronger survives.
    heatmap = np.maximum(bump(118, 3, 0.9), bump(3, 8, 0.8))
    assert cells(non_max_suppression(heatmap)) == [(118, 3)]
    # A peak on bin 0 is a local maximum although its left neighbour is bin 119.
    heatmap = bump(0, 2, 0.6)
    assert cells(non_max_suppression(heatmap)) == [(0, 2)]
    # A peak on bin 119 suppresses bin 6 (7 bins away across the wrap) but not bin 7.
    two = np.maximum(bump(119, 5, 0.9, sigma=0.5), bump(6, 5, 0.8, sigma=0.5))
    assert cells(non_max_suppression(two)) == [(119, 5)]
    two = np.maximum(bump(119, 5, 0.9, sigma=0.5), bump(7, 5, 0.8, sigma=0.5))
    assert cells(non_max_suppression(two)) == [(119, 5), (7, 5)]


def test_window_is_seven_bins_at_every_distance():
    near_far = np.maximum(bump(10, 0, 0.9, sigma=0.5), bump(17, 11, 0.8, sigma=0.5))
    assert cells(non_max_suppression(near_far)) == [(10, 0)]
    apart = np.maximum(bump(10, 0, 0.9, sigma=0.5), bump(18, 11, 0.8, sigma=0.5))
    assert cells(non_max_suppression(apart)) == [(10, 0), (18, 11)]


def test_at_most_five_sorted_by_score():
    heatmap = np.zeros((120, 12))
    scores = [0.3, 0.9, 0.5, 0.2, 0.8, 0.6, 0.4, 0.7, 0.95, 0.15]
    for k, s in enumerate(scores):
        heatmap = np.maximum(heatmap, bump(12 * k, k % 12, s, sigma=1.0))
    result = non_max_suppression(heatmap)
    assert [round(w.score, 6) for w in result] == [0.95, 0.9, 0.8, 0.7, 0.6]
    assert cells(result) == [(96, 8), (12, 1), (48, 4), (84, 7), (60, 5)]
    assert len(non_max_suppression(heatmap, NMSConfig(max_candidates=8))) == 8


def test_min_score_drops_weak_peaks():
    heatmap = np.maximum(bump(30, 4, 0.1, sigma=1.0), bump(90, 4, 0.0999, sigma=1.0))
    assert cells(non_max_suppression(heatmap)) == [(30, 4)]
    assert non_max_suppression(np.zeros((120, 12))) == []


def test_flank_of_a_broad_peak_is_not_a_candidate():
    broad = bump(60, 5, 1.0, sigma=6.0)
    assert cells(non_max_suppression(broad)) == [(60, 5)]
    greedy = non_max_suppression(broad, NMSConfig(peaks_only=False))
    assert len(greedy) > 1  # plain greedy NMS takes the flanks outside the window


def test_ties_are_deterministic():
    flat = np.full((120, 12), 0.5)
    assert cells(non_max_suppression(flat)) == [(0, 0), (8, 0), (16, 0), (24, 0), (32, 0)]
    column_tie = np.zeros((120, 12))
    column_tie[50, [3, 9]] = 0.8
    assert cells(non_max_suppression(column_tie)) == [(50, 3)]


def test_nan_cells_are_ignored():
    heatmap = bump(20, 4, 0.8)
    heatmap[100, 2] = np.nan
    assert cells(non_max_suppression(heatmap)) == [(20, 4)]


def test_random_heatmaps_match_reference_and_respect_the_window():
    rng = np.random.default_rng(0)
    config = NMSConfig()
    maps = []
    for _ in range(150):
        heat = np.zeros((120, 12))
        for _ in range(rng.integers(0, 9)):
            heat = np.maximum(
                heat,
                bump(int(rng.integers(120)), int(rng.integers(12)), rng.uniform(0, 1),
                     sigma=rng.uniform(0.5, 4.0)),
            )  # fmt: skip
        heat += rng.uniform(0, 0.15, size=heat.shape)
        maps.append(heat.astype(np.float32))
    batch = batch_non_max_suppression(np.stack(maps), config)
    for heat, result in zip(maps, batch, strict=True):
        got = cells(result)
        assert got == reference_nms(heat, config)
        assert len(got) <= 5
        scores = [w.score for w in result]
        assert scores == sorted(scores, reverse=True)
        for a in range(len(got)):
            assert result[a].score == pytest.approx(float(heat[got[a]]))
            assert heat[got[a]] == heat[got[a][0]].max()
            for b in range(a):
                assert circular_gap(got[a][0], got[b][0]) > config.angle_window_bins
        assert result == non_max_suppression(heat, config)


def test_batch_shapes_and_errors():
    assert batch_non_max_suppression(np.zeros((0, 120, 12))) == []
    assert select_peaks(np.zeros((2, 120, 12))).shape == (2, 5, 2)
    with pytest.raises(ValueError):
        non_max_suppression(np.zeros((12, 120)))
    with pytest.raises(ValueError):
        batch_non_max_suppression(np.zeros((120, 12)))


def test_targets_of_separate_neighbours_come_back():
    nav = Navigator(boxes_to_mesh(shell(4.0, 4.0), "box"))
    here, heading = np.array([2.0, 2.0]), 0.3
    angles = [0.0, 120.0, 240.0]
    near = np.array([waypoint_position(here, heading, math.radians(a), 1.5) for a in angles])
    target = waypoint_target(nav, np.array([2.0, 0.0, 2.0]), heading, near)
    result = non_max_suppression(target)
    assert cells(result) == [(0, 5), (40, 5), (80, 5)]
    assert all(w.score == pytest.approx(1.0) for w in result)


def test_fast_enough_for_a_planner():
    rng = np.random.default_rng(1)
    maps = rng.uniform(0, 1, size=(200, 120, 12)).astype(np.float32)
    non_max_suppression(maps[0])  # warm up
    start = time.perf_counter()
    for heat in maps:
        non_max_suppression(heat)
    per_map = (time.perf_counter() - start) / len(maps)
    assert per_map < 1e-3, f"{per_map * 1e6:.0f} us per heatmap"
