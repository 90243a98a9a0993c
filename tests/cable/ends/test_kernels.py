"""The grasp stage's compiled kernels give what the NumPy formulas they replace give."""

import numpy as np

from sensorimotor.cable.grasp import (
    _axis_runs,
    _bridge_gaps,
    _centres_colours,
    _edge_along,
    _march_mask,
    _patch_grid,
    _plane_distance,
    _tip_run,
)
from sensorimotor.cable.trace import cross_sections


def _cross_sections_by_arrays(mask: np.ndarray, points: np.ndarray, tangents: np.ndarray,
                              half_width: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`cross_sections` as it was written in NumPy, all sections at once."""
    h, w = mask.shape
    n = len(points)
    t = np.arange(-half_width, half_width + 1, dtype=np.float64)
    u = np.floor(points[:, :1] + t[None, :] * -tangents[:, 1:2] + 0.5).astype(np.intp)
    v = np.floor(points[:, 1:2] + t[None, :] * tangents[:, :1] + 0.5).astype(np.intp)
    inside = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    flat = mask.reshape(-1) != 0
    vals = flat.take(np.where(inside, v * w + u, 0)) & inside
    size = t.size
    nearest = np.argmin(np.where(vals, np.abs(t)[None, :], np.inf), axis=1)
    rows = np.arange(n)
    has = vals[rows, nearest]
    idx = np.arange(size)
    before = np.maximum.accumulate(np.where(vals, -1, idx[None, :]), axis=1)[rows, nearest]
    after = np.minimum.accumulate(np.where(vals, size, idx[None, :])[:, ::-1],
                                  axis=1)[:, ::-1][rows, nearest]
    width = np.where(has, after - before - 1, 0).astype(np.float64)
    offset = np.where(has, 0.5 * (before + after) - half_width, np.nan)
    return offset, width


def test_cross_sections_hand_worked() -> None:
    """A band over rows 10..14: a section along +v through (20, 11) finds its middle,
    row 12, 1 px on, and 5 wide; one through row 30 (8 px read each side) none; from
    row 7 the band (3 px on) beats a line at row 3 (4 px back); equally near runs on
    both sides: the negative side's."""
    mask = np.zeros((40, 50), bool)
    mask[10:15] = True
    mask[3, :] = True  # a second run, further away, on the negative side
    up = np.array([[1.0, 0.0]])  # the normal (-t_v, t_u) = (0, 1): along +v
    offset, width = cross_sections(mask, np.array([[20.0, 11.0]]), up, 8)
    assert offset.tolist() == [1.0] and width.tolist() == [5.0]
    offset, width = cross_sections(mask, np.array([[20.0, 30.0]]), up, 8)
    assert np.isnan(offset[0]) and width[0] == 0.0
    # (20, 7): rows 3 and 10 lie 4 and 3 px away: the nearer run wins, not the first
    offset, width = cross_sections(mask, np.array([[20.0, 7.0]]), up, 8)
    assert offset.tolist() == [5.0] and width.tolist() == [5.0]
    tie = np.zeros((40, 50), bool)
    tie[17, :] = tie[23, :] = True
    offset, width = cross_sections(tie, np.array([[20.0, 20.0]]), up, 8)
    assert offset.tolist() == [-3.0] and width.tolist() == [1.0]


def test_cross_sections_equal_the_array_formula() -> None:
    """Random masks (bool, 0/255 and int), points inside, on and beyond the border, on
    half pixels (where floor(x + 0.5) rounds), and tangents at random and on round
    angles: offsets and widths bit for bit."""
    rng = np.random.default_rng(6)
    for trial in range(400):
        h, w = int(rng.integers(5, 60)), int(rng.integers(5, 80))
        mask = rng.random((h, w)) < rng.uniform(0.2, 0.9)
        mask = [mask, mask.astype(np.uint8) * 255, mask.astype(np.int32)][trial % 3]
        n = int(rng.integers(1, 40))
        points = rng.uniform(-10.0, max(h, w) + 10.0, (n, 2))
        if trial % 4 == 0:
            points = np.round(points * 2.0) / 2.0
        angle = rng.uniform(0.0, 2.0 * np.pi, n)
        if trial % 5 == 0:
            angle = np.round(angle / (np.pi / 4)) * (np.pi / 4)
        tangents = np.stack([np.cos(angle), np.sin(angle)], axis=1)
        half_width = int(rng.integers(0, 15))
        got = cross_sections(mask, points, tangents, half_width)
        want = _cross_sections_by_arrays(mask, points, tangents, half_width)
        for g, e in zip(got, want, strict=True):
            assert g.dtype == e.dtype and g.shape == e.shape
            np.testing.assert_array_equal(g, e)


def _march_by_arrays(mask: np.ndarray, origin: np.ndarray, direction: np.ndarray,
                     limit: float) -> float:
    """:func:`_march_mask` as it was written in NumPy."""
    t = np.arange(0.0, limit + 0.5, 0.5)
    pts = origin + t[:, None] * direction
    u = np.floor(pts[:, 0] + 0.5).astype(np.intp)
    v = np.floor(pts[:, 1] + 0.5).astype(np.intp)
    inside = (u >= 0) & (u < mask.shape[1]) & (v >= 0) & (v < mask.shape[0])
    on = np.zeros(len(t), dtype=bool)
    on[inside] = mask[v[inside], u[inside]]
    off = np.flatnonzero(~on)
    return float(t[off[0] - 1]) + 0.25 if off.size and off[0] > 0 else (
        0.0 if off.size else float(t[-1]))


def test_march_mask_hand_worked_and_equal_to_the_array_formula() -> None:
    mask = np.zeros((20, 30), bool)
    mask[5, 3:12] = True  # pixels 3..11: from u = 4 the march leaves at u = 11.5
    east = np.array([1.0, 0.0])
    assert _march_mask(mask, np.array([4.0, 5.0]), east, 20.0) == 7.25
    assert _march_mask(mask, np.array([1.0, 5.0]), east, 20.0) == 0.0  # off at once
    assert _march_mask(mask, np.array([4.0, 5.0]), east, 3.0) == 3.0  # on to the limit
    rng = np.random.default_rng(61)
    for trial in range(500):
        h, w = int(rng.integers(3, 40)), int(rng.integers(3, 40))
        mask = rng.random((h, w)) < 0.85
        if trial % 2:
            mask = mask.astype(np.uint8) * 255
        origin = rng.uniform(-3.0, max(h, w) + 3.0, 2)
        if trial % 3 == 0:
            origin = np.round(origin * 2.0) / 2.0
        a = rng.uniform(0.0, 2.0 * np.pi)
        direction = np.array([np.cos(a), np.sin(a)])
        limit = float(rng.uniform(0.0, 30.0))
        assert _march_mask(mask, origin, direction, limit) == \
            _march_by_arrays(mask, origin, direction, limit)


def _edge_by_arrays(score: np.ndarray, origin: np.ndarray, direction: np.ndarray,
                    reach: float) -> float:
    """:func:`_edge_along` as it was written in NumPy (bilinear samples, 0 outside)."""
    t = np.arange(0.0, reach + 2.0, 0.25)
    pts = origin + t[:, None] * direction
    h, w = score.shape
    u0 = np.floor(pts[:, 0]).astype(np.intp)
    v0 = np.floor(pts[:, 1]).astype(np.intp)
    fu, fv = pts[:, 0] - u0, pts[:, 1] - v0
    ok = (u0 >= 0) & (v0 >= 0) & (u0 + 1 < w) & (v0 + 1 < h)
    u0, v0, fu, fv = u0[ok], v0[ok], fu[ok], fv[ok]
    p00, p01 = score[v0, u0].astype(np.float64), score[v0, u0 + 1].astype(np.float64)
    p10, p11 = score[v0 + 1, u0].astype(np.float64), score[v0 + 1, u0 + 1].astype(np.float64)
    gu, gv = 1 - fu, 1 - fv
    vals = np.zeros(len(pts))
    vals[ok] = gu * gv * p00 + fu * gv * p01 + gu * fv * p10 + fu * fv * p11
    inner = vals[t <= max(reach - 2.0, 0.5)]
    if inner.size == 0:
        return reach
    half = 0.5 * float(np.median(inner))
    above = np.flatnonzero(vals >= half)
    if half <= 0 or above.size == 0:
        return reach
    i = int(above[-1])
    if i + 1 >= len(t):
        return reach
    v0_, v1_ = vals[i], vals[i + 1]
    f = (v0_ - half) / (v0_ - v1_) if v0_ != v1_ else 0.0
    return float(t[i] + f * (t[i + 1] - t[i]))


def test_edge_along_hand_worked_and_equal_to_the_array_formula() -> None:
    score = np.zeros((10, 40), np.uint8)
    score[:, :21] = 200  # a step down from u = 20 to 21: half of 200 is crossed at 20.5
    assert _edge_along(score, np.array([2.0, 4.0]), np.array([1.0, 0.0]), 19.0) == 18.5
    rng = np.random.default_rng(62)
    for trial in range(500):
        h, w = int(rng.integers(3, 40)), int(rng.integers(3, 40))
        score = rng.integers(0, 256, (h, w), dtype=np.uint8)
        if trial % 2:  # smooth: plateaus and steps, where the crossings are
            score = (np.cumsum(rng.random((h, w)) < 0.1, axis=1) % 2 * 180).astype(np.uint8)
        origin = rng.uniform(-3.0, max(h, w) + 3.0, 2)
        a = rng.uniform(0.0, 2.0 * np.pi)
        direction = np.array([np.cos(a), np.sin(a)])
        reach = float(rng.uniform(-2.5, 30.0))
        assert _edge_along(score, origin, direction, reach) == \
            _edge_by_arrays(score, origin, direction, reach)


def _tip_run_by_arrays(flag: np.ndarray, s: np.ndarray, window: int, shortest: float,
                       longest: float) -> tuple[int, int, bool]:
    """:func:`_tip_run` as it was written in NumPy."""
    padded = np.empty(len(flag) + 2, np.int8)
    padded[1:-1] = flag
    padded[0], padded[-1] = padded[1], padded[-2]
    smooth = (padded[:-2] + padded[1:-1] + padded[2:]) >= 2
    start = 0
    while smooth[start:window].any():
        first = start + int(np.argmax(smooth[start:window]))
        stop = np.flatnonzero(~smooth[first:])
        last = first + int(stop[0]) if stop.size else len(smooth)
        span = s[last - 1] - s[first] + 1.0
        if span < shortest and last < window:
            start = last
            continue
        if span > longest or last >= len(smooth):
            return 0, 0, True
        if span < shortest:
            return 0, 0, False
        return first, last, False
    return 0, 0, False


def test_tip_run_hand_worked_and_equal_to_the_array_formula() -> None:
    s = np.arange(20.0)
    flag = np.zeros(20, bool)
    flag[1:8] = True  # 7 samples from the second: a run of 1..7, 7 px
    assert _tip_run(flag, s, 4, 4.0, 30.0) == (1, 8, False)
    assert _tip_run(flag, s, 4, 4.0, 5.0) == (0, 0, True)  # too long
    flag[0] = flag[12:] = True
    flag[1:3] = flag[4:8] = False  # a blip at the tip, then nothing in the window
    assert _tip_run(flag, s, 4, 4.0, 30.0) == (0, 0, False)
    rng = np.random.default_rng(63)
    for _ in range(2000):
        n = int(rng.integers(1, 40))
        flag = rng.random(n) < rng.uniform(0.1, 0.9)
        s = np.cumsum(rng.uniform(0.5, 1.5, n))
        window = int(rng.integers(0, 12))
        shortest, longest = float(rng.uniform(0.0, 8.0)), float(rng.uniform(2.0, 30.0))
        assert _tip_run(flag, s, window, shortest, longest) == \
            _tip_run_by_arrays(flag, s, window, shortest, longest)


def _axis_runs_by_arrays(on: np.ndarray, centre: int, least: float
                         ) -> list[tuple[int, int] | None]:
    """The plug-like runs of :func:`_plug_beyond` as they were found in NumPy."""
    n_across = on.shape[0]
    idx = np.arange(n_across)[:, None]
    before = np.maximum.accumulate(np.where(on, -1, idx), axis=0)[centre]
    after = np.minimum.accumulate(np.where(on, n_across, idx)[::-1], axis=0)[::-1][centre]
    lo_all, hi_all = before + 1, after - 1
    plug_like = on[centre] & (hi_all - lo_all + 1 >= least) & (lo_all > 0) \
        & (hi_all < n_across - 1)
    return [(lo, hi) if good else None
            for lo, hi, good in zip(lo_all.tolist(), hi_all.tolist(), plug_like.tolist(),
                                    strict=True)]


def test_axis_runs_hand_worked_and_equal_to_the_array_formula() -> None:
    on = np.zeros((9, 4), np.uint8)
    on[2:7, 0] = 1  # rows 2..6 through the axis (row 4)
    on[1:9, 1] = 1  # reaches the last row: the table, not a plug
    on[3:5, 2] = 1  # 2 rows: narrower than 2.5
    lo, hi = _axis_runs(on, 4, 2.5)
    assert lo.tolist() == [2, -1, -1, -1] and hi.tolist() == [6, -1, -1, -1]
    rng = np.random.default_rng(64)
    for _ in range(500):
        n_across, n_along = int(rng.integers(1, 30)), int(rng.integers(1, 30))
        on = (rng.random((n_across, n_along)) < rng.uniform(0.3, 0.95)).astype(np.uint8)
        centre = int(rng.integers(0, n_across))
        least = float(rng.uniform(0.0, 10.0))
        lo, hi = _axis_runs(on, centre, least)
        got = [(a, b) if a >= 0 else None for a, b in zip(lo.tolist(), hi.tolist(), strict=True)]
        assert got == _axis_runs_by_arrays(on.astype(bool), centre, least)


def _plane_distance_by_arrays(patch: np.ndarray, c: np.ndarray, ramp_a: np.ndarray,
                              ramp_l: np.ndarray) -> np.ndarray:
    """:func:`_plane_distance` as :func:`_table_residual` computed it in NumPy."""
    dist = None
    for k in range(3):
        diff = patch[:, :, k].astype(np.float32)
        diff -= c[0, k]
        diff -= (ramp_a * c[1, k])[:, None]
        diff -= (ramp_l * c[2, k])[None, :]
        np.abs(diff, out=diff)
        dist = diff if dist is None else np.maximum(dist, diff, out=dist)
    return dist


def test_plane_distance_equals_the_array_formula() -> None:
    """uint8 and float32 patches, planes of any tilt: float32 bit for bit (a float64
    intermediate anywhere would round differently)."""
    rng = np.random.default_rng(65)
    for trial in range(300):
        n_a, n_l = int(rng.integers(1, 40)), int(rng.integers(1, 70))
        patch = rng.integers(0, 256, (n_a, n_l, 3), dtype=np.uint8)
        if trial % 3 == 0:
            patch = (patch + rng.random((n_a, n_l, 3))).astype(np.float32)
        c = (rng.normal(0.0, 1.0, (3, 3)) * [[80.0], [30.0], [30.0]] + [[120.0], [0], [0]]
             ).astype(np.float32)
        ramp_a = np.arange(n_a, dtype=np.float32) / n_a
        ramp_l = np.arange(n_l, dtype=np.float32) / n_l
        got = _plane_distance(patch, c, ramp_a, ramp_l)
        want = _plane_distance_by_arrays(patch, c, ramp_a, ramp_l)
        assert got.dtype == np.float32
        np.testing.assert_array_equal(got, want)


def _bridge_gaps_by_arrays(flags: np.ndarray, through: np.ndarray, longest: int
                           ) -> np.ndarray:
    """:func:`_bridge_gaps` as it was written in NumPy."""
    on = np.flatnonzero(flags)
    if on.size < 2:
        return flags
    jumps = np.flatnonzero((np.diff(on) > 1) & (np.diff(on) <= longest + 1))
    out = flags.copy()
    for j in jumps.tolist():
        lo, hi = int(on[j]) + 1, int(on[j + 1])
        if through[lo:hi].all():
            out[lo:hi] = True
    return out


def test_bridge_gaps_hand_worked_and_equal_to_the_array_formula() -> None:
    flags = np.array([1, 0, 0, 1, 0, 0, 0, 1, 1, 0, 1], bool)
    through = np.array([0, 1, 1, 0, 1, 0, 1, 0, 0, 1, 0], bool)
    # the 2-gap is bridged, the 3-gap has an unflagged sample not ``through``, the
    # 1-gap at the end is bridged
    want = np.array([1, 1, 1, 1, 0, 0, 0, 1, 1, 1, 1], bool)
    np.testing.assert_array_equal(_bridge_gaps(flags, through, 3), want)
    assert not _bridge_gaps(flags, through, 1)[1]  # a 2-gap is longer than 1
    rng = np.random.default_rng(66)
    for _ in range(1000):
        n = int(rng.integers(1, 40))
        flags = rng.random(n) < rng.uniform(0.1, 0.9)
        through = rng.random(n) < rng.uniform(0.3, 1.0)
        longest = int(rng.integers(0, 6))
        np.testing.assert_array_equal(_bridge_gaps(flags, through, longest),
                                      _bridge_gaps_by_arrays(flags, through, longest))


def test_patch_grid_equals_the_array_formula() -> None:
    """The float32 maps as NumPy computed them (float64 broadcasts, then rounded), and the
    border test of their extremes."""
    rng = np.random.default_rng(67)
    for _ in range(300):
        w, h = int(rng.integers(20, 200)), int(rng.integers(20, 200))
        tip = rng.uniform(-5.0, max(w, h) + 5.0, 2)
        a = rng.uniform(0.0, 2.0 * np.pi)
        axis = np.array([np.cos(a), np.sin(a)])
        length, half = int(rng.integers(0, 60)), int(rng.integers(0, 20))
        along = np.arange(0, length + 1, dtype=np.float32)
        across = np.arange(-half, half + 1, dtype=np.float32)
        nrm = np.array([-axis[1], axis[0]])
        mx = (tip[0] + along[None, :] * axis[0] + across[:, None] * nrm[0]).astype(np.float32)
        my = (tip[1] + along[None, :] * axis[1] + across[:, None] * nrm[1]).astype(np.float32)
        inside = not (mx.min() < 0 or my.min() < 0 or mx.max() > w - 1 or my.max() > h - 1)
        gx, gy, g_inside = _patch_grid(float(tip[0]), float(tip[1]), float(axis[0]),
                                       float(axis[1]), length, half, w, h)
        np.testing.assert_array_equal(gx, mx)
        np.testing.assert_array_equal(gy, my)
        assert gx.dtype == np.float32 and g_inside == inside


def test_centres_colours_equal_the_array_formula() -> None:
    """Offsets with NaN (no run), samples beyond every border (clamped), half pixels;
    runs under 3 px wide (the centre pixel alone) and wider (three pixels across)."""
    rng = np.random.default_rng(68)
    for trial in range(300):
        h, w = int(rng.integers(2, 50)), int(rng.integers(2, 50))
        image = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
        n = int(rng.integers(1, 40))
        pts = rng.uniform(-5.0, max(h, w) + 5.0, (n, 2))
        if trial % 3 == 0:
            pts = np.round(pts * 2.0) / 2.0
        a = rng.uniform(0.0, 2.0 * np.pi, n)
        tan = np.stack([np.cos(a), np.sin(a)], axis=1)
        off = rng.uniform(-6.0, 6.0, n)
        off[rng.random(n) < 0.3] = np.nan
        width = np.where(np.isfinite(off), rng.integers(1, 8, n).astype(np.float64), np.nan)
        normals = np.stack([-tan[:, 1], tan[:, 0]], axis=1)
        centres = pts + np.where(np.isfinite(off), off, 0.0)[:, None] * normals
        across = np.where(width >= 3.0, 1.0, 0.0)[:, None]
        want = np.zeros((n, 3))
        for a in (-1.0, 0.0, 1.0):
            at = centres + a * across * normals
            u = np.clip(np.floor(at[:, 0] + 0.5).astype(np.intp), 0, w - 1)
            v = np.clip(np.floor(at[:, 1] + 0.5).astype(np.intp), 0, h - 1)
            want += image[v, u].astype(np.float64)
        got_centres, got_colour = _centres_colours(pts, tan, off, width, image, w, h)
        np.testing.assert_array_equal(got_centres, centres)
        np.testing.assert_allclose(got_colour, want / 3.0, rtol=0, atol=1e-12)
        narrow = ~(width >= 3.0)  # (the centre alone: its pixel's value exactly)
        u = np.clip(np.floor(centres[:, 0] + 0.5).astype(np.intp), 0, w - 1)
        v = np.clip(np.floor(centres[:, 1] + 0.5).astype(np.intp), 0, h - 1)
        np.testing.assert_array_equal(got_colour[narrow], image[v, u][narrow].astype(np.float64))
