"""The segmentation's faster paths give what the code they replaced gave, bit for bit.

Each test keeps the replaced NumPy/OpenCV computation as its reference and holds the new
one to it on random masks and images and on edge cases (tiny, all 0, all 255).
"""

import math

import cv2
import numpy as np

from sensorimotor.cable.segment import (
    SegmentOptions,
    _across,
    _background_model,
    _background_residue,
    _block_mean_4x4,
    _component,
    _ellipse_element,
    _histograms_2_4,
    _shade_gain,
    binarize,
    table_gaps,
)


def _component_by_polygons(crop: np.ndarray, contours: tuple, i: int, holes: list[int],
                           offset: tuple[int, int]) -> np.ndarray:
    """The blob as select_cable drew it before: the outer contour filled, its holes
    filled with 0 and drawn again with 1, then the minimum with the crop."""
    blob = np.zeros(crop.shape, np.uint8)
    cv2.drawContours(blob, contours, i, 1, cv2.FILLED, offset=offset)
    hole_list = [contours[j] for j in holes]
    if hole_list:
        cv2.drawContours(blob, hole_list, -1, 0, cv2.FILLED, offset=offset)
        cv2.drawContours(blob, hole_list, -1, 1, 1, offset=offset)
    cv2.min(blob, crop, dst=blob)
    return blob


