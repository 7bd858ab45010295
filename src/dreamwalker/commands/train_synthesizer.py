"""``dreamwalker train synthesizer``: render the training houses' panoramas, train the scene
synthesizer on pairs and chains of neighbouring viewpoints, score it against the bare
reprojection on val_unseen houses and write the checkpoint with its card.

The run folder keeps the rendered houses (``data/``), the training state (``state.pt``) and the
per-epoch history, so a rerun with the same folder resumes; ``metrics.json`` is written at the
end. The checkpoint goes to ``--weights`` (default ``RUN/synthesizer_PRESET.safetensors``).
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import asdict, replace
from pathlib import Path

from rich.console import Console
from rich.table import Table

from ..config import apply_overrides
from ..config import preset as get_preset
from ..data.digest import preset_benchmark_digest
from ..data.generate import GENERATOR_VERSION, house_seeds
from ..paths import atomic_write_bytes, ensure_output_dir
from ..training.synthesizer import (
    VARIANTS,
    fidelity_by_step,
    held_out_pairs,
    train_synthesizer,
    write_synthesizer_checkpoint,
)
from ..training.synthesizer_data import build_panoramas
from .progress import progress_bar, training_bar
from .train import check_data_folder


def synthesizer_table(scores: dict) -> Table:
    """Held-out one-step fidelity per variant."""
    table = Table(title="val_unseen pairs, one step")
    for name in ("variant", "PSNR (dB)", "SSIM", "depth error (m)", "semantic mIoU"):
        table.add_column(name)
    for variant in VARIANTS:
        s = scores[variant]
        table.add_row(
            variant,
            f"{s['psnr_db']:.2f}",
            f"{s['ssim']:.3f}",
            f"{s['depth_error_m']:.3f}",
            f"{s['miou']:.3f}",
        )
    return table


def run_train_synthesizer(
    *,
    preset: str,
    run_dir: Path | None,
    weights: Path | None,
    workers: int,
    command: str,
    epochs: int | None = None,
    assignments: Sequence[str] = (),
) -> dict:
    """Train the preset's scene synthesizer (its config with every ``"field=value"`` of
    ``assignments`` applied, e.g. ``synthesizer.model.image_channels=8,16,32,48``); returns
    the held-out one-step scores."""
    console = Console()
    config = apply_overrides(get_preset(preset), assignments)
    training = config.synthesizer
    if epochs is not None:
        training = replace(training, optim=replace(training.optim, epochs=epochs))
    if training.model.camera_height_m != config.world.render.camera_height_m:
        raise ValueError(
            f"preset {preset}: synthesizer.model.camera_height_m "
            f"{training.model.camera_height_m} differs from the renderer's "
            f"{config.world.render.camera_height_m}"
        )
    run_dir = ensure_output_dir(run_dir or Path("runs") / f"train_synthesizer_{preset}")
    weights = weights or run_dir / f"synthesizer_{preset}.safetensors"
    seeds = house_seeds(config.benchmark)
    train_houses = seeds["train"][: training.max_train_houses]
    eval_houses = seeds["val_unseen"][: training.max_eval_houses]
    height = training.model.height_px
    identity = {
        "world": asdict(config.world),
        "data": asdict(training.data),
        "height": height,
        "generator_version": GENERATOR_VERSION,
    }
    started = time.perf_counter()

    check_data_folder(run_dir / "data", identity)
    with progress_bar("render train houses", len(train_houses)) as advance:
        train_store = build_panoramas(
            train_houses, config.world, training.data, height, run_dir / "data" / "train",
            workers, on_house=advance,
        )  # fmt: skip
    with progress_bar("render val_unseen houses", len(eval_houses)) as advance:
        eval_store = build_panoramas(
            eval_houses, config.world, replace(training.data, headings_per_node=1), height,
            run_dir / "data" / "val_unseen", workers, on_house=advance,
        )  # fmt: skip
    console.print(
        f"{len(train_store)} training panoramas ({len(train_store.edges)} edges) from "
        f"{len(train_houses)} houses, {len(eval_store)} val_unseen panoramas from "
        f"{len(eval_houses)} houses ({time.perf_counter() - started:.0f} s)"
    )
    directed = 2 * len(train_store.edges)
    steps = -(-directed // training.optim.batch_size)
    with training_bar("train synthesizer", steps, training.optim.epochs, "{:.3f}") as on_step:
        model, history = train_synthesizer(
            training, train_store, eval_store, run_dir=run_dir, on_step=on_step
        )
    pairs = held_out_pairs(eval_store, training.eval_pairs, training.data.data_seed + 1)
    scores = {v: s[0].to_dict() for v, s in fidelity_by_step(model, eval_store, pairs).items()}
    data = {
        "benchmark_seed": config.benchmark.seed,
        "benchmark_digest": preset_benchmark_digest(config.preset, config.benchmark.seed),
        "train_house_seeds": train_houses,
        "val_unseen_house_seeds": eval_houses,
        "train_panoramas": len(train_store),
        "train_edges": len(train_store.edges),
        "val_unseen_panoramas": len(eval_store),
        "data_seed": training.data.data_seed,
    }
    metrics = {"val_unseen_one_step": scores}
    write_synthesizer_checkpoint(weights, model, training, metrics, history, data, command)
    seconds = time.perf_counter() - started
    atomic_write_bytes(
        run_dir / "metrics.json",
        json.dumps({"val_unseen_one_step": scores, "seconds": seconds}, indent=2).encode(),
    )
    console.print(synthesizer_table(scores))
    console.print(f"wrote {weights} in {seconds / 60:.1f} min")
    return scores
