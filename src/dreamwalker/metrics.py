"""VLN-CE episode metrics as pure functions over a trajectory.

The definitions follow VLN-CE's Habitat measures (``habitat_extensions/measures.py`` and Habitat's
``Success``/``SPL``), with success distance 3.0 m, compared strictly (``d < 3.0``):

- **NE** (navigation error): geodesic distance in metres from the final position to the goal.
- **TL** (trajectory length): sum of the Euclidean lengths of the steps actually walked, metres.
- **SR** (success): the agent called STOP *and* NE < 3.0 m. An episode that ran out of its 500
  low-level actions without STOP is not a success, wherever it ended: Habitat's ``Success``
  measure requires ``task.is_stop_called``, which the action limit never sets.
- **OR** (oracle success): some position of the trajectory (the start included) lies within
  3.0 m (geodesic, strict) of the goal. It needs no STOP.
- **SPL**: ``S * l / max(l, p)`` with ``l`` the episode's start-to-goal geodesic distance and
  ``p`` the TL.
- **nDTW**: ``exp(-DTW(Q, R) / (|R| * 3.0))`` where ``Q`` is the agent's positions with
  consecutive repeats removed (turns and blocked moves add no point, as in VLN-CE) and ``R`` the
  reference path. VLN-CE measures point distances with the Euclidean norm and ``R`` is the
  ground truth's dense ``locations`` (one point per 0.25 m forward step); we do the same by
  default. VLN-CE runs ``fastdtw`` (an approximation that can only over-estimate the DTW cost);
  we compute the exact DTW, so our nDTW is greater than or equal to VLN-CE's fastdtw value,
  and equal to its exact-``dtw`` setting.
- **SDTW**: ``S * nDTW``.
- **steps**: low-level actions taken, STOP included (VLN-CE's ``StepsTaken``).

All positions are ``(x, y, z)`` metres in the scene frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from .actions import SUCCESS_DISTANCE_M

GeodesicFn = Callable[[np.ndarray, np.ndarray], float]
"""Shortest walkable distance in metres between two points ``[3]`` (``inf`` if unreachable)."""

PointDistanceFn = Callable[[np.ndarray, np.ndarray], float]
"""Distance in metres between two points ``[3]``, used inside DTW."""


def _as_points(points: Any, name: str) -> np.ndarray:
    """``points`` as a float64 ``[N, 3]`` array with at least one row."""
    array = np.asarray(points, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 3 or array.shape[0] == 0:
        raise ValueError(f"{name} must be a non-empty [N, 3] array, got shape {array.shape}")
    return array


def euclidean_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Straight-line distance in metres between two points ``[3]``."""
    return float(np.linalg.norm(np.asarray(a, np.float64) - np.asarray(b, np.float64)))


def navigation_error(final_position: np.ndarray, goal: np.ndarray, geodesic: GeodesicFn) -> float:
    """NE: geodesic distance in metres from ``final_position`` ``[3]`` to ``goal`` ``[3]``."""
    return float(geodesic(np.asarray(final_position, np.float64), np.asarray(goal, np.float64)))


def trajectory_length(positions: np.ndarray) -> float:
    """TL: sum of the Euclidean step lengths of ``positions`` ``[T, 3]``, metres (0 for T = 1)."""
    points = _as_points(positions, "positions")
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def success(
    stopped: bool, navigation_error_m: float, success_distance_m: float = SUCCESS_DISTANCE_M
) -> bool:
    """SR of one episode: the agent called STOP and ended strictly within the success distance.

    ``stopped`` is False for an episode cut off by the action limit: that is never a success.
    """
    return bool(stopped) and navigation_error_m < success_distance_m


def oracle_navigation_error(positions: np.ndarray, goal: np.ndarray, geodesic: GeodesicFn) -> float:
    """Smallest geodesic distance in metres from any point of ``positions`` ``[T, 3]`` to ``goal``."""
    points = _as_points(positions, "positions")
    target = np.asarray(goal, np.float64)
    return float(min(geodesic(point, target) for point in _unique_consecutive(points)))


def oracle_success(
    positions: np.ndarray,
    goal: np.ndarray,
    geodesic: GeodesicFn,
    success_distance_m: float = SUCCESS_DISTANCE_M,
) -> bool:
    """OR of one episode: some point of ``positions`` ``[T, 3]`` is strictly within the success
    distance (geodesic) of ``goal`` ``[3]``."""
    return oracle_navigation_error(positions, goal, geodesic) < success_distance_m


def spl(success_flag: bool, start_geodesic_m: float, path_length_m: float) -> float:
    """Success weighted by path length: ``S * l / max(l, p)``, in [0, 1].

    ``start_geodesic_m`` (l) is the episode's start-to-goal geodesic distance, ``path_length_m``
    (p) the walked TL, both metres. A successful episode with l = p = 0 scores 1.
    """
    if not success_flag:
        return 0.0
    longest = max(start_geodesic_m, path_length_m)
    return 1.0 if longest <= 0.0 else float(start_geodesic_m / longest)


def _unique_consecutive(points: np.ndarray) -> np.ndarray:
    """``points`` ``[N, 3]`` with each run of identical consecutive rows kept once."""
    keep = np.ones(len(points), dtype=bool)
    keep[1:] = np.any(points[1:] != points[:-1], axis=1)
    return points[keep]


def _pairwise_distances(
    query: np.ndarray, reference: np.ndarray, distance: PointDistanceFn | None
) -> np.ndarray:
    """Distance matrix ``[len(query), len(reference)]`` in metres (Euclidean when ``None``)."""
    if distance is None:
        return np.linalg.norm(query[:, None, :] - reference[None, :, :], axis=2)
    return np.array([[distance(q, r) for r in reference] for q in query], dtype=np.float64)