def _random_mask(rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    """Blobs with holes, spurs, diagonal contacts and nested islands, levels 0/128/255."""
    kind = rng.integers(4)
    if kind == 0:  # salt: single pixels and diagonal contacts everywhere
        mask = (rng.random(shape) < rng.uniform(0.2, 0.6)).astype(np.uint8)
    elif kind == 1:  # smooth blobs (thresholded blurred noise): rings and islands
        noise = cv2.GaussianBlur(rng.random(shape).astype(np.float32), (0, 0), 2.0)
        mask = (np.abs(noise - noise.mean()) < rng.uniform(0.005, 0.03)).astype(np.uint8)
    elif kind == 2:  # thick strokes with holes and one-pixel spurs
        mask = np.zeros(shape, np.uint8)
        for _ in range(rng.integers(1, 6)):
            p = rng.integers(0, (shape[1], shape[0]), size=(2, 2))
            cv2.line(mask, tuple(map(int, p[0])), tuple(map(int, p[1])), 1,
                     int(rng.integers(1, 6)))
        mask[rng.random(shape) < 0.05] ^= 1
    else:  # a checkerboard's diagonal contacts, patched
        yy, xx = np.indices(shape)
        mask = ((yy + xx) % 2 == 0).astype(np.uint8)
        mask[rng.random(shape) < 0.2] = 0
    levels = np.where(rng.random(shape) < 0.5, 128, 255).astype(np.uint8)
    return mask * levels


def test_component_is_the_polygon_fill_of_its_contours() -> None:
    rng = np.random.default_rng(71)
    shapes = [(1, 1), (2, 3), (5, 5), (17, 9), (40, 60), (64, 64)]
    cases = [np.full((6, 7), 255, np.uint8), np.full((1, 5), 128, np.uint8)]
    cases += [_random_mask(rng, shapes[k % len(shapes)]) for k in range(240)]
    checked = 0
    for mask in cases:
        contours, hierarchy = cv2.findContours(mask, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)
        if not contours:
            continue
        parents = hierarchy[0, :, 3]
        for i in np.flatnonzero(parents < 0):
            u0, v0, bw, bh = cv2.boundingRect(contours[i])
            h, w = mask.shape
            pu, pv = min(u0, 4), min(v0, 4)
            u1, v1 = min(w, u0 + bw + 4), min(h, v0 + bh + 4)
            crop = mask[v0 - pv:v1, u0 - pu:u1]
            offset = (pu - u0, pv - v0)
            holes = [int(j) for j in np.flatnonzero(parents == i)]
            before = crop.copy()
            got = _component(crop, contours[i], offset)
            np.testing.assert_array_equal(
                got, _component_by_polygons(crop, contours, int(i), holes, offset))
            np.testing.assert_array_equal(crop, before)  # (the crop is left as it is)
            checked += 1
    assert checked > 1000


def _shade_gain_by_opencv(model: np.ndarray, most: float, knee: float) -> np.ndarray | None:
    """_shade_gain as it was: OpenCV's grey, calcHist, NumPy's cumsum and searchsorted."""
    lum = cv2.cvtColor(model, cv2.COLOR_BGR2GRAY)
    cum = np.cumsum(cv2.calcHist([lum], [0], None, [256], [0, 256]).ravel())
    ref = float(np.searchsorted(cum, 0.9 * cum[-1]))
    level = knee * ref
    if level < 1.0 or cum[math.ceil(level) - 1] == 0:
        return None
    ratio = level / np.maximum(np.arange(256, dtype=np.float64), 0.5)
    table = np.rint(32.0 * np.minimum(np.maximum(ratio, 1.0), most)).astype(np.uint8)
    return cv2.LUT(lum, table)


def test_shade_gain_is_the_opencv_and_numpy_computation() -> None:
    rng = np.random.default_rng(74)
    models = [np.zeros((4, 5, 3), np.uint8), np.full((3, 3, 3), 255, np.uint8),
              np.full((1, 1, 3), 90, np.uint8), np.zeros((1, 9, 3), np.uint8)]
    for _ in range(150):
        h, w = (int(x) for x in rng.integers(1, 130, 2))
        yy, xx = np.indices((h, w))
        light = rng.uniform(0.05, 1.0) + (1 - rng.uniform(0.05, 1.0)) * (xx / w + yy / h) / 2
        base = rng.integers(0, 256, 3)
        noise = rng.integers(-20, 21, (h, w, 3))
        model = np.clip(base * light[..., None] + noise, 0, 255).astype(np.uint8)
        if rng.random() < 0.3:
            model = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
        models.append(model)
    returned = 0
    for model in models:
        for most, knee in ((3.0, 0.6), (7.9, 1.0), (1.5, 0.3)):
            got, want = _shade_gain(model, most, knee), _shade_gain_by_opencv(model, most, knee)
            assert (got is None) == (want is None)
            if want is not None:
                np.testing.assert_array_equal(got, want)
                returned += 1
    assert returned > 50


def test_histograms_2_4_count_every_second_and_fourth_pixel() -> None:
    rng = np.random.default_rng(75)
    images = [np.zeros((1, 1), np.uint8), np.full((3, 7), 255, np.uint8),
              np.zeros((9, 8), np.uint8), np.full((1, 17), 255, np.uint8)]
    for _ in range(120):
        h, w = (int(x) for x in rng.integers(1, 70, 2))
        image = rng.integers(0, 256, (h, w), dtype=np.uint8)
        if rng.random() < 0.5:  # mostly a few levels, as a score's table
            image = np.minimum(image, rng.integers(1, 4)).astype(np.uint8)
        images.append(image)
    images.append(rng.integers(0, 256, (480, 640), dtype=np.uint8))
    for image in images:
        every2, every4 = _histograms_2_4(image)
        for got, step in ((every2, 2), (every4, 4)):
            assert got.dtype == np.float64
            np.testing.assert_array_equal(
                got, np.bincount(image[::step, ::step].ravel(), minlength=256))


def _table_gaps_whole(image: np.ndarray, mask: np.ndarray, parts, share: float,
                      element_factor: float, min_side: int):
    """table_gaps as it was, in whole-picture OpenCV and NumPy calls: both models
    flipped and closed everywhere, every down-sampled pixel's centre tested."""
    h, w = mask.shape
    sh, sw = parts.small.shape[:2]
    flip = (*tuple(0.0 if b else 255.0 for b in parts.is_bright), 0.0)
    model = cv2.bitwise_xor(parts.model, flip)
    side = round(parts.side * element_factor) | 1
    lifted = cv2.morphologyEx(model, cv2.MORPH_CLOSE,
                              cv2.getStructuringElement(cv2.MORPH_RECT, (side, side)),
                              borderType=cv2.BORDER_REFLECT)
    times = cv2.multiply(np.arange(256, dtype=np.uint8)[None], share)
    small = cv2.bitwise_xor(parts.small, flip)
    plain = cv2.LUT(cv2.subtract(small, model).max(axis=2), times)
    table = cv2.absdiff(small, lifted).max(axis=2) < plain
    step_v, step_u = round(h / sh), round(w / sw)
    covered = mask[step_v // 2::step_v, step_u // 2::step_u][:sh, :sw] > 0
    found = np.zeros((sh, sw), np.uint8)
    found[:covered.shape[0], :covered.shape[1]][covered & table[:covered.shape[0],
                                                                 :covered.shape[1]]] = 255
    if not found.any():
        return None
    c0, r0, cw, ch = cv2.boundingRect(found)
    c0, r0 = max(0, c0 - 2), max(0, r0 - 2)
    c1, r1 = min(sw, c0 + cw + 4), min(sh, r0 + ch + 4)
    u0, v0 = round(c0 * w / sw), round(r0 * h / sh)
    size = (round((c1 - c0) * w / sw), round((r1 - r0) * h / sh))
    u1, v1 = min(w, u0 + size[0]), min(h, v0 + size[1])

    def up(low: np.ndarray) -> np.ndarray:
        return cv2.resize(low[r0:r1, c0:c1], size, interpolation=cv2.INTER_LINEAR)[
            : v1 - v0, : u1 - u0]

    img = cv2.bitwise_xor(image[v0:v1, u0:u1], flip)
    near = cv2.absdiff(img, up(lifted)).max(axis=2)
    gaps = (mask[v0:v1, u0:u1] > 0) & (near < cv2.LUT(cv2.subtract(img, up(model)).max(axis=2),
                                                      times))
    gaps = cv2.morphologyEx(gaps.view(np.uint8), cv2.MORPH_OPEN,
                            _ellipse_element(max(3, min_side | 1))) > 0
    if not gaps.any():
        return None
    return (u0, v0, u1 - u0, v1 - v0), gaps


def test_table_gaps_in_the_masks_box_are_the_whole_picture_ones() -> None:
    rng = np.random.default_rng(76)
    found = 0
    for trial in range(60):
        h, w = ((160, 240), (161, 243), (480, 640), (64, 64), (40, 300))[trial % 5]
        image = np.full((h, w, 3), int(rng.integers(60, 200)), np.uint8)
        for _ in range(int(rng.integers(1, 4))):  # strands of both polarities, some at
            # the picture's side
            p0 = (int(rng.integers(-10, w + 10)), int(rng.integers(-10, h + 10)))
            p1 = (int(rng.integers(0, w)), int(rng.integers(0, h)))
            colour = tuple(int(c) for c in rng.choice([20, 250], 3))
            cv2.line(image, p0, p1, colour, int(rng.integers(3, 9)))
        image = cv2.add(image, rng.integers(0, 8, image.shape, dtype=np.uint8))
        parts = _background_model(image, 4, 1 / 68, bool(trial % 2))
        values = _background_residue(image, parts, 1.0, 0.6, smooth=True)
        mask, refusal = binarize(image, "background",
                                 SegmentOptions(max_foreground=1.0, min_eta=0.0), values)
        if refusal is not None:
            continue
        if trial % 7 == 3:  # a mask of a few pixels only
            keep = np.zeros_like(mask)
            keep[h // 3:h // 3 + 5, w // 2:w // 2 + 9] = 1
            mask *= keep
        want = _table_gaps_whole(image, mask, parts, 0.5, 1.5, 5)
        for box in (None, cv2.boundingRect(mask)):
            got = table_gaps(image, mask, parts, 0.5, 1.5, 5, box)
            assert (got is None) == (want is None)
            if want is not None:
                assert got[0] == want[0]
                np.testing.assert_array_equal(got[1], want[1])
        found += want is not None
    empty = np.zeros((160, 240), np.uint8)
    assert table_gaps(np.zeros((160, 240, 3), np.uint8), empty,
                      _background_model(np.zeros((160, 240, 3), np.uint8), 4, 1 / 68,
                                        False)) is None
    assert found >= 5


def test_across_is_opencvs_16_bit_linear_resize() -> None:
    rng = np.random.default_rng(77)
    shapes = [(120, 160, 3), (120, 160), (2, 2, 3), (2, 2), (1, 2, 3), (5, 3, 3), (7, 9),
              (1, 1), (3, 1, 3)]
    for shape in shapes:
        for trial in range(6):
            low = rng.integers(0, 256, shape, dtype=np.uint8)
            if trial < 2:
                low[:] = 255 * trial
            channels = 3 if len(shape) == 3 else 1
            want = cv2.resize(np.left_shift(low, 3, dtype=np.uint16),
                              (shape[1] * 4, shape[0]), interpolation=cv2.INTER_LINEAR)
            got = np.empty((shape[0], shape[1] * 4 * channels), np.uint16)
            _across(low.reshape(shape[0], -1), channels, got)
            np.testing.assert_array_equal(got.reshape(want.shape), want)


def test_block_mean_4x4_is_opencvs_area_mean() -> None:
    rng = np.random.default_rng(78)
    for shape in ((4, 4, 3), (8, 12, 3), (12, 4, 3), (480, 640, 3), (20, 36, 3)):
        for trial in range(5):
            if trial < 2:
                image = np.full(shape, 255 * trial, np.uint8)
            else:  # block sums on exact halves, often
                image = (rng.integers(0, 4, shape) * 64 + rng.integers(0, 2, shape) * 8
                         + rng.integers(0, 2, shape)).astype(np.uint8)
            h, w = shape[:2]
            got = np.empty((h // 4, w // 4, 3), np.uint8)
            _block_mean_4x4(image.reshape(h, -1), got.reshape(h // 4, -1))
            np.testing.assert_array_equal(
                got, cv2.resize(image, (w // 4, h // 4), interpolation=cv2.INTER_AREA))
