"""``dreamwalker train waypoints``: render the data, train the predictor, evaluate it against the
depth baseline on val_unseen houses and write the checkpoint with its card
(``training.house_runs.train_waypoints_run``).

The run folder keeps the rendered houses (``data/``), the training state (``state.pt``) and the
per-epoch history, so a rerun with the same folder resumes; ``metrics.json`` is written at the
end. The checkpoint goes to ``--weights`` (default ``RUN/waypoints_PRESET.safetensors``).
"""

from __future__ import annotations

from rich.console import Console

from ..config import preset as get_preset
from ..training.house_runs import train_waypoints_run
from ..training.run_options import RunOptions
from .progress import RichProgress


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


def run_train_waypoints(preset: str, options: RunOptions) -> dict:
    """Train the preset's waypoint predictor; returns the final val_unseen metrics."""
    console = Console()
    run = train_waypoints_run(get_preset(preset), options, RichProgress(console))
    console.print(waypoint_scores_table(run.metrics["val_unseen"]))
    console.print(f"wrote {run.weights} in {run.seconds / 60:.1f} min")
    return run.metrics["val_unseen"]


__all__ = ["format_value", "run_train_waypoints", "waypoint_scores_table"]
