"""Panorama fidelity metrics on small synthetic images with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dreamwalker.evaluation.image_metrics import (
    PSNR_CAP_DB,
    ConfusionMatrix,
    depth_error_m,
    psnr,
    semantic_miou,
    ssim,
    ssim_map,
)

HEIGHT = 24
WIDTH = 48


def textured_rgb(batch: int = 2, seed: int = 0) -> np.ndarray:
    """A uint8 ``[batch, HEIGHT, WIDTH, 3]`` panorama: smooth gradients plus random texture."""
    rng = np.random.default_rng(seed)
    rows = np.linspace(0.0, 1.0, HEIGHT)[:, None, None]
    cols = np.linspace(0.0, 2.0 * math.pi, WIDTH, endpoint=False)[None, :, None]
    base = 120.0 + 60.0 * rows + 40.0 * np.sin(cols + np.array([0.0, 1.0, 2.0]))
    texture = rng.uniform(-30.0, 30.0, size=(batch, HEIGHT, WIDTH, 3))
    return np.clip(base[None] + texture, 0, 255).astype(np.uint8)


def noisy(rgb: np.ndarray, sigma: float, seed: int = 1) -> np.ndarray:
    """``rgb`` plus Gaussian noise of ``sigma`` grey levels, clipped back to uint8."""
    rng = np.random.default_rng(seed)
    values = rgb.astype(np.float64) + rng.normal(0.0, sigma, size=rgb.shape)
    return np.clip(np.rint(values), 0, 255).astype(np.uint8)


def full_mask(batch: int = 2) -> np.ndarray:
    """All pixels count: bool ``[batch, HEIGHT, WIDTH]``."""
    return np.ones((batch, HEIGHT, WIDTH), dtype=bool)


# ------------------------------------------------------------------------------ PSNR / SSIM


def test_identical_images_give_psnr_cap_and_ssim_one() -> None:
    rgb = textured_rgb()
    np.testing.assert_array_equal(psnr(rgb, rgb, full_mask()), [PSNR_CAP_DB, PSNR_CAP_DB])
    np.testing.assert_allclose(ssim(rgb, rgb, full_mask()), [1.0, 1.0], rtol=0, atol=1e-12)


def test_psnr_of_constant_error_is_exact() -> None:
    true = textured_rgb().clip(0, 240)
    predicted = true + np.uint8(10)
    expected = 20.0 * math.log10(255.0 / 10.0)
    np.testing.assert_allclose(psnr(predicted, true, full_mask()), expected, rtol=1e-12)
    # Float input in 0..255 gives the same answer.
    as_float = psnr(predicted.astype(np.float32), true.astype(np.float64), full_mask())
    np.testing.assert_allclose(as_float, expected, rtol=1e-12)


def test_psnr_never_exceeds_the_cap() -> None:
    true = np.zeros((1, 400, 400, 3), dtype=np.uint8)
    predicted = true.copy()
    predicted[0, 0, 0, 0] = 1  # MSE 1 / 480000: uncapped PSNR would be about 104.8 dB
    assert psnr(predicted, true, np.ones((1, 400, 400), dtype=bool))[0] == PSNR_CAP_DB


def test_mask_excludes_pixels() -> None:
    true = textured_rgb()
    predicted = noisy(true, 8.0)
    mask = np.zeros((2, HEIGHT, WIDTH), dtype=bool)
    mask[:, 6:18, 10:30] = True
    corrupted = predicted.copy()
    corrupted[~mask] = 255 - corrupted[~mask]
    assert psnr(corrupted, true, mask) == pytest.approx(psnr(predicted, true, mask), rel=1e-12)
    # SSIM windows (7 px, reach 3) see neighbours, so corrupt only pixels beyond their reach.
    far = np.ones((2, HEIGHT, WIDTH), dtype=bool)
    far[:, 3:21, 7:33] = False
    corrupted = predicted.copy()
    corrupted[far] = 0
    np.testing.assert_allclose(ssim(corrupted, true, mask), ssim(predicted, true, mask), atol=1e-12)
    assert not np.allclose(ssim(corrupted, true, full_mask()), ssim(predicted, true, full_mask()))


def test_ssim_falls_as_noise_rises() -> None:
    true = textured_rgb()
    scores = [ssim(noisy(true, sigma), true, full_mask()) for sigma in (2.0, 8.0, 20.0, 50.0)]
    for cleaner, noisier in zip(scores, scores[1:], strict=False):
        assert np.all(noisier < cleaner)
    assert np.all(scores[0] < 1.0)


@pytest.mark.parametrize("shift", [1, 3, 17, WIDTH - 2])
def test_ssim_is_unchanged_by_rolling_in_longitude(shift: int) -> None:
    true = textured_rgb()
    predicted = noisy(true, 25.0)
    rolled_true = np.roll(true, shift, axis=2)
    rolled_predicted = np.roll(predicted, shift, axis=2)
    np.testing.assert_allclose(
        ssim(rolled_predicted, rolled_true, full_mask()),
        ssim(predicted, true, full_mask()),
        rtol=0,
        atol=1e-12,
    )
    # The map itself rolls with the images: the seam at the image edge is invisible.
    np.testing.assert_allclose(
        ssim_map(rolled_predicted, rolled_true),
        np.roll(ssim_map(predicted, true), shift, axis=2),
        rtol=0,
        atol=1e-12,
    )


def test_empty_mask_raises() -> None:
    rgb = textured_rgb()
    mask = full_mask()
    mask[1] = False
    with pytest.raises(ValueError, match="sample 1"):
        psnr(rgb, rgb, mask)
    with pytest.raises(ValueError, match="sample 1"):
        ssim(rgb, rgb, mask)


def test_bad_inputs_raise() -> None:
    rgb = textured_rgb()
    with pytest.raises(ValueError, match="bool"):
        psnr(rgb, rgb, full_mask().astype(np.uint8))
    with pytest.raises(ValueError, match=r"\[B, H, W, 3\]"):
        psnr(rgb[0], rgb[0], full_mask()[0])
    with pytest.raises(ValueError, match="0..255"):
        psnr(rgb.astype(np.float64) * 2.0, rgb, full_mask())
    with pytest.raises(ValueError, match="odd"):
        ssim(rgb, rgb, full_mask(), window=6)


# ------------------------------------------------------------------------------ depth


def test_depth_error_counts_predicted_zero_and_ignores_true_zero() -> None:
    true = np.array([[[2.0, 4.0, 0.0, 3.0]]])
    predicted = np.array([[[2.5, 0.0, 9.0, 3.0]]])
    mask = np.array([[[True, True, True, False]]])
    # Pixel 0: 0.5 m; pixel 1: predicted unknown, full 4 m; pixel 2: true unknown, skipped;
    # pixel 3: unmasked.
    np.testing.assert_allclose(depth_error_m(predicted, true, mask), [(0.5 + 4.0) / 2.0])


def test_depth_error_per_sample_and_raises_without_pixels() -> None:
    true = np.array([[[1.0, 2.0]], [[3.0, 0.0]]])
    predicted = np.array([[[1.0, 1.0]], [[1.0, 5.0]]])
    mask = np.ones((2, 1, 2), dtype=bool)
    np.testing.assert_allclose(depth_error_m(predicted, true, mask), [0.5, 2.0])
    true[1] = 0.0
    with pytest.raises(ValueError, match="sample 1"):
        depth_error_m(predicted, true, mask)
    with pytest.raises(ValueError, match=">= 0"):
        depth_error_m(-predicted, np.abs(true) + 1.0, mask)


# ------------------------------------------------------------------------------ semantics


def test_miou_on_a_hand_computed_two_class_example() -> None:
    true = np.array([[[0, 0, 1, 1, 1]]])
    predicted = np.array([[[0, 1, 1, 1, 0]]])
    mask = np.array([[[True, True, True, True, False]]])
    # Masked pixels: (t, p) = (0,0), (0,1), (1,1), (1,1).
    # Class 0: intersection 1, union 2 -> 1/2. Class 1: intersection 2, union 3 -> 2/3.
    confusion = ConfusionMatrix(2)
    confusion.add(predicted, true, mask)
    np.testing.assert_array_equal(confusion.matrix, [[1, 1], [0, 2]])
    np.testing.assert_allclose(confusion.iou(), [0.5, 2.0 / 3.0])
    assert confusion.miou() == pytest.approx((0.5 + 2.0 / 3.0) / 2.0)
    assert confusion.pixel_accuracy() == pytest.approx(3.0 / 4.0)
    assert semantic_miou(predicted, true, mask, 2) == pytest.approx(7.0 / 12.0)


def test_miou_leaves_out_classes_absent_from_truth() -> None:
    true = np.array([[[0, 0, 1, 1]]])
    predicted = np.array([[[0, 2, 1, 1]]])
    mask = np.ones((1, 1, 4), dtype=bool)
    confusion = ConfusionMatrix(4)
    confusion.add(predicted, true, mask)
    iou = confusion.iou()
    # Class 2 only predicted: IoU 0 but not in the mean. Class 3 in neither: NaN.
    np.testing.assert_allclose(iou[:3], [0.5, 1.0, 0.0])
    assert math.isnan(iou[3])
    assert confusion.miou() == pytest.approx(0.75)


def test_confusion_accumulates_over_adds() -> None:
    rng = np.random.default_rng(3)
    predicted = rng.integers(0, 5, size=(4, 6, 8))
    true = rng.integers(0, 5, size=(4, 6, 8))
    mask = rng.random((4, 6, 8)) < 0.7
    in_two = ConfusionMatrix(5)
    in_two.add(predicted[:1], true[:1], mask[:1])
    in_two.add(predicted[1:], true[1:], mask[1:])
    in_one = ConfusionMatrix(5)
    in_one.add(predicted, true, mask)
    np.testing.assert_array_equal(in_two.matrix, in_one.matrix)
    assert in_two.total == int(mask.sum())
    np.testing.assert_array_equal(in_two.iou(), in_one.iou())
    assert in_two.miou() == in_one.miou()
    assert in_two.pixel_accuracy() == in_one.pixel_accuracy()


def test_bad_class_id_raises_and_names_it() -> None:
    true = np.array([[[0, 1, 7]]])
    predicted = np.array([[[0, -2, 1]]])
    confusion = ConfusionMatrix(3)
    with pytest.raises(ValueError, match="class id 7"):
        confusion.add(np.zeros_like(true), true, np.ones((1, 1, 3), dtype=bool))
    with pytest.raises(ValueError, match="class id -2"):
        confusion.add(predicted, np.zeros_like(predicted), np.ones((1, 1, 3), dtype=bool))
    assert confusion.total == 0
    # An out-of-range id on an unmasked pixel is ignored.
    confusion.add(np.zeros_like(true), true, np.array([[[True, True, False]]]))
    assert confusion.total == 2
    with pytest.raises(ValueError, match="empty"):
        ConfusionMatrix(3).miou()
