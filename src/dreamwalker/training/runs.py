"""What every ``dreamwalker train ...`` run shares: its folder and checkpoint path, the stamp
that keeps cached data of one config from mixing with another's, the benchmark's houses it
renders, the card fields naming them, and the ``metrics.json`` it ends with.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, TypeVar

from ..config import Config
from ..data.digest import preset_benchmark_digest
from ..data.generate import GENERATOR_VERSION, house_seeds
from ..errors import OutputFolderError
from ..paths import atomic_write_bytes, ensure_output_dir
from .run_options import RunOptions, RunPaths, RunProgress

Rendered = TypeVar("Rendered")


@dataclass(frozen=True)
class TrainedRun:
    """What a finished run wrote: the checkpoint, the metrics of ``metrics.json`` (without its
    ``seconds``) and the run's wall time in seconds."""

    weights: Path
    metrics: dict[str, Any]
    seconds: float


@dataclass(frozen=True)
class HouseSplit:
    """The generated houses (seeds) a run trains and scores on."""

    train: list[int]
    val_unseen: list[int]


def run_paths(part: str, preset: str, options: RunOptions) -> RunPaths:
    """The run folder (created; default ``runs/train_PART_PRESET``) and the checkpoint file
    (default ``RUN_DIR/PART_PRESET.safetensors``) of ``options``."""
    run_dir = ensure_output_dir(options.run_dir or Path("runs") / f"train_{part}_{preset}")
    return RunPaths(run_dir, options.weights or run_dir / f"{part}_{preset}.safetensors")


def check_data_folder(folder: Path, identity: dict) -> None:
    """Refuse to mix cached houses rendered under another config: the first call stamps
    ``folder/config.json`` with ``identity``, a later one with another identity raises
    ``OutputFolderError``."""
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


def house_split(config: Config, max_train: int | None, max_eval: int | None) -> HouseSplit:
    """The first ``max_train`` train and ``max_eval`` val_unseen houses of ``config``'s
    benchmark (``None``: all)."""
    seeds = house_seeds(config.benchmark)
    return HouseSplit(seeds["train"][:max_train], seeds["val_unseen"][:max_eval])


def render_splits(
    render: Callable[[str, list[int], Path, Callable[[int, int], None]], Rendered],
    houses: HouseSplit,
    identity: dict[str, Any],
    run_dir: Path,
    progress: RunProgress,
) -> tuple[Rendered, Rendered]:
    """The train and the val_unseen data, each ``render(split, seeds, cache_dir, on_house)``
    with its cache in ``RUN_DIR/data/SPLIT``; the data folder is stamped with ``identity`` plus
    the generator's version (``check_data_folder``) first."""
    check_data_folder(run_dir / "data", {**identity, "generator_version": GENERATOR_VERSION})
    rendered = []
    for split, seeds in (("train", houses.train), ("val_unseen", houses.val_unseen)):
        with progress.houses(f"render {split} houses", len(seeds)) as advance:
            rendered.append(render(split, seeds, run_dir / "data" / split, advance))
    return rendered[0], rendered[1]


def house_card(config: Config, houses: HouseSplit, data_seed: int) -> dict[str, Any]:
    """The card's ``data`` fields that name the benchmark and the houses of a run."""
    return {
        "benchmark_seed": config.benchmark.seed,
        "benchmark_digest": preset_benchmark_digest(config.preset, config.benchmark.seed),
        "train_house_seeds": houses.train,
        "val_unseen_house_seeds": houses.val_unseen,
        "data_seed": data_seed,
    }


def world_and_data(config: Config, data: Any, **extra: Any) -> dict[str, Any]:
    """A data folder's identity: the world config, the data config (``asdict``) and ``extra``."""
    return {"world": asdict(config.world), "data": asdict(data), **extra}


def finish_run(run_dir: Path, weights: Path, metrics: dict[str, Any], started: float) -> TrainedRun:
    """Write ``RUN_DIR/metrics.json`` (``metrics`` and the seconds since ``started``, a
    ``time.perf_counter`` reading) and return the finished run."""
    seconds = time.perf_counter() - started
    text = json.dumps({**metrics, "seconds": seconds}, indent=2)
    atomic_write_bytes(run_dir / "metrics.json", text.encode())
    return TrainedRun(weights, metrics, seconds)


__all__ = [
    "HouseSplit",
    "TrainedRun",
    "check_data_folder",
    "finish_run",
    "house_card",
    "house_split",
    "render_splits",
    "run_paths",
    "world_and_data",
]
