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

from sensorimotor.cable.ellipse import _unwrapped_span, fit_line, principal_direction
from sensorimotor.cable.grasp import (
    _bilinear,
    _clean_samples,
    _connector_cues,
    _edge_along,
    _look_ahead,
    _march_mask,
    _plane_design,
    _sharp_step,
    _solve3,
    _table_residual,
    recentre_near_end,
)
from sensorimotor.cable.segment import (
    _blob_levels,
    _clean,
    _downsample_area,
    _ellipse_element,
    background_score,
    otsu_bimodality,
    select_cable,
)
from sensorimotor.cable.trace import arc_length, cross_sections, median, resample_polyline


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
            # (the compiled fit sums and eliminates in its own order: the planes agree
            # to the last few bits, which the float32 distances do not see)
            np.testing.assert_array_equal(dist, d0)
            np.testing.assert_allclose(table, t0, rtol=1e-12, atol=0)
            assert noise == n0
    flat, design = _plane_design(12, 10)
    assert not flat.flags.writeable and not design.flags.writeable
    rows, cols = np.divmod(flat, 10)
    np.testing.assert_array_equal(design[:, 1] * 12, rows)
    np.testing.assert_array_equal(np.rint(design[:, 2] * 10), cols)


def test_median_is_numpys_median_bit_for_bit():
    # (odd and even counts, ties, sorted and reversed runs, float32: the quickselect's
    # middle two and their mean in the values' own type)
    rng = np.random.default_rng(21)
    for trial in range(3000):
        n = int(rng.integers(1, 300))
        kind = trial % 4
        if kind == 0:
            v = rng.normal(size=n) * 40
        elif kind == 1:
            v = rng.integers(0, 5, n).astype(np.float64)
        elif kind == 2:
            v = np.sort(rng.normal(size=n))[::-1].copy()
        else:
            v = (rng.normal(size=n) * 1e3).astype(np.float32)
        got = median(v)
        assert isinstance(got, float)
        assert got == float(np.median(v).astype(v.dtype)), (trial, n)
        m = rng.normal(size=(n, 3))
        np.testing.assert_array_equal(median(m, axis=0), np.median(m, axis=0))


def test_arc_length_and_line_fit_match_the_numpy_formulas():
    rng = np.random.default_rng(22)
    for n in (1, 2, 3, 4, 5, 7, 8, 9, 31, 64, 257):
        p = np.cumsum(rng.normal(size=(n, 2)) * 3, axis=0) + 300
        for q in (p, p[::-1]):  # (a reversed view: strided rows)
            d = q[1:] - q[:-1]
            want = np.concatenate([[0.0], np.cumsum(np.hypot(d[:, 0], d[:, 1]))])
            np.testing.assert_array_equal(arc_length(q), want)
        if n < 2:
            continue
        c = p.sum(axis=0) / n
        x, y = (p - c)[:, 0], (p - c)[:, 1]
        th = 0.5 * math.atan2(2.0 * float(x @ y), float(x @ x) - float(y @ y))
        got_c, got_d, got_res = fit_line(p)
        np.testing.assert_array_equal(got_c, c)
        np.testing.assert_allclose(got_d, [math.cos(th), math.sin(th)], rtol=0, atol=1e-12)
        np.testing.assert_allclose(got_res, (p - c) @ np.array([-got_d[1], got_d[0]]),
                                   rtol=0, atol=1e-9)
        np.testing.assert_array_equal(principal_direction(p - c), got_d)
    # a line along v: the direction is (0, +-1), residuals the offsets across
    c, d, res = fit_line(np.array([[5.0, 0.0], [6.0, 1.0], [6.0, 2.0], [5.0, 3.0]]))
    assert abs(d[0]) < 1e-12 and abs(abs(d[1]) - 1.0) < 1e-12
    np.testing.assert_allclose(np.abs(res), 0.5)


def test_solve3_against_lapack_and_on_a_singular_system():
    rng = np.random.default_rng(23)
    for _ in range(200):
        a = rng.normal(size=(3, 3))
        b = rng.normal(size=(3, 3))
        np.testing.assert_allclose(_solve3(a, b), np.linalg.solve(a, b), rtol=1e-9, atol=1e-9)
    singular = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 0.0]])
    assert np.isnan(_solve3(singular, np.ones((3, 3)))).all()


