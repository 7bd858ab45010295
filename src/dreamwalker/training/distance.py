"""Training and evaluating the distance function ``F_d`` (``dreamwalker train distance``).

Data: ``distance_data`` graphs grown along the ground-truth paths of the benchmark's train
split; evaluation on its val_unseen split. Loss: squared error between predicted and true
geodesic distance, averaged over the labelled nodes of a batch of ``batch_size`` graphs (the
supplement's L2 loss; the distribution output's cross-entropy instead), plus, beyond the paper
and off by default, a pairwise sibling ranking loss (``SiblingRankingConfig``); AdamW with
gradient clipping and a cosine schedule (``training.loop``).

Every graph of a training batch is paired with one instruction of its path, drawn afresh each
epoch (R2R's three instructions per path act as augmentation). Evaluation pairs every graph
with its path's first instruction, and once more with the first instruction of *another* path
(the next path row, usually in the same house): the **swapped** error shows how much ``F_d``
reads the instruction.

Learning rate: the paper trains with 2.5e-5 for 10 epochs on R2R with frozen ResNet features.
Our ``cpu`` preset trains from scratch for a few minutes, and 2.5e-5 barely moves it in that
budget (see docs/distance.md for the measured comparison); the presets use 1e-3 and the paper's
value is kept in ``paper_learning_rate`` (the ``paper`` preset uses it).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ..actions import SUCCESS_DISTANCE_M
from ..checkpoint_kinds import KINDS
from ..data.hard_negatives import hard_negative
from ..data.schema import Vocabulary
from ..planning.distance import GraphBatch, collate_graphs
from ..planning.distance_model import (
    DistanceFunction,
    distribution_targets,
)
from ..training_configs import (
    PAPER_LEARNING_RATE,
    DistanceTrainingConfig,
    HardNegativeConfig,
    SiblingRankingConfig,
)
from .checkpoint import save_trained
from .distance_data import DistanceSamples
from .loop import train

KIND = KINDS["distance"].card_kind
STOP_RADIUS_M = SUCCESS_DISTANCE_M


@dataclass(frozen=True)
class DistanceBatch:
    """One minibatch: graphs, the token ids of their instructions, labels ``[N]`` (m; NaN =
    unknown)."""

    graphs: Any
    token_ids: torch.Tensor
    labels: torch.Tensor
    weights: torch.Tensor | None = None
    """``[N]`` per-node loss weights (``DistanceSamples.weights``; None: all 1)."""
    negative: torch.Tensor | None = None
    """``[N]`` bool: the node's graph is paired with a hard negative of its instruction
    (``HardNegativeConfig``; None: none is)."""


def distance_batch(
    model: DistanceFunction,
    samples: DistanceSamples,
    rows: np.ndarray,
    texts: list[int],
    instructions: Sequence[str] | None = None,
    negative_rows: Sequence[bool] | None = None,
) -> DistanceBatch:
    """The graphs ``rows`` of ``samples``, graph ``rows[k]`` paired with instruction
    ``texts[k]`` (an index into ``instructions``, default ``samples.instructions``);
    ``negative_rows[k]``: that instruction is a hard negative."""
    instructions = samples.instructions if instructions is None else instructions
    graphs = [samples.graph(int(g)) for g in rows]
    unique = sorted(set(texts))
    where = {t: k for k, t in enumerate(unique)}
    batch = collate_graphs(graphs, [where[t] for t in texts])
    token_ids = model.tokens([instructions[t] for t in unique])
    per_graph = [samples.graph_labels(int(g)) for g in rows]
    labels = torch.from_numpy(np.concatenate(per_graph))
    weights = None
    if samples.weights is not None:
        weights = torch.from_numpy(
            np.concatenate([samples.graph_weights(int(g)) for g in rows]).astype(np.float32)
        )
    negative = None
    if negative_rows is not None and any(negative_rows):
        negative = torch.from_numpy(
            np.concatenate(
                [
                    np.full(len(graph_labels), bool(flag))
                    for graph_labels, flag in zip(per_graph, negative_rows, strict=True)
                ]
            )
        )
    return DistanceBatch(batch, token_ids, labels, weights, negative)


def hard_negative_texts(samples: DistanceSamples, config: HardNegativeConfig) -> list[str | None]:
    """Per instruction of ``samples``, one hard negative (``data.hard_negatives``), drawn
    with ``config.seed``; None where the instruction names no landmark and no room."""
    rng = np.random.default_rng(config.seed)
    return [hard_negative(t, rng, config.landmark_share) for t in samples.instructions]


def training_batches(
    model: DistanceFunction,
    samples: DistanceSamples,
    batch_size: int,
    generator: torch.Generator,
    negatives: Sequence[str | None] | None = None,
    negative_fraction: float = 0.0,
) -> Iterator[DistanceBatch]:
    """One epoch: graphs shuffled by ``generator``, each with a random instruction of its
    path; with ``negatives`` (``hard_negative_texts``), a share ``negative_fraction`` of the
    graphs holding a node within the stop radius get that instruction's hard negative."""
    order = torch.randperm(len(samples), generator=generator).numpy()
    choices = samples.path_instructions()
    draws = torch.rand(len(samples), generator=generator).numpy()
    flips = torch.rand(len(samples), generator=generator).numpy()
    instructions = list(samples.instructions)
    offset = len(instructions)
    if negatives is not None:
        instructions += [t or "" for t in negatives]
    for start in range(0, len(order), batch_size):
        rows = order[start : start + batch_size]
        texts, flags = [], []
        for g in rows:
            options = choices[int(samples.graph_path[g])]
            text = int(options[min(int(draws[g] * len(options)), len(options) - 1)])
            flag = (
                negatives is not None
                and flips[g] < negative_fraction
                and negatives[text] is not None
                and bool(np.any(samples.graph_labels(int(g)) < STOP_RADIUS_M))
            )
            texts.append(offset + text if flag else text)
            flags.append(flag)
        yield distance_batch(model, samples, rows, texts, instructions, flags)


