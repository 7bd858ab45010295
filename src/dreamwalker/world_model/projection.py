"""Panorama geometry for the scene synthesizer: 12 views <-> one equirectangular panorama, and
point clouds unprojected from a panorama and reprojected at another pose with a z-buffer.

Equirectangular layout (DESIGN.md): ``[H, W]`` with ``W = 2H``; column ``c`` looks
``(c + 0.5) / W * 360 deg`` **clockwise** of the agent's heading (column 0 at the heading); row
``r`` is at elevation ``90 - (r + 0.5) / H * 180 deg`` (row 0 at the zenith). Depth in an
equirectangular panorama is the **range**: the distance in metres from the camera along the
pixel's ray (the views' depth is z-depth along each view's axis); 0 means "nothing known" (no hit
within the depth range, or no point landed there).

The 12 square 90-deg views reach 45 deg of elevation at the middle of their top edges (35 deg
at their corners), so the rows near the poles are not observed: ``ViewEquirectMap.covered``
marks the pixels the views see (half the panorama). Conversions take the nearest pixel (no
interpolation), so class ids are never blended; an equirectangular panorama taken to views and
back is unchanged on its covered pixels as long as it is not much finer than the views
(``height_px`` up to about 1.5 x ``view_size_px``; finer panoramas read some view pixels twice).

Unprojection puts every pixel with a range at ``eye + range * direction`` in the world frame (the
eye is the floor position plus the camera height). Reprojection maps every point to the target
pixel its direction falls in and keeps, per pixel, the nearest point (z-buffer; ties go to the
lower point index, so the result is deterministic). Without splatting, a panorama reprojected at
the pose it came from equals itself wherever it had a range. With ``splat_px`` a point is drawn
as a square of that radius that occludes what lies behind it, so fewer far points show through
the gaps between near ones when the target is nearer the surfaces than the source was; at the
source pose each pixel then holds the nearest point of its neighbourhood.

Everything here is batched torch (``float32``): the synthesizer trains and imagines through it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from ..geometry import NUM_VIEWS, VIEW_STEP_RAD


def equirect_width(height_px: int) -> int:
    """Width of an equirectangular panorama of ``height_px`` rows (``2 * height_px``)."""
    return 2 * int(height_px)


def equirect_angles(height_px: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixel-centre angles of an ``[H, 2H]`` panorama: ``(longitude [W], latitude [H])`` in rad.

    Longitude is clockwise of the heading in ``[0, 2 pi)``; latitude is elevation in
    ``(-pi/2, pi/2)``, decreasing with the row.
    """
    width = equirect_width(height_px)
    lon = (np.arange(width, dtype=np.float64) + 0.5) / width * 2.0 * math.pi
    lat = math.pi / 2.0 - (np.arange(height_px, dtype=np.float64) + 0.5) / height_px * math.pi
    return lon, lat


def local_directions(height_px: int) -> torch.Tensor:
    """Unit ray directions ``[H, W, 3]`` float32 of an equirectangular panorama at heading 0.

    World axes (x, y, z); at heading 0 the agent looks along -z and its right is +x, so the
    pixel at longitude ``lon`` looks along heading ``-lon``.
    """
    lon, lat = equirect_angles(height_px)
    heading = -lon[None, :]
    cos_lat = np.cos(lat)[:, None]
    x = -np.sin(heading) * cos_lat
    z = -np.cos(heading) * cos_lat
    y = np.broadcast_to(np.sin(lat)[:, None], x.shape)
    return torch.from_numpy(np.stack([x, y, z], axis=-1).astype(np.float32))


def world_directions(height_px: int, heading_rad: torch.Tensor) -> torch.Tensor:
    """Unit ray directions ``[B, H, W, 3]`` of panoramas at headings ``heading_rad [B]``."""
    base = local_directions(height_px).to(heading_rad.device)  # [H, W, 3]
    c = torch.cos(heading_rad).to(torch.float32)[:, None, None]
    s = torch.sin(heading_rad).to(torch.float32)[:, None, None]
    x, y, z = base[..., 0], base[..., 1], base[..., 2]
    # Rotation about +y by the heading (counter-clockwise seen from above).
    return torch.stack([c * x + s * z, y.expand_as(c * x), -s * x + c * z], dim=-1)


