"""Paired comparisons of two agents on the same episodes, with a house bootstrap interval.

Two runs are compared episode by episode (matched by ``episode_id``): the paired difference of
a metric is ``A − B`` per episode, and its mean is the effect. Episodes of one house are
correlated (same rooms, same doors, often the same path with three instructions), so the 95 %
interval comes from a **cluster bootstrap over houses** (``scene_id``): draw the houses with
replacement (4,000 draws, a fixed seed), keep every episode of each drawn house, take the mean
paired difference of the draw; the 2.5th and 97.5th percentiles bound the interval
(docs/protocol.md, DESIGN.md "Measuring honestly").

The verdict of a claim ``A − B > 0`` ("greater") or ``A − B < 0`` ("less") is read off the
interval alone: ``holds`` when it excludes zero in the claimed direction, ``fails`` when it
excludes zero the other way, ``undecided`` otherwise. Episodes from a single house are always
``undecided``: every draw is then that house, and the interval, however narrow, says nothing
of how another house would go.

Everything here is a pure function of the records (the JSON lines of ``episodes.jsonl``)
except ``compare_runs``, which reads two results folders.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import EvaluationError
from .results_file import load_results

BOOTSTRAP_DRAWS = 4000
"""Bootstrap draws of the interval (DESIGN.md)."""
BOOTSTRAP_SEED = 0
"""The bootstrap's fixed seed, so every page and ``compare.json`` is reproducible."""
CONFIDENCE = 0.95
MIN_HOUSES = 2
"""Fewer houses than this give no verdict but ``undecided`` (see the module docstring)."""

METRIC_KEYS: dict[str, str] = {"sr": "sr", "spl": "spl", "or": "osr", "osr": "osr", "ne": "ne"}
"""Metric names a comparison accepts → the key in an episode record's ``metrics``."""
METRIC_LABELS: dict[str, str] = {"sr": "SR", "spl": "SPL", "osr": "OR", "ne": "NE"}
PERCENT_METRICS = frozenset({"sr", "spl", "osr"})
"""Fractions in the records, shown as percentage points."""

CLAIMS = ("greater", "less")
HOLDS, FAILS, UNDECIDED = "holds", "fails", "undecided"
MINUS = "\u2212"


class PairingError(EvaluationError):
    """Two runs cannot be compared episode by episode (different episodes, or a record
    without the metric)."""


@dataclass(frozen=True)
class PairedDifference:
    """The paired difference ``A − B`` of one metric over the episodes both runs share.

    Values are in the metric's own units (fractions for SR, SPL and OR, metres for NE);
    ``describe`` shows rates in percentage points."""

    metric: str
    """Record key: ``sr``, ``spl``, ``osr`` or ``ne``."""
    claim: str
    """The claimed sign of ``A − B``: ``greater`` or ``less``."""
    mean_a: float
    mean_b: float
    difference: float
    """Mean over episodes of ``A − B`` (= ``mean_a − mean_b``)."""
    low: float
    high: float
    """The 95 % house-bootstrap interval of ``difference``."""
    episodes: int
    houses: int
    draws: int
    seed: int
    verdict: str
    """``holds``, ``fails`` or ``undecided`` (see the module docstring)."""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def describe(self, name_a: str, name_b: str) -> str:
        """One sentence, every word from the numbers: ``"Dreamwalker − greedy: +3.1 SR
        [−2.0, +8.4] over 96 episodes in 30 houses: undecided"``."""
        return f"{name_a} {MINUS} {name_b}: {self.evidence()}"

    def describe_claim(self, name_a: str, name_b: str) -> str:
        """``describe`` with the claimed direction: ``"perfect − learned (claimed higher):
        +3.1 SR [−2.0, +8.4] over 96 episodes in 6 houses: undecided"``."""
        direction = "higher" if self.claim == "greater" else "lower"
        return f"{name_a} {MINUS} {name_b} (claimed {direction}): {self.evidence()}"

    def evidence(self) -> str:
        """``+3.1 SR [−2.0, +8.4] over 96 episodes in 30 houses: undecided``."""
        return (
            f"{self.shown()} over {counted(self.episodes, 'episode')} in "
            f"{counted(self.houses, 'house')}: {self.verdict}"
        )

    def shown(self) -> str:
        """The difference and its interval, e.g. ``+3.1 SR [−2.0, +8.4]``."""
        return (
            f"{signed(self.scaled(self.difference))} {METRIC_LABELS[self.metric]} "
            f"{self.interval_text()}"
        )

    def interval_text(self) -> str:
        """``[−2.0, +8.4]`` in the shown units."""
        return f"[{signed(self.scaled(self.low))}, {signed(self.scaled(self.high))}]"

    def scaled(self, value: float) -> float:
        """``value`` in the shown units (percentage points for rates, metres for NE)."""
        return 100.0 * value if self.metric in PERCENT_METRICS else value


