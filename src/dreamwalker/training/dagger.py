"""The DAgger rounds of ``dreamwalker train distance`` (``config.distance.dagger``).

After ``F_d`` is trained on the reference graphs, each round walks the training episodes with
the greedy agent on the latest ``F_d`` mixed with the expert (``distance_rollouts``), adds the
labelled graphs of those walks, and goes on training on the union for ``dagger.epochs``
epochs. Each round's ``F_d`` is saved as ``RUN_DIR/round_K.safetensors`` (round 0: before the
first), so a rerun resumes from the last one saved. Every round is scored on the val_unseen
reference graphs and on the val_unseen graphs the plain greedy agent (no expert) builds with
it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from ..checkpoint_kinds import load
from ..config import Config
from ..data.schema import Episode, Vocabulary
from ..execution import ExecutionConfig
from ..planning.distance_model import DistanceFunction
from ..training_configs import DaggerConfig, DistanceTrainingConfig
from .distance import (
    evaluate_distance_function,
    label_mean,
    train_distance_function,
    write_distance_checkpoint,
)
from .distance_rollouts import build_rollout_samples
from .distance_samples import DistanceSamples
from .run_options import Checkpoints, RunProgress

SCORED = ("mae_m", "within_3m_accuracy", "within_3m_auroc", "within_3m_balanced_accuracy")
"""The scores of a round's summary (``DistanceEvaluation.to_dict`` keys)."""


@dataclass(frozen=True)
class DistanceRunSetting:
    """One distance run, resolved: its config (``config.distance`` is the training config),
    run folder, the checkpoints it observes with (``checkpoints.waypoints`` and, for imagined
    visits, ``checkpoints.synthesizer``), where per-house jobs run, and the card's command."""

    config: Config
    run_dir: Path
    checkpoints: Checkpoints
    where: ExecutionConfig
    command: str


@dataclass(frozen=True)
class ReferenceGraphs:
    """The graphs grown along the reference paths: ``train`` (trained on) and ``val_unseen``
    (scored on)."""

    train: DistanceSamples
    val_unseen: DistanceSamples


def loss_format(training: DistanceTrainingConfig) -> str:
    """How a progress bar shows ``F_d``'s loss: squared metres or nats."""
    return "{:.3f} m²" if training.model.output == "regression" else "{:.3f} nats"


def dagger_rounds(
    model: DistanceFunction,
    setting: DistanceRunSetting,
    vocab: Vocabulary,
    splits: dict[str, list[Episode]],
    reference: ReferenceGraphs,
    progress: RunProgress,
) -> tuple[DistanceFunction, list[dict[str, Any]]]:
    """Run ``setting.config.distance.dagger.rounds`` rounds from ``model`` (see the module
    docstring); ``splits`` are the ``train`` and ``val_unseen`` episodes. Returns the final
    model and one summary per round (round 0: before the first)."""
    training = setting.config.distance
    dagger = training.dagger
    train_mean = label_mean(reference.train)
    previous = setting.run_dir / "round_0.safetensors"
    if not previous.is_file():
        first = evaluate_distance_function(model, reference.val_unseen, train_mean)
        write_distance_checkpoint(previous, model, training, first, [], {}, setting.command)

    def walked(k: int, weights: Path, split: str, cfg: DaggerConfig) -> DistanceSamples:
        return _walk(setting, splits[split], split, k, weights, cfg, progress)

    plain = replace(dagger, expert_probability=(0.0,))
    extra: list[DistanceSamples] = []
    own = walked(0, previous, "val_unseen", plain)
    rounds = [_summary(0, model, own, 0, reference.val_unseen, train_mean, dagger)]
    for k in range(1, dagger.rounds + 1):
        added = walked(k, previous, "train", dagger)
        extra.append(added)
        saved = setting.run_dir / f"round_{k}.safetensors"
        if saved.is_file():
            model = load("distance", saved, fresh=True)  # the next round trains it in place
        else:
            union = DistanceSamples.concatenate([reference.train, *extra])
            model, history = _train_round(
                model, setting, vocab, union, reference.val_unseen, k, progress
            )
            result = evaluate_distance_function(model, reference.val_unseen, train_mean)
            write_distance_checkpoint(saved, model, training, result, history, {}, setting.command)
        previous = saved
        own = walked(k, saved, "val_unseen", plain)
        summary = _summary(k, model, own, len(added), reference.val_unseen, train_mean, dagger)
        rounds.append(summary)
        progress.note(f"round {k}: {json.dumps(summary)}")
    return model, rounds


def _walk(
    setting: DistanceRunSetting,
    episodes: list[Episode],
    split: str,
    round_index: int,
    weights: Path,
    dagger: DaggerConfig,
    progress: RunProgress,
) -> DistanceSamples:
    """The graphs of ``split``'s episodes walked in round ``round_index`` with the ``F_d``
    ``weights``, cached in ``RUN_DIR/rollouts/SPLIT_round_K``."""
    cache = setting.run_dir / "rollouts" / f"{split}_round_{round_index}"
    houses = len({e.scene_id for e in episodes})
    label = f"walk {split} episodes, round {round_index} (houses)"
    with progress.houses(label, houses) as advance:
        return build_rollout_samples(
            episodes, setting.config, dagger, max(round_index, 1),
            replace(setting.checkpoints, distance=weights),
            cache_dir=cache, where=setting.where, on_house=advance,
        )  # fmt: skip


def _train_round(
    model: DistanceFunction,
    setting: DistanceRunSetting,
    vocab: Vocabulary,
    union: DistanceSamples,
    eval_samples: DistanceSamples,
    k: int,
    progress: RunProgress,
) -> tuple[DistanceFunction, list[dict[str, float]]]:
    """Round ``k``'s training: ``dagger.epochs`` epochs on ``union`` from ``model``, its state
    in ``RUN_DIR/round_K``; the model and its per-epoch history."""
    training = setting.config.distance
    epochs = training.dagger.epochs
    round_training = replace(training, optim=replace(training.optim, epochs=epochs))
    steps = -(-len(union) // round_training.optim.batch_size)
    folder = setting.run_dir / f"round_{k}"
    folder.mkdir(parents=True, exist_ok=True)
    with progress.steps(f"train distance, round {k}", steps, epochs, loss_format(training)) as bar:
        return train_distance_function(
            round_training, vocab, union, eval_samples, run_dir=folder, on_step=bar, init=model
        )


def _summary(
    k: int,
    model: DistanceFunction,
    own: DistanceSamples,
    added: int,
    eval_samples: DistanceSamples,
    train_mean: float,
    dagger: DaggerConfig,
) -> dict[str, Any]:
    """Round ``k``'s scores on the reference graphs and on the agent's own graphs ``own``."""
    ref = evaluate_distance_function(model, eval_samples, train_mean).to_dict()
    agent = evaluate_distance_function(model, own, train_mean).to_dict()
    return {
        "round": k,
        "expert_probability": dagger.probability(k) if k else None,
        "added_graphs": added,
        "reference_graphs": {key: ref[key] for key in SCORED + ("swapped_mae_m",)},
        "own_graphs": {key: agent[key] for key in SCORED} | {"graphs": agent["graphs"]},
    }


__all__ = [
    "DistanceRunSetting",
    "ReferenceGraphs",
    "dagger_rounds",
    "loss_format",
    "SCORED",
]
