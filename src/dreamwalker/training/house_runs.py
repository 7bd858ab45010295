"""The whole runs of ``dreamwalker train waypoints``, ``train segmenter`` and ``train
synthesizer``: render the benchmark's train and val_unseen houses (cached in
``RUN_DIR/data``), train, score on val_unseen, write the checkpoint with its card and
``RUN_DIR/metrics.json``. A rerun in the same folder resumes (``training.loop``).

Each takes the resolved ``Config`` (the preset with any overrides: the single source of what
is computed) and ``RunOptions`` (where it writes and how it runs, which does not change the
weights); progress goes to a ``RunProgress``.
"""

from __future__ import annotations

import time
from contextlib import nullcontext
from dataclasses import replace
from typing import Any

from torch import nn

from ..config import Config
from ..machine import machine_description
from ..parallel import torch_threads
from .checkpoint import save_trained
from .run_options import QuietProgress, RunOptions, RunPaths, RunProgress
from .runs import (
    TrainedRun,
    finish_run,
    house_card,
    house_split,
    render_splits,
    run_paths,
    world_and_data,
)
from .segmenter import KIND as SEGMENTER_KIND
from .segmenter import evaluate_segmenter, fit_baseline, train_segmenter
from .segmenter_data import build_views
from .synthesizer import KIND as SYNTHESIZER_KIND
from .synthesizer import fidelity_by_step, held_out_pairs, train_synthesizer
from .synthesizer_data import build_panoramas
from .waypoint_data import build_samples
from .waypoints import KIND as WAYPOINTS_KIND
from .waypoints import evaluate_predictor, navigators_for, train_waypoint_predictor


def _finish(
    paths: RunPaths,
    options: RunOptions,
    kind: str,
    model: nn.Module,
    history: list[dict[str, float]],
    training: Any,
    data: dict[str, Any],
    metrics: dict[str, Any],
    started: float,
) -> TrainedRun:
    """Write ``model`` as the checkpoint of ``kind`` with its card (``save_trained``: the
    ``training`` config, ``data``, ``metrics``, ``history``, the command) and
    ``RUN_DIR/metrics.json``; ``started`` is the run's ``time.perf_counter`` start."""
    save_trained(paths.weights, model, kind, training, data, metrics, history, options.command)
    return finish_run(paths.run_dir, paths.weights, metrics, started)


