"""The semantic segmenter: RGB-D views -> per-pixel semantic class ids (paper §3.1, RedNet).

The paper follows Pathdreamer and predicts the semantics of a real observation with RedNet
(Jiang et al. 2018) from RGB-D. Ours keeps RedNet's shape in a small, from-scratch network:

- two encoder branches, one for RGB and one for depth, of ``len(channels)`` stages; stage 0
  works at ``1 / stem_stride`` of the view's resolution, every later stage halves it. After each stage the depth branch's
  features are added into the RGB branch (RedNet's fusion), and the fused map is kept as a skip;
- a decoder that upsamples the deepest fused map stage by stage (bilinear x2, 3x3 conv), adds
  the skip of that scale (through a 1x1 projection) and refines it with a 3x3 conv block;
- a 1x1 head to ``num_classes`` logits per pixel, upsampled (bilinear) to the view's size when
  the stem strides (the default: a full-resolution stage 0 costs about 3x the time on a CPU for
  little gain at 64-pixel views).

Inputs per view (DESIGN.md, "Panorama"): RGB uint8 ``[H, W, 3]`` and depth float32 metres
``[H, W]`` (0 = no hit within the range). The depth branch sees three channels: depth as a
fraction of ``max_depth_m`` (no hit read as 1), a no-hit mask, and the pixel's row as -1 (top)
.. +1 (bottom) -- views are level, so a row is an elevation angle, which separates floor from
ceiling where depth alone cannot. Any view size works (odd sizes too): every upsampling goes to
the size of its skip.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from ..geometry import NUM_VIEWS
from ..world.semantics import NUM_SEMANTIC_CLASSES

DEPTH_CHANNELS = 3
"""Channels of the depth branch's input: depth fraction, no-hit mask, row coordinate."""


@dataclass(frozen=True)
class SegmenterConfig:
    """Sizes of the segmenter."""

    channels: tuple[int, ...] = (16, 32, 48, 64)
    """Width of each encoder stage; stage 0 is at ``1 / stem_stride`` of the view's size, each
    later one at half the previous (so the deepest map is ``H / (stem_stride * 2**(len - 1))``)."""
    stem_stride: int = 2
    """Stride of stage 0's first conv: 1 (full resolution) or 2."""
    num_classes: int = NUM_SEMANTIC_CLASSES
    """Semantic classes (``world.semantics``); class ids are ``0 .. num_classes - 1``."""
    max_depth_m: float = 10.0
    """Depth is divided by this; 0 (no hit) and anything beyond read as 1."""
    batch_size: int = 48
    """Views per forward pass in ``predict_views`` (inference only)."""

    def __post_init__(self) -> None:
        if not self.channels or any(c < 1 for c in self.channels):
            raise ValueError(
                f"SegmenterConfig.channels must be positive widths, got {self.channels}"
            )
        if self.stem_stride not in (1, 2):
            raise ValueError(f"SegmenterConfig.stem_stride must be 1 or 2, got {self.stem_stride}")
        if self.num_classes < 2:
            raise ValueError(f"SegmenterConfig.num_classes must be >= 2, got {self.num_classes}")
        if self.max_depth_m <= 0:
            raise ValueError(f"SegmenterConfig.max_depth_m must be > 0, got {self.max_depth_m}")


def _conv_block(in_channels: int, out_channels: int, stride: int = 1) -> nn.Sequential:
    """3x3 conv (no bias), batch norm, ReLU."""
    return nn.Sequential(
        nn.Conv2d(in_channels, out_channels, 3, stride=stride, padding=1, bias=False),
        nn.BatchNorm2d(out_channels),
        nn.ReLU(inplace=True),
    )


class _Branch(nn.Module):
    """One encoder branch: per stage a 3x3 conv of stride ``stem_stride`` (stage 0) or 2 (the
    others) and a 3x3 conv; ``stages[i]`` is stage ``i``."""

    def __init__(self, in_channels: int, channels: tuple[int, ...], stem_stride: int):
        super().__init__()
        first = _conv_block(in_channels, channels[0], stem_stride)
        stages = [nn.Sequential(first, _conv_block(channels[0], channels[0]))]
        for previous, width in zip(channels[:-1], channels[1:], strict=True):
            stages.append(nn.Sequential(_conv_block(previous, width, 2), _conv_block(width, width)))
        self.stages = nn.ModuleList(stages)


class _UpStage(nn.Module):
    """Decoder stage: upsample to the skip's size, 3x3 conv to the skip's width, add the skip
    (1x1 projected), refine with a 3x3 conv block."""

    def __init__(self, in_channels: int, skip_channels: int):
        super().__init__()
        self.reduce = _conv_block(in_channels, skip_channels)
        self.skip = nn.Conv2d(skip_channels, skip_channels, 1)
        self.refine = _conv_block(skip_channels, skip_channels)

    def forward(self, x: torch.Tensor, skip: torch.Tensor) -> torch.Tensor:
        x = F.interpolate(x, size=skip.shape[-2:], mode="bilinear", align_corners=False)
        return self.refine(self.reduce(x) + self.skip(skip))


