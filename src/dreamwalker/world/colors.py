"""sRGB <-> linear RGB conversions shared by scene-file export and import."""

from __future__ import annotations

import numpy as np


def srgb_to_linear(srgb: np.ndarray) -> np.ndarray:
    """Linear RGB in [0, 1] (float64, same shape) of sRGB-encoded values in [0, 1]."""
    c = np.asarray(srgb, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb_u8(linear: np.ndarray) -> np.ndarray:
    """sRGB uint8 (same shape) of linear RGB values in [0, 1] (clipped)."""
    c = np.clip(np.asarray(linear, dtype=np.float64), 0.0, 1.0)
    srgb = np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1.0 / 2.4) - 0.055)
    return np.round(srgb * 255.0).astype(np.uint8)


def u8_srgb_to_linear_table() -> np.ndarray:
    """``[256]`` float32: linear value of each sRGB byte."""
    return srgb_to_linear(np.arange(256) / 255.0).astype(np.float32)
