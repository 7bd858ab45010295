"""Fidelity metrics for imagined equirectangular panoramas against the true ones.

These are the image-side measures of how well the world model imagines a view (Dreamwalker's
Fig. 5 analogue; FID needs a pretrained Inception network, which is not available offline, so
we report per-pixel measures instead):

- :func:`psnr`: peak signal-to-noise ratio of RGB, dB, peak 255, capped at
  :data:`PSNR_CAP_DB`.
- :func:`ssim` (and the map :func:`ssim_map`): structural similarity of BT.601 luma, with a
  Gaussian window, padded circularly in longitude (the panorama's width wraps around) and by
  reflection in latitude (its height does not).
- :func:`depth_error_m`: mean absolute range error, metres.
- :class:`ConfusionMatrix` / :func:`semantic_miou`: semantic IoU, mIoU and pixel accuracy,
  accumulated over many panoramas.

Every function takes numpy arrays with a leading batch dimension ``B`` and a boolean mask
``[B, H, W]`` of the pixels that count; per-sample metrics come back as float64 ``[B]``.
"""

from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as F

PSNR_CAP_DB = 100.0
"""Upper bound of :func:`psnr`, dB. Identical images (MSE 0) score exactly this."""

PSNR_PEAK = 255.0
"""Peak signal value of :func:`psnr`: 8-bit RGB."""

SSIM_SIGMA = 1.5
"""Standard deviation of the SSIM Gaussian window, pixels."""

SSIM_K1 = 0.01
SSIM_K2 = 0.03
SSIM_DYNAMIC_RANGE = 1.0
"""Dynamic range ``L`` of the luma that SSIM compares (luma of ``rgb / 255`` lies in 0..1)."""

BT601_LUMA_WEIGHTS = np.array([0.299, 0.587, 0.114], dtype=np.float64)
"""ITU-R BT.601 weights of R, G, B in luma ``Y``."""


# --------------------------------------------------------------------------------------------
# Input checks
# --------------------------------------------------------------------------------------------


def _check_rgb(array: np.ndarray, name: str) -> np.ndarray:
    """``array`` as float64 ``[B, H, W, 3]`` in 0..255.

    Accepts uint8 or a float array whose values are finite and within 0..255; raises
    ``ValueError`` on any other shape, dtype or value.
    """
    array = np.asarray(array)
    if array.ndim != 4 or array.shape[-1] != 3 or 0 in array.shape:
        raise ValueError(f"{name} must be a non-empty [B, H, W, 3] array, got {array.shape}")
    if array.dtype == np.uint8:
        return array.astype(np.float64)
    if not np.issubdtype(array.dtype, np.floating):
        raise ValueError(f"{name} must be uint8 or float in 0..255, got dtype {array.dtype}")
    values = array.astype(np.float64)
    if not np.all(np.isfinite(values)) or values.min() < 0.0 or values.max() > 255.0:
        raise ValueError(f"{name} must hold finite values in 0..255")
    return values


def _check_mask(mask: np.ndarray, shape: tuple[int, ...], name: str = "mask") -> np.ndarray:
    """``mask`` as a bool array of exactly ``shape`` (``[B, H, W]``); raises ``ValueError``."""
    mask = np.asarray(mask)
    if mask.dtype != np.bool_:
        raise ValueError(f"{name} must be a bool array, got dtype {mask.dtype}")
    if mask.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {mask.shape}")
    return mask


def _check_same_shape(first: np.ndarray, second: np.ndarray, names: str) -> None:
    """Raise ``ValueError`` unless ``first`` and ``second`` have the same shape."""
    if first.shape != second.shape:
        raise ValueError(f"{names} must have the same shape, got {first.shape} and {second.shape}")


def _require_pixels(counts: np.ndarray, what: str) -> None:
    """Raise ``ValueError`` naming the first sample whose pixel count (``[B]`` int) is 0."""
    empty = np.flatnonzero(counts == 0)
    if empty.size:
        raise ValueError(f"sample {int(empty[0])} has no pixels to score ({what})")


