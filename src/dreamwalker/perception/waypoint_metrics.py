"""How good predicted waypoints are against the true neighbours (``waypoint_targets``).

``WaypointScores`` keeps counts and sums, not means, so scores of panoramas, houses and splits
add up exactly (``a + b``, ``sum(scores, WaypointScores())``); the rates are read off at the end:

- ``recall_within_1m``: share of true neighbours with a predicted waypoint within 1 m (planar);
- ``mean_nearest_distance_m``: mean over predictions of the planar distance to the nearest true
  neighbour (predictions of panoramas without true neighbours are left out of it);
- ``navigable_share``: share of predictions that lie on the navigable area.

A rate whose denominator is 0 is ``nan`` (``None`` in ``to_dict``, which stays JSON-friendly).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from ..world.navigation import Navigator
from .heatmap import Waypoint, waypoint_position

HIT_RADIUS_M = 1.0
"""A true neighbour counts as found when a prediction lies within this many metres (inclusive)."""


def _points(array: np.ndarray | list, what: str) -> np.ndarray:
    points = np.asarray(array, dtype=np.float64)
    if points.size == 0:
        return np.zeros((0, 2))
    if points.ndim != 2 or points.shape[1] != 2:
        raise ValueError(f"{what} must be [N, 2] planar (x, z) positions, got {points.shape}")
    return points


@dataclass
class WaypointScores:
    """Counts over panoramas of predicted waypoints against true neighbours (all non-negative)."""

    num_true: int = 0
    """True neighbours seen."""
    num_true_hit: int = 0
    """True neighbours with a prediction within ``HIT_RADIUS_M``."""
    num_predictions: int = 0
    """Predicted waypoints."""
    num_matched_predictions: int = 0
    """Predictions in panoramas that have at least one true neighbour (the denominator of
    ``mean_nearest_distance_m``)."""
    sum_nearest_distance_m: float = 0.0
    """Sum over those predictions of the planar distance to the nearest true neighbour, metres."""
    num_on_navigable: int = 0
    """Predictions on the navigable area."""
    num_panoramas: int = 0
    """Panoramas added."""

    def add(
        self,
        predicted_xz: np.ndarray,
        true_xz: np.ndarray,
        on_navigable: np.ndarray,
    ) -> WaypointScores:
        """Add one panorama in place and return ``self``.

        predicted_xz: ``[P, 2]`` planar (x, z) metres of the predicted waypoints. true_xz:
        ``[T, 2]`` planar metres of the true neighbours. on_navigable: ``[P]`` bool, whether each
        prediction lies on the navigable area.
        """
        predicted = _points(predicted_xz, "predicted_xz")
        true = _points(true_xz, "true_xz")
        navigable = np.asarray(on_navigable, dtype=bool).reshape(-1)
        if navigable.shape[0] != predicted.shape[0]:
            raise ValueError(
                f"on_navigable has {navigable.shape[0]} entries for {predicted.shape[0]} predictions"
            )
        self.num_panoramas += 1
        self.num_true += len(true)
        self.num_predictions += len(predicted)
        self.num_on_navigable += int(navigable.sum())
        if len(true) and len(predicted):
            gaps = np.linalg.norm(predicted[:, None, :] - true[None, :, :], axis=2)  # [P, T]
            self.num_true_hit += int((gaps.min(axis=0) <= HIT_RADIUS_M).sum())
            self.num_matched_predictions += len(predicted)
            self.sum_nearest_distance_m += float(gaps.min(axis=1).sum())
        return self

    def __add__(self, other: WaypointScores) -> WaypointScores:
        if not isinstance(other, WaypointScores):
            return NotImplemented
        return WaypointScores(
            **{f.name: getattr(self, f.name) + getattr(other, f.name) for f in fields(self)}
        )

    def __radd__(self, other: object) -> WaypointScores:
        if other == 0:  # sum() starts from 0
            return WaypointScores(**asdict(self))
        return NotImplemented

    @property
    def recall_within_1m(self) -> float:
        """Share of true neighbours with a prediction within 1 m; ``nan`` without neighbours."""
        return self.num_true_hit / self.num_true if self.num_true else math.nan

    @property
    def mean_nearest_distance_m(self) -> float:
        """Mean distance (m) from a prediction to its nearest true neighbour, over panoramas that
        have true neighbours; ``nan`` when no such prediction was made."""
        if not self.num_matched_predictions:
            return math.nan
        return self.sum_nearest_distance_m / self.num_matched_predictions

    @property
    def navigable_share(self) -> float:
        """Share of predictions on the navigable area; ``nan`` without predictions."""
        return self.num_on_navigable / self.num_predictions if self.num_predictions else math.nan

    def to_dict(self) -> dict[str, float | int | None]:
        """The counts and the three rates (``None`` where undefined)."""
        out: dict[str, float | int | None] = dict(asdict(self))
        for name in ("recall_within_1m", "mean_nearest_distance_m", "navigable_share"):
            value = getattr(self, name)
            out[name] = None if math.isnan(value) else float(value)
        return out


def score_waypoints(
    navigator: Navigator,
    position: np.ndarray | list[float],
    heading: float,
    waypoints: list[Waypoint],
    true_xz: np.ndarray,
) -> WaypointScores:
    """Scores of one panorama: the ``waypoints`` (egocentric, as from ``nms`` or the depth
    baseline) of an agent at ``position [3]`` facing ``heading`` (rad) against the true
    neighbours ``true_xz [T, 2]`` (planar metres); "navigable" is ``navigator``'s grid."""
    p = np.asarray(position, dtype=np.float64)
    here = np.array([p[0], p[2]])
    predicted = np.array(
        [waypoint_position(here, heading, w.angle_rad, w.distance_m) for w in waypoints]
    ).reshape(-1, 2)
    on_navigable = navigator.grid.is_navigable_xz(predicted).reshape(-1)
    return WaypointScores().add(predicted, true_xz, on_navigable)


__all__ = ["HIT_RADIUS_M", "WaypointScores", "score_waypoints"]
