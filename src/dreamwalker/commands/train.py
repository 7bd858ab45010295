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
from ..experiments.score_tables import format_value, waypoint_scores_table
from ..training.house_runs import train_waypoints_run
from ..training.run_options import RunOptions
from .progress import RichProgress


def run_train_waypoints(preset: str, options: RunOptions) -> dict:
    """Train the preset's waypoint predictor; returns the final val_unseen metrics."""
    console = Console()
    run = train_waypoints_run(get_preset(preset), options, RichProgress(console))
    console.print(waypoint_scores_table(run.metrics["val_unseen"]))
    console.print(f"wrote {run.weights} in {run.seconds / 60:.1f} min")
    return run.metrics["val_unseen"]


__all__ = ["format_value", "run_train_waypoints", "waypoint_scores_table"]
