"""Non-maximum suppression: a ``[120, 12]`` waypoint heatmap -> at most 5 candidate waypoints
(DESIGN.md, "Waypoint heatmap"; paper, supplementary "Details of World Model").

Suppression works on directions: once a candidate is kept, every cell within
``angle_window_bins`` angle bins of it is suppressed **at every distance**. Two candidates at 2 m
at least 21 deg apart are at least 0.73 m apart, beyond the 0.5 m at which the environment graph
merges waypoints, and of two candidates in nearly the same direction the nearer lies on the way
to the farther. So the heatmap reduces to its angular profile (the best cell of each angle bin),
and NMS is a greedy pass over that profile, wrapping around bin 119 / bin 0:

1. candidates are the angle bins whose profile is a local maximum (at least as high as both
   neighbouring bins; ``NMSConfig.peaks_only``) and at least ``min_score``;
2. repeatedly take the highest remaining one (ties: the lowest angle bin), keep it at its best
   distance bin (ties: the nearest), and drop every candidate within the window;
3. stop after ``max_candidates`` or when none is left.

Everything is vectorised over a batch of heatmaps: about 0.1 ms for one heatmap alone, a few
tens of microseconds each in a batch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .heatmap import NUM_ANGLE_BINS, NUM_DISTANCE_BINS, Waypoint, bin_angle, bin_distance


@dataclass(frozen=True)
class NMSConfig:
    """How many candidates a heatmap gives and how far apart they must be."""

    max_candidates: int = 5
    """At most this many candidates per heatmap (the paper's 5)."""
    angle_window_bins: int = 7
    """Once a candidate is kept, everything within +-this many angle bins (+-21 deg at 3 deg a
    bin) is suppressed, at every distance."""
    min_score: float = 0.1
    """Peaks scoring below this are dropped."""
    peaks_only: bool = True
    """Only local maxima of the angular profile may become candidates, so the flank of a peak
    just outside the window of a stronger one is never taken for a waypoint of its own."""

    def __post_init__(self) -> None:
        if self.max_candidates < 0:
            raise ValueError(f"max_candidates must be >= 0, got {self.max_candidates}")
        if not 0 <= self.angle_window_bins < NUM_ANGLE_BINS:
            raise ValueError(
                f"angle_window_bins must be in [0, {NUM_ANGLE_BINS}), got {self.angle_window_bins}"
            )


def _check_heatmaps(heatmaps: np.ndarray) -> np.ndarray:
    array = np.asarray(heatmaps)
    if array.ndim != 3 or array.shape[1:] != (NUM_ANGLE_BINS, NUM_DISTANCE_BINS):
        raise ValueError(
            f"heatmaps must be [B, {NUM_ANGLE_BINS}, {NUM_DISTANCE_BINS}], got {array.shape}"
        )
    return array


def select_peaks(heatmaps: np.ndarray, config: NMSConfig | None = None) -> np.ndarray:
    """The cells NMS keeps: ``[B, max_candidates, 2]`` int64 ``(angle bin, distance bin)`` per
    heatmap of ``heatmaps [B, 120, 12]``, best first; rows past the last candidate are -1.

    NaN cells count as minus infinity (never kept).
    """
    config = config or NMSConfig()
    maps = _check_heatmaps(heatmaps)
    batch = maps.shape[0]
    out = np.full((batch, config.max_candidates, 2), -1, dtype=np.int64)
    if batch == 0 or config.max_candidates == 0:
        return out
    values = np.where(np.isnan(maps), -np.inf, maps.astype(np.float64, copy=False))
    best_distance = np.argmax(values, axis=2)  # [B, A]; first (nearest) on ties
    profile = np.take_along_axis(values, best_distance[:, :, None], axis=2)[:, :, 0]  # [B, A]
    allowed = profile >= config.min_score
    if config.peaks_only:
        allowed &= profile >= np.roll(profile, 1, axis=1)
        allowed &= profile >= np.roll(profile, -1, axis=1)
    remaining = np.where(allowed, profile, -np.inf)
    rows = np.arange(batch)
    window = np.arange(-config.angle_window_bins, config.angle_window_bins + 1)
    for k in range(config.max_candidates):
        angle = np.argmax(remaining, axis=1)  # first (lowest bin) on ties
        found = np.isfinite(remaining[rows, angle])
        if not found.any():
            break
        out[found, k, 0] = angle[found]
        out[found, k, 1] = best_distance[rows[found], angle[found]]
        suppressed = (angle[found, None] + window[None, :]) % NUM_ANGLE_BINS
        remaining[rows[found, None], suppressed] = -np.inf
    return out


def _to_waypoints(heatmap: np.ndarray, cells: np.ndarray) -> list[Waypoint]:
    return [
        Waypoint(
            angle_rad=float(bin_angle(int(i))),
            distance_m=float(bin_distance(int(j))),
            score=float(heatmap[i, j]),
        )
        for i, j in cells
        if i >= 0
    ]


def non_max_suppression(heatmap: np.ndarray, config: NMSConfig | None = None) -> list[Waypoint]:
    """Candidate waypoints of one heatmap ``[120, 12]``, best score first (at most
    ``config.max_candidates``), each at the centre angle and distance of its cell with ``score``
    the heatmap value there. Deterministic (see the module docstring for the tie rules)."""
    array = np.asarray(heatmap)
    if array.shape != (NUM_ANGLE_BINS, NUM_DISTANCE_BINS):
        raise ValueError(
            f"heatmap must be [{NUM_ANGLE_BINS}, {NUM_DISTANCE_BINS}], got {array.shape}"
        )
    return _to_waypoints(array, select_peaks(array[None], config)[0])


def batch_non_max_suppression(
    heatmaps: np.ndarray, config: NMSConfig | None = None
) -> list[list[Waypoint]]:
    """``non_max_suppression`` of every heatmap in ``heatmaps [B, 120, 12]``, in one vectorised
    pass; returns ``B`` lists."""
    maps = _check_heatmaps(heatmaps)
    cells = select_peaks(maps, config)
    return [_to_waypoints(maps[b], cells[b]) for b in range(maps.shape[0])]


__all__ = ["NMSConfig", "batch_non_max_suppression", "non_max_suppression", "select_peaks"]