def dtw_cost(cost: np.ndarray) -> float:
    """Exact dynamic-time-warping cost of a local cost matrix ``[N, M]`` (steps (1,0), (0,1),
    (1,1); both sequences matched end to end).

    Cells are filled one anti-diagonal at a time, so the work is vectorised over each diagonal.
    """
    n, m = cost.shape
    total = np.full((n + 1, m + 1), np.inf)
    total[0, 0] = 0.0
    for diagonal in range(2, n + m + 1):
        i = np.arange(max(1, diagonal - m), min(n, diagonal - 1) + 1)
        j = diagonal - i
        best = np.minimum(np.minimum(total[i - 1, j], total[i, j - 1]), total[i - 1, j - 1])
        total[i, j] = cost[i - 1, j - 1] + best
    return float(total[n, m])


def ndtw(
    positions: np.ndarray,
    reference_path: np.ndarray,
    distance: PointDistanceFn | None = None,
    success_distance_m: float = SUCCESS_DISTANCE_M,
) -> float:
    """Normalised DTW ``exp(-DTW / (|R| * d_th))`` in (0, 1] between the agent's ``positions``
    ``[T, 3]`` and ``reference_path`` ``[R, 3]``.

    Consecutive repeated positions are dropped first (VLN-CE adds a location only when the agent
    moved). ``distance`` between two points defaults to Euclidean, as in VLN-CE; a geodesic
    function may be passed instead. ``d_th`` is the success distance, 3.0 m.
    """
    query = _unique_consecutive(_as_points(positions, "positions"))
    reference = _as_points(reference_path, "reference_path")
    cost = dtw_cost(_pairwise_distances(query, reference, distance))
    return float(math.exp(-cost / (len(reference) * success_distance_m)))


def sdtw(success_flag: bool, ndtw_value: float) -> float:
    """Success weighted by nDTW: ``S * nDTW``."""
    return float(ndtw_value) if success_flag else 0.0


@dataclass(frozen=True)
class EpisodeMetrics:
    """The metrics of one episode.

    ne, tl: metres. sr, osr: 0.0 or 1.0. spl, ndtw, sdtw: in [0, 1] (ndtw/sdtw NaN when the
    episode has no reference path). steps: low-level actions taken, STOP included.
    """

    ne: float
    tl: float
    sr: float
    osr: float
    spl: float
    ndtw: float
    sdtw: float
    steps: int

    def to_dict(self) -> dict[str, float]:
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> EpisodeMetrics:
        """Rebuild from ``to_dict`` output (e.g. a line of ``episodes.jsonl``)."""
        return cls(
            **{
                f.name: int(values[f.name]) if f.name == "steps" else float(values[f.name])
                for f in fields(cls)
            }
        )


METRIC_NAMES: tuple[str, ...] = tuple(f.name for f in fields(EpisodeMetrics))


def compute_episode_metrics(
    positions: np.ndarray,
    stopped: bool,
    goal: np.ndarray,
    reference_path: np.ndarray | None,
    start_geodesic_m: float,
    geodesic_fn: GeodesicFn,
    *,
    steps: int | None = None,
    dtw_distance: PointDistanceFn | None = None,
    success_distance_m: float = SUCCESS_DISTANCE_M,
) -> EpisodeMetrics:
    """All metrics of one finished episode.

    Args:
        positions: ``[T, 3]`` metres, the start and the position after every action.
        stopped: whether the episode ended by the agent's STOP (not by the action limit).
        goal: ``[3]`` metres.
        reference_path: ``[R, 3]`` metres for nDTW/SDTW (VLN-CE uses the ground truth's dense
            ``locations``); ``None`` gives NaN for both.
        start_geodesic_m: start-to-goal geodesic distance in metres (SPL's ``l``).
        geodesic_fn: shortest walkable distance between two points, metres.
        steps: actions taken; defaults to ``T - 1`` (one position per action).
        dtw_distance: point distance inside DTW; Euclidean when ``None`` (VLN-CE).
        success_distance_m: the success threshold, strict.
    """
    points = _as_points(positions, "positions")
    ne = navigation_error(points[-1], goal, geodesic_fn)
    tl = trajectory_length(points)
    sr = success(stopped, ne, success_distance_m)
    osr = oracle_success(points, goal, geodesic_fn, success_distance_m)
    if reference_path is None or len(reference_path) == 0:
        ndtw_value = math.nan
    else:
        ndtw_value = ndtw(points, reference_path, dtw_distance, success_distance_m)
    return EpisodeMetrics(
        ne=ne,
        tl=tl,
        sr=float(sr),
        osr=float(osr),
        spl=spl(sr, start_geodesic_m, tl),
        ndtw=ndtw_value,
        sdtw=math.nan if math.isnan(ndtw_value) else sdtw(sr, ndtw_value),
        steps=len(points) - 1 if steps is None else int(steps),
    )


def aggregate(episodes: Sequence[EpisodeMetrics]) -> dict[str, float]:
    """Mean of every metric over ``episodes``, plus ``count``.

    sr, osr, spl, ndtw, sdtw stay fractions in [0, 1] (tables turn them into percent). NaN
    values (nDTW without a reference path) are left out of their mean; a metric with no value
    at all, or an empty list, gives NaN. The sums are exactly rounded (``math.fsum``), so the
    means do not depend on the episodes' order (workers finish in any order).
    """
    result: dict[str, float] = {"count": len(episodes)}
    for name in METRIC_NAMES:
        values = [float(getattr(e, name)) for e in episodes]
        values = [v for v in values if not math.isnan(v)]
        result[name] = math.fsum(values) / len(values) if values else math.nan
    return result
