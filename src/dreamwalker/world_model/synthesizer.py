"""The scene synthesizer (SS, paper section 3.1 and supplement "Details of World Model"): from a
panorama observed (or imagined) at one pose, a panorama at a nearby pose.

It works as Pathdreamer does, in two stages, on equirectangular panoramas (``projection``):

1. **Guidance.** The source panorama is unprojected to a point cloud with its range and
   reprojected at the target pose with a z-buffer (``projection.reproject``, 1-pixel splats):
   sparse guidance RGB, range and semantics, and a mask of where a point landed. The source
   itself is turned to the target's heading, so both inputs look the same way.
2. **Structure stage.** A U-Net reads the guidance (semantics, range, mask), the turned source
   (semantics, range, what it covers), the source's offset seen along each pixel's direction and
   the latitude, and predicts semantic logits and the range at the target.
3. **Image stage.** A second U-Net reads the predicted structure (class probabilities, range),
   the guidance RGB and mask, the turned source RGB and the same offset and latitude channels,
   and predicts RGB.

Both stages start out trusting the guidance where it exists: the guidance class adds a learned
weight (initially ``guidance_logit``) to its logit, and the range and RGB are blends
``gate * guidance + (1 - gate) * prediction`` on guided pixels, with gates the stages predict
(biased toward the guidance at first). Where the guidance is wrong (a background point showing
through a gap in the foreground) the network learns to close the gate.

Every convolution pads circularly in longitude (column ``W - 1`` touches column 0) and by
replication in latitude. The imagined panorama has the same form as the source
(``EquirectBatch``), so imagination can go on from an imagined panorama (multi-step).

Pathdreamer trains its image stage as a GAN with perceptual losses; we have no pretrained
feature network offline and a CPU budget, so both stages train with plain losses (cross-entropy
for semantics, L1 for range and RGB). The images come out blurrier than a GAN's.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from .projection import (
    equirect_angles,
    eye_positions,
    reproject,
    turn_equirect,
    unproject,
    world_directions,
)


@dataclass(frozen=True)
class SynthesizerConfig:
    """Sizes of the scene synthesizer."""

    height_px: int = 64
    """Rows of the equirectangular panoramas it works on (columns = 2 x rows)."""
    num_classes: int = 32
    """Semantic classes (``world.semantics``; 0 = nothing hit)."""
    semantic_embedding: int = 8
    """Width of the learned embedding of an input class id."""
    structure_channels: tuple[int, ...] = (16, 32, 64, 96)
    """U-Net widths per level of the structure stage (one 2x downsampling between levels)."""
    image_channels: tuple[int, ...] = (16, 32, 64, 96)
    """U-Net widths per level of the image stage."""
    max_range_m: float = 10.0
    """Ranges are read and predicted as a fraction of this."""
    offset_scale_m: float = 3.0
    """The source's offset channels are in units of this many metres."""
    splat_px: int = 1
    """Splat radius of the reprojected guidance points (``projection.reproject``)."""
    camera_height_m: float = 1.25
    """Camera height above the floor position (the world's ``RenderConfig``)."""
    guidance_logit: float = 4.0
    """Initial weight added to the guidance class's logit on guided pixels."""
    guidance_gate_bias: float = 2.0
    """Initial bias of the range and RGB gates (sigmoid(2) = 0.88 toward the guidance)."""

    def __post_init__(self) -> None:
        for name in ("structure_channels", "image_channels"):
            levels = len(getattr(self, name))
            if levels < 1:
                raise ValueError(f"{name} needs at least one level")
            if self.height_px % (2 ** (levels - 1)):
                raise ValueError(
                    f"height_px {self.height_px} must be divisible by 2^(levels-1) = "
                    f"{2 ** (levels - 1)} for {name} {getattr(self, name)}"
                )


