"""``dreamwalker train ...``: every learned part from scratch."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from .common import (
    Address,
    Epochs,
    Preset,
    RenderWorkers,
    Threads,
    WaypointsCheckpoint,
    backend_option,
    friendly_errors,
    run_dir_option,
    set_option,
    train_app,
    weights_option,
)

if TYPE_CHECKING:
    from ..execution import ExecutionConfig
    from ..training.run_options import RunOptions


def _run_options(
    run_dir: Path | None, weights: Path | None, jobs: ExecutionConfig, threads: int | None = None
) -> RunOptions:
    """The ``RunOptions`` of a training command: its folders, ``jobs`` (``ExecutionConfig``), the
    command line as typed and the torch threads."""
    from ..commands.command_line import recorded_command
    from ..training.run_options import RunOptions

    return RunOptions(run_dir, weights, jobs, recorded_command(sys.argv), threads)


@train_app.command("waypoints")
@friendly_errors
def train_waypoints(
    preset: Preset = "cpu",
    run_dir: Path | None = run_dir_option("waypoints"),
    weights: Path | None = weights_option("waypoints"),
    workers: RenderWorkers = 2,
):
    """Train the waypoint predictor (panorama -> 120 x 12 heatmap) and write its checkpoint."""
    from ..commands.train import run_train_waypoints
    from ..execution import ExecutionConfig

    run_train_waypoints(preset, _run_options(run_dir, weights, ExecutionConfig(workers)))


@train_app.command("distance")
@friendly_errors
def train_distance(
    preset: Preset = "cpu",
    data: Path | None = typer.Option(
        None,
        help="Benchmark folder (from `dreamwalker episodes`); default: generate the preset's into RUN_DIR/benchmark.",
    ),
    run_dir: Path | None = run_dir_option("distance", kept="grown graphs"),
    weights: Path | None = weights_option("distance"),
    waypoints: WaypointsCheckpoint = None,
    workers: int = typer.Option(
        2, help="Worker processes for growing graphs (with --backend ray: Ray workers)."
    ),
    backend: str = backend_option("graphs are grown and episodes walked"),
    address: Address = None,
    learning_rate: float | None = typer.Option(
        None, help="Override the preset's AdamW learning rate (e.g. the paper's 2.5e-5)."
    ),
    epochs: Epochs = None,
    init: Path | None = typer.Option(
        None, help="Go on training this F_d checkpoint (the second phase) instead of a new one."
    ),
    imagined_fraction: float | None = typer.Option(
        None, help="Share of visits observed through the scene synthesizer (second phase)."
    ),
    synthesizer: Path | None = typer.Option(
        None, help="Scene synthesizer for imagined visits (default: the shipped one)."
    ),
    set_fields: list[str] = set_option(
        "Override a config field, e.g. distance.model.output=regression or "
        "distance.dagger.rounds=0."
    ),
):
    """Train the distance function F_d (instruction + environment graph -> metres to the goal)."""
    from ..commands.train_distance import distance_flags, run_train_distance
    from ..execution import ExecutionConfig
    from ..training.distance_pipeline import DistanceInputs

    options = _run_options(run_dir, weights, ExecutionConfig(workers, backend, address))
    inputs = DistanceInputs(data, waypoints, init, synthesizer)
    flags = distance_flags(learning_rate, epochs, imagined_fraction)
    run_train_distance(preset, options, inputs, [*set_fields, *flags])


@train_app.command("synthesizer")
@friendly_errors
def train_synthesizer(
    preset: Preset = "cpu",
    run_dir: Path | None = run_dir_option("synthesizer"),
    weights: Path | None = weights_option("synthesizer"),
    workers: RenderWorkers = 2,
    epochs: Epochs = None,
    threads: Threads = None,
    set_fields: list[str] = set_option(
        "Override a config field, e.g. a half-width variant: "
        "synthesizer.model.image_channels=8,16,32,48 (with its own --run-dir)."
    ),
):
    """Train the scene synthesizer (panorama at one pose -> imagined panorama at a neighbour)."""
    from ..commands.train_synthesizer import run_train_synthesizer
    from ..execution import ExecutionConfig

    options = _run_options(run_dir, weights, ExecutionConfig(workers), threads)
    flags = [] if epochs is None else [f"synthesizer.optim.epochs={epochs}"]
    run_train_synthesizer(preset, options, [*set_fields, *flags])


@train_app.command("segmenter")
@friendly_errors
def train_segmenter(
    preset: Preset = "cpu",
    run_dir: Path | None = run_dir_option("segmenter"),
    weights: Path | None = weights_option("segmenter"),
    workers: RenderWorkers = 2,
    threads: Threads = None,
):
    """Train the semantic segmenter (RGB-D view -> per-pixel class) and write its checkpoint."""
    from ..commands.train_segmenter import run_train_segmenter
    from ..execution import ExecutionConfig

    options = _run_options(run_dir, weights, ExecutionConfig(workers), threads)
    run_train_segmenter(preset, options)
