"""Panorama pictures for people: the 12 views as strips, and equirectangular panoramas, each
under a band that labels every view by its heading.

View ``k`` of a panorama looks ``k * 30 deg`` clockwise of the agent's heading. Its label is
``ahead`` (k = 0), ``right`` (+90 deg), ``behind`` (180 deg), ``left`` (-90 deg), and otherwise
the signed angle clockwise of the heading: ``+30°``, ``+60°``, …, ``-30°``. Both pictures put
what is ahead in the middle and the agent's left on the left (``world.render.strip_order``).

An equirectangular panorama (``world_model.projection``: column 0 at the heading, longitude
growing clockwise) covers the whole sphere, but the 12 square views see only the rows within
about 45 deg of the horizon; the picture keeps only those rows (the panorama's ``valid``
pixels), so it has no black bands above and below.

Pictures are ``[H, W, 3]`` uint8 arrays, enlarged by a whole factor (nearest neighbour) so
that the labels fit; ``save_*`` write them as PNG.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from ..geometry import NUM_VIEWS
from ..world.render import Panorama, panorama_strip, strip_order

BAND_COLOR = (255, 255, 255)
INK = (20, 20, 20)
TICK = (120, 120, 120)
_NAMES = {0: "ahead", 90: "right", 180: "behind", -90: "left"}


def view_label(k: int, num_views: int = NUM_VIEWS) -> str:
    """The label of view ``k``: ``ahead``, ``right``, ``behind``, ``left`` or the signed angle
    clockwise of the heading in degrees (``+30°``, ``-60°``)."""
    degrees = round(((k % num_views) * 360 / num_views + 180) % 360 - 180)
    if degrees == -180:
        degrees = 180
    return _NAMES.get(degrees, f"{degrees:+d}°")


def _enlarge(pixels: np.ndarray, min_width_px: int) -> np.ndarray:
    """``pixels [H, W, 3]`` repeated by the smallest whole factor that makes them at least
    ``min_width_px`` wide (nearest neighbour)."""
    scale = max(1, math.ceil(min_width_px / pixels.shape[1]))
    return np.repeat(np.repeat(pixels, scale, axis=0), scale, axis=1)


def heading_band(width_px: int, ticks: list[tuple[float, str]], font_px: int) -> np.ndarray:
    """A white band ``[h, width_px, 3]`` uint8 with a tick and a label per ``(x_px, label)``
    (``x_px`` from the left, in pixels). Labels at the borders are set inside the band; named
    labels (no digits) go first, and a label that would touch one already set is left out
    (its tick stays)."""
    height = font_px + 10
    image = Image.new("RGB", (width_px, height), BAND_COLOR)
    draw = ImageDraw.Draw(image)
    font = ImageFont.load_default(size=font_px)
    taken: list[tuple[float, float]] = []
    order = sorted(ticks, key=lambda tick: any(c.isdigit() for c in tick[1]))
    for x, label in order:
        col = min(max(x, 0.0), width_px - 1.0)
        draw.line([(col, height - 5), (col, height - 1)], fill=TICK, width=1)
        anchor = "lm" if x <= 0 else "rm" if x >= width_px - 1 else "mm"
        left, _, right, _ = draw.textbbox((col, (height - 5) / 2), label, font=font, anchor=anchor)
        if any(left < b + 4 and a < right + 4 for a, b in taken):
            continue
        taken.append((left, right))
        draw.text((col, (height - 5) / 2), label, fill=INK, font=font, anchor=anchor)
    return np.asarray(image)


def _font_px(view_width_px: float) -> int:
    """Label size for views ``view_width_px`` wide: a third of a view, 10 to 20 pixels."""
    return int(min(20, max(10, round(view_width_px * 0.32))))


def panorama_picture(
    panorama: Panorama, max_depth_m: float = 10.0, min_width_px: int = 768
) -> np.ndarray:
    """The rgb, depth and semantic strips of ``panorama`` (``world.render.panorama_strip``)
    stacked top to bottom under a heading band: ``[band + 3 * S * f, 12 * S * f, 3]`` uint8,
    where ``S`` is the view size and ``f`` the enlargement to at least ``min_width_px``."""
    strips = np.concatenate(
        [panorama_strip(panorama, c, max_depth_m) for c in ("rgb", "depth", "semantic")], axis=0
    )
    pixels = _enlarge(strips, min_width_px)
    view_px = pixels.shape[1] / panorama.num_views
    ticks = [
        ((i + 0.5) * view_px, view_label(k, panorama.num_views))
        for i, k in enumerate(strip_order(panorama.num_views))
    ]
    band = heading_band(pixels.shape[1], ticks, _font_px(view_px))
    return np.concatenate([band, pixels], axis=0)


def covered_rows(valid: np.ndarray) -> slice:
    """The rows ``[first, last + 1)`` of a ``valid [H, W]`` mask that hold a valid pixel
    (all rows when none does)."""
    rows = np.flatnonzero(np.asarray(valid, dtype=bool).any(axis=1))
    if rows.size == 0:
        return slice(0, np.asarray(valid).shape[0])
    return slice(int(rows[0]), int(rows[-1]) + 1)


def equirect_picture(rgb: np.ndarray, valid: np.ndarray, min_width_px: int = 768) -> np.ndarray:
    """An equirectangular panorama as a picture ``[band + h * f, W * f, 3]`` uint8.

    rgb: ``[H, W, 3]`` (or ``[1, H, W, 3]``) float in 0..1, or uint8; valid: ``[H, W]`` bool,
    the pixels the views cover. The picture keeps ``covered_rows(valid)`` (``h`` rows), is
    turned so that the heading is in the middle (behind at both borders), enlarged by ``f`` to
    at least ``min_width_px`` wide and labelled by heading.
    """
    array = np.asarray(rgb)
    array = array.reshape(array.shape[-3:])
    if array.dtype != np.uint8:
        array = (np.clip(array, 0.0, 1.0) * 255).round().astype(np.uint8)
    mask = np.asarray(valid, dtype=bool).reshape(array.shape[:2])
    width = array.shape[1]
    turned = np.roll(array[covered_rows(mask)], width // 2, axis=1)
    pixels = _enlarge(turned, min_width_px)
    scale = pixels.shape[1] / width
    ticks = []
    for k in range(NUM_VIEWS):
        degrees = (k * 360 / NUM_VIEWS + 180) % 360 - 180  # in [-180, 180)
        x = (width / 2 + degrees / 360 * width) * scale
        ticks.append((x, view_label(k)))
        if k == NUM_VIEWS // 2:  # behind: at both borders
            ticks.append((pixels.shape[1] - 1.0, view_label(k)))
    band = heading_band(pixels.shape[1], ticks, _font_px(pixels.shape[1] / NUM_VIEWS))
    return np.concatenate([band, pixels], axis=0)


def save_picture(pixels: np.ndarray, path: str | Path) -> Path:
    """Write an ``[H, W, 3]`` uint8 picture as PNG (creating folders); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.asarray(pixels, dtype=np.uint8)).save(path)
    return path


def save_panorama_png(panorama: Panorama, path: str | Path, max_depth_m: float = 10.0) -> Path:
    """Write ``panorama_picture(panorama, max_depth_m)`` as a PNG; returns the path."""
    return save_picture(panorama_picture(panorama, max_depth_m), path)


__all__ = [
    "covered_rows",
    "equirect_picture",
    "heading_band",
    "panorama_picture",
    "save_panorama_png",
    "save_picture",
    "view_label",
]
