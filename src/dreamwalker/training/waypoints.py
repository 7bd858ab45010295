"""Training and evaluation of the waypoint predictor (``dreamwalker train waypoints``).

Data: ``waypoint_data`` panoramas of the benchmark's train houses; evaluation on its val_unseen
houses, one panorama per viewpoint at a seeded random heading, scored against the graph's true
neighbours within 3 m (``waypoint_metrics``), beside the depth-only baseline
(``depth_baseline``).

Augmentation is exact: rotating the agent by whole views rolls the 12 views and the heatmap's
angle bins together, and mirroring left-right reverses both (view ``k`` -> ``-k`` with each image
flipped, angle bin ``i`` -> ``-i``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from ..checkpoint_kinds import KINDS
from ..perception.depth_baseline import DepthBaselineConfig, depth_baseline_waypoints
from ..perception.heatmap import BINS_PER_VIEW, Waypoint, waypoint_position
from ..perception.nms import NMSConfig, batch_non_max_suppression
from ..perception.waypoint_metrics import WaypointScores, score_waypoints
from ..perception.waypoints import (
    WaypointPredictor,
    check_free_space,
    predict_waypoints,
)
from ..training_configs import WaypointTrainingConfig
from ..world.scene import WorldConfig, house_scene_id, load_scene
from .loop import train
from .waypoint_data import WaypointSamples

KIND = KINDS["waypoints"].card_kind


def rotate_and_mirror(
    rgb: torch.Tensor, depth: torch.Tensor, target: torch.Tensor, shift: int, mirror: bool
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """One panorama (rgb ``[12,H,W,3]``, depth ``[12,H,W]``, target ``[120,12]``) as seen after
    mirroring the world left-right (if ``mirror``) and then turning ``shift`` views clockwise."""
    if mirror:
        views = (-torch.arange(12)).remainder(12)
        rgb, depth = rgb[views].flip(2), depth[views].flip(2)
        target = target[(-torch.arange(target.shape[0])).remainder(target.shape[0])]
    # New heading = old - shift views: new view k is old view k + shift.
    rgb, depth = torch.roll(rgb, -shift, 0), torch.roll(depth, -shift, 0)
    return rgb, depth, torch.roll(target, -shift * BINS_PER_VIEW, 0)


def augment(
    rgb: torch.Tensor, depth: torch.Tensor, target: torch.Tensor, generator: torch.Generator
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Random whole-view rotations and mirrors of a batch (rgb ``[B,12,H,W,3]``, depth
    ``[B,12,H,W]``, target ``[B,120,12]``), exact for a 12-view panorama."""
    shifts = torch.randint(0, 12, (rgb.shape[0],), generator=generator).tolist()
    mirrors = torch.randint(0, 2, (rgb.shape[0],), generator=generator).tolist()
    items = [
        rotate_and_mirror(rgb[i], depth[i], target[i], shift, bool(mirror))
        for i, (shift, mirror) in enumerate(zip(shifts, mirrors, strict=True))
    ]
    return tuple(torch.stack(parts) for parts in zip(*items, strict=True))  # type: ignore[return-value]


def batches(
    samples: WaypointSamples, batch_size: int, generator: torch.Generator, augmented: bool = True
) -> Iterator[tuple[torch.Tensor, torch.Tensor, torch.Tensor]]:
    """One shuffled epoch of ``(rgb, depth float32, target float32)`` minibatches."""
    order = torch.randperm(len(samples), generator=generator)
    for start in range(0, len(samples), batch_size):
        index = order[start : start + batch_size].numpy()
        rgb = torch.from_numpy(samples.rgb[index])
        depth = torch.from_numpy(samples.depth[index].astype(np.float32))
        target = torch.from_numpy(samples.target[index].astype(np.float32))
        if augmented:
            rgb, depth, target = augment(rgb, depth, target, generator)
        yield rgb, depth, target


def heatmap_loss(model: WaypointPredictor, batch, positive_weight: float = 0.0) -> torch.Tensor:
    """Squared error between the predicted heatmap probabilities and the Gaussian targets,
    weighted ``1 + positive_weight * target`` per cell and averaged over cells (0: plain MSE)."""
    rgb, depth, target = batch
    error = (torch.sigmoid(model(rgb, depth)) - target).square()
    return (error * (1.0 + positive_weight * target)).mean()


def navigators_for(samples: WaypointSamples, world: WorldConfig) -> dict[int, Any]:
    """The navigator of every house in ``samples``, by house seed (loads each scene once)."""
    return {
        int(seed): load_scene(house_scene_id(int(seed)), world).navigator
        for seed in np.unique(samples.house)
    }


def predict_heatmaps(
    model: WaypointPredictor, samples: WaypointSamples, batch_size: int = 32
) -> np.ndarray:
    """The model's heatmaps ``[N, 120, 12]`` of every sample (eval mode, batched)."""
    model.eval()
    heatmaps = []
    for start in range(0, len(samples), batch_size):
        observations = [
            {"rgb": samples.rgb[i], "depth": samples.depth[i].astype(np.float32)}
            for i in range(start, min(start + batch_size, len(samples)))
        ]
        predictions = predict_waypoints(model, observations, free_space_check=False)
        heatmaps += [p.heatmap for p in predictions]
    return np.stack(heatmaps) if heatmaps else np.zeros((0, 120, 12), np.float32)