def counted(number: int, noun: str) -> str:
    """``1 house``, ``30 houses``."""
    return f"{number} {noun}{'' if number == 1 else 's'}"


def signed(value: float, digits: int = 1) -> str:
    """``+3.1`` / ``−2.0`` (a true minus sign); zero shows as ``+0.0``."""
    text = f"{abs(value):.{digits}f}"
    return f"{MINUS}{text}" if value < 0 and float(text) != 0.0 else f"+{text}"


def metric_key(metric: str) -> str:
    """The record key of a metric name (``sr``, ``spl``, ``or``/``osr``, ``ne``)."""
    key = METRIC_KEYS.get(metric.lower())
    if key is None:
        raise ValueError(f"unknown metric {metric!r}; choose from sr, spl, or, ne")
    return key


def verdict(low: float, high: float, claim: str) -> str:
    """``holds`` if ``[low, high]`` excludes zero on the claimed side, ``fails`` if it excludes
    zero on the other side, else ``undecided`` (an interval touching zero decides nothing)."""
    if claim not in CLAIMS:
        raise ValueError(f"claim must be one of {', '.join(CLAIMS)}, got {claim!r}")
    if low > 0.0:
        return HOLDS if claim == "greater" else FAILS
    if high < 0.0:
        return HOLDS if claim == "less" else FAILS
    return UNDECIDED


def combined_verdict(verdicts: Sequence[str]) -> str:
    """The verdict of a claim made of parts that must all hold: ``fails`` if any part fails,
    ``holds`` if every part holds, else ``undecided``."""
    if not verdicts:
        raise ValueError("no verdicts to combine")
    if FAILS in verdicts:
        return FAILS
    return HOLDS if all(v == HOLDS for v in verdicts) else UNDECIDED


def bootstrap_means(
    values: Sequence[float] | np.ndarray,
    clusters: Sequence[Any] | np.ndarray,
    *,
    draws: int = BOOTSTRAP_DRAWS,
    seed: int = BOOTSTRAP_SEED,
) -> np.ndarray:
    """``[draws]`` means of ``values`` under a cluster bootstrap: each draw takes as many
    clusters as there are, with replacement, and averages every value of the drawn clusters
    (a cluster drawn twice counts twice). With one cluster per value it is the plain
    bootstrap."""
    values = np.asarray(values, dtype=np.float64)
    clusters = np.asarray(clusters)
    if values.ndim != 1 or len(values) == 0 or clusters.shape != values.shape:
        raise ValueError("values and clusters must be equally long, non-empty 1-D sequences")
    if draws < 1:
        raise ValueError(f"draws must be >= 1, got {draws}")
    _, index = np.unique(clusters, return_inverse=True)
    count = int(index.max()) + 1
    sums = np.bincount(index, weights=values, minlength=count)
    sizes = np.bincount(index, minlength=count).astype(np.float64)
    picks = np.random.default_rng(seed).integers(0, count, size=(draws, count))
    return sums[picks].sum(axis=1) / sizes[picks].sum(axis=1)


def bootstrap_interval(
    values: Sequence[float] | np.ndarray,
    clusters: Sequence[Any] | np.ndarray,
    *,
    draws: int = BOOTSTRAP_DRAWS,
    seed: int = BOOTSTRAP_SEED,
    confidence: float = CONFIDENCE,
) -> tuple[float, float]:
    """The ``confidence`` interval (percentiles) of the mean of ``values`` under the cluster
    bootstrap of ``bootstrap_means``."""
    tail = 50.0 * (1.0 - confidence)
    means = bootstrap_means(values, clusters, draws=draws, seed=seed)
    low, high = np.percentile(means, [tail, 100.0 - tail])
    return float(low), float(high)


def _by_episode(records: Sequence[Mapping[str, Any]], name: str) -> dict[str, Mapping]:
    """Records keyed by ``str(episode_id)``; a repeated id is an error naming ``name``."""
    keyed: dict[str, Mapping] = {}
    for record in records:
        episode_id = str(record["episode_id"])
        if episode_id in keyed:
            raise PairingError(f"{name} holds episode {episode_id} twice")
        keyed[episode_id] = record
    return keyed


def _mismatch_message(name_a: str, name_b: str, only_a: list[str], only_b: list[str]) -> str:
    def listed(ids: list[str]) -> str:
        shown = ", ".join(ids[:5]) + (f" and {len(ids) - 5} more" if len(ids) > 5 else "")
        return shown or "none"

    return (
        f"{name_a} and {name_b} ran different episodes, so they cannot be compared "
        f"episode by episode: only in {name_a}: {listed(only_a)}; only in {name_b}: "
        f"{listed(only_b)}. Run both on the same split and episode selection."
    )