def test_sharp_step_finds_the_first_sharp_fall():
    # a fall at sample 12: found from the first sample whose look-ahead (3 samples for a
    # width of 5, max(3, width / 2)) reaches it, the run cut just past that sample
    profile = np.concatenate([np.full(12, 30.0), np.full(10, 2.0)])
    assert _sharp_step(profile, 0, len(profile), 4.0, 5.0) == 10
    # a soft fall (over ten samples) is no object's edge
    soft = np.concatenate([np.full(12, 30.0), np.linspace(30.0, 2.0, 10), np.full(8, 2.0)])
    assert _sharp_step(soft, 0, len(soft), 4.0, 5.0) == -1
    # a fall that rises again within a cable's width is a dip, not a face
    dip = np.concatenate([np.full(12, 30.0), np.full(2, 2.0), np.full(10, 30.0)])
    assert _sharp_step(dip, 0, len(dip), 4.0, 5.0) == -1
    # float32 profiles (the plug patches') give the same answer
    assert _sharp_step(profile.astype(np.float32), 0, len(profile), 4.0, 5.0) == 10


def test_edge_along_puts_the_tip_at_the_half_contrast_crossing():
    score = np.zeros((40, 80), np.uint8)
    score[:, :50] = 200  # a cable ending at u = 49.5 (the step between pixels 49 and 50)
    # (the ray read up to its reach + 2: past the edge)
    tip = _edge_along(score, np.array([20.0, 20.0]), np.array([1.0, 0.0]), 29.0)
    assert tip == pytest.approx(29.5, abs=1e-9)  # from u = 20 on: 49.5 - 20
    # a ray that stops short of the edge keeps the mask's reach
    assert _edge_along(score, np.array([20.0, 20.0]), np.array([1.0, 0.0]), 25.0) == 25.0
    # no contrast on the ray: the mask's reach is kept
    assert _edge_along(np.zeros((40, 80), np.uint8), np.array([20.0, 20.0]),
                       np.array([1.0, 0.0]), 25.0) == 25.0