def heatmap_candidates(
    heatmaps: np.ndarray,
    samples: WaypointSamples,
    nms: NMSConfig,
    free_space_margin_m: float | None,
) -> list[list[Waypoint]]:
    """NMS candidates of each heatmap, through the free-space check unless the margin is
    ``None``."""
    candidates = batch_non_max_suppression(heatmaps, nms)
    if free_space_margin_m is None:
        return candidates
    return [
        check_free_space(c, samples.depth[i].astype(np.float32), free_space_margin_m)
        for i, c in enumerate(candidates)
    ]


def score_samples(
    samples: WaypointSamples, navigators: dict[int, Any], candidates: list[list[Waypoint]]
) -> WaypointScores:
    """``candidates[i]`` (sample ``i``'s waypoints) scored against the true neighbours."""
    scores = WaypointScores()
    for i, waypoints in enumerate(candidates):
        scores = scores + score_waypoints(
            navigators[int(samples.house[i])],
            samples.position[i],
            float(samples.heading[i]),
            waypoints,
            samples.neighbours[i],
        )
    return scores


@dataclass(frozen=True)
class WaypointEvaluation:
    """Scores on the same panoramas of the learned predictor's raw NMS candidates
    (``learned_raw``), of those after the free-space check (``learned``, what agents use), and of
    the depth baseline; and the predictor's mean heatmap MSE."""

    learned: WaypointScores
    learned_raw: WaypointScores
    baseline: WaypointScores
    heatmap_mse: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "learned": self.learned.to_dict(),
            "learned_raw": self.learned_raw.to_dict(),
            "baseline": self.baseline.to_dict(),
            "heatmap_mse": self.heatmap_mse,
        }


def evaluate_predictor(
    model: WaypointPredictor,
    samples: WaypointSamples,
    world: WorldConfig,
    baseline: DepthBaselineConfig | None = None,
    navigators: dict[int, Any] | None = None,
) -> WaypointEvaluation:
    """Score ``model`` and the depth baseline on ``samples`` against their true neighbours."""
    baseline = baseline or DepthBaselineConfig()
    navigators = navigators or navigators_for(samples, world)
    heatmaps = predict_heatmaps(model, samples)
    nms = model.config.nms
    raw = heatmap_candidates(heatmaps, samples, nms, None)
    checked = heatmap_candidates(heatmaps, samples, nms, model.config.free_space_margin_m)
    trivial = [
        depth_baseline_waypoints(samples.depth[i].astype(np.float32), baseline)
        for i in range(len(samples))
    ]
    mse = (
        float(np.mean((heatmaps - samples.target.astype(np.float32)) ** 2)) if len(samples) else 0.0
    )
    return WaypointEvaluation(
        learned=score_samples(samples, navigators, checked),
        learned_raw=score_samples(samples, navigators, raw),
        baseline=score_samples(samples, navigators, trivial),
        heatmap_mse=mse,
    )


def candidate_positions(position: np.ndarray, heading: float, waypoints) -> np.ndarray:
    """Planar world positions ``[P, 2]`` of egocentric waypoints seen from ``position [3]``."""
    xz = np.array([position[0], position[2]])
    return np.array(
        [waypoint_position(xz, heading, w.angle_rad, w.distance_m) for w in waypoints]
    ).reshape(-1, 2)


def train_waypoint_predictor(
    config: WaypointTrainingConfig,
    train_samples: WaypointSamples,
    eval_samples: WaypointSamples,
    world: WorldConfig,
    run_dir: Path | None = None,
    on_step: Callable[[int, int, float], None] | None = None,
    navigators: dict[int, Any] | None = None,
) -> tuple[WaypointPredictor, list[dict[str, float]]]:
    """Train a predictor from scratch (seeded by ``config.optim.seed``); evaluate on
    ``eval_samples`` after every epoch. Returns the model (eval mode) and the history."""
    torch.manual_seed(config.optim.seed)
    model = WaypointPredictor(config.model)
    navigators = navigators or navigators_for(eval_samples, world)

    def evaluate(m: WaypointPredictor) -> dict[str, float]:
        result = evaluate_predictor(m, eval_samples, world, config.baseline, navigators)
        return {
            "val_heatmap_mse": result.heatmap_mse,
            "val_recall_within_1m": result.learned_raw.recall_within_1m,
            "val_mean_nearest_m": result.learned_raw.mean_nearest_distance_m,
            "val_navigable_share": result.learned_raw.navigable_share,
        }

    steps = -(-len(train_samples) // config.optim.batch_size)
    history = train(
        model,
        config.optim,
        lambda generator: batches(train_samples, config.optim.batch_size, generator),
        lambda m, batch: heatmap_loss(m, batch, config.positive_weight),
        run_dir=run_dir,
        evaluate=evaluate,
        on_step=on_step,
        steps_per_epoch=steps,
    )
    return model, history


__all__ = [
    "KIND",
    "WaypointEvaluation",
    "WaypointTrainingConfig",
    "augment",
    "rotate_and_mirror",
    "batches",
    "candidate_positions",
    "evaluate_predictor",
    "heatmap_candidates",
    "heatmap_loss",
    "navigators_for",
    "predict_heatmaps",
    "score_samples",
    "train_waypoint_predictor",
]
