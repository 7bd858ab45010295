"""``dreamwalker train distance``: grow the training graphs, train ``F_d``, evaluate it on
val_unseen and write the checkpoint with its card.

Episodes come from a benchmark folder (``--data``); without one, the preset's benchmark is
generated into ``RUN/benchmark`` first (deterministic, so it equals ``dreamwalker episodes``).
The run folder keeps the grown graphs (``graphs/``, one file per house), the training state
and the per-epoch history, so a rerun resumes; ``metrics.json`` is written at the end.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import asdict, replace
from pathlib import Path

from rich.console import Console

from ..checkpoint_io import portable_name
from ..checkpoint_kinds import load, resolve
from ..config import apply_overrides
from ..data.digest import recorded_digest
from ..data.generate import house_jobs, write_benchmark
from ..data.io import read_episodes
from ..errors import EpisodeFormatError
from ..evaluation.session import benchmark_config, split_episodes
from ..parallel import torch_threads
from ..paths import atomic_write_bytes, ensure_output_dir
from ..ray_backend import check_backend
from ..training.distance import (
    evaluate_distance_function,
    label_mean,
    train_distance_function,
    write_distance_checkpoint,
)
from ..training.distance_data import build_distance_samples
from .progress import progress_bar, training_bar
from .train import check_data_folder, format_value


def _file_sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def ensure_benchmark(
    data: Path | None,
    run_dir: Path,
    preset: str,
    workers: int,
    *,
    backend: str = "local",
    address: str | None = None,
) -> Path:
    """The benchmark folder to train on: ``data``, or the preset's benchmark generated into
    ``run_dir/benchmark`` (once; on ``backend``, see ``write_benchmark``)."""
    if data is not None:
        return Path(data)
    folder = run_dir / "benchmark"
    if (folder / "benchmark.json").is_file():
        return folder
    from ..config import preset as get_preset

    config = get_preset(preset)
    with progress_bar("generate benchmark houses", len(house_jobs(config.benchmark))) as advance:
        write_benchmark(
            ensure_output_dir(folder),
            config.benchmark,
            config.world,
            workers=workers,
            on_house=advance,
            backend=backend,
            address=address,
        )
    return folder


def distance_table(metrics: dict) -> str:
    """Markdown table of the headline numbers of a ``DistanceEvaluation`` dict."""
    rows = [
        "| | value |",
        "|---|---|",
        f"| mean absolute error | {format_value(metrics['mae_m'], 1, 'm')} |",
        f"| ... of visited nodes | {format_value(metrics['visited_mae_m'], 1, 'm')} |",
        f"| ... of candidate nodes | {format_value(metrics['candidate_mae_m'], 1, 'm')} |",
        f"| mean signed error, visited / candidate | {metrics['visited_bias_m']:+.2f} m / "
        f"{metrics['candidate_bias_m']:+.2f} m |",
        f"| predicting the training mean | {format_value(metrics['mean_baseline_mae_m'], 1, 'm')} |",
        f"| with another path's instruction | {format_value(metrics['swapped_mae_m'], 1, 'm')} |",
        f"| 'within 3 m' verdict right | {format_value(metrics['within_3m_accuracy'], 100, '%')} |",
        f"| 'within 3 m' AUROC / balanced accuracy | "
        f"{metrics.get('within_3m_auroc', float('nan')):.3f} / "
        f"{format_value(metrics.get('within_3m_balanced_accuracy', float('nan')), 100, '%')} |",
        f"| nodes / graphs | {metrics['nodes']} / {metrics['graphs']} |",
    ]
    return "\n".join(rows) + "\n"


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
    *,
    preset: str,
    data: Path | None,
    run_dir: Path | None,
    weights: Path | None,
    waypoints: Path | None,
    workers: int,
    command: str,
    learning_rate: float | None = None,
    epochs: int | None = None,
    init: Path | None = None,
    imagined_fraction: float | None = None,
    synthesizer: Path | None = None,
    assignments: tuple[str, ...] | list[str] = (),
    backend: str = "local",
    address: str | None = None,
) -> dict:
    """Train the preset's ``F_d`` (optionally with another learning rate or epoch count);
    returns the final val_unseen metrics.

    The second phase (supplement): ``init`` is the first phase's checkpoint to go on from, and
    ``imagined_fraction`` of the visits in the training graphs are observed through the scene
    synthesizer (``synthesizer``, default the shipped one). Then val_unseen graphs are grown
    both ways (real, and imagined at the same fraction) and ``F_d`` is scored on both, before
    and after (``phase_two`` in ``metrics.json`` and on the card). ``assignments``
    (``"field=value"``) override the preset's config first, e.g.
    ``distance.model.output=regression`` or ``distance.dagger.rounds=0``. ``backend`` and
    ``address`` say where the benchmark's houses are generated, the graphs grown and the DAgger
    episodes walked (``local`` worker processes or ``ray`` workers, see ``parallel.run_jobs``);
    what is written does not depend on them."""
    check_backend(backend, address)  # an unknown backend or a missing ray fails before any work
    console = Console()
    run_dir = ensure_output_dir(run_dir or Path("runs") / f"train_distance_{preset}")
    weights = weights or run_dir / f"distance_{preset}.safetensors"
    started = time.perf_counter()
    folder = ensure_benchmark(data, run_dir, preset, workers, backend=backend, address=address)
    config = apply_overrides(benchmark_config(folder, preset), assignments)
    training = config.distance
    if learning_rate is not None or epochs is not None:
        optim = replace(
            training.optim,
            learning_rate=training.optim.learning_rate if learning_rate is None else learning_rate,
            epochs=training.optim.epochs if epochs is None else epochs,
        )
        training = replace(training, optim=optim)
    if imagined_fraction is not None:
        if not 0.0 <= imagined_fraction <= 1.0:
            raise ValueError(f"--imagined-fraction must be in [0, 1], got {imagined_fraction}")
        training = replace(
            training, data=replace(training.data, imagined_fraction=imagined_fraction)
        )
    initial = None
    if init is not None:
        initial = load("distance", init, preset, fresh=True)  # trained in place
        if asdict(initial.config) != asdict(training.model):
            raise ValueError(f"{init}: its model config differs from preset {preset}'s")
    synthesizer_weights = None
    if training.data.imagined_fraction > 0:
        synthesizer_weights = resolve("synthesizer", synthesizer, preset)
        load("synthesizer", synthesizer_weights)  # a bad checkpoint fails here
    waypoint_weights = resolve("waypoints", waypoints, preset)
    load("waypoints", waypoint_weights)  # a bad checkpoint fails here, in one line
    train_file = folder / "train" / "train.json.gz"
    vocab = read_episodes(train_file).vocab
    if vocab is None:
        raise EpisodeFormatError(f"{train_file}: field 'instruction_vocab' is missing")
    splits = {}
    for split, limit in (
        ("train", training.max_train_paths),
        ("val_unseen", training.max_eval_paths),
    ):
        episodes = split_episodes(folder, split)
        if limit is not None:
            keep = sorted({e.trajectory_id for e in episodes})[:limit]
            episodes = [e for e in episodes if e.trajectory_id in set(keep)]
        splits[split] = episodes
    identity = {
        "world": asdict(config.world),
        "data": asdict(training.data),
        "train_episodes_sha256": _file_sha256(train_file),
        "waypoints_sha256": _file_sha256(waypoint_weights),
    }
    if synthesizer_weights is not None:
        identity["synthesizer_sha256"] = _file_sha256(synthesizer_weights)
    if training.data.semantics == "predicted":
        identity["segmenter_sha256"] = _file_sha256(resolve("segmenter", None, preset))
    check_data_folder(run_dir / "graphs", identity)
    grown = [(split, training.data, episodes) for split, episodes in splits.items()]
    if initial is not None and training.data.imagined_fraction > 0:
        real = replace(training.data, imagined_fraction=0.0)
        grown.append(("val_unseen_real", real, splits["val_unseen"]))
    samples = {}
    for name, grow, episodes in grown:
        scenes = len({e.scene_id for e in episodes})
        with progress_bar(f"grow {name} graphs (houses)", scenes) as advance:
            samples[name] = build_distance_samples(
                episodes,
                config.world,
                grow,
                weights=waypoint_weights,
                preset=preset,
                synthesizer=synthesizer_weights,
                cache_dir=run_dir / "graphs" / name,
                workers=workers,
                on_house=advance,
                backend=backend,
                address=address,
            )
    train_samples, eval_samples = samples["train"], samples["val_unseen"]
    train_mean = label_mean(train_samples)
    scored = {"imagined": eval_samples, "real": samples.get("val_unseen_real")}
    before = {}
    if "val_unseen_real" in samples:
        with torch_threads(1):
            before = {
                k: evaluate_distance_function(initial, v, train_mean).to_dict()
                for k, v in scored.items()
            }
    console.print(
        f"{len(train_samples)} training graphs from {len(train_samples.path_ids)} paths, "
        f"{len(eval_samples)} val_unseen graphs from {len(eval_samples.path_ids)} paths "
        f"({time.perf_counter() - started:.0f} s)"
    )
    steps = -(-len(train_samples) // training.optim.batch_size)
    unit = "{:.3f} m²" if training.model.output == "regression" else "{:.3f} nats"
    bar = training_bar("train distance", steps, training.optim.epochs, unit)
    with torch_threads(1), bar as on_step:
        model, history = train_distance_function(
            training,
            vocab,
            train_samples,
            eval_samples,
            run_dir=run_dir,
            on_step=on_step,
            init=initial,
        )
        rounds = []
        if training.dagger.rounds > 0:
            model, rounds = _dagger_rounds(
                model, training, config, vocab, splits, train_samples, eval_samples,
                run_dir=run_dir, waypoints=waypoint_weights, preset=preset, workers=workers,
                command=command, console=console, backend=backend, address=address,
            )  # fmt: skip
        evaluation = evaluate_distance_function(model, eval_samples, train_mean)
        phase_two = {}
        if before:
            after = {k: evaluate_distance_function(model, v, train_mean).to_dict()
                     for k, v in scored.items()}  # fmt: skip
            phase_two = {"before": before, "after": after, "init": portable_name(init)}
    metrics = evaluation.to_dict()
    data_card = {
        "benchmark": str(folder),
        "benchmark_seed": config.benchmark.seed,
        "benchmark_digest": recorded_digest(folder),
        "waypoints": portable_name(waypoint_weights),
        "waypoints_sha256": identity["waypoints_sha256"],
        "train_paths": len(train_samples.path_ids),
        "train_graphs": len(train_samples),
        "val_unseen_paths": len(eval_samples.path_ids),
        "val_unseen_graphs": len(eval_samples),
        "data_seed": training.data.data_seed,
        "train_label_mean_m": train_mean,
        "init": None if init is None else portable_name(init),
        "synthesizer": None if synthesizer_weights is None else portable_name(synthesizer_weights),
    }
    if phase_two:
        data_card["phase_two"] = phase_two
    if rounds:
        data_card["dagger_rounds"] = rounds
    write_distance_checkpoint(weights, model, training, evaluation, history, data_card, command)
    seconds = time.perf_counter() - started
    atomic_write_bytes(
        run_dir / "metrics.json",
        json.dumps(
            {
                "val_unseen": metrics,
                "phase_two": phase_two,
                "dagger_rounds": rounds,
                "seconds": seconds,
            },
            indent=2,
        ).encode(),
    )
    console.print(distance_table(metrics))
    if phase_two:
        console.print(phase_two_table(phase_two))
    console.print(f"wrote {weights} in {seconds / 60:.1f} min")
    return metrics


def _dagger_rounds(
    model,
    training,
    config,
    vocab,
    splits,
    train_samples,
    eval_samples,
    *,
    run_dir: Path,
    waypoints: Path,
    preset: str,
    workers: int,
    command: str,
    console: Console,
    backend: str = "local",
    address: str | None = None,
):
    """The DAgger rounds (``training.distance_rollouts``): walk the training episodes with the
    greedy agent on the latest ``F_d`` mixed with the expert, add the labelled graphs, and go
    on training on the union; each round's ``F_d`` is saved as ``RUN/round_K.safetensors`` (a
    rerun resumes from the last one saved). Each round is scored on the val_unseen reference
    graphs and on val_unseen graphs the plain greedy agent (no expert) builds with it.
    Returns the final model and one summary per round (round 0: before the first)."""
    from ..training.distance_data import DistanceSamples
    from ..training.distance_rollouts import build_rollout_samples

    dagger = training.dagger
    train_mean = label_mean(train_samples)
    previous = run_dir / "round_0.safetensors"
    if not previous.is_file():
        first = evaluate_distance_function(model, eval_samples, train_mean)
        write_distance_checkpoint(previous, model, training, first, [], {}, command)
    val_config = replace(dagger, expert_probability=(0.0,))

    def walked(round_index: int, weights: Path, split: str, cfg) -> DistanceSamples:
        episodes = splits[split]
        name = f"{split}_round_{round_index}"
        houses = len({e.scene_id for e in episodes})
        with progress_bar(f"walk {split} episodes, round {round_index} (houses)", houses) as adv:
            return build_rollout_samples(
                episodes, config.world, config.env, config.agent, cfg, max(round_index, 1),
                distance=weights, waypoints=waypoints, preset=preset,
                cache_dir=run_dir / "rollouts" / name, workers=workers, on_house=adv,
                backend=backend, address=address,
            )  # fmt: skip

    def summary(round_index: int, m, own: DistanceSamples, added: int) -> dict:
        ref = evaluate_distance_function(m, eval_samples, train_mean).to_dict()
        agent = evaluate_distance_function(m, own, train_mean).to_dict()
        keys = ("mae_m", "within_3m_accuracy", "within_3m_auroc", "within_3m_balanced_accuracy")
        return {
            "round": round_index,
            "expert_probability": dagger.probability(round_index) if round_index else None,
            "added_graphs": added,
            "reference_graphs": {k: ref[k] for k in keys + ("swapped_mae_m",)},
            "own_graphs": {k: agent[k] for k in keys} | {"graphs": agent["graphs"]},
        }

    extra: list[DistanceSamples] = []
    rounds = []
    own = walked(0, previous, "val_unseen", val_config)
    rounds.append(summary(0, model, own, 0))
    for k in range(1, dagger.rounds + 1):
        added = walked(k, previous, "train", dagger)
        extra.append(added)
        saved = run_dir / f"round_{k}.safetensors"
        if saved.is_file():
            model = load("distance", saved, fresh=True)  # the next round trains it in place
        else:
            union = DistanceSamples.concatenate([train_samples, *extra])
            round_training = replace(training, optim=replace(training.optim, epochs=dagger.epochs))
            steps = -(-len(union) // round_training.optim.batch_size)
            unit = "{:.3f} m²" if training.model.output == "regression" else "{:.3f} nats"
            bar = training_bar(f"train distance, round {k}", steps, dagger.epochs, unit)
            (run_dir / f"round_{k}").mkdir(parents=True, exist_ok=True)
            with bar as on_step:
                model, history = train_distance_function(
                    round_training, vocab, union, eval_samples,
                    run_dir=run_dir / f"round_{k}", on_step=on_step, init=model,
                )  # fmt: skip
            result = evaluate_distance_function(model, eval_samples, train_mean)
            write_distance_checkpoint(saved, model, training, result, history, {}, command)
        previous = saved
        own = walked(k, saved, "val_unseen", val_config)
        rounds.append(summary(k, model, own, len(added)))
        console.print(f"round {k}: {json.dumps(rounds[-1])}")
    return model, rounds


__all__ = ["distance_table", "ensure_benchmark", "phase_two_table", "run_train_distance"]
