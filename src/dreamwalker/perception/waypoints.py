"""The waypoint predictor: a panorama -> a 120 x 12 heatmap of likely waypoints -> at most 5
candidates (paper §3 "Waypoint Action Space", after Hong et al. 2022).

Per-view RGB-D features (``encoders.PanoramaEncoder``) are projected to ``d_model`` and given a
learned embedding of their view index; a small transformer mixes them, each view attending only
to itself and its two neighbours (circularly: view 0 sees views 11 and 1). Each view then
predicts the 10 angle bins it is centred on (its direction -15 deg ... +12 deg) times the 12
distance bins; the 12 slices are stitched into the ``[120, 12]`` heatmap (``heatmap.py``'s
layout). Outputs are sigmoids, trained by MSE against Gaussian targets
(``waypoint_targets.py``); ``nms.py`` turns a heatmap into candidates.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from torch import nn

from ..geometry import NUM_VIEWS
from .depth_baseline import free_distance_by_angle
from .encoders import EncoderConfig, PanoramaEncoder
from .heatmap import BINS_PER_VIEW, NUM_ANGLE_BINS, NUM_DISTANCE_BINS, Waypoint, angle_to_bin
from .nms import NMSConfig, batch_non_max_suppression


@dataclass(frozen=True)
class WaypointPredictorConfig:
    """Sizes of the waypoint predictor and its candidate selection."""

    encoder: EncoderConfig = field(default_factory=EncoderConfig)
    d_model: int = 128
    """Width of the view transformer."""
    heads: int = 4
    layers: int = 2
    dropout: float = 0.1
    nms: NMSConfig = field(default_factory=lambda: NMSConfig(min_score=0.3))
    """Candidate selection. ``min_score`` 0.3: see docs/waypoints.md for the sweep."""
    free_space_margin_m: float | None = 0.35
    """Free-space check at inference: a candidate is pulled back to this far short of the first
    obstacle the depth image shows in its direction (and dropped if that leaves less than 0.5 m);
    ``None`` turns the check off. Training is not affected."""


def neighbour_attention_mask(num_views: int = NUM_VIEWS) -> torch.Tensor:
    """``[V, V]`` bool, True where attention is *blocked*: view ``k`` may attend only to views
    ``k - 1``, ``k`` and ``k + 1`` (mod ``V``)."""
    k = torch.arange(num_views)
    gap = (k[:, None] - k[None, :]).remainder(num_views)
    allowed = (gap == 0) | (gap == 1) | (gap == num_views - 1)
    return ~allowed


class WaypointPredictor(nn.Module):
    """Panorama -> heatmap logits ``[B, 120, 12]`` (``forward``) or probabilities (``heatmap``)."""

    def __init__(self, config: WaypointPredictorConfig):
        super().__init__()
        self.config = config
        self.encoder = PanoramaEncoder(config.encoder)
        self.project = nn.Linear(config.encoder.view_dim, config.d_model)
        self.view_embedding = nn.Parameter(torch.zeros(NUM_VIEWS, config.d_model))
        nn.init.normal_(self.view_embedding, std=0.02)
        layer = nn.TransformerEncoderLayer(
            config.d_model,
            config.heads,
            dim_feedforward=2 * config.d_model,
            dropout=config.dropout,
            batch_first=True,
            norm_first=True,
        )
        self.transformer = nn.TransformerEncoder(layer, config.layers, enable_nested_tensor=False)
        self.head = nn.Sequential(
            nn.LayerNorm(config.d_model),
            nn.Linear(config.d_model, config.d_model),
            nn.ReLU(inplace=True),
            nn.Linear(config.d_model, BINS_PER_VIEW * NUM_DISTANCE_BINS),
        )
        self.register_buffer("attention_mask", neighbour_attention_mask(), persistent=False)

    def forward(self, rgb: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        """rgb ``[B, 12, H, W, 3]`` uint8, depth ``[B, 12, H, W]`` metres -> logits ``[B, 120, 12]``."""
        views = self.encoder(rgb, depth)
        return self.logits_from_view_features(views)

    def logits_from_view_features(self, views: torch.Tensor) -> torch.Tensor:
        """Per-view encoder features ``[B, 12, D]`` -> heatmap logits ``[B, 120, 12]``."""
        x = self.project(views) + self.view_embedding
        x = self.transformer(x, mask=self.attention_mask)
        per_view = self.head(x).reshape(x.shape[0], NUM_VIEWS * BINS_PER_VIEW, NUM_DISTANCE_BINS)
        # Row 10 k + o of ``per_view`` (o = 0..9) is view k's bin offset o - 5, i.e. angle bin
        # 10 k + o - 5: rolling by -5 puts angle bin i at row i.
        return torch.roll(per_view, shifts=-(BINS_PER_VIEW // 2), dims=1)

    @torch.no_grad()
    def heatmap(self, rgb: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        """Probabilities ``[B, 120, 12]`` in [0, 1]."""
        return torch.sigmoid(self.forward(rgb, depth))


@dataclass(frozen=True)
class WaypointPrediction:
    """The predictor's output for one panorama: ``heatmap [120, 12]`` float32, its ``candidates``
    (at most ``NMSConfig.max_candidates``, best first), the pooled panorama ``feature [D]`` and
    the per-view features ``view_features [12, D]`` it is the mean of."""

    heatmap: np.ndarray
    candidates: list[Waypoint]
    feature: np.ndarray
    view_features: np.ndarray


def _as_batch(observations: Mapping[str, Any] | list[Mapping[str, Any]]):
    items = [observations] if isinstance(observations, Mapping) else list(observations)
    rgb = torch.from_numpy(np.stack([np.asarray(o["rgb"]) for o in items]))
    depth = torch.from_numpy(np.stack([np.asarray(o["depth"], dtype=np.float32) for o in items]))
    return rgb, depth


def check_free_space(
    candidates: list[Waypoint], depth: np.ndarray, margin_m: float, min_distance_m: float = 0.5
) -> list[Waypoint]:
    """Pull each candidate back to ``margin_m`` short of the first obstacle that ``depth``
    (``[12, H, W]`` metres) shows in its direction (``depth_baseline.free_distance_by_angle``);
    drop those left nearer than ``min_distance_m``. Order and scores are kept."""
    free = free_distance_by_angle(np.asarray(depth, dtype=np.float32))
    kept = []
    for w in candidates:
        limit = float(free[angle_to_bin(w.angle_rad)]) - margin_m
        distance = min(w.distance_m, limit)
        if distance >= min_distance_m:
            kept.append(Waypoint(w.angle_rad, distance, w.score))
    return kept


@torch.no_grad()
def predict_waypoints(
    model: WaypointPredictor,
    observations: Mapping[str, Any] | list[Mapping[str, Any]],
    free_space_check: bool = True,
) -> list[WaypointPrediction]:
    """Heatmaps, candidates and panorama features for one observation mapping (``rgb``,
    ``depth``) or a list of them, in one batched forward pass (the model must be in eval mode).

    Candidates are the heatmap's NMS peaks, then (unless ``free_space_check`` is off or the
    config's ``free_space_margin_m`` is ``None``) passed through ``check_free_space``."""
    rgb, depth = _as_batch(observations)
    views = model.encoder(rgb, depth)
    heatmaps = torch.sigmoid(model.logits_from_view_features(views)).numpy()
    view_features = views.numpy()
    features = view_features.mean(axis=1)
    candidates = batch_non_max_suppression(heatmaps, model.config.nms)
    margin = model.config.free_space_margin_m
    if free_space_check and margin is not None:
        depths = depth.numpy()
        candidates = [check_free_space(c, depths[i], margin) for i, c in enumerate(candidates)]
    return [
        WaypointPrediction(heatmaps[i], candidates[i], features[i], view_features[i])
        for i in range(len(heatmaps))
    ]


__all__ = [
    "NUM_ANGLE_BINS",
    "WaypointPrediction",
    "check_free_space",
    "WaypointPredictor",
    "WaypointPredictorConfig",
    "neighbour_attention_mask",
    "predict_waypoints",
]
