"""The segmentation's fast paths give what the plain OpenCV/NumPy calls they replace give."""

import cv2
import numpy as np
import pytest

from sensorimotor.cable.segment import _downsample_area, _histogram, _lift, _times_table


@pytest.mark.parametrize("scale", [2, 3, 4, 8])
def test_lift_equals_the_full_size_product(scale: int) -> None:
    """The gain resized and multiplied in its band of rows only, as over the whole picture:
    bands at the top, the bottom, in between and several of them, sides that the scale
    divides and some that it does not (the plain path)."""
    rng = np.random.default_rng([5, scale])
    for trial in range(150):
        sh, sw = int(rng.integers(2, 50)), int(rng.integers(2, 90))
        gain = np.full((sh, sw), 32, np.uint8)
        for _ in range(int(rng.integers(0, 4))):
            r0, c0 = int(rng.integers(0, sh)), int(rng.integers(0, sw))
            r1, c1 = min(sh, r0 + int(rng.integers(1, 6))), min(sw, c0 + int(rng.integers(1, 9)))
            gain[r0:r1, c0:c1] = rng.integers(32, 97, (r1 - r0, c1 - c0))
        h = sh * scale + (1 if trial % 5 == 0 else 0)
        values = rng.integers(0, 256, (h, sw * scale), dtype=np.uint8)
        up = cv2.resize(gain, values.shape[::-1], interpolation=cv2.INTER_LINEAR)
        expected = cv2.multiply(values, up, scale=1.0 / 32.0)
        _lift(values, gain)
        np.testing.assert_array_equal(values, expected)


def test_downsample_area_equals_opencv_area_mean() -> None:
    rng = np.random.default_rng(7)
    for shape in ((480, 640, 3), (480, 640), (96, 128, 3), (60, 84, 3)):
        image = rng.integers(0, 256, shape, dtype=np.uint8)
        for scale in (2, 4, 8):
            size = (shape[1] // scale, shape[0] // scale)
            np.testing.assert_array_equal(
                _downsample_area(image, scale),
                cv2.resize(image, size, interpolation=cv2.INTER_AREA))


def test_histogram_of_a_strided_sample_read_in_place() -> None:
    rng = np.random.default_rng(8)
    for shape in ((480, 640), (121, 160), (64, 66)):
        values = rng.integers(0, 256, shape, dtype=np.uint8)
        for step in (1, 2, 4):
            expected = np.bincount(values[::step, ::step].ravel(), minlength=256)
            np.testing.assert_array_equal(_histogram(values, step), expected)


@pytest.mark.parametrize("share", [0.0001, 0.3, 0.5, 0.7, 1.0])
def test_times_table_is_opencvs_product(share: float) -> None:
    x = np.random.default_rng(9).integers(0, 256, (480, 640), dtype=np.uint8)
    np.testing.assert_array_equal(cv2.LUT(x, _times_table(share)), cv2.multiply(x, share))