def _clean_samples_plain(off, width, s, w, s_grasp, factor):
    """grasp_tangent's choice of samples as first written, in NumPy."""
    good = np.isfinite(off) & (width <= 1.3 * w + 1.0)
    strip = good & (width < 0.7 * w)
    if strip.any() and np.count_nonzero(good & ~strip) >= 5:
        ref = float(np.median(off[good & ~strip]))
        good &= ~(strip & (np.abs(off - ref) > 0.15 * w))
    clean = good.mean() if good.size else 0.0
    if factor > 0 and np.count_nonzero(good) >= 5:
        own = max(w, float(np.sort(width[good])[np.count_nonzero(good) // 4]))
        single = good & (width <= factor * own + 1.0)
        before, after = s < s_grasp, s > s_grasp
        if np.count_nonzero(single) >= max(5, 0.5 * np.count_nonzero(good)) and all(
                np.count_nonzero(single & side) >= min(3, np.count_nonzero(good & side))
                for side in (before, after)):
            good = single
    if np.count_nonzero(good) < 5:
        good = np.isfinite(off)
    return good, clean


def test_grasp_samples_match_the_numpy_choice():
    rng = np.random.default_rng(24)
    for trial in range(2000):
        n = int(rng.integers(0, 60))
        w = float(rng.uniform(4, 14))
        width = np.round(w * rng.choice([0.5, 1.0, 1.0, 1.0, 1.2, 1.6], n)
                         + rng.normal(0, 1, n))
        off = rng.normal(0, 0.3 * w, n)
        off[rng.random(n) < 0.1] = np.nan
        s = np.arange(n, dtype=np.float64) + float(rng.uniform(0, 5))
        s_grasp = float(rng.uniform(0, n + 5))
        factor = float(rng.choice([0.0, 1.15]))
        got, clean = _clean_samples(off, width, s, w, s_grasp, factor)
        want, clean0 = _clean_samples_plain(off, width, s, w, s_grasp, factor)
        np.testing.assert_array_equal(got, want, err_msg=str(trial))
        assert clean == clean0


def test_connector_cues_match_the_numpy_formulas():
    rng = np.random.default_rng(25)
    for trial in range(1500):
        n = int(rng.integers(1, 70))
        w = float(rng.uniform(4, 14))
        width = np.round(w * rng.choice([1.0, 1.0, 1.6, 2.2], n) + rng.normal(0, 1, n))
        s = np.cumsum(rng.uniform(0.8, 1.2, n))
        ok = rng.random(n) > 0.1
        cable = rng.uniform(0, 255, 3)
        colour = cable + rng.normal(0, 8, (n, 3))
        colour[: int(rng.integers(0, n + 1))] += rng.choice([0.0, 60.0])  # a plug, or none
        step = float(rng.uniform(12, 40))
        wide, local, dcol, coloured, flag = _connector_cues(colour, width, s, ok, 1.4 * w,
                                                            cable, step)
        w0 = width > 1.4 * w
        inner = (s > 0.5 * s[-1]) & ok
        if np.count_nonzero(inner & ~w0) >= 5:
            inner &= ~w0
        l0 = np.median(colour[inner], axis=0) if np.count_nonzero(inner) >= 5 else cable
        d0 = np.abs(colour - l0).max(axis=1)
        c0 = d0 > step
        if ok.any() and np.count_nonzero(c0 & ok) / np.count_nonzero(ok) > 0.8:
            c0[:] = False
        for got, want in ((wide, w0), (local, l0), (dcol, d0), (coloured, c0),
                          (flag, (w0 | c0) & ok)):
            np.testing.assert_array_equal(got, want, err_msg=str(trial))


def _normals(tangents: np.ndarray) -> np.ndarray:
    """The normals ``(-t_v, t_u)`` of unit tangents (N, 2)."""
    return tangents[:, ::-1] * np.array([-1.0, 1.0])


def _recentre_plain(mask, from_end, upto_px, width_px, spacing_px, from_px=0.0):
    """recentre_near_end as first written, in NumPy."""
    cum = arc_length(from_end)
    upto = min(float(upto_px), float(cum[-1]))
    first = max(float(from_px), 0.0) + spacing_px
    if upto < first + spacing_px:
        return from_end
    pts, s, tan = resample_polyline(from_end, spacing_px, (first, upto))
    half = math.ceil(1.5 * width_px) + 1
    off, width = cross_sections(mask, pts, tan, half)
    h, w = mask.shape
    inside = (pts[:, 0] >= half) & (pts[:, 0] <= w - 1 - half) & (pts[:, 1] >= half) \
        & (pts[:, 1] <= h - 1 - half)
    good = np.isfinite(off) & (width <= 1.3 * width_px + 1.0) & inside \
        & (width >= 0.7 * width_px) & (np.abs(off) <= width_px)
    if np.count_nonzero(good) < 3 or float(np.abs(off[good]).max()) < 0.25 * width_px + 1.0:
        return from_end
    idx = np.flatnonzero(good)
    centred = pts[idx] + off[idx][:, None] * _normals(tan[idx])
    if len(centred) >= 3:
        centred[1:-1] = (centred[:-2] + centred[1:-1] + centred[2:]) / 3.0
    return np.vstack([from_end[cum < first - 0.5 * spacing_px], centred,
                      from_end[cum > s[-1] + 0.5 * spacing_px]])


def test_recentre_near_end_matches_the_numpy_formulas():
    # a bent band of mask and chords cutting its corner (some run off the picture)
    rng = np.random.default_rng(26)
    moved = 0
    for trial in range(60):
        mask = np.zeros((120, 160), np.uint8)
        t = np.linspace(0.0, 1.0, 40)
        radius = float(rng.uniform(25, 70))
        arc = np.stack([20 + radius * np.sin(2.2 * t), 100 - radius * (1 - np.cos(2.2 * t))], 1)
        arc += rng.uniform(-15, 40, 2)
        w = float(rng.uniform(5, 11))
        cv2.polylines(mask, [np.rint(arc).astype(np.int32)], False, 1, thickness=round(w))
        chords = arc[::6] + rng.normal(0, 1.5, (len(arc[::6]), 2))
        for line in (chords, chords[::-1]):  # (a reversed view too)
            for from_px in (0.0, 6.0):
                got = recentre_near_end(mask.astype(bool), line, 30.0, w, 1.0, from_px)
                want = _recentre_plain(mask.astype(bool), line, 30.0, w, 1.0, from_px)
                assert (got is line) == (want is line)
                np.testing.assert_array_equal(got, want, err_msg=str(trial))
                moved += got is not line
    assert moved > 20  # (the comparison covers moved centerlines, not only unmoved ones)


def _look_ahead_plain(tx, ty, ax, ay, w, h, want, width, least):
    """_plug_beyond's look-ahead as first written, in Python floats."""
    def inside(x, y):
        return 0 <= x <= w - 1 and 0 <= y <= h - 1

    def room(side, sgn):
        x0, y0 = tx + sgn * side * -ay, ty + sgn * side * ax
        if not inside(x0, y0):
            return -1.0
        most = float(want)
        for c, d, hi in ((x0, ax, w - 1), (y0, ay, h - 1)):
            if d > 1e-9:
                most = min(most, (hi - c) / d)
            elif d < -1e-9:
                most = min(most, -c / d)
        return most

    half, length = -1, -1
    for half_try in (math.ceil(3.0 * width) + 2, math.ceil(2.0 * width) + 2):
        length_try = want
        for _ in range(2):
            if all(inside(tx + length_try * ax + sgn * half_try * -ay,
                          ty + length_try * ay + sgn * half_try * ax) for sgn in (-1, 1)):
                break
            rooms = []
            for sgn in (-1, 1):
                p0 = (tx + sgn * half_try * -ay, ty + sgn * half_try * ax)
                for c, d, hi in ((p0[0], ax, w - 1), (p0[1], ay, h - 1)):
                    if d > 1e-9:
                        rooms.append((hi - c) / d)
                    elif d < -1e-9:
                        rooms.append(-c / d)
            length_try = int(max(0.0, min(rooms) - 1.0)) if rooms else length_try
        if not all(inside(tx + sgn * half_try * -ay, ty + sgn * half_try * ax)
                   for sgn in (-1, 1)):
            length_try = 0
        if length_try > length:
            half, length = half_try, length_try
        if length >= want:
            break
    below = half
    if length < least:
        wide, narrow = math.ceil(2.0 * width) + 2, math.ceil(width) + 2
        half, below, length = wide, wide, 0
        for sgn in (-1, 1):
            far = room(wide, -sgn)
            if far < 0:
                continue
            for side in range(wide, narrow - 1, -1):
                near = room(side, sgn)
                if near < 0:
                    continue
                got = int(max(0.0, min(far, near) - 1.0)) if min(far, near) < want else want
                if got > length:
                    half, below, length = (wide, side, got) if sgn < 0 else (side, wide, got)
                if got >= want:
                    break
        if length < least:
            return half, below, -1
    return half, below, length


def test_look_ahead_matches_the_python_version():
    # tips all over a 640x480 picture, most near its border, axes every way
    rng = np.random.default_rng(27)
    cut = 0
    for trial in range(20000):
        width = float(rng.uniform(3, 14))
        near = rng.random() < 0.8
        tx = float(rng.choice([rng.uniform(0, 3 * width), rng.uniform(637 - 3 * width, 639)])
                   if near and rng.random() < 0.5 else rng.uniform(0, 639))
        ty = float(rng.choice([rng.uniform(0, 3 * width), rng.uniform(477 - 3 * width, 479)])
                   if near else rng.uniform(0, 479))
        a = float(rng.uniform(-math.pi, math.pi))
        if rng.random() < 0.2:  # along a border
            a = float(rng.choice([0.0, math.pi / 2, math.pi, -math.pi / 2]))
        ax, ay = math.cos(a), math.sin(a)
        want = math.ceil(min(60.0, 5.0 * width + 10.0))
        least = max(4.0, width) + 2
        got = _look_ahead(tx, ty, ax, ay, 640, 480, want, width, least)
        assert got == _look_ahead_plain(tx, ty, ax, ay, 640, 480, want, width, least), trial
        cut += 0 <= got[2] < want
    assert cut > 2000  # (most draws cut the look-ahead short: the border logic is covered)


def _blob_levels_plain(values, mask, step):
    """_blob_levels as first written: masked cv2.calcHist histograms and their medians."""
    def histogram_median(levels, counts):
        cum = np.cumsum(counts)
        n = round(float(cum[-1]))
        lo, hi = np.searchsorted(cum, ((n - 1) // 2, n // 2), side="right").tolist()
        return 0.5 * (float(levels[lo]) + float(levels[hi]))

    levels = np.arange(256, dtype=np.float64)
    small_v = np.ascontiguousarray(values[step // 2::step, step // 2::step])
    small_m = np.ascontiguousarray(mask[step // 2::step, step // 2::step]).view(np.uint8)
    on = cv2.calcHist([small_v], [0], small_m, [256], [0, 256]).ravel()
    if not on.any():
        on = cv2.calcHist([values], [0], mask.view(np.uint8), [256], [0, 256]).ravel()
    blob = histogram_median(levels, on)
    counts = cv2.calcHist([small_v], [0], cv2.compare(small_m, 0, cv2.CMP_EQ), [256],
                          [0, 256]).ravel()
    if not counts.any():
        return blob, math.inf, math.inf
    level = histogram_median(levels, counts)
    deviation = np.abs(levels - level)
    order = np.argsort(deviation, kind="stable")
    return blob, level, 1.4826 * histogram_median(deviation[order], counts[order]) + 0.5


def test_blob_levels_match_the_calchist_medians():
    rng = np.random.default_rng(28)
    for trial in range(300):
        h, w = (int(x) for x in rng.integers(16, 120, 2))
        values = _tie_rich(rng, (h, w)) if trial % 2 else np.clip(
            rng.normal(40, 12, (h, w)), 0, 255).astype(np.uint8)
        mask = np.zeros((h, w), bool)
        kind = trial % 5
        if kind == 0:  # a thin line the stride misses: read at full resolution
            mask[:, 3] = True
        elif kind == 1:  # everything: no table left
            mask[:] = True
        else:
            u0, v0 = int(rng.integers(0, w - 4)), int(rng.integers(0, h - 4))
            mask[v0:v0 + int(rng.integers(2, 40)), u0:u0 + int(rng.integers(2, 40))] = True
            values[mask] = np.clip(values[mask].astype(int) + 90, 0, 255)
        step = int(rng.choice([1, 4, 8]))
        assert _blob_levels(values, mask, step) == _blob_levels_plain(values, mask, step), trial
