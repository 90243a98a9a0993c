"""The cable pipeline's fast paths against the plain computations they replace.

Each speed-up must give the same numbers bit for bit (the pipeline's results were checked
end to end when they went in); these tests pin the places where that is easy to get wrong:
rounding, border handling, a shortcut taken only in the common case.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from sensorimotor.cable.ellipse import _unwrapped_span
from sensorimotor.cable.grasp import (
    _bilinear,
    _march_mask,
    _plane_design,
    _table_residual,
)
from sensorimotor.cable.segment import (
    _clean,
    _downsample_area,
    _ellipse_element,
    background_score,
    otsu_bimodality,
    select_cable,
)


def _tie_rich(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """An 8-bit image whose block sums often end in exactly one half (rounding ties)."""
    if rng.random() < 0.5:
        return rng.integers(0, 256, shape, dtype=np.uint8)
    return (rng.integers(0, 4, shape) * 64 + rng.integers(0, 2, shape) * 8).astype(np.uint8)


@pytest.mark.parametrize("shape", [(480, 640, 3), (16, 16, 3), (48, 40, 3), (64, 64),
                                   (481, 640, 3), (30, 50, 3)])
@pytest.mark.parametrize("scale", [1, 2, 3, 4, 5, 8])
def test_downsample_area_is_opencvs_area_mean_bit_for_bit(shape, scale):
    rng = np.random.default_rng([scale, *shape])
    h, w = shape[:2]
    for _ in range(4):
        image = _tie_rich(rng, shape)
        plain = cv2.resize(image, (max(1, w // scale), max(1, h // scale)),
                           interpolation=cv2.INTER_AREA)
        np.testing.assert_array_equal(_downsample_area(image, scale), plain)


def _background_score_plain(image, scale=4, kernel_per_px=1 / 68, flip=False):
    """background_score as first written: one cv2.resize, percentiles along axis 0."""
    h, w = image.shape[:2]
    small = cv2.resize(image, (max(1, w // scale), max(1, h // scale)),
                       interpolation=cv2.INTER_AREA)
    side = max(3, round(min(h, w) * kernel_per_px) | 1)
    element = cv2.getStructuringElement(cv2.MORPH_RECT, (side, side))
    opened = cv2.morphologyEx(small, cv2.MORPH_OPEN, element, borderType=cv2.BORDER_REFLECT)
    closed = cv2.morphologyEx(small, cv2.MORPH_CLOSE, element, borderType=cv2.BORDER_REFLECT)
    bright = cv2.subtract(small, opened)[::2, ::2].reshape(-1, 3)
    dark = cv2.subtract(closed, small)[::2, ::2].reshape(-1, 3)
    k = max(0, int(0.995 * len(bright)) - 1)
    is_bright = (np.partition(bright, k, axis=0)[k].astype(np.int16)
                 >= np.partition(dark, k, axis=0)[k]) != flip
    model = np.where(is_bright, opened, closed)
    model = cv2.resize(model, (w, h), interpolation=cv2.INTER_LINEAR).astype(np.int16)
    residue = np.where(is_bright, image.astype(np.int16) - model, model - image)
    return np.clip(residue, 0, 255).max(axis=2).astype(np.uint8)


@pytest.mark.parametrize("flip", [False, True])
def test_background_score_matches_the_plain_computation(flip):
    rng = np.random.default_rng(3 + flip)
    for shape in ((480, 640, 3), (120, 200, 3), (97, 131, 3)):
        image = cv2.GaussianBlur(_tie_rich(rng, shape), (5, 5), 0)
        cv2.line(image, (5, 7), (shape[1] - 9, shape[0] - 4), (30, 220, 90), 4)
        np.testing.assert_array_equal(background_score(image, flip=flip),
                                      _background_score_plain(image, flip=flip))


def _blobs(rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    """A 0/128/255 mask: bars, rings, specks, some touching the border or a corner."""
    mask = np.zeros((h, w), np.uint8)
    for _ in range(rng.integers(1, 5)):
        p0 = (int(rng.integers(-5, w + 5)), int(rng.integers(-5, h + 5)))
        p1 = (int(rng.integers(-5, w + 5)), int(rng.integers(-5, h + 5)))
        cv2.line(mask, p0, p1, int(rng.choice([128, 255])), int(rng.integers(1, 9)))
    if rng.random() < 0.5:
        cv2.circle(mask, (int(rng.integers(0, w)), int(rng.integers(0, h))),
                   int(rng.integers(5, 30)), 255, int(rng.integers(2, 6)))
    specks = rng.random((h, w)) < 0.002
    mask[specks] = 255
    for corner in ((0, 0), (0, -1), (-1, 0), (-1, -1)):
        if rng.random() < 0.3:
            mask[corner] = 255
    return mask


@pytest.mark.parametrize("side", [3, 5, 7])
def test_opening_and_closing_in_a_box_match_the_whole_picture(side):
    rng = np.random.default_rng(side)
    kernel = _ellipse_element(side)
    for trial in range(40):
        h, w = (int(rng.integers(16, 120)), int(rng.integers(16, 160)))
        mask = _blobs(rng, h, w) if trial else np.zeros((h, w), np.uint8)
        plain = cv2.morphologyEx(mask, cv2.MORPH_OPEN, kernel)
        plain = cv2.morphologyEx(plain, cv2.MORPH_CLOSE, kernel)
        fast = mask.copy()
        u0, v0, bw, bh = _clean(fast, kernel)
        np.testing.assert_array_equal(fast, plain)
        outside = np.ones_like(fast, dtype=bool)
        outside[v0:v0 + bh, u0:u0 + bw] = False
        assert not fast[outside].any()


def test_select_cable_in_a_box_finds_the_same_cable():
    rng = np.random.default_rng(11)
    for _ in range(30):
        mask = _blobs(rng, 120, 160)
        cv2.line(mask, (3, 60), (150, 70), 255, 5)  # always one long bar
        cv2.circle(mask, (40, 30), 12, 0, -1)  # a hole in whatever crosses it
        box = _clean(mask, _ellipse_element(3))
        plain, fast = select_cable(mask), select_cable(mask, roi=box)
        assert bool(plain) == bool(fast)
        if not plain:
            assert plain.reason == fast.reason
            continue
        np.testing.assert_array_equal(fast.mask, plain.mask)
        np.testing.assert_array_equal(fast.contour, plain.contour)
        assert (fast.width_px, fast.length_px, fast.n_cables, fast.bbox) == \
               (plain.width_px, plain.length_px, plain.n_cables, plain.bbox)


def test_otsu_bimodality_on_degenerate_histograms():
    for values in (np.zeros((40, 40), np.uint8), np.full((300, 300), 255, np.uint8),
                   np.array([0, 255] * 50, np.uint8), np.arange(256, dtype=np.uint8)):
        threshold, eta, gap = otsu_bimodality(values)
        assert all(math.isfinite(x) for x in (threshold, eta, gap))
    two = np.array([10] * 70 + [200] * 30, np.uint8)
    threshold, eta, gap = otsu_bimodality(two)
    assert 10 <= threshold < 200 and eta == pytest.approx(1.0) and gap == pytest.approx(190)


def _bilinear_plain(image: np.ndarray, pts: np.ndarray) -> np.ndarray:
    out = np.zeros(len(pts))
    h, w = image.shape
    for i, (u, v) in enumerate(pts):
        a, b = math.floor(u), math.floor(v)
        if 0 <= a < w - 1 and 0 <= b < h - 1:
            fu, fv = u - a, v - b
            out[i] = ((1 - fu) * (1 - fv) * float(image[b, a]) + fu * (1 - fv)
                      * float(image[b, a + 1]) + (1 - fu) * fv * float(image[b + 1, a])
                      + fu * fv * float(image[b + 1, a + 1]))
    return out


def test_bilinear_samples_inside_and_partly_outside():
    rng = np.random.default_rng(5)
    image = rng.integers(0, 256, (40, 60), dtype=np.uint8)
    inside = rng.uniform([0, 0], [58.99, 38.99], (200, 2))
    partly = rng.uniform([-3, -3], [62, 42], (200, 2))
    for pts in (inside, partly, partly[:1]):
        np.testing.assert_array_equal(_bilinear(image, pts), _bilinear_plain(image, pts))
        # a strided (non-contiguous) image takes the indexed path: same numbers
        wide = np.zeros((40, 120), np.uint8)
        wide[:, ::2] = image
        np.testing.assert_array_equal(_bilinear(wide[:, ::2], pts), _bilinear(image, pts))


def test_march_mask_inside_and_across_the_border():
    mask = np.zeros((30, 40), bool)
    mask[10:20, 5:40] = True
    origin = np.array([10.0, 15.0])
    assert _march_mask(mask, origin, np.array([1.0, 0.0]), 10.0) == 10.0  # stays on
    assert _march_mask(mask, origin, np.array([1.0, 0.0]), 60.0) == 29.25  # leaves it
    assert _march_mask(mask, origin, np.array([0.0, 1.0]), 20.0) == 4.25
    assert _march_mask(mask, origin, np.array([-1.0, 0.0]), 20.0) == 5.75


def test_unwrapped_span_is_numpys_unwrap():
    rng = np.random.default_rng(2)
    for _ in range(300):
        theta = np.cumsum(rng.normal(0.0, rng.choice([0.05, 0.5, 2.0]), rng.integers(2, 30)))
        theta = np.arctan2(np.sin(theta), np.cos(theta))  # wrapped into (-pi, pi]
        unwrapped = np.unwrap(theta)
        assert _unwrapped_span(theta) == abs(float(unwrapped[-1]) - float(unwrapped[0]))
    jump = np.array([3.0, -3.0, 3.0, -math.pi, math.pi])
    assert _unwrapped_span(jump) == abs(float(np.unwrap(jump)[-1] - np.unwrap(jump)[0]))


def _table_residual_plain(patch, row):
    """_table_residual without the cable's mask, as first written (rows and columns)."""
    n_a, n_l = patch.shape[:2]
    border = np.zeros((n_a, n_l), dtype=bool)
    border[:3] = border[-3:] = True
    border[:, -3:] = True
    ii, jj = np.nonzero(border)
    design = np.stack([np.ones(ii.size), ii / n_a, jj / n_l], axis=1)
    values = patch[ii, jj].astype(np.float64)
    keep = None
    for _ in range(2):
        d = design if keep is None else design[keep]
        v = values if keep is None else values[keep]
        coef = np.linalg.solve(d.T @ d, d.T @ v)
        res = np.max(np.abs(values - design @ coef), axis=1)
        keep = res <= 3.0 * (float(np.median(res if keep is None else res[keep])) + 0.5)
    c = coef.astype(np.float32)
    diff = patch.astype(np.float32) - c[0]
    diff -= (np.arange(n_a, dtype=np.float32) / n_a)[:, None, None] * c[1]
    diff -= (np.arange(n_l, dtype=np.float32) / n_l)[None, :, None] * c[2]
    np.abs(diff, out=diff)
    dist = np.max(diff, axis=2)
    return dist, coef[0] + (row / n_a) * coef[1], float(np.median(dist[ii, jj]))