class SemanticSegmenter(nn.Module):
    """The RGB-D encoder-decoder of the module docstring.

    ``forward(rgb [N, 3, H, W] float, depth [N, 3, H, W] float)`` -> logits
    ``[N, num_classes, H, W]``; build the inputs with ``prepare_inputs``. For numpy views use
    ``predict_views`` / ``predict_panorama``.
    """

    def __init__(self, config: SegmenterConfig | None = None):
        super().__init__()
        self.config = config or SegmenterConfig()
        channels = self.config.channels
        self.rgb = _Branch(3, channels, self.config.stem_stride)
        self.depth = _Branch(DEPTH_CHANNELS, channels, self.config.stem_stride)
        self.up = nn.ModuleList(
            _UpStage(channels[i + 1], channels[i]) for i in reversed(range(len(channels) - 1))
        )
        self.head = nn.Conv2d(channels[0], self.config.num_classes, 1)

    def forward(self, rgb: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        skips = []
        x, d = rgb, depth
        for rgb_stage, depth_stage in zip(self.rgb.stages, self.depth.stages, strict=True):
            d = depth_stage(d)
            x = rgb_stage(x) + d
            skips.append(x)
        x = skips.pop()
        for stage in self.up:
            x = stage(x, skips.pop())
        logits = self.head(x)
        if logits.shape[-2:] != rgb.shape[-2:]:
            logits = F.interpolate(
                logits, size=rgb.shape[-2:], mode="bilinear", align_corners=False
            )
        return logits


def prepare_inputs(
    rgb: torch.Tensor, depth: torch.Tensor, max_depth_m: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """Network inputs from views: rgb ``[N, H, W, 3]`` uint8, depth ``[N, H, W]`` metres (0 = no
    hit) -> rgb ``[N, 3, H, W]`` in -0.5 .. 0.5 and depth ``[N, 3, H, W]`` (depth fraction with no
    hit read as 1, no-hit mask 0/1, row coordinate -1 .. 1)."""
    if rgb.ndim != 4 or rgb.shape[-1] != 3 or depth.shape != rgb.shape[:3]:
        raise ValueError(
            f"expected rgb [N, H, W, 3] and depth [N, H, W], got {tuple(rgb.shape)} and "
            f"{tuple(depth.shape)}"
        )
    n, h, w = depth.shape
    x = rgb.permute(0, 3, 1, 2).float().div(255.0).sub(0.5)
    metres = depth.float()
    no_hit = (metres <= 0).float()
    fraction = torch.where(metres > 0, metres / max_depth_m, torch.ones_like(metres)).clamp(max=1.0)
    rows = torch.linspace(-1.0, 1.0, h) if h > 1 else torch.zeros(1)
    row = rows.view(1, h, 1).expand(n, h, w)
    return x, torch.stack([fraction, no_hit, row], dim=1)


@torch.no_grad()
def predict_views(model: SemanticSegmenter, rgb: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """Class ids ``[N, H, W]`` int16 of views rgb ``[N, H, W, 3]`` uint8 and depth ``[N, H, W]``
    float32 metres (0 = no hit), in batches of ``model.config.batch_size``. The model is put in
    eval mode."""
    rgb = np.asarray(rgb)
    depth = np.asarray(depth)
    if rgb.dtype != np.uint8:
        raise ValueError(f"rgb must be uint8 [N, H, W, 3], got {rgb.dtype}")
    model.eval()
    out = np.empty(depth.shape, dtype=np.int16)
    step = max(1, model.config.batch_size)
    for start in range(0, len(rgb), step):
        stop = start + step
        x, d = prepare_inputs(
            torch.from_numpy(rgb[start:stop]),
            torch.from_numpy(depth[start:stop].astype(np.float32, copy=False)),
            model.config.max_depth_m,
        )
        out[start:stop] = model(x, d).argmax(dim=1).to(torch.int16).numpy()
    return out


def predict_view(model: SemanticSegmenter, rgb: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """Class ids ``[H, W]`` int16 of one view (rgb ``[H, W, 3]`` uint8, depth ``[H, W]`` float32
    metres, 0 = no hit)."""
    return predict_views(model, np.asarray(rgb)[None], np.asarray(depth)[None])[0]


def predict_panorama(model: SemanticSegmenter, rgb: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """Class ids ``[12, H, W]`` int16 of a panorama (rgb ``[12, H, W, 3]`` uint8, depth
    ``[12, H, W]`` float32 metres, 0 = no hit), as the renderer's ``semantic`` channel."""
    if np.shape(rgb)[0] != NUM_VIEWS:
        raise ValueError(f"expected a {NUM_VIEWS}-view panorama, got rgb {np.shape(rgb)}")
    return predict_views(model, rgb, depth)


__all__ = [
    "DEPTH_CHANNELS",
    "SegmenterConfig",
    "SemanticSegmenter",
    "predict_panorama",
    "predict_view",
    "predict_views",
    "prepare_inputs",
]
