"""Panorama encoders: small CNNs in plain torch for the RGB and the depth of each view.

The paper encodes RGB with an ImageNet ResNet-18 and depth with a PointGoal ResNet-50. No such
weights exist offline, so ours are small CNNs trained from scratch. They are trained end to end
by the waypoint task (``training/waypoints.py``) and shipped inside the waypoint predictor's
checkpoint; later parts reuse the trained encoder frozen as the panorama feature of the
environment graph (``PanoramaEncoder.pooled``).

Inputs follow DESIGN.md's panorama layout: ``rgb [B, 12, H, W, 3]`` uint8 and ``depth [B, 12, H, W]``
float32 metres (0 = nothing within range, read as the range itself). Views are resized to
``EncoderConfig.input_size_px`` first, so one encoder serves any render size.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from ..geometry import NUM_VIEWS


@dataclass(frozen=True)
class EncoderConfig:
    """Sizes of the per-view CNNs."""

    input_size_px: int = 64
    """Views are resized (area interpolation) to this square size before encoding."""
    rgb_channels: tuple[int, ...] = (16, 32, 64, 64)
    """Output channels of the RGB CNN's stride-2 conv blocks."""
    depth_channels: tuple[int, ...] = (16, 32, 64, 64)
    """Output channels of the depth CNN's stride-2 conv blocks."""
    rgb_dim: int = 64
    """RGB feature size per view."""
    depth_dim: int = 64
    """Depth feature size per view."""
    max_depth_m: float = 10.0
    """Depth is divided by this (and 0 = no hit becomes 1.0)."""
    spatial_head: bool = True
    """Flatten the last feature map into the linear head (keeps *where* in the view things are,
    which the waypoint heatmap needs) instead of averaging it away."""

    @property
    def view_dim(self) -> int:
        """Feature size per view: RGB and depth features concatenated."""
        return self.rgb_dim + self.depth_dim


class ViewCNN(nn.Module):
    """Stride-2 3x3 conv blocks (conv, batch norm, ReLU) and a linear layer over the last
    feature map, flattened (``spatial=True``) or averaged: ``[N, C, S, S]`` -> ``[N, out_dim]``.
    ``size_px`` is the input side S (needed for the flattened size)."""

    def __init__(
        self,
        in_channels: int,
        channels: tuple[int, ...],
        out_dim: int,
        size_px: int = 64,
        spatial: bool = False,
    ):
        super().__init__()
        layers: list[nn.Module] = []
        previous = in_channels
        for width in channels:
            layers += [
                nn.Conv2d(previous, width, 3, stride=2, padding=1, bias=False),
                nn.BatchNorm2d(width),
                nn.ReLU(inplace=True),
            ]
            previous = width
        self.body = nn.Sequential(*layers)
        self.spatial = spatial
        side = size_px
        for _ in channels:
            side = (side + 1) // 2
        self.head = nn.Linear(previous * side * side if spatial else previous, out_dim)

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        maps = self.body(images)
        return self.head(maps.flatten(1) if self.spatial else maps.mean(dim=(2, 3)))


def prepare_rgb(rgb: torch.Tensor, size_px: int) -> torch.Tensor:
    """``[B, V, H, W, 3]`` uint8 -> ``[B*V, 3, size, size]`` float in [-0.5, 0.5]."""
    b, v, h, w, _ = rgb.shape
    x = rgb.reshape(b * v, h, w, 3).permute(0, 3, 1, 2).float().div_(255.0).sub_(0.5)
    return _resize(x, size_px)


def prepare_depth(depth: torch.Tensor, size_px: int, max_depth_m: float) -> torch.Tensor:
    """``[B, V, H, W]`` metres -> ``[B*V, 1, size, size]`` in [0, 1]; 0 (no hit) reads as 1."""
    b, v, h, w = depth.shape
    x = depth.reshape(b * v, 1, h, w).float()
    x = (
        torch.where(x <= 0, torch.full_like(x, max_depth_m), x).clamp_(max=max_depth_m)
        / max_depth_m
    )
    return _resize(x, size_px)


def _resize(x: torch.Tensor, size_px: int) -> torch.Tensor:
    if x.shape[-1] == size_px and x.shape[-2] == size_px:
        return x
    return F.interpolate(x, size=(size_px, size_px), mode="area")


class PanoramaEncoder(nn.Module):
    """Per-view RGB and depth CNNs; ``forward`` gives ``[B, 12, view_dim]`` features."""

    def __init__(self, config: EncoderConfig):
        super().__init__()
        self.config = config
        size, spatial = config.input_size_px, config.spatial_head
        self.rgb = ViewCNN(3, config.rgb_channels, config.rgb_dim, size, spatial)
        self.depth = ViewCNN(1, config.depth_channels, config.depth_dim, size, spatial)

    def forward(self, rgb: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        """rgb ``[B, 12, H, W, 3]`` uint8, depth ``[B, 12, H, W]`` metres -> ``[B, 12, D]``."""
        if rgb.shape[:2] != depth.shape[:2] or rgb.shape[1] != NUM_VIEWS:
            raise ValueError(
                f"expected rgb [B, {NUM_VIEWS}, H, W, 3] and depth [B, {NUM_VIEWS}, H, W], got "
                f"{tuple(rgb.shape)} and {tuple(depth.shape)}"
            )
        b, v = rgb.shape[:2]
        size = self.config.input_size_px
        rgb_features = self.rgb(prepare_rgb(rgb, size)).reshape(b, v, -1)
        depth_features = self.depth(prepare_depth(depth, size, self.config.max_depth_m))
        return torch.cat([rgb_features, depth_features.reshape(b, v, -1)], dim=-1)

    @torch.no_grad()
    def pooled(self, rgb: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        """The panorama feature ``[B, D]``: per-view features averaged over the 12 views (a
        rotation-invariant summary, the environment graph's node embedding)."""
        return self.forward(rgb, depth).mean(dim=1)


__all__ = ["EncoderConfig", "PanoramaEncoder", "ViewCNN", "prepare_depth", "prepare_rgb"]