def paired_values(
    records_a: Sequence[Mapping[str, Any]],
    records_b: Sequence[Mapping[str, Any]],
    metric: str = "sr",
    names: tuple[str, str] = ("A", "B"),
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(a, b, houses)``: the metric of each shared episode in both runs and its house, in
    sorted episode-id order. The two runs must hold exactly the same episodes, each in the same
    house; otherwise ``PairingError`` naming both (``names``)."""
    key = metric_key(metric)
    keyed_a, keyed_b = _by_episode(records_a, names[0]), _by_episode(records_b, names[1])
    if keyed_a.keys() != keyed_b.keys():
        only_a = sorted(keyed_a.keys() - keyed_b.keys())
        only_b = sorted(keyed_b.keys() - keyed_a.keys())
        raise PairingError(_mismatch_message(*names, only_a, only_b))
    if not keyed_a:
        raise PairingError(f"{names[0]} and {names[1]} hold no episodes to compare")
    ids = sorted(keyed_a)
    a, b, houses = [], [], []
    for episode_id in ids:
        ra, rb = keyed_a[episode_id], keyed_b[episode_id]
        if ra["scene_id"] != rb["scene_id"]:
            raise PairingError(
                f"episode {episode_id} is in {ra['scene_id']} in {names[0]} but in "
                f"{rb['scene_id']} in {names[1]}: the runs are on different benchmarks"
            )
        a.append(_metric_value(ra, key, names[0]))
        b.append(_metric_value(rb, key, names[1]))
        houses.append(str(ra["scene_id"]))
    return np.asarray(a), np.asarray(b), np.asarray(houses)


def _metric_value(record: Mapping[str, Any], key: str, name: str) -> float:
    metrics = record.get("metrics")
    value = math.nan if not metrics else float(metrics.get(key, math.nan))
    if not math.isfinite(value):
        raise PairingError(
            f"{name}, episode {record['episode_id']}: no finite {key!r} (a split scored "
            "without goals has no metrics; score test with its held-back goals)"
        )
    return value


def compare_records(
    records_a: Sequence[Mapping[str, Any]],
    records_b: Sequence[Mapping[str, Any]],
    *,
    metric: str = "sr",
    claim: str = "greater",
    names: tuple[str, str] = ("A", "B"),
    draws: int = BOOTSTRAP_DRAWS,
    seed: int = BOOTSTRAP_SEED,
) -> PairedDifference:
    """The paired difference ``A − B`` of ``metric`` between two runs' episode records, its
    house-bootstrap interval and the verdict of ``claim`` (``undecided`` on fewer than
    ``MIN_HOUSES`` houses)."""
    if claim not in CLAIMS:
        raise ValueError(f"claim must be one of {', '.join(CLAIMS)}, got {claim!r}")
    a, b, houses = paired_values(records_a, records_b, metric, names)
    low, high = bootstrap_interval(a - b, houses, draws=draws, seed=seed)
    house_count = len(set(houses.tolist()))
    judged = verdict(low, high, claim) if house_count >= MIN_HOUSES else UNDECIDED
    return PairedDifference(
        metric=metric_key(metric),
        claim=claim,
        mean_a=float(a.mean()),
        mean_b=float(b.mean()),
        difference=float((a - b).mean()),
        low=low,
        high=high,
        episodes=len(a),
        houses=house_count,
        draws=draws,
        seed=seed,
        verdict=judged,
    )


def compare_runs(
    run_a: str | Path, run_b: str | Path, *, metric: str = "sr", claim: str = "greater"
) -> PairedDifference:
    """``compare_records`` on the ``episodes.jsonl`` of two results folders (named in
    errors)."""
    records = []
    for run in (run_a, run_b):
        found = load_results(run)
        if not found:
            raise PairingError(f"{run} holds no finished episodes ({Path(run) / 'episodes.jsonl'})")
        records.append(found)
    return compare_records(
        records[0], records[1], metric=metric, claim=claim, names=(str(run_a), str(run_b))
    )


__all__ = [
    "BOOTSTRAP_DRAWS",
    "BOOTSTRAP_SEED",
    "FAILS",
    "MINUS",
    "HOLDS",
    "MIN_HOUSES",
    "UNDECIDED",
    "PairedDifference",
    "PairingError",
    "bootstrap_interval",
    "bootstrap_means",
    "combined_verdict",
    "compare_records",
    "compare_runs",
    "counted",
    "metric_key",
    "paired_values",
    "signed",
    "verdict",
]
