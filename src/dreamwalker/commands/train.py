"""``dreamwalker train waypoints``: render the data, train the predictor, evaluate it against the
depth baseline on val_unseen houses and write the checkpoint with its card.

The run folder keeps the rendered houses (``data/``), the training state (``state.pt``) and the
per-epoch history, so a rerun with the same folder resumes; ``metrics.json`` is written at the
end. The checkpoint goes to ``--weights`` (default ``RUN/waypoints_PRESET.safetensors``).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict
from pathlib import Path

from rich.console import Console

from ..config import preset as get_preset
from ..data.digest import preset_benchmark_digest
from ..data.generate import GENERATOR_VERSION, house_seeds
from ..errors import OutputFolderError
from ..paths import atomic_write_bytes, ensure_output_dir
from ..training.waypoint_data import build_samples
from ..training.waypoints import (
    evaluate_predictor,
    navigators_for,
    train_waypoint_predictor,
    write_waypoint_checkpoint,
)
from .progress import progress_bar, training_bar


def check_data_folder(folder: Path, identity: dict) -> None:
    """Refuse to mix cached houses rendered under another config."""
    stamp = folder / "config.json"
    text = json.dumps(identity, sort_keys=True, indent=1)
    if stamp.is_file():
        if stamp.read_text() != text:
            raise OutputFolderError(
                f"{folder}: rendered under another config (see {stamp}); use another --run-dir "
                "or delete this folder"
            )
        return
    atomic_write_bytes(stamp, text.encode())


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


def run_train_waypoints(
    *, preset: str, run_dir: Path | None, weights: Path | None, workers: int, command: str
) -> dict:
    """Train the preset's waypoint predictor; returns the final val_unseen metrics."""
    console = Console()
    config = get_preset(preset)
    training = config.waypoints
    run_dir = ensure_output_dir(run_dir or Path("runs") / f"train_waypoints_{preset}")
    weights = weights or run_dir / f"waypoints_{preset}.safetensors"
    seeds = house_seeds(config.benchmark)
    train_houses = seeds["train"][: training.max_train_houses]
    eval_houses = seeds["val_unseen"][: training.max_eval_houses]
    identity = {
        "world": asdict(config.world),
        "data": asdict(training.data),
        "generator_version": GENERATOR_VERSION,
    }
    started = time.perf_counter()

    check_data_folder(run_dir / "data", identity)
    with progress_bar("render train houses", len(train_houses)) as advance:
        train_samples = build_samples(
            train_houses,
            config.world,
            training.data,
            run_dir / "data" / "train",
            workers,
            on_house=advance,
        )
    with progress_bar("render val_unseen houses", len(eval_houses)) as advance:
        eval_samples = build_samples(
            eval_houses,
            config.world,
            training.data,
            run_dir / "data" / "val_unseen",
            workers,
            headings_per_node=1,
            off_graph_per_node=0,
            on_house=advance,
        )
    console.print(
        f"{len(train_samples)} training panoramas from {len(train_houses)} houses, "
        f"{len(eval_samples)} val_unseen panoramas from {len(eval_houses)} houses "
        f"({time.perf_counter() - started:.0f} s)"
    )
    steps = -(-len(train_samples) // training.optim.batch_size)
    with training_bar("train waypoints", steps, training.optim.epochs, "{:.4f}") as on_step:
        navigators = navigators_for(eval_samples, config.world)
        model, history = train_waypoint_predictor(
            training,
            train_samples,
            eval_samples,
            config.world,
            run_dir=run_dir,
            on_step=on_step,
            navigators=navigators,
        )
    evaluation = evaluate_predictor(
        model, eval_samples, config.world, training.baseline, navigators
    )
    metrics = evaluation.to_dict()
    data = {
        "benchmark_seed": config.benchmark.seed,
        "benchmark_digest": preset_benchmark_digest(config.preset, config.benchmark.seed),
        "train_house_seeds": train_houses,
        "val_unseen_house_seeds": eval_houses,
        "train_panoramas": len(train_samples),
        "val_unseen_panoramas": len(eval_samples),
        "data_seed": training.data.data_seed,
    }
    write_waypoint_checkpoint(weights, model, training, evaluation, history, data, command)
    seconds = time.perf_counter() - started
    atomic_write_bytes(
        run_dir / "metrics.json",
        json.dumps({"val_unseen": metrics, "seconds": seconds}, indent=2).encode(),
    )
    console.print(waypoint_scores_table(metrics))
    console.print(f"wrote {weights} in {seconds / 60:.1f} min")
    return metrics


__all__ = ["run_train_waypoints", "waypoint_scores_table"]
