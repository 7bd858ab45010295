"""``F_d`` scored where the agent plans: on the graphs it built itself, decision by decision.

The runner (which holds the goal; the agent never does) labels every node of every
``planning.distance_trace.DistanceTrace`` with its true geodesic distance to the goal after the
episode (``label_traces``) and stores them in the episode's record as ``distance_probe``.
``probe_metrics`` then summarises one run's records:

- mean absolute error over all nodes and by kind (visited, candidate, imagined), and by
  true-distance bin (1 m bins up to 10 m, then one bin);
- the calibration of the distance (mean true distance per predicted-distance bin) and of the
  stop verdict (share truly within the radius per stop-score decile);
- "within 3 m" as a detector: AUROC of the stop score (``P(d < 3 m)``, or ``-F_d`` without a stop
  head) and the balanced accuracy of the verdict (``P >= 0.5``, or ``F_d <= 3``), over visited
  nodes, where the agent can stop;
- **sibling ranking**: at each decision with at least two siblings (selectable candidates next
  to the agent) of known distance, whether the one with the least ``F_d`` is truly the nearest;
  beside it, the chance rate (the mean of ``1 / siblings``), the regret (how much further, in
  metres, the chosen sibling is than the nearest) and the share of choices within
  ``SIBLING_SLACK_M`` of the nearest (siblings a few centimetres apart are near ties); and the
  same ranking by the gap between the nearest and the second-nearest sibling
  (``SIBLING_GAP_EDGES_M``), which says whether the misses are near ties or clear choices;
- **sibling ranking on imagined panoramas** (Dreamwalker): at the decisions where the search
  imagined walking to every such sibling, whether the sibling whose own ``F_d`` is least
  *once its imagined panorama is in the graph* (the trace's imagined nodes, matched to the
  siblings by position) is truly the nearest, beside the ranking by the real graph's ``F_d``
  on the same decisions (``imagined_sibling_*``). The search's move rewards are read from
  those imagined graphs, so this is the ranking the planner sees one step ahead;
- **the planner's own choice** (``chosen_sibling_*``): at the decisions after which the agent
  walked to one of the siblings (the next decision stands within ``ARRIVAL_SLACK_M`` of it),
  whether that sibling is truly the nearest, beside the least ``F_d``'s ranking on the same
  decisions. It is conditioned on the agent having chosen a sibling (not a stop or a farther
  candidate).

Every decision counts once: a node seen at ten decisions is ten samples, as the agent read it
ten times.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from ..actions import SUCCESS_DISTANCE_M
from ..errors import OffNavigableError

SIBLING_SLACK_M = 0.5
"""A sibling choice this close (m) to the nearest sibling counts as near (``sibling_near``)."""
SIBLING_GAP_EDGES_M = (0.0, 0.5, 1.0, 2.0)
"""Gap bins (m) between the nearest and second-nearest sibling: [0, 0.5), ..., [2, inf)."""
ARRIVAL_SLACK_M = 0.5
"""The agent counts as having walked to a sibling when the next decision stands this close (m)."""
BIN_EDGES_M = tuple(range(11))
"""True-distance bins: [0, 1), ..., [9, 10), then [10, inf)."""


def label_traces(
    traces: Sequence[Any],
    geodesic: Callable[[np.ndarray, np.ndarray], float],
    goal: np.ndarray,
    floor_y: float,
) -> list[dict[str, Any]]:
    """Each trace as JSON with ``true`` (``[N]``) and ``imagined_true`` (``[M]``) added: the
    geodesic distance (m, to cm) from each node, at ``floor_y``, to ``goal``; None where the
    node is off the navigable area or cut off. ``geodesic(a [3], b [3])`` is the environment's
    (snapping as the success test does)."""
    cache: dict[tuple[float, float], float | None] = {}

    def truth(xz: np.ndarray) -> list[float | None]:
        out = []
        for x, z in np.asarray(xz, dtype=np.float64).reshape(-1, 2):
            key = (round(float(x), 3), round(float(z), 3))
            if key not in cache:
                try:
                    d = float(geodesic(np.array([x, floor_y, z]), goal))
                except OffNavigableError:
                    d = math.inf
                cache[key] = round(d, 2) if math.isfinite(d) else None
            out.append(cache[key])
        return out

    rows = []
    for trace in traces:
        row = trace.to_json()
        row["true"] = truth(trace.xz)
        row["imagined_true"] = truth(trace.imagined_xz)
        rows.append(row)
    return rows


def _floats(values: Iterable[float | None] | None) -> np.ndarray:
    if values is None:
        return np.zeros(0)
    return np.array([np.nan if v is None else float(v) for v in values], dtype=np.float64)


def auroc(scores: np.ndarray, positive: np.ndarray) -> float:
    """Area under the ROC curve of ``scores`` for the boolean ``positive`` (ties count half;
    NaN when one class is empty), by the rank-sum statistic."""
    from scipy.stats import rankdata

    pos = int(positive.sum())
    neg = int(len(positive) - pos)
    if pos == 0 or neg == 0:
        return math.nan
    ranks = rankdata(scores)
    return float((ranks[positive].sum() - pos * (pos + 1) / 2) / (pos * neg))


def balanced_accuracy(verdict: np.ndarray, positive: np.ndarray) -> float:
    """Mean of the true-positive and true-negative rates (NaN when a class is empty)."""
    if positive.all() or not positive.any():
        return math.nan
    return float(0.5 * (verdict[positive].mean() + (~verdict[~positive]).mean()))


def probe_metrics(
    records: Sequence[Mapping[str, Any]], radius_m: float = SUCCESS_DISTANCE_M
) -> dict[str, Any]:
    """The summary of ``distance_probe`` over a run's episode records (module docstring)."""
    kinds = {"visited": [], "candidate": [], "imagined": []}
    stop_scores, stop_truth, has_stop = [], [], True
    sibling_right, sibling_chance, sibling_regret, sibling_gap = [], [], [], []
    imagined_right, imagined_real_right, imagined_chance = [], [], []
    chosen_right, chosen_real_right = [], []
    decisions = 0
    for record in records:
        rows = record.get("distance_probe") or []
        for index, row in enumerate(rows):
            decisions += 1
            fd, true = _floats(row["fd"]), _floats(row["true"])
            visited = np.array(row["visited"], dtype=bool)
            stop = None if row.get("stop") is None else _floats(row["stop"])
            has_stop &= stop is not None
            kinds["visited"].append((fd[visited], true[visited]))
            kinds["candidate"].append((fd[~visited], true[~visited]))
            kinds["imagined"].append((_floats(row["imagined_fd"]), _floats(row["imagined_true"])))
            score = stop if stop is not None else -fd
            stop_scores.append(score[visited])
            stop_truth.append(true[visited])
            siblings = [s for s in row["siblings"] if np.isfinite(true[s])]
            if len(siblings) >= 2:
                chosen = min(siblings, key=lambda s: (fd[s], s))
                nearest = min(true[s] for s in siblings)
                sibling_right.append(bool(true[chosen] <= nearest + 1e-6))
                sibling_chance.append(1.0 / len(siblings))
                sibling_regret.append(float(true[chosen] - nearest))
                sibling_gap.append(float(np.diff(np.sort([true[s] for s in siblings])[:2])[0]))
                ahead = _imagined_sibling_distances(row, siblings)
                if ahead is not None:
                    pick = min(siblings, key=lambda s: (ahead[s], s))
                    imagined_right.append(bool(true[pick] <= nearest + 1e-6))
                    imagined_real_right.append(sibling_right[-1])
                    imagined_chance.append(1.0 / len(siblings))
                walked = (
                    _walked_to(row, rows[index + 1], siblings) if index + 1 < len(rows) else None
                )
                if walked is not None:
                    chosen_right.append(bool(true[walked] <= nearest + 1e-6))
                    chosen_real_right.append(sibling_right[-1])
    out: dict[str, Any] = {"decisions": decisions, "stop_head": bool(has_stop and decisions)}
    if not decisions:
        return out
    every = {k: _joined(v) for k, v in kinds.items()}
    fd_all = np.concatenate([every[k][0] for k in kinds])
    true_all = np.concatenate([every[k][1] for k in kinds])
    known = np.isfinite(true_all) & np.isfinite(fd_all)
    error = fd_all[known] - true_all[known]
    out["nodes"] = int(known.sum())
    out["mae_m"] = float(np.abs(error).mean()) if error.size else math.nan
    for kind, (f, t) in every.items():
        k = np.isfinite(t) & np.isfinite(f)
        out[f"{kind}_nodes"] = int(k.sum())
        out[f"{kind}_mae_m"] = float(np.abs(f[k] - t[k]).mean()) if k.any() else math.nan
    out["by_true_distance"] = _bins(true_all[known], fd_all[known], "true")
    out["calibration_distance"] = _bins(fd_all[known], true_all[known], "predicted")
    score = np.concatenate(stop_scores)
    truth = np.concatenate(stop_truth)
    k = np.isfinite(truth) & np.isfinite(score)
    positive = truth[k] < radius_m
    verdict = score[k] >= 0.5 if has_stop else -score[k] <= radius_m
    out["visited_samples"] = int(k.sum())
    out["visited_within_share"] = float(positive.mean()) if k.any() else math.nan
    out["within_auroc"] = auroc(score[k], positive)
    out["within_balanced_accuracy"] = balanced_accuracy(verdict, positive)
    out["within_accuracy"] = float((verdict == positive).mean()) if k.any() else math.nan
    out["calibration_stop"] = _stop_calibration(score[k], positive) if has_stop else []
    out["sibling_decisions"] = len(sibling_right)
    out["sibling_right"] = float(np.mean(sibling_right)) if sibling_right else math.nan
    out["sibling_chance"] = float(np.mean(sibling_chance)) if sibling_chance else math.nan
    regret = np.array(sibling_regret)
    out["sibling_regret_m"] = float(regret.mean()) if regret.size else math.nan
    out["sibling_near"] = (
        float((regret <= SIBLING_SLACK_M + 1e-6).mean()) if regret.size else math.nan
    )
    out["sibling_by_gap"] = _sibling_gap_bins(
        np.array(sibling_gap), np.array(sibling_right, dtype=bool), np.array(sibling_chance)
    )
    out["imagined_sibling_decisions"] = len(imagined_right)
    out["imagined_sibling_right"] = _mean_or_nan(imagined_right)
    out["imagined_sibling_real_right"] = _mean_or_nan(imagined_real_right)
    out["imagined_sibling_chance"] = _mean_or_nan(imagined_chance)
    out["chosen_sibling_decisions"] = len(chosen_right)
    out["chosen_sibling_right"] = _mean_or_nan(chosen_right)
    out["chosen_sibling_real_right"] = _mean_or_nan(chosen_real_right)
    return out