@dataclass(frozen=True)
class ViewEquirectMap:
    """Nearest-pixel lookup tables between a 12-view panorama of ``view_size_px`` square views and
    an ``[height_px, 2 * height_px]`` equirectangular panorama.

    view_pixel: ``[H, W]`` int64 index into the flattened ``[12 * S * S]`` views for every
    equirectangular pixel (0 where not covered); covered: ``[H, W]`` bool;
    equirect_pixel: ``[12 * S * S]`` int64 index into the flattened ``[H * W]`` panorama for every
    view pixel; view_cos: ``[S * S]`` cosine between each view pixel's ray and its view's axis
    (z-depth = range x cos); equirect_cos: ``[H, W]`` the same for the view pixel each covered
    equirectangular pixel reads (1 where not covered).
    """

    view_size_px: int
    height_px: int
    view_pixel: np.ndarray
    covered: np.ndarray
    equirect_pixel: np.ndarray
    view_cos: np.ndarray
    equirect_cos: np.ndarray

    @property
    def width_px(self) -> int:
        return equirect_width(self.height_px)

    @staticmethod
    def build(view_size_px: int, height_px: int) -> ViewEquirectMap:
        s = int(view_size_px)
        h = int(height_px)
        if s < 1 or h < 2:
            raise ValueError(f"need view_size_px >= 1 and height_px >= 2, got {s}, {h}")
        lon, lat = equirect_angles(h)
        lon_g, lat_g = np.meshgrid(lon, lat)  # [H, W]
        view = np.rint(lon_g / VIEW_STEP_RAD).astype(np.int64) % NUM_VIEWS
        rel = lon_g - view * VIEW_STEP_RAD
        rel = (rel + math.pi) % (2.0 * math.pi) - math.pi  # clockwise of the view's axis
        right = np.cos(lat_g) * np.sin(rel)
        up = np.sin(lat_g)
        ahead = np.cos(lat_g) * np.cos(rel)
        u = right / ahead
        v = up / ahead
        covered = (np.abs(u) <= 1.0) & (np.abs(v) <= 1.0) & (ahead > 0)
        col = np.clip(np.floor((u + 1.0) / 2.0 * s), 0, s - 1).astype(np.int64)
        row = np.clip(np.floor((1.0 - v) / 2.0 * s), 0, s - 1).astype(np.int64)
        view_pixel = np.where(covered, view * s * s + row * s + col, 0)

        centres = (np.arange(s, dtype=np.float64) + 0.5) / s * 2.0 - 1.0
        vu = np.broadcast_to(centres[None, :], (s, s))
        vv = np.broadcast_to(-centres[:, None], (s, s))
        norm = np.sqrt(vu * vu + vv * vv + 1.0)
        view_cos = (1.0 / norm).reshape(-1)
        # Every view pixel's ray, as longitude (clockwise of the heading) and latitude.
        pix_rel = np.arctan2(vu, 1.0).reshape(-1)  # clockwise of the view's axis
        pix_lat = np.arctan2(vv, np.sqrt(1.0 + vu * vu)).reshape(-1)
        equirect_pixel = np.empty(NUM_VIEWS * s * s, dtype=np.int64)
        w = equirect_width(h)
        for k in range(NUM_VIEWS):
            pix_lon = (k * VIEW_STEP_RAD + pix_rel) % (2.0 * math.pi)
            c = np.clip(np.floor(pix_lon / (2.0 * math.pi) * w), 0, w - 1).astype(np.int64)
            r = np.clip(np.floor((math.pi / 2.0 - pix_lat) / math.pi * h), 0, h - 1)
            equirect_pixel[k * s * s : (k + 1) * s * s] = r.astype(np.int64) * w + c
        equirect_cos = np.where(covered, np.tile(view_cos, NUM_VIEWS)[view_pixel], 1.0)
        return ViewEquirectMap(
            view_size_px=s,
            height_px=h,
            view_pixel=view_pixel,
            covered=covered,
            equirect_pixel=equirect_pixel,
            view_cos=view_cos.astype(np.float32),
            equirect_cos=equirect_cos.astype(np.float32),
        )

    def views_to_equirect(
        self, rgb: np.ndarray, depth: np.ndarray, semantic: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """12 views (rgb ``[..., 12, S, S, 3]`` uint8, z-depth ``[..., 12, S, S]`` m, semantic
        ``[..., 12, S, S]``) -> equirectangular rgb ``[..., H, W, 3]`` uint8, range
        ``[..., H, W]`` float32 m (0 = unknown or not covered), semantic ``[..., H, W]`` int16
        (0 where not covered)."""
        lead = depth.shape[:-3]
        n = NUM_VIEWS * self.view_size_px**2
        flat_rgb = np.asarray(rgb).reshape(*lead, n, 3)
        flat_depth = np.asarray(depth, dtype=np.float32).reshape(*lead, n)
        flat_sem = np.asarray(semantic).reshape(*lead, n)
        index = self.view_pixel
        covered = self.covered
        out_rgb = np.where(covered[..., None], flat_rgb[..., index, :], 0).astype(np.uint8)
        z = flat_depth[..., index]
        out_depth = np.where(covered, z / self.equirect_cos, 0.0).astype(np.float32)
        out_sem = np.where(covered, flat_sem[..., index], 0).astype(np.int16)
        return out_rgb, out_depth, out_sem

    def equirect_to_views(
        self, rgb: np.ndarray, depth: np.ndarray, semantic: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Equirectangular rgb ``[..., H, W, 3]``, range ``[..., H, W]`` m, semantic
        ``[..., H, W]`` -> 12 views: rgb ``[..., 12, S, S, 3]`` uint8, z-depth
        ``[..., 12, S, S]`` float32 m (0 = unknown), semantic ``[..., 12, S, S]`` int16."""
        lead = depth.shape[:-2]
        s = self.view_size_px
        flat_rgb = np.asarray(rgb).reshape(*lead, -1, 3)
        flat_depth = np.asarray(depth, dtype=np.float32).reshape(*lead, -1)
        flat_sem = np.asarray(semantic).reshape(*lead, -1)
        index = self.equirect_pixel
        cos = np.tile(self.view_cos, NUM_VIEWS)
        out_rgb = flat_rgb[..., index, :].reshape(*lead, NUM_VIEWS, s, s, 3).astype(np.uint8)
        out_depth = (flat_depth[..., index] * cos).reshape(*lead, NUM_VIEWS, s, s)
        out_sem = flat_sem[..., index].reshape(*lead, NUM_VIEWS, s, s).astype(np.int16)
        return out_rgb, out_depth.astype(np.float32), out_sem


def eye_positions(position: torch.Tensor, camera_height_m: float) -> torch.Tensor:
    """Camera positions ``[B, 3]`` of agents standing at floor points ``position [B, 3]``."""
    eye = position.to(torch.float32).clone()
    eye[:, 1] += camera_height_m
    return eye


def unproject(range_m: torch.Tensor, eye: torch.Tensor, heading_rad: torch.Tensor) -> torch.Tensor:
    """World points ``[B, H, W, 3]`` of panoramas ``range_m [B, H, W]`` seen from ``eye [B, 3]``
    at ``heading_rad [B]``. Pixels without a range (0) land on the eye; mask them with
    ``range_m > 0``."""
    directions = world_directions(range_m.shape[1], heading_rad)
    return eye[:, None, None, :] + directions * range_m[..., None]


@dataclass(frozen=True)
class Reprojection:
    """Point clouds seen from target poses, as equirectangular guidance images.

    range_m: ``[B, H, W]`` float32 metres from the target eye (0 where no point landed);
    values: ``[B, H, W, C]`` the attributes of the nearest point (0 where none);
    mask: ``[B, H, W]`` bool, a point landed there.
    """

    range_m: torch.Tensor
    values: torch.Tensor
    mask: torch.Tensor


def _nearest_per_pixel(pixel: torch.Tensor, key: torch.Tensor, pixels: int) -> torch.Tensor:
    """Index of the element with the least finite z-buffer ``key [M]`` in each pixel that
    ``pixel [M]`` (ids below ``pixels``) names, ties to the lower index: two scatter minima,
    no sort; pixels whose keys are all infinite get none."""
    if len(pixel) == 0:
        return pixel
    least = torch.full((pixels,), math.inf, dtype=key.dtype, device=key.device)
    least = least.scatter_reduce(0, pixel, key, reduce="amin")
    index = torch.arange(len(pixel), device=pixel.device)
    nearest = torch.where((key == least[pixel]) & (key < math.inf), index, len(pixel))
    first = torch.full((pixels,), len(pixel), dtype=index.dtype, device=index.device)
    first = first.scatter_reduce(0, pixel, nearest, reduce="amin")
    return first[first < len(pixel)]


def reproject(
    points: torch.Tensor,
    valid: torch.Tensor,
    values: torch.Tensor,
    eye: torch.Tensor,
    heading_rad: torch.Tensor,
    height_px: int,
    splat_px: int = 0,
    min_range_m: float = 0.05,
) -> Reprojection:
    """Z-buffer ``points [B, N, 3]`` (world metres; ``valid [B, N]`` bool) with attributes
    ``values [B, N, C]`` into ``[height_px, 2 height_px]`` panoramas seen from ``eye [B, 3]`` at
    ``heading_rad [B]``. Points nearer the eye than ``min_range_m`` are dropped.

    ``splat_px > 0`` also writes every point into the pixels up to that many rows/columns away
    (columns wrap around), so that a cloud seen from nearer than it was taken leaves fewer holes.
    In the z-buffer a splatted copy counts as 2 % further per pixel of offset, so at equal range
    a point's own pixel wins; the stored range is the point's true range.
    """
    b, n, _ = points.shape
    h = int(height_px)
    w = equirect_width(h)
    d = points.to(torch.float32) - eye[:, None, :].to(torch.float32)
    rng = torch.linalg.vector_norm(d, dim=-1)  # [B, N]
    keep = valid & (rng > min_range_m)
    lat = torch.asin((d[..., 1] / rng.clamp_min(1e-9)).clamp(-1.0, 1.0))
    point_heading = torch.atan2(-d[..., 0], -d[..., 2])
    lon = torch.remainder(heading_rad[:, None].to(torch.float32) - point_heading, 2.0 * math.pi)
    col = torch.floor(lon / (2.0 * math.pi) * w).long().clamp(0, w - 1)
    row = torch.floor((math.pi / 2.0 - lat) / math.pi * h).long().clamp(0, h - 1)
    device = points.device
    # Every point of every batch element stays in place (no boolean indexing, which dominates
    # the cost here); a dropped point, or a splatted copy outside the panorama, gets an
    # infinite key and never wins. Element order: splat offset, then batch, then point.
    first_pixel = (torch.arange(b, device=device) * (h * w))[:, None]
    key = torch.where(keep, rng, math.inf).reshape(-1)
    if splat_px > 0:
        offsets = torch.tensor(
            [(dr, dc) for dr in range(-splat_px, splat_px + 1)
             for dc in range(-splat_px, splat_px + 1)],
            device=device,
        )  # fmt: skip
        offsets = offsets[torch.argsort(offsets.abs().amax(dim=1), stable=True)]  # own pixel first
        spread = offsets.abs().amax(dim=1).to(torch.float32)
        rows = row.reshape(1, -1) + offsets[:, 0:1]
        cols = torch.remainder(col.reshape(1, -1) + offsets[:, 1:2], w)
        inside = (rows >= 0) & (rows < h)
        key = torch.where(inside, key[None, :] * (1.0 + 0.02 * spread[:, None]), math.inf)
        pixel = first_pixel.reshape(1, b, 1) + (rows.clamp(0, h - 1) * w + cols).reshape(-1, b, n)
        pixel, key = pixel.reshape(-1), key.reshape(-1)
    else:
        pixel = (first_pixel + row * w + col).reshape(-1)
    winners = _nearest_per_pixel(pixel, key, b * h * w)
    target = pixel[winners]
    chosen = winners % (b * n)
    flat_range = rng.reshape(-1)
    out_range = torch.zeros(b * h * w, dtype=torch.float32, device=device)
    out_values = torch.zeros(b * h * w, values.shape[-1], dtype=values.dtype, device=device)
    mask = torch.zeros(b * h * w, dtype=torch.bool, device=device)
    out_range[target] = flat_range[chosen]
    out_values[target] = values.reshape(b * n, -1)[chosen]
    mask[target] = True
    return Reprojection(
        range_m=out_range.view(b, h, w),
        values=out_values.view(b, h, w, -1),
        mask=mask.view(b, h, w),
    )


def turn_equirect(image: torch.Tensor, delta_heading_rad: torch.Tensor) -> torch.Tensor:
    """Re-express panoramas ``image [B, H, W, ...]`` taken at some heading as seen at that heading
    plus ``delta_heading_rad [B]`` (counter-clockwise positive), by rolling columns to the nearest
    whole column (an exact rotation when the turn is a multiple of ``360 / W`` deg)."""
    w = image.shape[2]
    shifts = torch.round(delta_heading_rad / (2.0 * math.pi) * w).long()
    out = torch.empty_like(image)
    for i in range(image.shape[0]):
        # Turning left by delta moves what was at longitude lon to lon + delta.
        out[i] = torch.roll(image[i], shifts=int(shifts[i]), dims=1)
    return out


__all__ = [
    "Reprojection",
    "ViewEquirectMap",
    "equirect_angles",
    "equirect_width",
    "eye_positions",
    "local_directions",
    "reproject",
    "turn_equirect",
    "unproject",
    "world_directions",
]
