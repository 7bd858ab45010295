"""The score tables the waypoint and ``F_d`` pages share with their training commands, which
print them: markdown, one row per number, rates in percent and distances in metres."""

from __future__ import annotations


def format_value(value, scale: float, unit: str) -> str:
    """``value`` as a percentage (``unit`` "%", times ``scale``) or with ``unit``; "-" for a
    missing or NaN value."""
    if value is None or value != value:
        return "-"
    return f"{scale * value:.1f} %" if unit == "%" else f"{value:.2f} {unit}"


def waypoint_scores_table(metrics: dict) -> str:
    """Markdown table: learned vs depth baseline, the issue's three numbers."""
    rows = [
        "| predictor | true neighbours hit within 1 m | mean distance to nearest true neighbour | predictions on navigable area |",
        "|---|---|---|---|",
    ]
    labels = (
        ("learned_raw", "learned, raw NMS candidates"),
        ("learned", "learned + free-space check (what agents use)"),
        ("baseline", "depth baseline"),
    )
    for name, label in labels:
        if name not in metrics:
            continue
        m = metrics[name]
        rows.append(
            f"| {label} | {format_value(m['recall_within_1m'], 100, '%')} "
            f"| {format_value(m['mean_nearest_distance_m'], 1, 'm')} "
            f"| {format_value(m['navigable_share'], 100, '%')} |"
        )
    return "\n".join(rows) + "\n"


def distance_table(metrics: dict) -> str:
    """Markdown table of the headline numbers of a ``DistanceEvaluation`` dict."""
    rows = [
        "| | value |",
        "|---|---|",
        f"| mean absolute error | {format_value(metrics['mae_m'], 1, 'm')} |",
        f"| ... of visited nodes | {format_value(metrics['visited_mae_m'], 1, 'm')} |",
        f"| ... of candidate nodes | {format_value(metrics['candidate_mae_m'], 1, 'm')} |",
        f"| mean signed error, visited / candidate | {metrics['visited_bias_m']:+.2f} m / "
        f"{metrics['candidate_bias_m']:+.2f} m |",
        f"| predicting the training mean | {format_value(metrics['mean_baseline_mae_m'], 1, 'm')} |",
        f"| with another path's instruction | {format_value(metrics['swapped_mae_m'], 1, 'm')} |",
        f"| 'within 3 m' verdict right | {format_value(metrics['within_3m_accuracy'], 100, '%')} |",
        f"| 'within 3 m' AUROC / balanced accuracy | "
        f"{metrics.get('within_3m_auroc', float('nan')):.3f} / "
        f"{format_value(metrics.get('within_3m_balanced_accuracy', float('nan')), 100, '%')} |",
        f"| nodes / graphs | {metrics['nodes']} / {metrics['graphs']} |",
    ]
    return "\n".join(rows) + "\n"


__all__ = ["distance_table", "format_value", "waypoint_scores_table"]