def _walked_to(
    row: Mapping[str, Any], following: Mapping[str, Any], siblings: Sequence[int]
) -> int | None:
    """The sibling the agent walked to between two decisions: the one within
    ``ARRIVAL_SLACK_M`` of where the next decision stands (the controller arrives near a
    waypoint, not on it), or None."""
    stood = np.asarray(following["xz"][following["current"]], dtype=np.float64)
    gaps = [
        float(np.linalg.norm(np.asarray(row["xz"][s], dtype=np.float64) - stood)) for s in siblings
    ]
    best = int(np.argmin(gaps))
    return siblings[best] if gaps[best] <= ARRIVAL_SLACK_M else None


def _xz_key(xz: Sequence[float]) -> tuple[float, float]:
    """A node's world position as a key (rounded to the mm the traces store)."""
    return (round(float(xz[0]), 3), round(float(xz[1]), 3))


def _mean_or_nan(values: Sequence[float | bool]) -> float:
    return float(np.mean(values)) if len(values) else math.nan


def _imagined_sibling_distances(
    row: Mapping[str, Any], siblings: Sequence[int]
) -> dict[int, float] | None:
    """Each sibling's ``F_d`` in the graph where the search imagined walking to it (its
    imagined node, matched by position to the mm), or None unless every sibling has one."""
    fd = _floats(row.get("imagined_fd"))
    by_xz = {
        _xz_key(xz): float(d)
        for xz, d in zip(row.get("imagined_xz") or [], fd, strict=True)
        if np.isfinite(d)
    }
    if not by_xz:
        return None
    out = {}
    for s in siblings:
        key = _xz_key(row["xz"][s])
        if key not in by_xz:
            return None
        out[s] = by_xz[key]
    return out


