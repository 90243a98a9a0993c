"""The compiled kernels of the trace and the pipeline against the plain Python and NumPy
they replaced: masks read pixel by pixel with NumPy indexing on random masks (any
difference moves a traced point), medians against np.median."""

import math

import cv2
import numpy as np
import pytest

from sensorimotor.cable.trace import (
    _hypot,
    _joined,
    _Mask,
    _near_connected,
    _path_on_mask,
    _reader,
    _Visited,
    _window,
)


def _blobs(rng: np.random.Generator) -> np.ndarray:
    """A 60x80 mask of random discs and bars touching the border now and then."""
    yy, xx = np.mgrid[:60, :80]
    mask = np.zeros((60, 80), bool)
    for _ in range(rng.integers(1, 6)):
        cx, cy, rad = rng.uniform(-5, 85), rng.uniform(-5, 65), rng.uniform(2, 12)
        mask |= (xx - cx) ** 2 + (yy - cy) ** 2 <= rad ** 2
    for _ in range(rng.integers(0, 3)):
        a, d = rng.uniform(0, math.pi), rng.uniform(-40, 40)
        mask |= np.abs(np.cos(a) * (xx - 40) + np.sin(a) * (yy - 30) - d) <= rng.uniform(1, 4)
    return mask


def _on(mask: np.ndarray, x: float, y: float) -> bool:
    u, v = math.floor(x + 0.5), math.floor(y + 0.5)
    return 0 <= u < mask.shape[1] and 0 <= v < mask.shape[0] and bool(mask[v, u])


