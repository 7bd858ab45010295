"""``dreamwalker train distance``: grow the training graphs, train ``F_d``, evaluate it on
val_unseen and write the checkpoint with its card (``training.distance_pipeline``).

Episodes come from a benchmark folder (``--data``); without one, the preset's benchmark is
generated into ``RUN/benchmark`` first (deterministic, so it equals ``dreamwalker episodes``).
The run folder keeps the grown graphs (``graphs/``, one file per house), the training state
and the per-epoch history, so a rerun resumes; ``metrics.json`` is written at the end.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

from rich.console import Console

from ..config import apply_overrides
from ..evaluation.session import benchmark_config
from ..experiments.score_tables import distance_table
from ..ray_backend import check_backend
from ..training.distance_pipeline import DistanceInputs, ensure_benchmark, train_distance_run
from ..training.run_options import RunOptions
from ..training.runs import run_paths
from .progress import RichProgress


def distance_flags(
    learning_rate: float | None, epochs: int | None, imagined_fraction: float | None
) -> list[str]:
    """The ``--set`` assignments of ``train distance``'s shorthand flags (``None``: unset);
    they apply after the command's own ``--set`` ones."""
    if imagined_fraction is not None and not 0.0 <= imagined_fraction <= 1.0:
        raise ValueError(f"--imagined-fraction must be in [0, 1], got {imagined_fraction}")
    flags = {
        "distance.optim.learning_rate": learning_rate,
        "distance.optim.epochs": epochs,
        "distance.data.imagined_fraction": imagined_fraction,
    }
    return [f"{field}={value!r}" for field, value in flags.items() if value is not None]


def phase_two_table(phase_two: dict) -> str:
    """F_d's mean absolute error on val_unseen graphs with real and with imagined observations,
    before and after the second phase (markdown)."""
    lines = [
        "| F_d | real observations | some imagined |",
        "|---|---:|---:|",
    ]
    for when in ("before", "after"):
        row = phase_two[when]
        lines.append(
            f"| {when} the second phase | {row['real']['mae_m']:.3f} m | "
            f"{row['imagined']['mae_m']:.3f} m |"
        )
    return "\n".join(lines) + "\n"


def run_train_distance(
    preset: str, options: RunOptions, inputs: DistanceInputs, assignments: Sequence[str] = ()
) -> dict:
    """Train the preset's ``F_d`` on the benchmark ``inputs.data`` (generated first when
    ``None``), with every ``"field=value"`` of ``assignments`` applied to the benchmark's
    config (e.g. ``distance.model.output=regression``, ``distance.dagger.rounds=0``); prints
    the scores and returns the final val_unseen metrics."""
    jobs = options.jobs
    check_backend(jobs.backend, jobs.address)  # an unknown backend fails before any work
    console = Console()
    progress = RichProgress(console)
    run_dir = run_paths("distance", preset, options).run_dir
    folder = ensure_benchmark(inputs.data, run_dir, preset, jobs, progress)
    config = apply_overrides(benchmark_config(folder, preset), assignments)
    run = train_distance_run(
        config, replace(inputs, data=folder), replace(options, run_dir=run_dir), progress
    )
    console.print(distance_table(run.metrics["val_unseen"]))
    if run.metrics["phase_two"]:
        console.print(phase_two_table(run.metrics["phase_two"]))
    console.print(f"wrote {run.weights} in {run.seconds / 60:.1f} min")
    return run.metrics["val_unseen"]


__all__ = ["distance_flags", "distance_table", "phase_two_table", "run_train_distance"]