def distance_loss(
    model: DistanceFunction,
    batch: DistanceBatch,
    ranking: SiblingRankingConfig | None = None,
    negatives: HardNegativeConfig | None = None,
) -> torch.Tensor:
    """Over the batch's labelled nodes, weighted by ``batch.weights``: the mean squared error
    (m^2) of the regression output, or the cross-entropy of the distribution output against
    ``distribution_targets``; plus ``ranking.weight`` times the sibling ranking loss
    (``SiblingRankingConfig``) when that is on; plus, for graphs paired with a hard negative
    (``batch.negative``, whose nodes are left out of the rest), ``negatives.weight`` times
    ``-log(1 - P(d < r))`` over their nodes within the stop radius."""
    raw = model.raw(batch.graphs, model.encode(batch.token_ids))
    known = torch.isfinite(batch.labels)
    if batch.weights is not None:
        known &= batch.weights > 0
    negative_loss = None
    if batch.negative is not None:
        near_goal = batch.negative & known & (batch.labels < STOP_RADIUS_M)
        known &= ~batch.negative
        if bool(near_goal.any()):
            log_p = torch.log_softmax(raw[near_goal], dim=-1)
            far = torch.logsumexp(log_p[:, model.stop_bins() :], dim=-1)  # log(1 - P(d < r))
            negative_loss = -far.mean()
    labels = batch.labels[known]
    weights = batch.weights[known] if batch.weights is not None else torch.ones_like(labels)
    if model.has_stop:
        targets = distribution_targets(labels, model.config)
        per_node = -(targets * torch.log_softmax(raw[known], dim=-1)).sum(-1)
    else:
        per_node = (raw[known] * model.config.distance_scale_m - labels) ** 2
    loss = (per_node * weights).sum() / weights.sum().clamp_min(1e-6)
    if negative_loss is not None and negatives is not None:
        loss = loss + negatives.weight * negative_loss
    if ranking is None or ranking.weight == 0:
        return loss
    near, far = sibling_pairs(batch.graphs, batch.labels, known, ranking.margin_m)
    if not len(near):
        return loss
    predicted = model.distances_and_stop_of_raw(raw)[0]
    gap = (predicted[near] - predicted[far]) / ranking.temperature_m
    return loss + ranking.weight * torch.nn.functional.softplus(gap).mean()