def _sibling_gap_bins(
    gap: np.ndarray, right: np.ndarray, chance: np.ndarray
) -> list[dict[str, float]]:
    """Sibling ranking per bin of the gap (m) between the two nearest siblings: decisions,
    share of all sibling decisions, share ranked right, chance rate."""
    rows = []
    edges = list(SIBLING_GAP_EDGES_M) + [math.inf]
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        inside = (gap >= lo) & (gap < hi)
        if inside.any():
            rows.append(
                {
                    "gap_from_m": float(lo),
                    "gap_to_m": float(hi),
                    "decisions": int(inside.sum()),
                    "share": float(inside.mean()),
                    "right": float(right[inside].mean()),
                    "chance": float(chance[inside].mean()),
                }
            )
    return rows


def _joined(parts: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    if not parts:
        return np.zeros(0), np.zeros(0)
    return np.concatenate([a for a, _ in parts]), np.concatenate([b for _, b in parts])


def _bins(key: np.ndarray, other: np.ndarray, name: str) -> list[dict[str, float]]:
    """Per 1-m bin of ``key`` (the last open): count, mean of ``other`` and the mean absolute
    and signed error of the prediction (``predicted - true``, whichever of the two is which)."""
    rows = []
    edges = list(BIN_EDGES_M) + [math.inf]
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        inside = (key >= lo) & (key < hi)
        if not inside.any():
            continue
        signed = other[inside] - key[inside]
        if name == "true":  # key is the truth, other the prediction
            bias = signed
        else:  # key is the prediction, other the truth
            bias = -signed
        rows.append(
            {
                f"{name}_from_m": float(lo),
                f"{name}_to_m": float(hi),
                "nodes": int(inside.sum()),
                "mean_other_m": float(other[inside].mean()),
                "mae_m": float(np.abs(signed).mean()),
                "bias_m": float(bias.mean()),
            }
        )
    return rows


def _stop_calibration(score: np.ndarray, positive: np.ndarray) -> list[dict[str, float]]:
    """Per tenth of the stop probability: samples, mean probability, share truly within."""
    rows = []
    for lo in np.arange(0.0, 1.0, 0.1):
        hi = lo + 0.1
        inside = (score >= lo) & ((score < hi) if hi < 1.0 - 1e-9 else (score <= 1.0))
        if inside.any():
            rows.append(
                {
                    "from": round(float(lo), 1),
                    "to": round(float(hi), 1),
                    "samples": int(inside.sum()),
                    "mean_probability": float(score[inside].mean()),
                    "within_share": float(positive[inside].mean()),
                }
            )
    return rows


__all__ = [
    "SIBLING_GAP_EDGES_M",
    "SIBLING_SLACK_M",
    "auroc",
    "balanced_accuracy",
    "label_traces",
    "probe_metrics",
]
