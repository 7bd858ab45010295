"""Training and evaluation of the semantic segmenter (``dreamwalker train segmenter``).

Data: ``segmenter_data`` views of the benchmark's train houses, their true semantics the
targets. Loss: per-pixel cross-entropy, each class weighted ``(median frequency / frequency) **
class_weight_power`` (capped at ``max_class_weight``; power 0 is plain cross-entropy), the
frequencies counted over the training pixels. The only augmentation is an exact one: a view
mirrored left-right with its semantics. Initialisation, shuffling and mirroring are seeded by
``optim.seed`` (``training.loop``).

Evaluation on views of the val_unseen houses: per-class IoU, mIoU over the classes present in
the truth, and pixel accuracy (``evaluation.image_metrics.ConfusionMatrix``), beside a trivial
baseline that sees no image content, only where a pixel is and how far: ``RowDepthPrior``, the
most frequent training class of each (image row, depth bin) cell.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from ..checkpoint_kinds import KINDS
from ..perception.segmenter import (
    SemanticSegmenter,
    predict_views,
    prepare_inputs,
)
from ..training_configs import RowDepthPriorConfig, SegmenterTrainingConfig
from ..world.semantics import SEMANTIC_CLASSES
from .loop import train
from .segmenter_data import SegmenterViews

KIND = KINDS["segmenter"].card_kind
"""The card kind of a segmenter checkpoint."""


class RowDepthPrior:
    """The baseline: per (row, depth bin) the most frequent training class.

    ``fit`` counts classes per cell over views ``[N, H, W]``; ``predict(depth [N, H, W] metres)``
    gives ``[N, H, W]`` int16 class ids. A cell never seen in training takes the most frequent
    class of its row.
    """

    def __init__(
        self, config: RowDepthPriorConfig, num_classes: int, height_px: int, max_depth_m: float
    ):
        self.config = config
        self.num_classes = num_classes
        self.height_px = height_px
        self.bins = int(np.ceil(max_depth_m / config.depth_bin_m)) + 2
        self.counts = np.zeros((height_px, self.bins, num_classes), dtype=np.int64)

    def _cell(self, depth: np.ndarray) -> np.ndarray:
        d = np.asarray(depth, dtype=np.float32)
        index = 1 + np.floor(d / self.config.depth_bin_m).astype(np.int64)
        return np.where(d > 0, np.clip(index, 1, self.bins - 1), 0)

    def fit(self, depth: np.ndarray, semantic: np.ndarray) -> RowDepthPrior:
        n, h, w = semantic.shape
        rows = np.broadcast_to(np.arange(h)[None, :, None], (n, h, w))
        flat = (rows * self.bins + self._cell(depth)) * self.num_classes + semantic.astype(np.int64)
        counts = np.bincount(flat.ravel(), minlength=self.counts.size)
        self.counts += counts.reshape(self.counts.shape)
        return self

    def table(self) -> np.ndarray:
        """``[H, bins]`` int16: the class predicted in each cell."""
        best = self.counts.argmax(axis=2)
        row_best = self.counts.sum(axis=1).argmax(axis=1)
        seen = self.counts.sum(axis=2) > 0
        return np.where(seen, best, row_best[:, None]).astype(np.int16)

    def predict(self, depth: np.ndarray) -> np.ndarray:
        n, h, w = np.shape(depth)
        if h != self.height_px:
            raise ValueError(f"RowDepthPrior was fitted on {self.height_px}-row views, got {h}")
        rows = np.broadcast_to(np.arange(h)[None, :, None], (n, h, w))
        return self.table()[rows, self._cell(depth)]


def class_weights(semantic: np.ndarray, config: SegmenterTrainingConfig) -> torch.Tensor:
    """Loss weight per class ``[num_classes]`` float32 from the training targets ``[N, H, W]``
    (see the module docstring); classes absent from training get weight 1 (they are never a
    target)."""
    num_classes = config.model.num_classes
    counts = np.bincount(semantic.ravel().astype(np.int64), minlength=num_classes)
    weights = np.ones(num_classes, dtype=np.float64)
    present = counts > 0
    if present.any() and config.class_weight_power > 0:
        frequency = counts[present] / counts.sum()
        raw = (np.median(frequency) / frequency) ** config.class_weight_power
        weights[present] = np.minimum(raw, config.max_class_weight)
    return torch.tensor(weights, dtype=torch.float32)


def batches(
    views: SegmenterViews, batch_size: int, generator: torch.Generator, max_depth_m: float
) -> Iterator[tuple[torch.Tensor, torch.Tensor, torch.Tensor]]:
    """One shuffled epoch of ``(rgb [B,3,H,W], depth [B,3,H,W], target [B,H,W] int64)``
    minibatches (``perception.segmenter.prepare_inputs``), half of the views mirrored."""
    order = torch.randperm(len(views), generator=generator)
    for start in range(0, len(views), batch_size):
        index = order[start : start + batch_size].numpy()
        rgb = torch.from_numpy(views.rgb[index])
        depth = torch.from_numpy(views.depth[index].astype(np.float32))
        target = torch.from_numpy(views.semantic[index].astype(np.int64))
        mirror = torch.randint(0, 2, (len(index),), generator=generator).bool()
        rgb[mirror] = rgb[mirror].flip(2)
        depth[mirror] = depth[mirror].flip(2)
        target[mirror] = target[mirror].flip(2)
        yield (*prepare_inputs(rgb, depth, max_depth_m), target)


def segmentation_loss(
    model: SemanticSegmenter, batch, weights: torch.Tensor | None = None
) -> torch.Tensor:
    """Weighted cross-entropy over every pixel of the batch."""
    rgb, depth, target = batch
    return F.cross_entropy(model(rgb, depth), target, weight=weights)


@dataclass(frozen=True)
class SegmentationScores:
    """Scores over many views: ``iou`` per class (NaN where a class is in neither truth nor
    prediction), ``miou`` over the classes present in the truth, ``pixel_accuracy``, and the true
    pixel count per class ``support``."""

    iou: tuple[float, ...]
    miou: float
    pixel_accuracy: float
    support: tuple[int, ...]

    def to_dict(self) -> dict[str, Any]:
        names = [c.name for c in SEMANTIC_CLASSES]
        return {
            "miou": self.miou,
            "pixel_accuracy": self.pixel_accuracy,
            "iou": {
                names[c]: (None if np.isnan(v) else v)
                for c, v in enumerate(self.iou)
                if self.support[c] > 0
            },
            "support": {names[c]: int(s) for c, s in enumerate(self.support) if s > 0},
        }


def score_segmentation(
    predicted: np.ndarray, truth: np.ndarray, num_classes: int
) -> SegmentationScores:
    """Score predicted class ids ``[N, H, W]`` against the truth ``[N, H, W]`` (every pixel)."""
    from ..evaluation.image_metrics import ConfusionMatrix

    confusion = ConfusionMatrix(num_classes)
    confusion.add(predicted, truth.astype(np.int64), np.ones(truth.shape, dtype=bool))
    support = confusion.matrix.sum(axis=1)
    return SegmentationScores(
        iou=tuple(float(v) for v in confusion.iou()),
        miou=confusion.miou(),
        pixel_accuracy=confusion.pixel_accuracy(),
        support=tuple(int(s) for s in support),
    )


def fit_baseline(train_views: SegmenterViews, config: SegmenterTrainingConfig) -> RowDepthPrior:
    """The trivial baseline fitted on the training views."""
    model = config.model
    prior = RowDepthPrior(
        config.baseline, model.num_classes, train_views.rgb.shape[1], model.max_depth_m
    )
    return prior.fit(train_views.depth, train_views.semantic)


@dataclass(frozen=True)
class SegmenterEvaluation:
    """The learned segmenter and the baseline scored on the same views."""

    learned: SegmentationScores
    baseline: SegmentationScores
    views: int

    def to_dict(self) -> dict[str, Any]:
        return {
            "learned": self.learned.to_dict(),
            "baseline": self.baseline.to_dict(),
            "views": self.views,
        }


def evaluate_segmenter(
    model: SemanticSegmenter, views: SegmenterViews, baseline: RowDepthPrior
) -> SegmenterEvaluation:
    """Score ``model`` and ``baseline`` on ``views`` against their true semantics."""
    depth = views.depth.astype(np.float32)
    c = model.config.num_classes
    return SegmenterEvaluation(
        learned=score_segmentation(predict_views(model, views.rgb, depth), views.semantic, c),
        baseline=score_segmentation(baseline.predict(depth), views.semantic, c),
        views=len(views),
    )


def train_segmenter(
    config: SegmenterTrainingConfig,
    train_views: SegmenterViews,
    eval_views: SegmenterViews,
    run_dir: Path | None = None,
    on_step: Callable[[int, int, float], None] | None = None,
) -> tuple[SemanticSegmenter, list[dict[str, float]]]:
    """Train a segmenter from scratch (seeded by ``config.optim.seed``); score ``eval_views``
    after every epoch. Returns the model (eval mode) and the history."""
    torch.manual_seed(config.optim.seed)
    model = SemanticSegmenter(config.model)
    weights = class_weights(train_views.semantic, config)

    def evaluate(m: SemanticSegmenter) -> dict[str, float]:
        c = m.config.num_classes
        predicted = predict_views(m, eval_views.rgb, eval_views.depth.astype(np.float32))
        scores = score_segmentation(predicted, eval_views.semantic, c)
        return {"val_miou": scores.miou, "val_pixel_accuracy": scores.pixel_accuracy}

    steps = -(-len(train_views) // config.optim.batch_size)
    history = train(
        model,
        config.optim,
        lambda generator: batches(
            train_views, config.optim.batch_size, generator, config.model.max_depth_m
        ),
        lambda m, batch: segmentation_loss(m, batch, weights),
        run_dir=run_dir,
        evaluate=evaluate,
        on_step=on_step,
        steps_per_epoch=steps,
    )
    return model, history


__all__ = [
    "KIND",
    "RowDepthPrior",
    "RowDepthPriorConfig",
    "SegmentationScores",
    "SegmenterEvaluation",
    "SegmenterTrainingConfig",
    "batches",
    "class_weights",
    "evaluate_segmenter",
    "fit_baseline",
    "score_segmentation",
    "segmentation_loss",
    "train_segmenter",
]