@dataclass(frozen=True)
class EquirectBatch:
    """Equirectangular panoramas with their poses (torch, batch ``B``, ``[H, W] = [H, 2H]``).

    rgb: ``[B, H, W, 3]`` float32 in 0..1; range_m: ``[B, H, W]`` float32 metres (0 = nothing
    known); semantic: ``[B, H, W]`` int64 class ids; valid: ``[B, H, W]`` bool, the pixels the
    panorama observes (the views' coverage); position: ``[B, 3]`` float32 floor position in the
    world frame (metres); heading: ``[B]`` float32 world heading (rad).
    """

    rgb: torch.Tensor
    range_m: torch.Tensor
    semantic: torch.Tensor
    valid: torch.Tensor
    position: torch.Tensor
    heading: torch.Tensor

    def __len__(self) -> int:
        return int(self.rgb.shape[0])

    def index(self, rows) -> EquirectBatch:
        """The panoramas at ``rows`` (an int tensor, list or slice)."""
        return EquirectBatch(*(t[rows] for t in self.tensors()))

    def tensors(self) -> tuple[torch.Tensor, ...]:
        return (self.rgb, self.range_m, self.semantic, self.valid, self.position, self.heading)

    @staticmethod
    def concatenate(parts: list[EquirectBatch]) -> EquirectBatch:
        return EquirectBatch(
            *(torch.cat(ts) for ts in zip(*(p.tensors() for p in parts), strict=True))
        )


@dataclass(frozen=True)
class SynthesizerInputs:
    """What the network reads at the target pose (all ``[B, H, W]`` unless noted).

    guidance: the reprojected source (``projection.Reprojection``: range_m, values =
    rgb + class id ``[B, H, W, 4]``, mask); source: the source turned to the target heading;
    offset: ``[B, 2, H, W]`` the source eye minus the target eye, along and across each pixel's
    horizontal direction, in units of ``offset_scale_m``.
    """

    guidance_rgb: torch.Tensor
    guidance_range_m: torch.Tensor
    guidance_semantic: torch.Tensor
    guidance_mask: torch.Tensor
    source_rgb: torch.Tensor
    source_range_m: torch.Tensor
    source_semantic: torch.Tensor
    source_valid: torch.Tensor
    offset: torch.Tensor


@dataclass(frozen=True)
class SynthesizerOutput:
    """semantic_logits ``[B, C, H, W]``; range_fraction ``[B, H, W]`` in 0..1 (x max range);
    rgb ``[B, 3, H, W]`` in 0..1."""

    semantic_logits: torch.Tensor
    range_fraction: torch.Tensor
    rgb: torch.Tensor


def _pad(x: torch.Tensor) -> torch.Tensor:
    """Pad one pixel: circular in width (longitude), replicated in height (latitude)."""
    return F.pad(F.pad(x, (1, 1, 0, 0), mode="circular"), (0, 0, 1, 1), mode="replicate")


