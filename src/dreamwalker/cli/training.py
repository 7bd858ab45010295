"""``dreamwalker train ...``: every learned part from scratch."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from .common import PRESET_HELP, friendly_errors, train_app


@train_app.command("waypoints")
@friendly_errors
def train_waypoints(
    preset: str = typer.Option("cpu", help=PRESET_HELP),
    run_dir: Path | None = typer.Option(
        None,
        help="Folder for rendered data and training state (default runs/train_waypoints_PRESET); a rerun resumes.",
    ),
    weights: Path | None = typer.Option(
        None, help="Checkpoint to write (default RUN_DIR/waypoints_PRESET.safetensors)."
    ),
    workers: int = typer.Option(2, help="Worker processes for rendering."),
):
    """Train the waypoint predictor (panorama -> 120 x 12 heatmap) and write its checkpoint."""
    from ..commands.command_line import recorded_command
    from ..commands.train import run_train_waypoints
    from ..training.run_options import HouseJobs, RunOptions

    options = RunOptions(run_dir, weights, HouseJobs(workers), recorded_command(sys.argv))
    run_train_waypoints(preset, options)


@train_app.command("distance")
@friendly_errors
def train_distance(
    preset: str = typer.Option("cpu", help=PRESET_HELP),
    data: Path | None = typer.Option(
        None,
        help="Benchmark folder (from `dreamwalker episodes`); default: generate the preset's into RUN_DIR/benchmark.",
    ),
    run_dir: Path | None = typer.Option(
        None,
        help="Folder for grown graphs and training state (default runs/train_distance_PRESET); a rerun resumes.",
    ),
    weights: Path | None = typer.Option(
        None, help="Checkpoint to write (default RUN_DIR/distance_PRESET.safetensors)."
    ),
    waypoints: Path | None = typer.Option(
        None, help="Waypoint predictor checkpoint (default: the shipped one of the preset)."
    ),
    workers: int = typer.Option(
        2, help="Worker processes for growing graphs (with --backend ray: Ray workers)."
    ),
    backend: str = typer.Option(
        "local",
        help="Where graphs are grown and episodes walked: local (processes here) or ray (Ray "
        "workers).",
    ),
    address: str | None = typer.Option(
        None, help="Ray cluster address, e.g. HEAD:6379 (default: a local Ray instance)."
    ),
    learning_rate: float | None = typer.Option(
        None, help="Override the preset's AdamW learning rate (e.g. the paper's 2.5e-5)."
    ),
    epochs: int | None = typer.Option(None, help="Override the preset's number of epochs."),
    init: Path | None = typer.Option(
        None, help="Go on training this F_d checkpoint (the second phase) instead of a new one."
    ),
    imagined_fraction: float | None = typer.Option(
        None, help="Share of visits observed through the scene synthesizer (second phase)."
    ),
    synthesizer: Path | None = typer.Option(
        None, help="Scene synthesizer for imagined visits (default: the shipped one)."
    ),
    set_fields: list[str] = typer.Option(
        [],
        "--set",
        help="Override a config field, e.g. distance.model.output=regression or "
        "distance.dagger.rounds=0.",
    ),
):
    """Train the distance function F_d (instruction + environment graph -> metres to the goal)."""
    from ..commands.command_line import recorded_command
    from ..commands.train_distance import distance_flags, run_train_distance
    from ..training.distance_pipeline import DistanceInputs
    from ..training.run_options import HouseJobs, RunOptions

    jobs = HouseJobs(workers, backend, address)
    options = RunOptions(run_dir, weights, jobs, recorded_command(sys.argv))
    inputs = DistanceInputs(data, waypoints, init, synthesizer)
    flags = distance_flags(learning_rate, epochs, imagined_fraction)
    run_train_distance(preset, options, inputs, [*set_fields, *flags])


@train_app.command("synthesizer")
@friendly_errors
def train_synthesizer(
    preset: str = typer.Option("cpu", help=PRESET_HELP),
    run_dir: Path | None = typer.Option(
        None,
        help="Folder for rendered data and training state (default runs/train_synthesizer_PRESET); a rerun resumes.",
    ),
    weights: Path | None = typer.Option(
        None, help="Checkpoint to write (default RUN_DIR/synthesizer_PRESET.safetensors)."
    ),
    workers: int = typer.Option(2, help="Worker processes for rendering."),
    epochs: int | None = typer.Option(None, help="Override the preset's number of epochs."),
    threads: int | None = typer.Option(
        None, help="Torch threads for training (default: torch's own choice)."
    ),
    set_fields: list[str] = typer.Option(
        [],
        "--set",
        help="Override a config field, e.g. a half-width variant: "
        "synthesizer.model.image_channels=8,16,32,48 (with its own --run-dir).",
    ),
):
    """Train the scene synthesizer (panorama at one pose -> imagined panorama at a neighbour)."""
    from ..commands.command_line import recorded_command
    from ..commands.train_synthesizer import run_train_synthesizer
    from ..training.run_options import HouseJobs, RunOptions

    command = recorded_command(sys.argv)
    options = RunOptions(run_dir, weights, HouseJobs(workers), command, threads)
    flags = [] if epochs is None else [f"synthesizer.optim.epochs={epochs}"]
    run_train_synthesizer(preset, options, [*set_fields, *flags])


@train_app.command("segmenter")
@friendly_errors
def train_segmenter(
    preset: str = typer.Option("cpu", help=PRESET_HELP),
    run_dir: Path | None = typer.Option(
        None,
        help="Folder for rendered data and training state (default runs/train_segmenter_PRESET); a rerun resumes.",
    ),
    weights: Path | None = typer.Option(
        None, help="Checkpoint to write (default RUN_DIR/segmenter_PRESET.safetensors)."
    ),
    workers: int = typer.Option(2, help="Worker processes for rendering."),
    threads: int | None = typer.Option(
        None, help="Torch threads for training (default: torch's own choice)."
    ),
):
    """Train the semantic segmenter (RGB-D view -> per-pixel class) and write its checkpoint."""
    from ..commands.command_line import recorded_command
    from ..commands.train_segmenter import run_train_segmenter
    from ..training.run_options import HouseJobs, RunOptions

    command = recorded_command(sys.argv)
    options = RunOptions(run_dir, weights, HouseJobs(workers), command, threads)
    run_train_segmenter(preset, options)
