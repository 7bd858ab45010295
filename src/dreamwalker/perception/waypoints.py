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
from .encoders import EncoderConfig, PanoramaEncoder
from .heatmap import BINS_PER_VIEW, NUM_ANGLE_BINS, NUM_DISTANCE_BINS, Waypoint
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
    nms: NMSConfig = field(default_factory=NMSConfig)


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
    (at most ``NMSConfig.max_candidates``, best first) and the pooled panorama ``feature [D]``."""

    heatmap: np.ndarray
    candidates: list[Waypoint]
    feature: np.ndarray


def _as_batch(observations: Mapping[str, Any] | list[Mapping[str, Any]]):
    items = [observations] if isinstance(observations, Mapping) else list(observations)
    rgb = torch.from_numpy(np.stack([np.asarray(o["rgb"]) for o in items]))
    depth = torch.from_numpy(np.stack([np.asarray(o["depth"], dtype=np.float32) for o in items]))
    return rgb, depth


@torch.no_grad()
def predict_waypoints(
    model: WaypointPredictor, observations: Mapping[str, Any] | list[Mapping[str, Any]]
) -> list[WaypointPrediction]:
    """Heatmaps, candidates and panorama features for one observation mapping (``rgb``,
    ``depth``) or a list of them, in one batched forward pass (the model must be in eval mode)."""
    rgb, depth = _as_batch(observations)
    views = model.encoder(rgb, depth)
    heatmaps = torch.sigmoid(model.logits_from_view_features(views)).numpy()
    features = views.mean(dim=1).numpy()
    candidates = batch_non_max_suppression(heatmaps, model.config.nms)
    return [
        WaypointPrediction(heatmaps[i], candidates[i], features[i]) for i in range(len(heatmaps))
    ]


__all__ = [
    "NUM_ANGLE_BINS",
    "WaypointPrediction",
    "WaypointPredictor",
    "WaypointPredictorConfig",
    "neighbour_attention_mask",
    "predict_waypoints",
]