def train_waypoints_run(
    config: Config, options: RunOptions, progress: RunProgress = QuietProgress()
) -> TrainedRun:
    """Train ``config.waypoints``'s predictor; ``metrics["val_unseen"]`` scores it (and the
    depth baseline) against the true neighbours (``WaypointEvaluation``)."""
    training, world = config.waypoints, config.world
    paths = run_paths("waypoints", config.preset, options)
    houses = house_split(config, training.max_train_houses, training.max_eval_houses)
    started = time.perf_counter()

    def render(split, seeds, cache, on_house):
        one = {"headings_per_node": 1, "off_graph_per_node": 0} if split == "val_unseen" else {}
        workers = options.jobs.workers
        return build_samples(seeds, world, training.data, cache, workers, **one, on_house=on_house)

    identity = world_and_data(config, training.data)
    train, held_out = render_splits(render, houses, identity, paths.run_dir, progress)
    progress.note(
        f"{len(train)} training panoramas from {len(houses.train)} houses, {len(held_out)} "
        f"val_unseen panoramas from {len(houses.val_unseen)} houses "
        f"({time.perf_counter() - started:.0f} s)"
    )
    steps = -(-len(train) // training.optim.batch_size)
    with progress.steps("train waypoints", steps, training.optim.epochs, "{:.4f}") as on_step:
        navigators = navigators_for(held_out, world)
        model, history = train_waypoint_predictor(
            training, train, held_out, world,
            run_dir=paths.run_dir, on_step=on_step, navigators=navigators,
        )  # fmt: skip
    evaluation = evaluate_predictor(model, held_out, world, training.baseline, navigators)
    data = house_card(config, houses, training.data.data_seed) | {
        "train_panoramas": len(train),
        "val_unseen_panoramas": len(held_out),
    }
    metrics = {"val_unseen": evaluation.to_dict()}
    return _finish(paths, options, WAYPOINTS_KIND, model, history, training, data, metrics, started)


def train_segmenter_run(
    config: Config, options: RunOptions, progress: RunProgress = QuietProgress()
) -> TrainedRun:
    """Train ``config.segmenter``'s segmenter (training and scoring with ``options.threads``
    torch threads when given); ``metrics["val_unseen"]`` scores it and the row-and-depth
    baseline (``SegmenterEvaluation``)."""
    training, world = config.segmenter, config.world
    paths = run_paths("segmenter", config.preset, options)
    houses = house_split(config, training.max_train_houses, training.max_eval_houses)
    started = time.perf_counter()

    def render(split, seeds, cache, on_house):
        data = training.data
        if split == "val_unseen":
            data = replace(data, headings_per_node=1)
        return build_views(seeds, world, data, cache, options.jobs.workers, on_house=on_house)

    identity = world_and_data(config, training.data)
    train, held_out = render_splits(render, houses, identity, paths.run_dir, progress)
    rendered = time.perf_counter() - started
    progress.note(
        f"{len(train)} training views from {len(houses.train)} houses, {len(held_out)} "
        f"val_unseen views from {len(houses.val_unseen)} houses ({rendered:.0f} s)"
    )
    steps = -(-len(train) // training.optim.batch_size)
    threads = options.threads
    with torch_threads(threads) if threads else nullcontext():
        with progress.steps("train segmenter", steps, training.optim.epochs, "{:.3f}") as on_step:
            model, history = train_segmenter(
                training, train, held_out, run_dir=paths.run_dir, on_step=on_step
            )
        evaluation = evaluate_segmenter(model, held_out, fit_baseline(train, training))
    data = house_card(config, houses, training.data.data_seed) | {
        "train_views": len(train),
        "val_unseen_views": len(held_out),
        "seconds": round(time.perf_counter() - started, 1),
        "render_seconds": round(rendered, 1),
        "torch_threads": threads,
        "machine": machine_description(),
    }
    metrics = {"val_unseen": evaluation.to_dict()}
    return _finish(paths, options, SEGMENTER_KIND, model, history, training, data, metrics, started)


def train_synthesizer_run(
    config: Config, options: RunOptions, progress: RunProgress = QuietProgress()
) -> TrainedRun:
    """Train ``config.synthesizer``'s scene synthesizer (the whole run with
    ``options.threads`` torch threads when given); ``metrics["val_unseen_one_step"]`` holds the
    held-out one-step scores of each variant (``synthesizer.VARIANTS``)."""
    training, world = config.synthesizer, config.world
    if training.model.camera_height_m != world.render.camera_height_m:
        raise ValueError(
            f"preset {config.preset}: synthesizer.model.camera_height_m "
            f"{training.model.camera_height_m} differs from the renderer's "
            f"{world.render.camera_height_m}"
        )
    threads = options.threads
    with torch_threads(threads) if threads is not None else nullcontext():
        return _synthesizer_run(config, options, progress)


def _synthesizer_run(config: Config, options: RunOptions, progress: RunProgress) -> TrainedRun:
    training, world = config.synthesizer, config.world
    paths = run_paths("synthesizer", config.preset, options)
    houses = house_split(config, training.max_train_houses, training.max_eval_houses)
    height = training.model.height_px
    started = time.perf_counter()

    def render(split, seeds, cache, on_house):
        data = training.data
        if split == "val_unseen":
            data = replace(data, headings_per_node=1)
        workers = options.jobs.workers
        return build_panoramas(seeds, world, data, height, cache, workers, on_house=on_house)

    identity = world_and_data(config, training.data, height=height)
    train, held_out = render_splits(render, houses, identity, paths.run_dir, progress)
    progress.note(
        f"{len(train)} training panoramas ({len(train.edges)} edges) from "
        f"{len(houses.train)} houses, {len(held_out)} val_unseen panoramas from "
        f"{len(houses.val_unseen)} houses ({time.perf_counter() - started:.0f} s)"
    )
    steps = -(-2 * len(train.edges) // training.optim.batch_size)  # every directed edge
    with progress.steps("train synthesizer", steps, training.optim.epochs, "{:.3f}") as on_step:
        model, history = train_synthesizer(
            training, train, held_out, run_dir=paths.run_dir, on_step=on_step
        )
    pairs = held_out_pairs(held_out, training.eval_pairs, training.data.data_seed + 1)
    scores = {v: s[0].to_dict() for v, s in fidelity_by_step(model, held_out, pairs).items()}
    data = house_card(config, houses, training.data.data_seed) | {
        "train_panoramas": len(train),
        "train_edges": len(train.edges),
        "val_unseen_panoramas": len(held_out),
    }
    metrics = {"val_unseen_one_step": scores}
    return _finish(
        paths, options, SYNTHESIZER_KIND, model, history, training, data, metrics, started
    )


__all__ = ["train_segmenter_run", "train_synthesizer_run", "train_waypoints_run"]