class _Block(nn.Module):
    """Two 3x3 convolutions with circular longitude padding, GroupNorm and SiLU."""

    def __init__(self, in_channels: int, out_channels: int):
        super().__init__()
        groups = max(1, min(8, out_channels // 4))
        self.conv1 = nn.Conv2d(in_channels, out_channels, 3)
        self.norm1 = nn.GroupNorm(groups, out_channels)
        self.conv2 = nn.Conv2d(out_channels, out_channels, 3)
        self.norm2 = nn.GroupNorm(groups, out_channels)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = F.silu(self.norm1(self.conv1(_pad(x))))
        return F.silu(self.norm2(self.conv2(_pad(x))))


class PanoramaUNet(nn.Module):
    """A U-Net over equirectangular maps ``[B, in, H, W] -> [B, out, H, W]`` with 2x average
    pooling between levels and nearest upsampling back."""

    def __init__(self, in_channels: int, out_channels: int, widths: tuple[int, ...]):
        super().__init__()
        self.down = nn.ModuleList()
        previous = in_channels
        for width in widths:
            self.down.append(_Block(previous, width))
            previous = width
        self.up = nn.ModuleList(
            _Block(widths[i + 1] + widths[i], widths[i]) for i in reversed(range(len(widths) - 1))
        )
        self.head = nn.Conv2d(widths[0], out_channels, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        skips = []
        for level, block in enumerate(self.down):
            if level:
                x = F.avg_pool2d(x, 2)
            x = block(x)
            skips.append(x)
        skips.pop()
        for block in self.up:
            skip = skips.pop()
            x = F.interpolate(x, size=skip.shape[-2:], mode="nearest")
            x = block(torch.cat([x, skip], dim=1))
        return self.head(x)


class SceneSynthesizer(nn.Module):
    """The two-stage synthesizer (see the module docstring)."""

    def __init__(self, config: SynthesizerConfig):
        super().__init__()
        self.config = config
        e = config.semantic_embedding
        self.embed = nn.Embedding(config.num_classes, e)
        # guidance: class, range, mask; source: class, range, valid; offset 2; latitude 1.
        # Outputs: logits, range, range gate.
        self.structure = PanoramaUNet(2 * e + 7, config.num_classes + 2, config.structure_channels)
        # probabilities, range; guidance rgb + mask; source rgb + valid; offset 2; latitude 1.
        # Outputs: rgb, rgb gate.
        self.image = PanoramaUNet(config.num_classes + 12, 4, config.image_channels)
        self.guidance_weight = nn.Parameter(torch.tensor(float(config.guidance_logit)))
        with torch.no_grad():
            self.structure.head.bias[config.num_classes + 1] = config.guidance_gate_bias
            self.image.head.bias[3] = config.guidance_gate_bias
        _, lat = equirect_angles(config.height_px)
        self.register_buffer(
            "latitude", torch.sin(torch.from_numpy(lat).float())[:, None], persistent=False
        )

    @torch.no_grad()
    def prepare(
        self, source: EquirectBatch, target_position: torch.Tensor, target_heading: torch.Tensor
    ) -> SynthesizerInputs:
        """Guidance and turned source at targets ``target_position [B, 3]`` (floor, metres),
        ``target_heading [B]`` (rad). Not differentiable (a geometric step)."""
        h = self.config.height_px
        if source.rgb.shape[1] != h:
            raise ValueError(f"panoramas have {source.rgb.shape[1]} rows, the model {h}")
        height = self.config.camera_height_m
        target_position = target_position.to(torch.float32)
        target_heading = target_heading.to(torch.float32)
        source_eye = eye_positions(source.position, height)
        target_eye = eye_positions(target_position, height)
        b = len(source)
        points = unproject(source.range_m, source_eye, source.heading).reshape(b, -1, 3)
        has_range = (source.range_m > 0) & source.valid
        values = torch.cat([source.rgb, source.semantic[..., None].to(torch.float32)], dim=-1)
        guidance = reproject(
            points,
            has_range.reshape(b, -1),
            values.reshape(b, -1, 4),
            target_eye,
            target_heading,
            h,
            splat_px=self.config.splat_px,
        )
        turn = target_heading - source.heading
        directions = world_directions(h, target_heading)  # [B, H, W, 3]
        horizontal = F.normalize(directions[..., [0, 2]], dim=-1)
        d = (source_eye - target_eye)[:, [0, 2]][:, None, None, :]
        along = (horizontal * d).sum(-1)
        across = horizontal[..., 0] * d[..., 1] - horizontal[..., 1] * d[..., 0]
        offset = torch.stack([along, across], dim=1) / self.config.offset_scale_m
        return SynthesizerInputs(
            guidance_rgb=guidance.values[..., :3],
            guidance_range_m=guidance.range_m,
            guidance_semantic=guidance.values[..., 3].round().long(),
            guidance_mask=guidance.mask,
            source_rgb=turn_equirect(source.rgb, turn),
            source_range_m=turn_equirect(source.range_m, turn),
            source_semantic=turn_equirect(source.semantic, turn),
            source_valid=turn_equirect(source.valid, turn),
            offset=offset,
        )

    def forward(self, inputs: SynthesizerInputs) -> SynthesizerOutput:
        c = self.config
        b, h, w = inputs.guidance_mask.shape
        latitude = self.latitude.expand(b, 1, h, w)
        g_mask = inputs.guidance_mask[:, None].float()
        s_valid = inputs.source_valid[:, None].float()
        structure_in = torch.cat(
            [
                self.embed(inputs.guidance_semantic).permute(0, 3, 1, 2) * g_mask,
                (inputs.guidance_range_m / c.max_range_m)[:, None],
                g_mask,
                self.embed(inputs.source_semantic).permute(0, 3, 1, 2) * s_valid,
                (inputs.source_range_m / c.max_range_m)[:, None],
                s_valid,
                inputs.offset,
                latitude,
            ],
            dim=1,
        )
        structure = self.structure(structure_in)
        guided = F.one_hot(inputs.guidance_semantic.clamp(0, c.num_classes - 1), c.num_classes)
        guided = guided.permute(0, 3, 1, 2).float() * g_mask
        logits = structure[:, : c.num_classes] + self.guidance_weight * guided
        g_range = (inputs.guidance_range_m / c.max_range_m).clamp(0, 1)
        range_gate = torch.sigmoid(structure[:, c.num_classes + 1]) * g_mask[:, 0]
        range_fraction = range_gate * g_range + (1 - range_gate) * torch.sigmoid(
            structure[:, c.num_classes]
        )
        image_in = torch.cat(
            [
                torch.softmax(logits, dim=1),
                range_fraction[:, None],
                inputs.guidance_rgb.permute(0, 3, 1, 2),
                g_mask,
                inputs.source_rgb.permute(0, 3, 1, 2),
                s_valid,
                inputs.offset,
                latitude,
            ],
            dim=1,
        )
        image = self.image(image_in)
        rgb_gate = torch.sigmoid(image[:, 3:4]) * g_mask
        guidance_rgb = inputs.guidance_rgb.permute(0, 3, 1, 2)
        rgb = rgb_gate * guidance_rgb + (1 - rgb_gate) * torch.sigmoid(image[:, :3])
        return SynthesizerOutput(logits, range_fraction, rgb)

    def imagined(
        self,
        output: SynthesizerOutput,
        inputs: SynthesizerInputs,
        target_position: torch.Tensor,
        target_heading: torch.Tensor,
    ) -> EquirectBatch:
        """The network's output as a panorama at the target (observing what the source's views
        cover, turned to the target heading)."""
        valid = inputs.source_valid
        zero = torch.zeros((), dtype=torch.float32)
        return EquirectBatch(
            rgb=torch.where(valid[..., None], output.rgb.permute(0, 2, 3, 1), zero),
            range_m=torch.where(valid, output.range_fraction * self.config.max_range_m, zero),
            # max(dim=1).indices: the argmax over classes (ties to the lower class, as argmax),
            # about 1.3x faster here than a channels-last copy and its argmax, 1.8x than
            # argmax(dim=1).
            semantic=torch.where(valid, output.semantic_logits.max(dim=1).indices, 0),
            valid=valid,
            position=target_position.to(torch.float32),
            heading=target_heading.to(torch.float32),
        )

    @torch.no_grad()
    def synthesize(
        self, source: EquirectBatch, target_position: torch.Tensor, target_heading: torch.Tensor
    ) -> EquirectBatch:
        """Imagine the panoramas at ``target_position [B, 3]``, ``target_heading [B]``."""
        inputs = self.prepare(source, target_position, target_heading)
        return self.imagined(self(inputs), inputs, target_position, target_heading)


__all__ = [
    "EquirectBatch",
    "PanoramaUNet",
    "SceneSynthesizer",
    "SynthesizerConfig",
    "SynthesizerInputs",
    "SynthesizerOutput",
    "guidance_panorama",
]


def guidance_panorama(
    inputs: SynthesizerInputs, target_position: torch.Tensor, target_heading: torch.Tensor
) -> EquirectBatch:
    """The bare reprojection as a panorama: the guidance where a point landed, 0 elsewhere (the
    baseline the synthesizer must beat)."""
    mask = inputs.guidance_mask
    zero = torch.zeros((), dtype=torch.float32)
    return EquirectBatch(
        rgb=torch.where(mask[..., None], inputs.guidance_rgb, zero),
        range_m=torch.where(mask, inputs.guidance_range_m, zero),
        semantic=torch.where(mask, inputs.guidance_semantic, 0),
        valid=inputs.source_valid,
        position=target_position.to(torch.float32),
        heading=target_heading.to(torch.float32),
    )
