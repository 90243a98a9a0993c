"""The segmentation's Numba kernels give what the OpenCV calls they replace give, bit for bit.

Each kernel re-derives an OpenCV rounding (the area mean's half to even, INTER_LINEAR's
fixed point, GaussianBlur's binomial, cv2.multiply's product, cv2.threshold's floor):
these tests hold them to the library on ties, borders and odd sizes.
"""

import math

import cv2
import numpy as np
import pytest

from sensorimotor.cable.segment import (
    SegmentOptions,
    _background_model,
    _background_residue,
    _BackgroundModel,
    _binarize,
    _downsample_area,
    _residue_levels,
    _shade_gain,
    _threshold,
    binarize,
    table_gaps,
)


def _tie_rich(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """An 8-bit image whose block sums and interpolations often fall on exact halves."""
    if rng.random() < 0.5:
        return rng.integers(0, 256, shape, dtype=np.uint8)
    return (rng.integers(0, 4, shape) * 64 + rng.integers(0, 2, shape) * 8).astype(np.uint8)


def _residue_plain(image: np.ndarray, parts: _BackgroundModel, max_shade_gain: float,
                   shade_knee: float) -> np.ndarray:
    """The background residue in whole-picture OpenCV calls: the model up-sampled, every
    channel's saturated residue in its polarity, their largest, times the shade gain."""
    h, w = image.shape[:2]
    up = cv2.resize(parts.model, (w, h), interpolation=cv2.INTER_LINEAR)
    planes = [cv2.subtract(image[:, :, c].copy(), up[:, :, c].copy()) if bright
              else cv2.subtract(up[:, :, c].copy(), image[:, :, c].copy())
              for c, bright in enumerate(parts.is_bright)]
    residue = cv2.max(cv2.max(planes[0], planes[1]), planes[2])
    gain = _shade_gain(parts.model, max_shade_gain, shade_knee) if max_shade_gain > 1 else None
    if gain is not None:
        up_gain = cv2.resize(gain, (w, h), interpolation=cv2.INTER_LINEAR)
        residue = cv2.multiply(residue, up_gain, scale=1.0 / 32.0)
    return residue


def test_block_mean_is_opencvs_area_mean_on_ties() -> None:
    rng = np.random.default_rng(61)
    for shape in ((480, 640, 3), (16, 16, 3), (4, 4, 3), (36, 100, 3)):
        for _ in range(6):
            image = _tie_rich(rng, shape)
            size = (shape[1] // 4, shape[0] // 4)
            np.testing.assert_array_equal(
                _downsample_area(image, 4), cv2.resize(image, size, interpolation=cv2.INTER_AREA))
    for level in (0, 8, 255):  # flat images: every block sum a tie or a maximum
        image = np.full((32, 48, 3), level, np.uint8)
        np.testing.assert_array_equal(_downsample_area(image, 4), image[::4, ::4])


@pytest.mark.parametrize("scale", [2, 4, 8])
def test_fused_residue_is_the_whole_picture_computation(scale: int) -> None:
    """Random models of random polarities (the shade gain off, on, and lifting much of
    the picture), sides of every width modulo the SIMD lanes, smoothed and not."""
    rng = np.random.default_rng([62, scale])
    for _ in range(40):
        sh, sw = int(rng.integers(2, 40)), int(rng.integers(2, 60))
        image = _tie_rich(rng, (sh * scale, sw * scale, 3))
        model = cv2.GaussianBlur(_tie_rich(rng, (sh, sw, 3)), (3, 3), 0)
        is_bright = rng.integers(0, 2, 3).astype(bool)
        parts = _BackgroundModel(model, model, is_bright, 3)
        for gain, knee in ((1.0, 0.6), (3.0, 0.6), (7.9, 1.0)):
            plain = _residue_plain(image, parts, gain, knee)
            np.testing.assert_array_equal(_background_residue(image, parts, gain, knee), plain)
            np.testing.assert_array_equal(
                _background_residue(image, parts, gain, knee, smooth=True),
                cv2.GaussianBlur(plain, (3, 3), 0))


def test_fused_residue_of_a_picture_in_shade_and_its_odd_crops() -> None:
    """A cable under a hard shadow (the gain above 1 in a band of rows), the whole picture
    and crops whose sides the factor does not divide (the OpenCV path), both polarities."""
    rng = np.random.default_rng(63)
    image = np.full((240, 320, 3), 170, np.uint8)
    image[:, 180:] //= 3  # the shadow
    cv2.line(image, (10, 30), (300, 200), (40, 60, 200), 5)
    image = cv2.add(image, rng.integers(0, 6, image.shape, dtype=np.uint8))
    for crop in (image, np.ascontiguousarray(image[:237, :318])):
        for flip in (False, True):
            parts = _background_model(crop, 4, 1 / 68, flip)
            np.testing.assert_array_equal(_background_residue(crop, parts, 3.0, 0.6),
                                          _residue_plain(crop, parts, 3.0, 0.6))


def test_residue_levels_are_the_percentiles_of_the_residues() -> None:
    rng = np.random.default_rng(64)
    for _ in range(30):
        sh, sw = int(rng.integers(1, 50)), int(rng.integers(1, 70))
        small = _tie_rich(rng, (sh, sw, 3))
        opened = cv2.erode(small, np.ones((3, 3), np.uint8))
        closed = cv2.dilate(small, np.ones((3, 3), np.uint8))
        bright = cv2.subtract(small, opened)[::2, ::2].reshape(-1, 3)
        dark = cv2.subtract(closed, small)[::2, ::2].reshape(-1, 3)
        k = max(0, int(0.995 * len(bright)) - 1)
        kth = np.zeros(6, np.int64)
        _residue_levels(small, opened, closed, k, kth)
        expected = np.concatenate([np.partition(bright, k, axis=0)[k],
                                   np.partition(dark, k, axis=0)[k]])
        np.testing.assert_array_equal(kth, expected)


def test_threshold_is_two_opencv_thresholds_a_count_and_a_box() -> None:
    """The one-pass threshold's mask is binarize's two cv2.threshold calls' (a threshold
    of x passes the values above floor(x)), its count cv2.countNonZero's and its box
    cv2.boundingRect's: empty, one pixel, touching the sides, strided input."""
    rng = np.random.default_rng(65)
    cases = [np.zeros((20, 30), np.uint8), np.full((20, 30), 255, np.uint8)]
    one = np.zeros((20, 30), np.uint8)
    one[0, 29] = 200
    cases.append(one)
    for _ in range(60):
        h, w = int(rng.integers(1, 120)), int(rng.integers(1, 160))
        values = cv2.GaussianBlur((rng.random((h, w)) < 0.05).astype(np.uint8) * 200, (5, 5), 0)
        cases.append(cv2.add(values, rng.integers(0, 12, (h, w), dtype=np.uint8)))
    cases.append(cases[-1][:, ::2])
    for values in cases:
        for weak, strong in ((10.0, 20.5), (10.7, 10.7), (0.2, 254.9), (-3.0, 3.0),
                             (float(rng.uniform(0, 60)), float(rng.uniform(60, 200)))):
            plain = cv2.threshold(values, weak, 128, cv2.THRESH_BINARY)[1]
            cv2.add(plain, cv2.threshold(values, strong, 127, cv2.THRESH_BINARY)[1], dst=plain)
            mask = np.empty(values.shape, np.uint8)
            count, u0, v0, u1, v1 = _threshold(values, max(0, math.floor(weak) + 1),
                                               max(0, math.floor(strong) + 1), mask)
            np.testing.assert_array_equal(mask, plain)
            assert count == cv2.countNonZero(plain)
            assert (u0, v0, u1 - u0, v1 - v0) == cv2.boundingRect(plain)


def test_binarize_box_is_the_masks_bounding_rect() -> None:
    rng = np.random.default_rng(67)
    opts = SegmentOptions(min_eta=0.0, min_contrast=0.0, max_foreground=1.0)
    for _ in range(30):
        h, w = int(rng.integers(16, 120)), int(rng.integers(16, 160))
        values = cv2.GaussianBlur((rng.random((h, w)) < 0.05).astype(np.uint8) * 200, (5, 5), 0)
        for method in ("background", "otsu"):
            mask, refusal, box = _binarize(values, method, opts, values)
            assert refusal is None
            assert box is None or box == cv2.boundingRect(mask)
            np.testing.assert_array_equal(mask, binarize(values, method, opts, values)[0])


def test_table_gaps_down_sampled_test_is_the_plain_one() -> None:
    """table_gaps finds gaps exactly where the down-sampled test in whole-image OpenCV
    calls says the covered pixels are table."""
    rng = np.random.default_rng(66)
    found = 0
    for trial in range(40):
        image = np.full((160, 240, 3), 150, np.uint8)
        for _ in range(3):  # strands closer than the model's element, of both polarities
            p0 = (int(rng.integers(0, 240)), int(rng.integers(0, 160)))
            p1 = (int(rng.integers(0, 240)), int(rng.integers(0, 160)))
            colour = tuple(int(c) for c in rng.choice([20, 250], 3))
            cv2.line(image, p0, p1, colour, int(rng.integers(3, 9)))
        image = cv2.add(image, rng.integers(0, 8, image.shape, dtype=np.uint8))
        parts = _background_model(image, 4, 1 / 68, bool(trial % 2))
        values = _background_residue(image, parts, 1.0, 0.6, smooth=True)
        mask, refusal = binarize(image, "background", SegmentOptions(max_foreground=1.0,
                                                                    min_eta=0.0), values)
        if refusal is not None:
            continue
        flip = (*tuple(0.0 if b else 255.0 for b in parts.is_bright), 0.0)
        small, model = cv2.bitwise_xor(parts.small, flip), cv2.bitwise_xor(parts.model, flip)
        side = round(parts.side * 1.5) | 1
        lifted = cv2.morphologyEx(model, cv2.MORPH_CLOSE,
                                  cv2.getStructuringElement(cv2.MORPH_RECT, (side, side)),
                                  borderType=cv2.BORDER_REFLECT)
        plain = cv2.multiply(cv2.subtract(small, model).max(axis=2), 0.5)
        table = cv2.absdiff(small, lifted).max(axis=2) < plain
        covered = mask[2::4, 2::4] > 0
        gaps = table_gaps(image, mask, parts, 0.5, 1.5, 5)
        if not (covered & table).any():
            assert gaps is None
        found += gaps is not None
    assert found  # (some pictures have gaps to look at)