def sibling_pairs(
    graphs: GraphBatch, labels: torch.Tensor, known: torch.Tensor, margin_m: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Node ids ``(near [P], far [P])`` of every ordered pair of siblings, candidates joined
    to the same visited node by an edge, with known labels (``known`` ``[N]`` bool) and
    ``labels[far] > labels[near] + margin_m``. A candidate next to two visited nodes is a
    sibling in both groups."""
    source, target = graphs.edge_index[0], graphs.edge_index[1]
    visited = graphs.visited > 0.5
    keep = visited[source] & ~visited[target] & known[target]
    parent, child = source[keep], target[keep]
    distance = labels[child]
    ordered = (parent[:, None] == parent[None, :]) & (
        distance[:, None] + margin_m < distance[None, :]
    )
    i, j = torch.nonzero(ordered, as_tuple=True)
    return child[i], child[j]


@dataclass(frozen=True)
class DistanceEvaluation:
    """``F_d`` against the true distances on one split's graphs (all labelled nodes).

    mae_m: mean absolute error. mean_baseline_mae_m: the error of predicting the training
    labels' mean everywhere. within_3m_accuracy: share of nodes whose verdict "within 3 m"
    (predicted <= 3, true < 3) is right. swapped_mae_m: the error with every graph paired with
    another path's instruction. visited_/candidate_: the same over visited and candidate nodes
    (bias = mean signed error, predicted minus true). by_true_distance: per 1-m bin of the true distance, the node
    count and mean absolute and signed errors.
    """

    nodes: int
    graphs: int
    mae_m: float
    rmse_m: float
    mean_baseline_mae_m: float
    within_3m_accuracy: float
    swapped_mae_m: float
    visited_mae_m: float
    candidate_mae_m: float
    visited_bias_m: float
    candidate_bias_m: float
    by_true_distance: list[dict[str, float]]
    within_3m_auroc: float = math.nan
    """AUROC of the stop score (``P(d < 3 m)``, or ``-F_d`` without a stop head) for "truly
    within 3 m", over all labelled nodes."""
    within_3m_balanced_accuracy: float = math.nan

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@torch.no_grad()
def predict_samples(
    model: DistanceFunction, samples: DistanceSamples, swap: bool = False, batch_graphs: int = 64
) -> np.ndarray:
    """Predicted distances ``[N]`` (m) of every node of ``samples``: each graph with its path's
    first instruction, or (``swap``) the first instruction of the next path row."""
    return predict_samples_with_stop(model, samples, swap, batch_graphs)[0]


@torch.no_grad()
def predict_samples_with_stop(
    model: DistanceFunction, samples: DistanceSamples, swap: bool = False, batch_graphs: int = 64
) -> tuple[np.ndarray, np.ndarray | None]:
    """``predict_samples`` and the stop probabilities ``[N]`` (None without a stop head)."""
    model.eval()
    firsts = [int(options[0]) for options in samples.path_instructions()]
    paths = len(samples.path_ids)
    out, stops = [], []
    for start in range(0, len(samples), batch_graphs):
        rows = np.arange(start, min(start + batch_graphs, len(samples)))
        owner = samples.graph_path[rows]
        if swap:
            owner = (owner + 1) % max(paths, 1)
        batch = distance_batch(model, samples, rows, [firsts[int(p)] for p in owner])
        d, p = model.distances_and_stop(batch.graphs, model.encode(batch.token_ids))
        out.append(d.numpy())
        if p is not None:
            stops.append(p.numpy())
    distances = np.concatenate(out) if out else np.zeros(0, np.float32)
    if not model.has_stop:
        return distances, None
    return distances, np.concatenate(stops) if stops else np.zeros(0, np.float32)


@torch.no_grad()
def negative_stop_gap(
    model: DistanceFunction,
    samples: DistanceSamples,
    config: HardNegativeConfig | None = None,
    batch_graphs: int = 64,
    negatives: Sequence[str | None] | None = None,
) -> float:
    """How much the end of the instruction decides the stop: over the nodes within the stop
    radius of the goal, the mean ``P(d < r)`` with each path's first instruction minus with a
    hard negative of it (``negatives``, one per instruction; default ``hard_negative_texts``
    seeded by ``config.seed``); NaN when no node is near a goal or ``F_d`` has no stop head."""
    if not model.has_stop:
        return math.nan
    config = config or HardNegativeConfig()
    model.eval()
    if negatives is None:
        negatives = hard_negative_texts(samples, config)
    firsts = [int(options[0]) for options in samples.path_instructions()]
    offset = len(samples.instructions)
    instructions = list(samples.instructions) + [t or "" for t in negatives]
    gaps = []
    for start in range(0, len(samples), batch_graphs):
        rows = np.arange(start, min(start + batch_graphs, len(samples)))
        rows = np.array(
            [g for g in rows if negatives[firsts[int(samples.graph_path[g])]] is not None],
            dtype=np.int64,
        )
        if not len(rows):
            continue
        texts = [firsts[int(samples.graph_path[g])] for g in rows]
        scores = []
        for shifted in (texts, [offset + t for t in texts]):
            batch = distance_batch(model, samples, rows, shifted, instructions)
            _, p = model.distances_and_stop(batch.graphs, model.encode(batch.token_ids))
            scores.append(p.numpy())
        labels = batch.labels.numpy()
        near = np.isfinite(labels) & (labels < STOP_RADIUS_M)
        gaps.append(scores[0][near] - scores[1][near])
    joined = np.concatenate(gaps) if gaps else np.zeros(0)
    return float(joined.mean()) if joined.size else math.nan


def evaluate_distance_function(
    model: DistanceFunction, samples: DistanceSamples, train_mean_m: float
) -> DistanceEvaluation:
    """Score ``model`` on ``samples`` (see ``DistanceEvaluation``)."""
    predicted, stop = predict_samples_with_stop(model, samples)
    swapped = predict_samples(model, samples, swap=True)
    return score_predictions(samples, predicted, swapped, train_mean_m, stop)


def score_predictions(
    samples: DistanceSamples,
    predicted: np.ndarray,
    swapped: np.ndarray,
    train_mean_m: float,
    stop: np.ndarray | None = None,
) -> DistanceEvaluation:
    """``DistanceEvaluation`` of predictions ``[N]`` (m) of every node of ``samples``, with
    their own instructions (``predicted``) and swapped ones (``swapped``), and the stop
    probabilities ``stop`` ``[N]`` where ``F_d`` has a stop head."""
    from ..evaluation.distance_probe import auroc, balanced_accuracy

    labels = samples.labels
    known = np.isfinite(labels)
    error = predicted[known] - labels[known]
    absolute = np.abs(error)
    true_within = labels[known] < STOP_RADIUS_M
    if stop is not None:
        score, verdict = stop[known], stop[known] >= 0.5
    else:
        score, verdict = -predicted[known], predicted[known] <= STOP_RADIUS_M
    visited = samples.visited[known]
    bins = []
    top = int(math.ceil(float(labels[known].max()))) if known.any() else 0
    for lo in range(0, top):
        inside = (labels[known] >= lo) & (labels[known] < lo + 1)
        if inside.any():
            bins.append(
                {
                    "from_m": float(lo),
                    "to_m": float(lo + 1),
                    "nodes": int(inside.sum()),
                    "mae_m": float(absolute[inside].mean()),
                    "bias_m": float(error[inside].mean()),
                }
            )
    return DistanceEvaluation(
        nodes=int(known.sum()),
        graphs=len(samples),
        mae_m=float(absolute.mean()),
        rmse_m=float(np.sqrt(np.mean(error**2))),
        mean_baseline_mae_m=float(np.abs(labels[known] - train_mean_m).mean()),
        within_3m_accuracy=float(np.mean(true_within == verdict)),
        swapped_mae_m=float(np.abs(swapped[known] - labels[known]).mean()),
        visited_mae_m=float(absolute[visited].mean()) if visited.any() else math.nan,
        candidate_mae_m=float(absolute[~visited].mean()) if (~visited).any() else math.nan,
        visited_bias_m=float(error[visited].mean()) if visited.any() else math.nan,
        candidate_bias_m=float(error[~visited].mean()) if (~visited).any() else math.nan,
        by_true_distance=bins,
        within_3m_auroc=auroc(score, true_within),
        within_3m_balanced_accuracy=balanced_accuracy(verdict, true_within),
    )


def new_distance_function(
    config: DistanceTrainingConfig, vocab: Vocabulary, train_samples: DistanceSamples
) -> DistanceFunction:
    """A fresh ``F_d`` (seeded by ``config.optim.seed``) normalised to the training features."""
    torch.manual_seed(config.optim.seed)
    model = DistanceFunction(config.model, vocab, train_samples.feature_dim)
    features = train_samples.features.astype(np.float32)
    model.set_feature_normalisation(features.mean(axis=0), features.std(axis=0))
    return model


def train_distance_function(
    config: DistanceTrainingConfig,
    vocab: Vocabulary,
    train_samples: DistanceSamples,
    eval_samples: DistanceSamples,
    run_dir: Path | None = None,
    on_step: Callable[[int, int, float], None] | None = None,
    init: DistanceFunction | None = None,
) -> tuple[DistanceFunction, list[dict[str, float]]]:
    """Train ``F_d`` from scratch, or go on training ``init`` (trained in place, keeping its
    feature normalisation: the second phase); evaluate on ``eval_samples`` after every epoch.
    Returns the model (eval mode) and the per-epoch history."""
    model = init if init is not None else new_distance_function(config, vocab, train_samples)
    train_mean = label_mean(train_samples)

    negatives = config.negatives
    use_negatives = negatives.weight > 0
    if use_negatives and not model.has_stop:
        raise ValueError("hard negatives train the stop probability: use the distribution output")
    train_negatives = hard_negative_texts(train_samples, negatives) if use_negatives else None
    eval_negatives = hard_negative_texts(eval_samples, negatives) if model.has_stop else None

    def evaluate(m: DistanceFunction) -> dict[str, float]:
        result = evaluate_distance_function(m, eval_samples, train_mean)
        out = {
            "val_mae_m": result.mae_m,
            "val_within_3m_accuracy": result.within_3m_accuracy,
            "val_swapped_mae_m": result.swapped_mae_m,
        }
        if m.has_stop:
            out["val_negative_stop_gap"] = negative_stop_gap(
                m, eval_samples, negatives, negatives=eval_negatives
            )
        return out

    steps = -(-len(train_samples) // config.optim.batch_size)
    history = train(
        model,
        config.optim,
        lambda generator: training_batches(
            model,
            train_samples,
            config.optim.batch_size,
            generator,
            train_negatives,
            negatives.fraction,
        ),
        partial(distance_loss, ranking=config.ranking, negatives=negatives),
        run_dir=run_dir,
        evaluate=evaluate,
        on_step=on_step,
        steps_per_epoch=steps,
    )
    return model, history


def label_mean(samples: DistanceSamples) -> float:
    """Mean of the known labels (m): the trivial predictor's constant."""
    known = samples.labels[np.isfinite(samples.labels)]
    return float(known.mean()) if known.size else 0.0


def write_distance_checkpoint(
    weights: Path,
    model: DistanceFunction,
    config: DistanceTrainingConfig,
    evaluation: DistanceEvaluation,
    history: list[dict[str, float]],
    data: dict[str, Any],
    command: str,
) -> Path:
    """Save ``F_d`` with its card (config, vocabulary, feature width, metrics, command)."""
    metrics = {"val_unseen": evaluation.to_dict()}
    return save_trained(
        weights, model, KIND, config, data, metrics, history, command,
        vocabulary=list(model.vocab.word_list), feature_dim=model.feature_dim,
    )  # fmt: skip


__all__ = [
    "KIND",
    "PAPER_LEARNING_RATE",
    "DistanceBatch",
    "DistanceEvaluation",
    "DistanceTrainingConfig",
    "SiblingRankingConfig",
    "distance_batch",
    "distance_loss",
    "hard_negative_texts",
    "negative_stop_gap",
    "sibling_pairs",
    "evaluate_distance_function",
    "label_mean",
    "new_distance_function",
    "predict_samples",
    "predict_samples_with_stop",
    "score_predictions",
    "train_distance_function",
    "training_batches",
    "write_distance_checkpoint",
]
