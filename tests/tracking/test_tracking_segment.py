"""Segmentation stages on hand-made frames; recursive search equals the exhaustive scan."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sensorimotor.tracking import segment as sg

ORANGE = (25, 95, 235)  # BGR, hue about 19 degrees


def _frame(h=60, w=80, bg=(120, 120, 120)):
    return np.full((h, w, 3), bg, np.uint8)


def test_classify_hsv_hue_band_and_value():
    img = _frame()
    img[10:20, 10:20] = ORANGE
    img[30:40, 10:20] = (235, 95, 25)  # blue: wrong hue
    img[10:20, 40:50] = (3, 10, 25)  # orange hue but too dark
    mask = sg.classify_hsv(img)
    assert mask.dtype == np.uint8 and set(np.unique(mask)) <= {0, 1}
    assert mask[10:20, 10:20].all()
    assert not mask[30:40, 10:20].any()
    assert not mask[10:20, 40:50].any()
    assert mask.sum() == 100


def test_classify_hsv_wrapping_band():
    img = _frame()
    img[5:10, 5:10] = (60, 20, 230)  # red, hue about 355 degrees
    opt = sg.SegmentOptions(hue_deg=(340.0, 20.0))
    assert sg.classify_hsv(img, opt)[5:10, 5:10].all()
    assert not sg.classify_hsv(img)[5:10, 5:10].any()  # default band 2..40 deg


def test_bayer_filter_keeps_blobs_drops_fringes():
    mask = np.zeros((20, 20), np.uint8)
    mask[5:10, 5:10] = 1  # a 5x5 blob
    mask[15, 2:18] = 1  # a one-pixel line: a demosaicing fringe
    mask[2, 15] = 1  # an isolated pixel
    out = sg.filter_bayer_artefacts(mask, 7)
    assert not out[15].any() and out[2, 15] == 0
    # interior and edge-centre pixels of the blob have >= 7 of 9, corners only 4
    assert out[6:9, 6:9].all()
    assert out[5, 5] == 0 and out[5, 7] == 0  # an edge pixel has 6 of 9
    assert out.sum() == 9


def test_best_box_and_tie_centroid():
    mask = np.zeros((30, 40), np.uint8)
    mask[10:15, 10:17] = 1  # 5 rows x 7 columns: three 5x5 boxes hold 25
    ii = sg.integral_image(mask)
    opt = sg.SegmentOptions(min_box_count=5)
    tl, counts = sg.exhaustive_candidates(ii, opt)
    uv, n = sg.select_darts(tl, counts, opt)
    assert n.tolist() == [25]
    np.testing.assert_allclose(uv[0], [13.0, 12.0])  # centre of gravity of centres 12..14


def test_integral_image_rect_sums():
    rng = np.random.default_rng(1)
    mask = (rng.uniform(size=(37, 53)) < 0.3).astype(np.uint8)
    ii = sg.integral_image(mask)
    rects = np.array([[0, 0, 53, 37], [3, 4, 10, 20], [52, 36, 53, 37]])
    want = [mask[y0:y1, x0:x1].sum() for x0, y0, x1, y1 in rects]
    assert sg.rect_sums(ii, rects).tolist() == want


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), blobs=st.integers(0, 6), leaf=st.sampled_from([10, 16, 33]))
def test_recursive_search_equals_exhaustive(seed, blobs, leaf):
    rng = np.random.default_rng(seed)
    mask = (rng.uniform(size=(97, 131)) < 0.05).astype(np.uint8)
    for _ in range(blobs):
        x, y = rng.integers(0, 125), rng.integers(0, 90)
        mask[y:y + rng.integers(2, 9), x:x + rng.integers(2, 9)] = 1
    ii = sg.integral_image(mask)
    opt = sg.SegmentOptions(min_box_count=int(rng.integers(3, 20)), leaf_px=leaf,
                            tile_px=int(rng.choice([0, 40, 64])))
    a_tl, a_n = sg.exhaustive_candidates(ii, opt)
    b_tl, b_n = sg.recursive_candidates(ii, opt)
    np.testing.assert_array_equal(a_tl, b_tl)
    np.testing.assert_array_equal(a_n, b_n)
    np.testing.assert_array_equal(sg.select_darts(a_tl, a_n, opt)[0],
                                  sg.select_darts(b_tl, b_n, opt)[0])
    # the box-filter scan: the same boxes, and the same darts through its count grid
    c_tl, c_n, grid = sg.scan_candidates(mask, opt)
    np.testing.assert_array_equal(a_tl, c_tl)
    np.testing.assert_array_equal(a_n, c_n)
    full = sg.box_counts(ii, opt.box_px)
    np.testing.assert_array_equal(grid, np.where(full >= opt.min_box_count, full, 0))
    np.testing.assert_array_equal(sg.select_darts(a_tl, a_n, opt)[0],
                                  sg.select_darts(c_tl, c_n, opt, grid)[0])


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_detect_darts_same_with_either_search(seed):
    rng = np.random.default_rng(seed)
    img = _frame(300, 400)
    for _ in range(int(rng.integers(0, 5))):
        cv2.circle(img, (int(rng.integers(0, 400)), int(rng.integers(0, 300))),
                   int(rng.integers(2, 7)), ORANGE, -1)
    a = sg.detect_darts(img, sg.SegmentOptions(search="recursive", leaf_px=24, tile_px=96))
    b = sg.detect_darts(img, sg.SegmentOptions(search="scan"))
    np.testing.assert_array_equal(a.uv, b.uv)
    np.testing.assert_array_equal(a.count, b.count)


def test_detect_several_darts_colour_and_bayer_and_roi():
    img = _frame(120, 160)
    cv2.circle(img, (40, 30), 5, ORANGE, -1)
    cv2.circle(img, (120, 90), 5, ORANGE, -1)
    det = sg.detect_darts(img)
    assert len(det) == 2
    got = sorted(map(tuple, np.round(det.uv).astype(int).tolist()))
    assert got == [(40, 30), (120, 90)]
    # raw Bayer (BGGR) of the same frame, demosaiced inside
    raw = np.empty(img.shape[:2], np.uint8)
    raw[0::2, 0::2] = img[0::2, 0::2, 0]
    raw[0::2, 1::2] = img[0::2, 1::2, 1]
    raw[1::2, 0::2] = img[1::2, 0::2, 1]
    raw[1::2, 1::2] = img[1::2, 1::2, 2]
    det_b = sg.detect_darts(raw, sg.SegmentOptions(bayer_pattern="BGGR"))
    assert len(det_b) == 2
    assert np.abs(np.sort(det_b.uv, axis=0) - np.sort(det.uv, axis=0)).max() <= 1.0
    roi = sg.detect_darts(img, roi=(100, 70, 141, 111))
    assert len(roi) == 1 and np.allclose(roi.uv[0], [120, 90], atol=0.6)
    assert roi.offset == (100, 70)
    with pytest.raises(ValueError, match="bayer_pattern"):
        sg.detect_darts(raw)


def test_no_dart_and_bad_input():
    assert len(sg.detect_darts(_frame())) == 0
    assert len(sg.detect_darts(_frame(), roi=(500, 500, 600, 600))) == 0
    with pytest.raises(ValueError, match="image"):
        sg.detect_darts(np.zeros((10, 10, 3), np.float32))
    with pytest.raises(ValueError, match="min_neighbours"):
        sg.SegmentOptions(min_neighbours=10)
    with pytest.raises(ValueError, match="box_px"):
        sg.SegmentOptions(box_px=4)


def test_two_blobs_closer_than_the_separation_stay_two_darts():
    """Two darts overlapping in the image (flights 10 px apart, a gap between them) are two
    detections; one blob longer than the separation stays one."""
    mask = np.zeros((40, 60), np.uint8)
    mask[10:17, 10:17] = 1
    mask[10:17, 21:28] = 1  # 11 px to the right, 4 background columns between
    ii = sg.integral_image(mask)
    opt = sg.SegmentOptions(min_box_count=8, separation_px=16.0)
    uv, n = sg.select_darts(*sg.exhaustive_candidates(ii, opt), opt)
    assert len(n) == 2
    np.testing.assert_allclose(sorted(uv[:, 0]), [13.0, 24.0])
    merged = sg.SegmentOptions(min_box_count=8, separation_px=16.0, valley_ratio=0.0)
    n_merged = sg.select_darts(*sg.exhaustive_candidates(ii, merged), merged)[1]
    assert n_merged.tolist().count(25) == 1  # the second dart's best box was suppressed
    one = np.zeros((40, 60), np.uint8)
    one[10:17, 10:26] = 1  # one 16 px long blob: no valley inside
    ii = sg.integral_image(one)
    assert len(sg.select_darts(*sg.exhaustive_candidates(ii, opt), opt)[1]) == 1
    with pytest.raises(ValueError, match="valley_ratio"):
        sg.SegmentOptions(valley_ratio=1.5)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(0, 4))
def test_detections_on_the_pixels_box_equal_the_whole_region(seed, n):
    """detect_darts filters and counts only the dart pixels' bounding box: the mask, the
    counts and the darts equal the plain stages run on every pixel, blobs and speckle
    touching the image's and the window's borders included."""
    rng = np.random.default_rng(seed)
    img = _frame(70, 90)
    for _ in range(n):
        x, y = int(rng.integers(-3, 88)), int(rng.integers(-3, 68))
        cv2.circle(img, (x, y), int(rng.integers(2, 7)), ORANGE, -1)
    speck = rng.random(img.shape[:2]) < 0.01 * (seed % 2)  # isolated dart-coloured pixels
    img[speck] = ORANGE
    opt = (sg.SegmentOptions(), sg.SegmentOptions(min_box_count=1, min_neighbours=2),
           sg.SegmentOptions(box_px=3, min_box_count=1))[seed % 3]
    for roi in (None, (int(rng.integers(-5, 40)), int(rng.integers(-5, 30)),
                       int(rng.integers(45, 100)), int(rng.integers(35, 80)))):
        det = sg.detect_darts(img, opt, roi=roi)
        x0, y0 = det.offset
        region = img if roi is None else img[y0:y0 + det.mask.shape[0], x0:x0 + det.mask.shape[1]]
        mask = sg.filter_bayer_artefacts(sg.classify_hsv(region, opt), opt.min_neighbours)
        np.testing.assert_array_equal(det.mask, mask)
        window_mask, offset = sg.segment_window(img, opt, roi)  # the segmentation alone
        np.testing.assert_array_equal(window_mask, mask)
        assert offset == det.offset
        tl, counts, grid = sg.scan_candidates(mask, opt)
        uv, cnt = sg.select_darts(tl, counts, opt, grid)
        np.testing.assert_array_equal(det.uv, uv + np.array([x0, y0]))  # bit for bit
        np.testing.assert_array_equal(det.count, cnt)
