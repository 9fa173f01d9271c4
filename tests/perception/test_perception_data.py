"""Augmentations keep image and masks consistent; label selection; tensors for torchvision."""

from __future__ import annotations

import numpy as np
from det_toys import ellipse_sample

from transgrasp.perception.data import AugmentConfig, augment_example, example_from_sample, example_to_tensors


def _no_colour(**kw) -> AugmentConfig:
    """Geometry only: colour jitter and the photometric steps (white balance, blur, noise, JPEG) off, so pixel
    values stay the image's own and the tests below can compare them exactly."""
    return AugmentConfig(brightness=0.0, contrast=0.0, saturation=0.0, white_balance_prob=0.0, blur_prob=0.0,
                         noise_prob=0.0, jpeg_prob=0.0, **kw)


def test_geometric_augmentation_moves_masks_with_the_image():
    """Objects are the only bright pixels: after flip + zoom the masks must still cover exactly them."""
    sample = ellipse_sample(5, size=64)
    ex = example_from_sample(sample)
    bright = (ex.rgb.min(axis=2) >= 150)
    assert np.array_equal(bright, ex.masks.any(0))  # the premise of the test
    for seed in range(6):
        out = augment_example(ex, _no_colour(hflip_prob=0.5, scale_range=(0.8, 1.25)), np.random.default_rng(seed))
        assert out.rgb.shape == ex.rgb.shape and out.masks.shape[1:] == (64, 64)
        union = out.masks.any(0)
        bright = out.rgb.min(axis=2) >= 150
        # nearest-neighbour masks vs bilinear image: they may disagree only on a thin contour
        assert (union ^ bright).sum() <= 0.25 * max(union.sum(), 1)
        assert union[bright].mean() > 0.9


def test_flip_only_is_exact_and_seeded():
    ex = example_from_sample(ellipse_sample(2))
    cfg = _no_colour(hflip_prob=1.0, scale_range=(1.0, 1.0))
    out = augment_example(ex, cfg, np.random.default_rng(0))
    assert np.array_equal(out.rgb, ex.rgb[:, ::-1]) and np.array_equal(out.masks, ex.masks[:, :, ::-1])
    jitter = AugmentConfig()
    a = augment_example(ex, jitter, np.random.default_rng(7))
    b = augment_example(ex, jitter, np.random.default_rng(7))
    assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.masks, b.masks)


def test_zoom_out_pads_and_drops_nothing_that_remains_visible():
    ex = example_from_sample(ellipse_sample(4))
    out = augment_example(ex, _no_colour(hflip_prob=0.0, scale_range=(0.5, 0.5)), np.random.default_rng(1))
    assert len(out.masks) == len(ex.masks)
    assert np.allclose(out.masks.sum(axis=(1, 2)), 0.25 * ex.masks.sum(axis=(1, 2)), rtol=0.2)


def test_transparent_label_mode_drops_opaque_distractors():
    sample = ellipse_sample(0, n_objects=2, opaque_distractor=True)
    ex = example_from_sample(sample, "transparent")
    assert len(ex.masks) == 2 and ex.labels.tolist() == [1, 1]
    assert len(example_from_sample(sample, "category").masks) == 3
    image, target = example_to_tensors(ex)
    assert image.shape == (3, 64, 64) and float(image.min()) >= 0 and float(image.max()) <= 1
    ys, xs = np.nonzero(ex.masks[0])
    assert target["boxes"][0].tolist() == [xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]