def _window_reference(mask, x, y, dx, dy, step, r, rows):
    nx, ny = -dy, dx
    offsets, widths = [], []
    for i in range(rows):
        a = 0.0 if rows == 1 else step * (i / (rows - 1) - 0.5) * 0.66
        px, py = x + a * dx, y + a * dy
        hits = [k for k in range(-r, r + 1) if _on(mask, px + k * nx, py + k * ny)]
        if not hits:
            continue
        t0 = min(hits, key=lambda k: (abs(k), -k))  # nearest; at a tie the + side first
        lo = hi = t0
        while lo > -r and _on(mask, px + (lo - 1) * nx, py + (lo - 1) * ny):
            lo -= 1
        while hi < r and _on(mask, px + (hi + 1) * nx, py + (hi + 1) * ny):
            hi += 1
        offsets.append(0.5 * (lo + hi))
        widths.append(hi - lo + 1)
    if not offsets:
        return None
    return sum(offsets) / len(offsets), float(sorted(widths)[len(widths) // 2])


@pytest.mark.parametrize("seed", range(6))
def test_window_kernel_reads_what_pixel_indexing_reads(seed):
    rng = np.random.default_rng(seed)
    mask = _blobs(rng)
    r = 9
    m = _Mask(mask, r + 12)
    same = found = 0
    for _ in range(400):
        x, y = rng.uniform(-0.5, 79.5), rng.uniform(-0.5, 59.5)
        a = rng.uniform(0, 2 * math.pi)
        dx, dy = math.cos(a), math.sin(a)
        rows = int(rng.integers(1, 5))
        got = _window(m, x, y, dx, dy, 6.0, r, rows)
        want = _window_reference(mask, x, y, dx, dy, 6.0, r, rows)
        found += want is not None
        same += got == want
    assert found > 100  # the draws do hit cable
    assert same == 400


def _path_reference(mask, x0, y0, x1, y1):
    n = math.ceil(math.hypot(x1 - x0, y1 - y0))
    ddx, ddy = (x1 - x0) / max(n, 1), (y1 - y0) / max(n, 1)
    off = 0
    for k in range(1, n + 1):
        # (floor of the buffer coordinate + 0.5, as the kernel truncates it)
        if _on(mask, x0 + k * ddx, y0 + k * ddy):
            off = 0
        else:
            off += 1
            if off == 2:
                return False
    return True


@pytest.mark.parametrize("seed", range(4))
def test_path_kernel_finds_the_gaps_pixel_indexing_finds(seed):
    rng = np.random.default_rng(100 + seed)
    mask = _blobs(rng)
    m = _Mask(mask, 12)
    verdicts = []
    for _ in range(400):
        x0, y0, x1, y1 = rng.uniform(-0.5, 79.5), rng.uniform(-0.5, 59.5), \
            rng.uniform(-0.5, 79.5), rng.uniform(-0.5, 59.5)
        got = _path_on_mask(m.flat, m.pw, m.ph, m.ox, m.oy, m.w, m.h, x0, y0, x1, y1)
        assert got == _path_reference(mask, x0, y0, x1, y1), (x0, y0, x1, y1)
        verdicts.append(got)
    assert 0 < sum(verdicts) < len(verdicts)  # both answers were asked for


def test_joined_asks_the_mask_connectivity_only_across_a_gap():
    mask = np.zeros((20, 40), bool)
    mask[8:12, 2:38] = True  # one bar, then a second bar across a gap of table
    mask[8:12, 18:21] = False
    mk = _reader(_Mask(mask, 8))
    assert _joined(mk, 3.0, 10.0, 16.0, 10.0, 2.0)
    assert not _joined(mk, 3.0, 10.0, 30.0, 10.0, 2.0)
    mask[12:16, 10:30] = True  # joined below the gap: connected near the two points
    assert _joined(_reader(_Mask(mask, 8)), 12.0, 10.0, 26.0, 10.0, 3.0)


def test_visited_scan_answers_as_a_search_of_every_point():
    rng = np.random.default_rng(7)
    vis = _Visited(6.0)
    pts = []
    for k in range(300):
        p = (rng.uniform(0, 100), rng.uniform(0, 100), *(lambda a: (math.cos(a), math.sin(a)))(
            rng.uniform(0, 2 * math.pi)), int(rng.integers(0, 2)), k)
        vis.add(*p)
        pts.append(p)
    vis.forget(1, 150)
    pts = [p for p in pts if p[4] != 1 or p[5] < 150]
    hits = 0
    for _ in range(500):
        x, y, a = rng.uniform(0, 100), rng.uniform(0, 100), rng.uniform(0, 2 * math.pi)
        dx, dy, side, recent = math.cos(a), math.sin(a), int(rng.integers(0, 2)), 200
        want = any((px - x) ** 2 + (py - y) ** 2 <= (0.75 * 6.0) ** 2
                   and abs(pdx * dx + pdy * dy) >= 0.9
                   and not (pk >= recent if ps == side else pk < 2)
                   for px, py, pdx, pdy, ps, pk in pts)
        assert vis.retraces(x, y, dx, dy, side, recent, 0.9) == want
        hits += want
    assert 20 < hits < 480


def test_next_window_takes_the_first_try_a_python_loop_takes():
    from sensorimotor.cable.trace import _ACROSS_TABLE, _FOUND, _LEAVES, _NONE, _next_window
    rng = np.random.default_rng(11)
    angles = [0.0, 0.0, 0.3, -0.3, 0.3, -0.3, 0.6, -0.6]
    fracs = [1.0, 0.5, 1.0, 1.0, 0.5, 0.5, 1.0, 1.0]
    cos_, sin_ = np.cos(angles), np.sin(angles)
    kinds = set()
    for _ in range(8):
        mask = _blobs(rng)
        m = _Mask(mask, 30)
        for _ in range(100):
            x, y, a = rng.uniform(0, 79), rng.uniform(0, 59), rng.uniform(0, 2 * math.pi)
            dx, dy = math.cos(a), math.sin(a)
            want = None
            for k, frac in enumerate(fracs):
                ex, ey = cos_[k] * dx - sin_[k] * dy, sin_[k] * dx + cos_[k] * dy
                qx, qy = x + 8.0 * frac * ex, y + 8.0 * frac * ey
                if not (-0.5 <= qx <= 79.5 and -0.5 <= qy <= 59.5):
                    if k == 0:
                        want = (k, _LEAVES)
                        break
                    continue
                sec = _window_reference(mask, qx, qy, ex, ey, 8.0 * frac, 6, 2)
                if sec is not None and sec[1] >= 3.0:  # across table: the caller's to judge
                    joined = _path_reference(mask, x, y, qx - sec[0] * ey, qy + sec[0] * ex)
                    want = (k, _FOUND if joined else _ACROSS_TABLE)
                    break
            k, got, *_ = _next_window(m.flat, m.pw, m.ph, m.ox, m.oy, m.w, m.h, x, y, dx, dy,
                                      8.0, 6, 2, 3.0, x, y, cos_, sin_, np.array(fracs), 0,
                                      len(fracs))
            assert (k, got) == (want or (len(fracs), _NONE))
            kinds.add(got)
    assert kinds == {_NONE, _FOUND, _ACROSS_TABLE, _LEAVES}


def test_projection_onto_a_polyline_is_the_nearest_of_dense_samples():
    from sensorimotor.cable.trace import arc_length, point_at_arc_length, project_to_polyline
    rng = np.random.default_rng(3)
    for _ in range(20):
        line = np.cumsum(rng.normal(0, 5, (12, 2)), axis=0)
        line[4] = line[3]  # a repeated vertex (a zero-length segment)
        q = rng.normal(line.mean(axis=0), 10)
        s, d = project_to_polyline(line, q)
        dense = np.linspace(0, arc_length(line)[-1], 20001)
        dist = np.hypot(*(point_at_arc_length(line, dense) - q).T)
        k = int(np.argmin(dist))
        assert d == pytest.approx(dist[k], abs=1e-2)
        assert np.hypot(*(point_at_arc_length(line, s) - q)) == pytest.approx(d, abs=1e-9)
    with pytest.raises(ValueError, match="points"):
        project_to_polyline(np.zeros((1, 2)), np.zeros(2))


def test_a_given_box_reads_as_the_scanned_one():
    from sensorimotor.cable import segment_cable
    from sensorimotor.cable.trace import find_start, trace_cable
    from sensorimotor.sim.cables import simulate_cable_scene
    seg = segment_cable(simulate_cable_scene(np.random.default_rng(4)).image)
    start = find_start(seg.mask, seg.contour, seg.width_px)
    assert start is not None
    boxed = find_start(seg.mask, seg.contour, seg.width_px, box=seg.bbox)
    assert all(np.array_equal(a, b) for a, b in zip(start, boxed, strict=True))
    a = trace_cable(seg.mask, *start, seg.width_px)
    b = trace_cable(seg.mask, *start, seg.width_px, box=seg.bbox)
    assert np.array_equal(a.centerline, b.centerline) and len(a.centerline) > 10
    # a box larger than the on-pixels' reads the same
    u, v, w, h = seg.bbox
    c = trace_cable(seg.mask, *start, seg.width_px, box=(u - 7, v - 3, w + 20, h + 9))
    assert np.array_equal(a.centerline, c.centerline)


def test_median_colour_is_numpys_median_per_channel():
    from sensorimotor.cable.pipeline import _median_colour
    rng = np.random.default_rng(5)
    for shape in ((60, 80, 3), (7, 5, 3), (1, 1, 3), (2, 1, 3)):  # odd and even counts
        image = rng.integers(0, 256, shape, dtype=np.uint8)
        image[: shape[0] // 2] //= 4  # a skewed histogram
        want = np.median(image.reshape(-1, 3), axis=0)
        assert np.array_equal(_median_colour(image), want)


def _near_connected_reference(mask, x0, y0, x1, y1, margin):
    """The connectivity test as OpenCV labels it (the code the kernel replaced)."""
    g = math.ceil(margin)
    h, w = mask.shape
    a = max(0, math.floor(min(x0, x1) + 0.5) - g)
    b = min(w, math.floor(max(x0, x1) + 0.5) + g + 1)
    c = max(0, math.floor(min(y0, y1) + 0.5) - g)
    d = min(h, math.floor(max(y0, y1) + 0.5) + g + 1)
    if a >= b or c >= d:
        return False
    _, labels = cv2.connectedComponents(mask[c:d, a:b].astype(np.uint8), connectivity=8)
    found = []
    for x, y in ((x0, y0), (x1, y1)):
        u, v = math.floor(x + 0.5) - a, math.floor(y + 0.5) - c
        lo_v, lo_u = max(0, v - g), max(0, u - g)
        near = labels[lo_v:max(0, v + g + 1), lo_u:max(0, u + g + 1)]
        on = np.argwhere(near > 0)
        if on.size == 0:
            return False
        k = int(np.argmin((on[:, 0] + lo_v - v) ** 2 + (on[:, 1] + lo_u - u) ** 2))
        found.append(near[on[k, 0], on[k, 1]])
    return bool(found[0] == found[1])


@pytest.mark.parametrize("seed", range(4))
def test_near_connected_agrees_with_opencvs_labels(seed):
    rng = np.random.default_rng(200 + seed)
    mask = _blobs(rng)
    mk = _reader(_Mask(mask, 12))
    verdicts = []
    for _ in range(300):
        x0, y0, x1, y1 = rng.uniform(-0.5, 79.5), rng.uniform(-0.5, 59.5), \
            rng.uniform(-0.5, 79.5), rng.uniform(-0.5, 59.5)
        margin = rng.uniform(0.5, 6.0)
        got = _near_connected(mk, x0, y0, x1, y1, margin)
        assert got == _near_connected_reference(mask, x0, y0, x1, y1, margin)
        verdicts.append(got)
    assert 0 < sum(verdicts) < len(verdicts)


def test_hypot_is_cpythons_to_the_last_bit():
    rng = np.random.default_rng(9)
    pairs = np.concatenate([rng.normal(0, 3, (20000, 2)), rng.uniform(-700, 700, (20000, 2)),
                            [[0.0, 0.0], [3.0, 4.0], [-0.0, 1e-300], [1e308, 1e308]]])
    assert all(_hypot(float(x), float(y)) == math.hypot(x, y) for x, y in pairs)
    assert math.isinf(_hypot(math.inf, math.nan)) and math.isnan(_hypot(1.0, math.nan))


def _resample_reference(points, spacing, s_range=None):
    """resample_polyline as NumPy computed it: linspace, np.interp, hypot."""
    from sensorimotor.cable.trace import arc_length
    cum = arc_length(points)
    lo, hi = (0.0, cum[-1]) if s_range is None else s_range
    lo, hi = max(0.0, lo), min(cum[-1], hi)
    count = max(2, math.floor((hi - lo) / spacing) + 1)
    s = np.linspace(lo, hi, count)
    q = np.clip(np.concatenate([s, s + spacing, s - spacing]), 0.0, cum[-1])
    at = np.stack([np.interp(q, cum, points[:, 0]), np.interp(q, cum, points[:, 1])], axis=1)
    t = at[count:2 * count] - at[2 * count:]
    norm = np.hypot(t[:, 0], t[:, 1])[:, None]
    return at[:count], s, np.divide(t, norm, out=np.zeros_like(t), where=norm > 1e-12)


def test_resampling_is_numpys_linspace_and_interp_to_the_last_bit():
    from sensorimotor.cable.trace import resample_polyline
    rng = np.random.default_rng(12)
    for _ in range(300):
        n = int(rng.integers(1, 25))
        points = np.cumsum(rng.normal(0, 4, (n, 2)), axis=0)
        if n > 3:
            points[2] = points[1]  # a zero-length segment
        spacing = float(rng.choice([0.5, 1.0, 1.7]))
        for s_range in (None, (0.0, 20.0), (-3.0, 500.0), (5.0, 5.0), (3.3, 17.9)):
            got = resample_polyline(points, spacing, s_range)
            want = _resample_reference(points, spacing, s_range)
            assert all(np.array_equal(a, b) for a, b in zip(got, want, strict=True))
    with pytest.raises(ValueError, match="points"):
        resample_polyline(np.zeros((0, 2)), 1.0)


def test_find_start_keeps_two_widths_off_the_traces_to_avoid():
    from sensorimotor.cable.trace import find_start
    mask = np.zeros((60, 300), np.uint8)
    cv2.line(mask, (20, 30), (280, 30), 1, thickness=9)
    contour = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)[0][0][:, 0, :]
    mask = mask.astype(bool)
    start, direction = find_start(mask, contour, 9.0)
    assert abs(start[1] - 30.0) <= 1.0 and abs(abs(direction[0]) - 1.0) < 1e-6
    left = np.column_stack([np.arange(0.0, 200.0), np.full(200, 30.0)])
    again = find_start(mask, contour, 9.0, avoid=[left])
    assert again is not None and again[0][0] >= 199.0 + 18.0  # beyond 2 widths of it
    everywhere = np.column_stack([np.arange(0.0, 300.0), np.full(300, 30.0)])
    assert find_start(mask, contour, 9.0, avoid=[left, everywhere]) is None
