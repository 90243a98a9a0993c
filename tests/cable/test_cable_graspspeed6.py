"""The grasp stage's compiled kernels give what the NumPy formulas they replace give."""

import numpy as np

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