def test_table_residual_per_plane_matches_the_broadcast_formula():
    rng = np.random.default_rng(9)
    for n_a, n_l in ((21, 17), (53, 51), (9, 30)):
        i, j = np.mgrid[0:n_a, 0:n_l]
        plane = 90 + 0.8 * i[..., None] - 0.5 * j[..., None] + np.array([0, 20, -15])
        patch = np.clip(plane + rng.normal(0, 3, (n_a, n_l, 3)), 0, 255).astype(np.uint8)
        patch[n_a // 3:n_a // 2, 2:n_l - 5] = (20, 200, 40)  # a plug
        patch[:4, : n_l // 2] = 250  # a strand across the border
        for image in (patch, patch.astype(np.float32)):
            dist, table, noise = _table_residual(image, n_a // 2)
            d0, t0, n0 = _table_residual_plain(image, n_a // 2)
            np.testing.assert_array_equal(dist, d0)
            np.testing.assert_array_equal(table, t0)
            assert noise == n0
    flat, design = _plane_design(12, 10)
    assert not flat.flags.writeable and not design.flags.writeable
    rows, cols = np.divmod(flat, 10)
    np.testing.assert_array_equal(design[:, 1] * 12, rows)
    np.testing.assert_array_equal(np.rint(design[:, 2] * 10), cols)
