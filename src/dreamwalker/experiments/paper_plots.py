"""The plots of ``experiments paper``: SR and planning time against iterations and horizon,
and SR against the share of true distances (Fig. 3).

Error bars are each run's 95 % house-bootstrap interval of SR (``evaluation.paired``): the
spread of one run over houses, not a paired comparison (the page's tables and findings carry
those).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..evaluation.paired import bootstrap_interval
from .paper_comparisons import sweep_value


def sr_interval(records: Sequence[Mapping]) -> tuple[float, float]:
    """The 95 % house-bootstrap interval of a run's SR, in percent."""
    values = [float(r["metrics"]["sr"]) for r in records]
    low, high = bootstrap_interval(values, [str(r["scene_id"]) for r in records])
    return 100.0 * low, 100.0 * high


def _sr_with_bars(
    points: Sequence[tuple[float, Any, Mapping]], episodes: Mapping[str, Sequence[Mapping]]
) -> tuple[list[float], list[float], np.ndarray]:
    """x values, SR (%) and the ``[2, N]`` asymmetric error bars of finished runs."""
    xs, srs, bars = [], [], []
    for x, spec, metrics in points:
        sr = 100.0 * metrics["sr"]
        records = episodes.get(spec.key)
        low, high = sr_interval(records) if records else (sr, sr)
        xs.append(x)
        srs.append(sr)
        bars.append((max(sr - low, 0.0), max(high - sr, 0.0)))
    return xs, srs, np.asarray(bars, dtype=np.float64).reshape(-1, 2).T


def save_paper_plots(
    plan: Mapping[str, Sequence],
    done: Mapping[str, Mapping],
    episodes: Mapping[str, Sequence[Mapping]],
    images: Path,
) -> None:
    """``paper_search.png`` (SR and s/step against iterations and horizon) and
    ``paper_fig3.png`` (SR against the share of true distances), from the finished runs. A
    figure with no finished run is not drawn, and an older file of it is removed (it would show
    another benchmark's numbers)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    images.mkdir(parents=True, exist_ok=True)
    for name, tables in (("paper_search.png", ("table3", "table4")), ("paper_fig3.png", ("fig3",))):
        if not any(s.key in done for table in tables for s in plan[table]):
            (images / name).unlink(missing_ok=True)
    if any(s.key in done for table in ("table3", "table4") for s in plan[table]):
        _draw_search(plan, done, episodes, images, plt)
    if any(s.key in done for s in plan["fig3"]):
        _draw_fig3(plan, done, episodes, images, plt)


def _draw_search(plan, done, episodes, images: Path, plt) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4))
    for ax, table, field, label in (
        (axes[0], "table3", "iterations", "MCTS iterations"),
        (axes[1], "table4", "horizon", "planning horizon"),
    ):
        points = [(sweep_value(s, field), s, done.get(s.key)) for s in plan[table]]
        points = [p for p in points if p[2] is not None]
        if points:
            xs, srs, bars = _sr_with_bars(points, episodes)
            ax.errorbar(xs, srs, yerr=bars, marker="o", capsize=3, color="tab:blue")
            ax.set_ylabel("SR (%), 95 % interval over houses", color="tab:blue")
            runtime = ax.twinx()
            runtime.plot(
                xs, [m.get("s_per_step", math.nan) for _, _, m in points], "s--", color="tab:red"
            )
            runtime.set_ylabel("search s / decision", color="tab:red")
            runtime.set_ylim(bottom=0)
        ax.set_xlabel(label)
    fig.tight_layout()
    fig.savefig(images / "paper_search.png", dpi=110)
    plt.close(fig)


def _draw_fig3(plan, done, episodes, images: Path, plt) -> None:
    fig, ax = plt.subplots(figsize=(4.5, 3.4))
    points = [(s.true_distance_fraction, s, done.get(s.key)) for s in plan["fig3"]]
    points = [p for p in points if p[2] is not None]
    if points:
        xs, srs, bars = _sr_with_bars(points, episodes)
        ax.errorbar(xs, srs, yerr=bars, marker="o", capsize=3)
    ax.set_xlabel("share of F_d replaced by true distances")
    ax.set_ylabel("SR (%), 95 % interval over houses")
    fig.tight_layout()
    fig.savefig(images / "paper_fig3.png", dpi=110)
    plt.close(fig)


__all__ = ["save_paper_plots", "sr_interval"]