def _masked_mean(values: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Per-sample mean of ``values`` ``[B, H, W]`` over ``mask`` ``[B, H, W]``; float64 ``[B]``.

    Every sample's mask must hold at least one pixel (the caller checks).
    """
    weights = mask.astype(np.float64)
    return (values * weights).sum(axis=(1, 2)) / weights.sum(axis=(1, 2))


# --------------------------------------------------------------------------------------------
# PSNR
# --------------------------------------------------------------------------------------------


def psnr(predicted_rgb: np.ndarray, true_rgb: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Peak signal-to-noise ratio of RGB panoramas over the masked pixels, dB.

    Args:
        predicted_rgb: ``[B, H, W, 3]`` uint8, or float in 0..255.
        true_rgb: same shape and value range as ``predicted_rgb``.
        mask: ``[B, H, W]`` bool; the pixels that count (all 3 channels of each).

    Returns:
        float64 ``[B]``: ``10 * log10(255**2 / MSE)`` with the MSE taken over the masked
        pixels' channels, capped at :data:`PSNR_CAP_DB` (100 dB). MSE 0 gives exactly the cap;
        the cap also bounds tiny non-zero errors, so the score never exceeds it.

    Raises:
        ValueError: on bad shapes, dtypes or values, or if some sample's mask is empty.
    """
    predicted = _check_rgb(predicted_rgb, "predicted_rgb")
    true = _check_rgb(true_rgb, "true_rgb")
    _check_same_shape(predicted, true, "predicted_rgb and true_rgb")
    mask = _check_mask(mask, predicted.shape[:3])
    _require_pixels(mask.sum(axis=(1, 2)), "psnr mask is empty")
    squared_error = ((predicted - true) ** 2).mean(axis=-1)
    mse = _masked_mean(squared_error, mask)
    scores = np.full(mse.shape, PSNR_CAP_DB, dtype=np.float64)
    positive = mse > 0.0
    scores[positive] = 10.0 * np.log10(PSNR_PEAK**2 / mse[positive])
    return np.minimum(scores, PSNR_CAP_DB)


# --------------------------------------------------------------------------------------------
# SSIM
# --------------------------------------------------------------------------------------------


def _luma(rgb: np.ndarray) -> np.ndarray:
    """BT.601 luma of ``rgb / 255``: float64 ``[B, H, W]`` in 0..1 from ``[B, H, W, 3]``."""
    return (rgb / 255.0) @ BT601_LUMA_WEIGHTS


def _gaussian_window(window: int) -> torch.Tensor:
    """Normalised 2-D Gaussian kernel, sigma :data:`SSIM_SIGMA`: float64 ``[window, window]``."""
    offsets = torch.arange(window, dtype=torch.float64) - (window - 1) / 2.0
    profile = torch.exp(-(offsets**2) / (2.0 * SSIM_SIGMA**2))
    profile = profile / profile.sum()
    return torch.outer(profile, profile)


def _pad_panorama(images: torch.Tensor, pad: int) -> torch.Tensor:
    """Pad ``[N, C, H, W]`` by ``pad`` pixels: circularly in width, by reflection in height.

    Returns ``[N, C, H + 2 * pad, W + 2 * pad]``.
    """
    if pad == 0:
        return images
    wrapped = F.pad(images, (pad, pad, 0, 0), mode="circular")
    return F.pad(wrapped, (0, 0, pad, pad), mode="reflect")


def _check_window(window: int, height: int, width: int) -> None:
    """Raise ``ValueError`` unless ``window`` is an odd int that the panorama can pad for."""
    if isinstance(window, bool) or not isinstance(window, int) or window < 1 or window % 2 == 0:
        raise ValueError(f"window must be an odd positive int, got {window!r}")
    pad = window // 2
    if pad >= height or pad > width:
        raise ValueError(
            f"window {window} is too large for a {height}x{width} panorama "
            f"(reflection needs height > {pad}, wrapping needs width >= {pad})"
        )


def ssim_map(predicted_rgb: np.ndarray, true_rgb: np.ndarray, window: int = 7) -> np.ndarray:
    """Per-pixel SSIM of the BT.601 luma of two batches of equirectangular panoramas.

    Local means, variances and covariance are Gaussian-weighted (sigma 1.5 pixels, a
    ``window`` x ``window`` kernel) with ``torch.nn.functional.conv2d``. The images are padded
    by ``window // 2`` circularly in width (longitude wraps around) and by reflection in
    height, so the map has the images' size and rolls with them in width. Constants
    ``C1 = (0.01 * L)**2`` and ``C2 = (0.03 * L)**2`` with ``L = 1``.

    Args:
        predicted_rgb: ``[B, H, W, 3]`` uint8, or float in 0..255.
        true_rgb: same shape and value range as ``predicted_rgb``.
        window: odd kernel size in pixels; needs ``H > window // 2`` and ``W >= window // 2``.

    Returns:
        float64 ``[B, H, W]``, unitless, at most 1 (1 where the neighbourhoods agree exactly).

    Raises:
        ValueError: on bad shapes, dtypes, values or window.
    """
    predicted = _check_rgb(predicted_rgb, "predicted_rgb")
    true = _check_rgb(true_rgb, "true_rgb")
    _check_same_shape(predicted, true, "predicted_rgb and true_rgb")
    _check_window(window, predicted.shape[1], predicted.shape[2])
    x = torch.from_numpy(_luma(predicted))
    y = torch.from_numpy(_luma(true))
    # Five channels per sample, filtered independently: x, y, x^2, y^2, xy.
    stacked = torch.stack([x, y, x * x, y * y, x * y], dim=1)
    kernel = _gaussian_window(window).expand(5, 1, window, window)
    moments = F.conv2d(_pad_panorama(stacked, window // 2), kernel, groups=5)
    mu_x, mu_y, mean_xx, mean_yy, mean_xy = moments.unbind(dim=1)
    var_x = mean_xx - mu_x * mu_x
    var_y = mean_yy - mu_y * mu_y
    cov_xy = mean_xy - mu_x * mu_y
    c1 = (SSIM_K1 * SSIM_DYNAMIC_RANGE) ** 2
    c2 = (SSIM_K2 * SSIM_DYNAMIC_RANGE) ** 2
    numerator = (2.0 * mu_x * mu_y + c1) * (2.0 * cov_xy + c2)
    denominator = (mu_x * mu_x + mu_y * mu_y + c1) * (var_x + var_y + c2)
    return (numerator / denominator).numpy()


def ssim(
    predicted_rgb: np.ndarray, true_rgb: np.ndarray, mask: np.ndarray, window: int = 7
) -> np.ndarray:
    """Mean SSIM of luma over the masked pixels of each panorama.

    The :func:`ssim_map` is computed on the whole panorama and averaged over ``mask``. The
    window of a masked pixel still sees its unmasked neighbours (within ``window // 2``
    pixels, wrapping in width), so the mask excludes pixels from the average, not from the
    local statistics.

    Args:
        predicted_rgb: ``[B, H, W, 3]`` uint8, or float in 0..255.
        true_rgb: same shape and value range as ``predicted_rgb``.
        mask: ``[B, H, W]`` bool; the pixels whose SSIM is averaged.
        window: odd Gaussian kernel size in pixels (sigma 1.5).

    Returns:
        float64 ``[B]``, unitless, at most 1; identical images give 1.

    Raises:
        ValueError: on bad shapes, dtypes, values or window, or if some sample's mask is empty.
    """
    scores = ssim_map(predicted_rgb, true_rgb, window)
    mask = _check_mask(mask, scores.shape)
    _require_pixels(mask.sum(axis=(1, 2)), "ssim mask is empty")
    return _masked_mean(scores, mask)


# --------------------------------------------------------------------------------------------
# Depth
# --------------------------------------------------------------------------------------------


def _check_range(array: np.ndarray, name: str) -> np.ndarray:
    """``array`` as float64 ``[B, H, W]`` of finite, non-negative metres; raises ``ValueError``."""
    array = np.asarray(array)
    if array.ndim != 3 or 0 in array.shape:
        raise ValueError(f"{name} must be a non-empty [B, H, W] array, got {array.shape}")
    if not (np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)):
        raise ValueError(f"{name} must be a numeric array, got dtype {array.dtype}")
    values = array.astype(np.float64)
    if not np.all(np.isfinite(values)) or values.min() < 0.0:
        raise ValueError(f"{name} must hold finite ranges >= 0 m (0 means unknown)")
    return values


def depth_error_m(
    predicted_range: np.ndarray, true_range: np.ndarray, mask: np.ndarray
) -> np.ndarray:
    """Mean absolute range error of each panorama, metres.

    A pixel counts where ``mask`` is True and ``true_range > 0`` (0 means unknown in truth).
    A predicted 0 (unknown) is not excused: it counts as its full error ``|0 - true|``.

    Args:
        predicted_range: ``[B, H, W]`` float metres along each pixel's ray, >= 0.
        true_range: same shape, metres, >= 0; 0 marks pixels without a true range.
        mask: ``[B, H, W]`` bool; the pixels that may count.

    Returns:
        float64 ``[B]``: mean ``|predicted - true|`` over the counted pixels, metres.

    Raises:
        ValueError: on bad shapes or values, or if no pixel of some sample counts.
    """
    predicted = _check_range(predicted_range, "predicted_range")
    true = _check_range(true_range, "true_range")
    _check_same_shape(predicted, true, "predicted_range and true_range")
    counted = _check_mask(mask, true.shape) & (true > 0.0)
    _require_pixels(counted.sum(axis=(1, 2)), "no masked pixel has a true range > 0")
    return _masked_mean(np.abs(predicted - true), counted)


# --------------------------------------------------------------------------------------------
# Semantics
# --------------------------------------------------------------------------------------------


def _check_labels(array: np.ndarray, name: str) -> np.ndarray:
    """``array`` as an int64 ``[B, H, W]`` class-id array; raises ``ValueError``."""
    array = np.asarray(array)
    if array.ndim != 3:
        raise ValueError(f"{name} must be a [B, H, W] array, got {array.shape}")
    if not np.issubdtype(array.dtype, np.integer):
        raise ValueError(f"{name} must be an integer array, got dtype {array.dtype}")
    return array.astype(np.int64)


def _check_class_range(ids: np.ndarray, num_classes: int, name: str) -> None:
    """Raise ``ValueError`` naming a value of ``ids`` (int ``[N]``) outside ``[0, num_classes)``."""
    bad = ids[(ids < 0) | (ids >= num_classes)]
    if bad.size:
        raise ValueError(
            f"{name} holds class id {int(bad[0])}, outside [0, {num_classes}) "
            f"({bad.size} masked pixels out of range)"
        )


class ConfusionMatrix:
    """Semantic confusion counts accumulated over many panoramas.

    ``matrix[t, p]`` (int64 ``[num_classes, num_classes]``) counts the masked pixels whose
    true class is ``t`` and predicted class is ``p``. Per class ``c``:
    intersection ``matrix[c, c]``; union ``row_sum[c] + column_sum[c] - matrix[c, c]``.
    """

    def __init__(self, num_classes: int) -> None:
        """Start with all counts 0; ``num_classes`` (int >= 1) fixes the valid ids."""
        if isinstance(num_classes, bool) or not isinstance(num_classes, int) or num_classes < 1:
            raise ValueError(f"num_classes must be an int >= 1, got {num_classes!r}")
        self.num_classes = num_classes
        self._matrix = np.zeros((num_classes, num_classes), dtype=np.int64)

    @property
    def matrix(self) -> np.ndarray:
        """A copy of the counts, int64 ``[num_classes, num_classes]``, rows true, columns predicted."""
        return self._matrix.copy()

    @property
    def total(self) -> int:
        """Number of pixels accumulated so far."""
        return int(self._matrix.sum())

    def add(self, predicted: np.ndarray, true: np.ndarray, mask: np.ndarray) -> None:
        """Count the masked pixels of a batch of semantic panoramas.

        Args:
            predicted: ``[B, H, W]`` int class ids.
            true: ``[B, H, W]`` int class ids.
            mask: ``[B, H, W]`` bool; the pixels that count.

        Only masked pixels are checked and counted, so unmasked pixels may hold any id (an
        "ignore" label, say). Nothing is counted if the call raises.

        Raises:
            ValueError: on bad shapes or dtypes, or a masked class id outside
                ``[0, num_classes)`` (the message names the value).
        """
        predicted_ids = _check_labels(predicted, "predicted")
        true_ids = _check_labels(true, "true")
        _check_same_shape(predicted_ids, true_ids, "predicted and true")
        mask = _check_mask(mask, true_ids.shape)
        predicted_ids = predicted_ids[mask]
        true_ids = true_ids[mask]
        _check_class_range(predicted_ids, self.num_classes, "predicted")
        _check_class_range(true_ids, self.num_classes, "true")
        pairs = true_ids * self.num_classes + predicted_ids
        counts = np.bincount(pairs, minlength=self.num_classes**2)
        self._matrix += counts.reshape(self.num_classes, self.num_classes)

    def _true_counts(self) -> np.ndarray:
        """Pixels of each true class, int64 ``[num_classes]``."""
        return self._matrix.sum(axis=1)

    def iou(self) -> np.ndarray:
        """Intersection over union of each class, float64 ``[num_classes]`` in 0..1.

        NaN for a class that appears in neither prediction nor truth (union 0). A class that
        was predicted but never true gets IoU 0.
        """
        intersection = np.diag(self._matrix).astype(np.float64)
        union = self._true_counts() + self._matrix.sum(axis=0) - np.diag(self._matrix)
        result = np.full(self.num_classes, math.nan, dtype=np.float64)
        present = union > 0
        result[present] = intersection[present] / union[present]
        return result

    def miou(self) -> float:
        """Mean IoU over the classes that appear in the truth (true pixel count > 0).

        Such a class has union > 0, so its IoU is a number. Classes only predicted (never
        true) are left out of the mean; their false-positive pixels still lower the IoU of
        the true classes those pixels belong to. Classes in neither are left out too.

        Raises:
            ValueError: if no pixel has been accumulated.
        """
        in_truth = self._true_counts() > 0
        if not np.any(in_truth):
            raise ValueError("mIoU of an empty confusion matrix: no pixel has been added")
        return float(np.mean(self.iou()[in_truth]))

    def pixel_accuracy(self) -> float:
        """Fraction of accumulated pixels whose predicted class is the true one, 0..1.

        Raises:
            ValueError: if no pixel has been accumulated.
        """
        total = self.total
        if total == 0:
            raise ValueError("pixel accuracy of an empty confusion matrix: no pixel has been added")
        return float(np.trace(self._matrix)) / total


def semantic_miou(
    predicted: np.ndarray, true: np.ndarray, mask: np.ndarray, num_classes: int
) -> float:
    """mIoU of one batch: :meth:`ConfusionMatrix.miou` after a single :meth:`ConfusionMatrix.add`.

    Args:
        predicted: ``[B, H, W]`` int class ids.
        true: ``[B, H, W]`` int class ids.
        mask: ``[B, H, W]`` bool; the pixels that count.
        num_classes: number of classes; masked ids must lie in ``[0, num_classes)``.

    Returns:
        Mean IoU over the classes present in the masked truth, 0..1.
    """
    confusion = ConfusionMatrix(num_classes)
    confusion.add(predicted, true, mask)
    return confusion.miou()


__all__ = [
    "BT601_LUMA_WEIGHTS",
    "PSNR_CAP_DB",
    "PSNR_PEAK",
    "SSIM_DYNAMIC_RANGE",
    "SSIM_K1",
    "SSIM_K2",
    "SSIM_SIGMA",
    "ConfusionMatrix",
    "depth_error_m",
    "psnr",
    "semantic_miou",
    "ssim",
    "ssim_map",
]
