"""The whole run of ``dreamwalker train distance``: grow the training graphs, train ``F_d``,
run the DAgger rounds (``training.dagger``), score it on val_unseen and write the checkpoint
with its card.

The run folder keeps the grown graphs (``graphs/``, one file per house), the DAgger walks
(``rollouts/``), the training state and the per-epoch history, so a rerun resumes;
``metrics.json`` is written at the end.

The second phase (supplement): with ``DistanceInputs.init``, training goes on from that
checkpoint, and ``config.distance.data.imagined_fraction`` of the visits in the training graphs
are observed through the scene synthesizer. The val_unseen graphs are then grown both ways
(real, and imagined at the same fraction) and ``F_d`` is scored on both, before and after
(``phase_two`` in ``metrics.json`` and on the card).
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from ..checkpoint_io import portable_name
from ..checkpoint_kinds import KINDS, load
from ..config import Config
from ..config import preset as get_preset
from ..data.digest import recorded_digest
from ..data.generate import house_jobs, write_benchmark
from ..data.io import read_episodes
from ..data.layout import episodes_file
from ..data.schema import Episode
from ..errors import EpisodeFormatError
from ..execution import ExecutionConfig
from ..parallel import torch_threads
from ..paths import ensure_output_dir
from ..planning.distance_model import DistanceFunction
from .dagger import DistanceRunSetting, ReferenceGraphs, dagger_rounds, loss_format
from .distance import (
    evaluate_distance_function,
    label_mean,
    train_distance_function,
    write_distance_checkpoint,
)
from .distance_data import build_distance_samples
from .distance_samples import DistanceSamples
from .run_options import Checkpoints, QuietProgress, RunOptions, RunProgress
from .runs import TrainedRun, check_data_folder, finish_run, run_paths


@dataclass(frozen=True)
class DistanceInputs:
    """The files a distance run reads besides its config; ``None`` as each field says."""

    data: Path | None = None
    """The benchmark folder (``None``: the preset's, generated into ``RUN_DIR/benchmark``)."""
    waypoints: Path | None = None
    """The waypoint predictor (``None``: the shipped one)."""
    init: Path | None = None
    """An ``F_d`` checkpoint to go on training (the second phase; ``None``: a new ``F_d``)."""
    synthesizer: Path | None = None
    """The scene synthesizer of imagined visits (``None``: the shipped one)."""


def file_sha256(path: Path) -> str:
    """The hex SHA-256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def ensure_benchmark(
    data: Path | None, run_dir: Path, preset: str, where: ExecutionConfig, progress: RunProgress
) -> Path:
    """The benchmark folder to train on: ``data``, or the preset's benchmark generated into
    ``run_dir/benchmark`` once (deterministic, so it equals ``dreamwalker episodes``)."""
    if data is not None:
        return Path(data)
    folder = run_dir / "benchmark"
    if (folder / "benchmark.json").is_file():
        return folder
    config = get_preset(preset)
    with progress.houses("generate benchmark houses", len(house_jobs(config.benchmark))) as adv:
        write_benchmark(
            ensure_output_dir(folder), config.benchmark, config.world,
            workers=where.workers, on_house=adv, backend=where.backend, address=where.address,
        )  # fmt: skip
    return folder


def training_split(folder: Path, split: str, max_paths: int | None) -> list[Episode]:
    """The episodes of ``split`` in the benchmark ``folder``, of its first ``max_paths`` paths
    (sorted ids; ``None``: all)."""
    path = episodes_file(folder, split)
    if not path.is_file():
        raise FileNotFoundError(f"no episodes for split {split!r}: {path} does not exist")
    episodes = list(read_episodes(path).episodes)
    if max_paths is not None:
        keep = set(sorted({e.trajectory_id for e in episodes})[:max_paths])
        episodes = [e for e in episodes if e.trajectory_id in keep]
    return episodes


def train_distance_run(
    config: Config,
    inputs: DistanceInputs,
    options: RunOptions,
    progress: RunProgress = QuietProgress(),
) -> TrainedRun:
    """Train ``config.distance``'s ``F_d`` on the benchmark ``inputs.data`` (see the module
    docstring; ``config`` should be that benchmark's, ``evaluation.session.benchmark_config``).
    ``metrics`` holds ``val_unseen`` (``DistanceEvaluation``), ``phase_two`` and
    ``dagger_rounds``."""
    started = time.perf_counter()
    training = config.distance
    training.check_node_features()
    training.check_negatives()
    paths = run_paths("distance", config.preset, options)
    folder = ensure_benchmark(inputs.data, paths.run_dir, config.preset, options.jobs, progress)
    fraction = training.data.imagined_fraction
    if not 0.0 <= fraction <= 1.0:
        raise ValueError(f"--imagined-fraction must be in [0, 1], got {fraction}")
    initial = _initial_model(inputs.init, config)
    setting = DistanceRunSetting(
        config, paths.run_dir, _checkpoints(config, inputs), options.jobs, options.command
    )
    train_file = folder / "train" / "train.json.gz"
    vocab = read_episodes(train_file).vocab
    if vocab is None:
        raise EpisodeFormatError(f"{train_file}: field 'instruction_vocab' is missing")
    splits = {
        "train": training_split(folder, "train", training.max_train_paths),
        "val_unseen": training_split(folder, "val_unseen", training.max_eval_paths),
    }
    identity = _graph_identity(setting, folder)
    check_data_folder(paths.run_dir / "graphs", identity)
    samples = _grow_graphs(setting, splits, phase_two=initial is not None, progress=progress)
    reference = ReferenceGraphs(samples["train"], samples["val_unseen"])
    progress.note(
        f"{len(reference.train)} training graphs from {len(reference.train.path_ids)} paths, "
        f"{len(reference.val_unseen)} val_unseen graphs from "
        f"{len(reference.val_unseen.path_ids)} paths ({time.perf_counter() - started:.0f} s)"
    )
    train_mean = label_mean(reference.train)
    scored = {"imagined": reference.val_unseen, "real": samples.get("val_unseen_real")}
    phase_two: dict[str, Any] = {}
    with torch_threads(1):
        if "val_unseen_real" in samples:
            phase_two["before"] = _scores(initial, scored, train_mean)
        steps = -(-len(reference.train) // training.optim.batch_size)
        bar = progress.steps("train distance", steps, training.optim.epochs, loss_format(training))
        with bar as on_step:
            model, history = train_distance_function(
                training, vocab, reference.train, reference.val_unseen,
                run_dir=paths.run_dir, on_step=on_step, init=initial,
            )  # fmt: skip
            rounds: list[dict[str, Any]] = []
            if training.dagger.rounds > 0:
                model, rounds = dagger_rounds(model, setting, vocab, splits, reference, progress)
            evaluation = evaluate_distance_function(model, reference.val_unseen, train_mean)
            if phase_two:
                phase_two["after"] = _scores(model, scored, train_mean)
                phase_two["init"] = portable_name(inputs.init)
    card = _data_card(setting, folder, identity, reference, inputs.init) | (
        {"phase_two": phase_two} if phase_two else {}
    ) | ({"dagger_rounds": rounds} if rounds else {})  # fmt: skip
    write_distance_checkpoint(
        paths.weights, model, training, evaluation, history, card, options.command
    )
    metrics = {"val_unseen": evaluation.to_dict(), "phase_two": phase_two, "dagger_rounds": rounds}
    return finish_run(paths.run_dir, paths.weights, metrics, started)


def _initial_model(init: Path | None, config: Config) -> DistanceFunction | None:
    """The ``F_d`` to go on from (``None``: a new one); its model config must be the run's."""
    if init is None:
        return None
    initial = load("distance", init, config.preset, fresh=True)  # trained in place
    if asdict(initial.config) != asdict(config.distance.model):
        raise ValueError(f"{init}: its model config differs from preset {config.preset}'s")
    return initial


def _checkpoints(config: Config, inputs: DistanceInputs) -> Checkpoints:
    """The waypoint predictor and (for imagined visits) the synthesizer, resolved and loaded
    once here, so that a bad checkpoint fails in one line before any work."""
    synthesizer = None
    if config.distance.data.imagined_fraction > 0:
        synthesizer = inputs.synthesizer or KINDS["synthesizer"].shipped_path(config.preset)
        synthesizer = Path(synthesizer)
        load("synthesizer", synthesizer, config.preset)
    waypoints = Path(inputs.waypoints or KINDS["waypoints"].shipped_path(config.preset))
    load("waypoints", waypoints, config.preset)
    return Checkpoints(config.preset, waypoints=waypoints, synthesizer=synthesizer)


def _graph_identity(setting: DistanceRunSetting, folder: Path) -> dict[str, Any]:
    """What the cached graphs of ``RUN_DIR/graphs`` depend on (``check_data_folder``)."""
    config, checkpoints = setting.config, setting.checkpoints
    identity = {
        "world": asdict(config.world),
        "data": asdict(config.distance.data),
        "train_episodes_sha256": file_sha256(folder / "train" / "train.json.gz"),
        "waypoints_sha256": file_sha256(checkpoints.waypoints),
    }
    if checkpoints.synthesizer is not None:
        identity["synthesizer_sha256"] = file_sha256(checkpoints.synthesizer)
    if config.distance.data.semantics == "predicted":
        from ..checkpoint_kinds import KINDS

        identity["segmenter_sha256"] = file_sha256(KINDS["segmenter"].shipped_path(config.preset))
    return identity


def _grow_graphs(
    setting: DistanceRunSetting,
    splits: dict[str, list[Episode]],
    *,
    phase_two: bool,
    progress: RunProgress,
) -> dict[str, DistanceSamples]:
    """The reference graphs of ``train`` and ``val_unseen`` (cached in ``RUN_DIR/graphs``);
    in the second phase with imagined visits also ``val_unseen_real``, grown without."""
    grow = setting.config.distance.data
    grown = [(split, grow, episodes) for split, episodes in splits.items()]
    if phase_two and grow.imagined_fraction > 0:
        real = replace(grow, imagined_fraction=0.0)
        grown.append(("val_unseen_real", real, splits["val_unseen"]))
    samples = {}
    for name, data, episodes in grown:
        scenes = len({e.scene_id for e in episodes})
        with progress.houses(f"grow {name} graphs (houses)", scenes) as advance:
            samples[name] = build_distance_samples(
                episodes, setting.config.world, data, setting.checkpoints,
                cache_dir=setting.run_dir / "graphs" / name, where=setting.where,
                on_house=advance,
            )  # fmt: skip
    return samples


def _scores(
    model: DistanceFunction, scored: dict[str, DistanceSamples | None], train_mean: float
) -> dict[str, dict[str, Any]]:
    """``model``'s evaluation on each of ``scored``'s graph sets (the second phase)."""
    return {
        k: evaluate_distance_function(model, v, train_mean).to_dict() for k, v in scored.items()
    }


def _data_card(
    setting: DistanceRunSetting,
    folder: Path,
    identity: dict[str, Any],
    reference: ReferenceGraphs,
    init: Path | None,
) -> dict[str, Any]:
    """The card's ``data``: the benchmark, the checkpoints read and the graphs' counts."""
    checkpoints, training = setting.checkpoints, setting.config.distance
    synthesizer = checkpoints.synthesizer
    return {
        "benchmark": str(folder),
        "benchmark_seed": setting.config.benchmark.seed,
        "benchmark_digest": recorded_digest(folder),
        "waypoints": portable_name(checkpoints.waypoints),
        "waypoints_sha256": identity["waypoints_sha256"],
        "train_paths": len(reference.train.path_ids),
        "train_graphs": len(reference.train),
        "val_unseen_paths": len(reference.val_unseen.path_ids),
        "val_unseen_graphs": len(reference.val_unseen),
        "data_seed": training.data.data_seed,
        "train_label_mean_m": label_mean(reference.train),
        "init": None if init is None else portable_name(init),
        "synthesizer": None if synthesizer is None else portable_name(synthesizer),
    }


__all__ = [
    "DistanceInputs",
    "ensure_benchmark",
    "file_sha256",
    "train_distance_run",
    "training_split",
]
