"""The grasp stage's closed forms and compiled kernels give what the NumPy and LAPACK
code they replace gave (to rounding where LAPACK's 3x3 solve and eigenproblem gave way)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from sensorimotor.cable.ellipse import (
    Ellipse,
    _closest_point_scalar,
    _cubic_roots,
    _ellipse_stats,
    ellipse_from_conic,
    fit_ellipse_direct,
)
from sensorimotor.cable.grasp import _plug_columns


def _fit_ellipse_direct_lapack(points: np.ndarray) -> Ellipse | None:
    """:func:`fit_ellipse_direct` as it was, with ``np.linalg.solve`` and ``eig``."""
    p = np.asarray(points, dtype=np.float64)
    mean = p.sum(axis=0) / len(p)
    q = p - mean
    scale = math.sqrt(float((q[:, 0] ** 2 + q[:, 1] ** 2).sum()) / len(p))
    if scale <= 1e-12:
        return None
    x, y = (q / scale).T
    d1 = np.stack([x * x, x * y, y * y], axis=1)
    d2 = np.stack([x, y, np.ones_like(x)], axis=1)
    s1, s2, s3 = d1.T @ d1, d1.T @ d2, d2.T @ d2
    try:
        t = -np.linalg.solve(s3, s2.T)
    except np.linalg.LinAlgError:
        return None
    m = s1 + s2 @ t
    m = np.array([m[2] / 2.0, -m[1], m[0] / 2.0])
    try:
        _, vec = np.linalg.eig(m)
    except np.linalg.LinAlgError:
        return None
    vec = np.real(vec)
    cond = 4.0 * vec[0] * vec[2] - vec[1] ** 2
    good = np.flatnonzero(cond > 0)
    if good.size == 0:
        return None
    a1 = vec[:, good[0]]
    ell = ellipse_from_conic(np.concatenate([a1, t @ a1]))
    if ell is None:
        return None
    return Ellipse(center=ell.center * scale + mean, axes=ell.axes * scale, angle=ell.angle)


def _arc(rng: np.random.Generator, noise: float) -> np.ndarray:
    a = rng.uniform(5.0, 300.0)
    b = rng.uniform(2.0, a)
    n = int(rng.integers(5, 40))
    t0, span = rng.uniform(0.0, 2.0 * np.pi), rng.uniform(0.5, 2.0 * np.pi)
    th = np.linspace(t0, t0 + span, n)
    ang = rng.uniform(-np.pi / 2, np.pi / 2)
    rot = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
    local = np.stack([a * np.cos(th), b * np.sin(th)], axis=1)
    return local @ rot.T + rng.uniform(0.0, 640.0, 2) + rng.normal(0.0, noise, (n, 2))


def _angle_gap(a: float, b: float) -> float:
    d = abs(a - b) % math.pi
    return min(d, math.pi - d)


@pytest.mark.parametrize("noise", [0.3, 1.0])
def test_direct_fit_matches_lapack_on_noisy_arcs(noise):
    """Centre, axes and angle agree with the LAPACK fit to a few parts in 1e9 of the
    major axis on arcs of half a radian and more with pixel noise (the centrelines'
    case); both find an ellipse or neither does."""
    rng = np.random.default_rng(7)
    for _ in range(400):
        pts = _arc(rng, noise)
        ref, new = _fit_ellipse_direct_lapack(pts), fit_ellipse_direct(pts)
        assert (ref is None) == (new is None)
        if ref is None:
            continue
        tol = 1e-7 * ref.axes[0]
        np.testing.assert_allclose(new.center, ref.center, rtol=0, atol=tol)
        np.testing.assert_allclose(new.axes, ref.axes, rtol=0, atol=tol)
        if ref.axes[0] > 1.001 * ref.axes[1]:  # (a near-circle's angle is arbitrary)
            assert _angle_gap(new.angle, ref.angle) < 1e-6


def test_direct_fit_degenerate_inputs():
    """Collinear, duplicated (all the same, or only two distinct), NaN and infinite
    points give None; five points on a circle give it; a perfect circle's axes agree."""
    line = np.stack([np.arange(10.0), 2.0 * np.arange(10.0) + 3.0], axis=1)
    assert fit_ellipse_direct(line) is None
    assert fit_ellipse_direct(np.full((8, 2), 5.0)) is None
    assert fit_ellipse_direct(np.array([[0.0, 0.0], [1.0, 1.0]] * 4)) is None
    with_nan = _arc(np.random.default_rng(1), 0.5)
    with_nan[3, 1] = np.nan
    assert fit_ellipse_direct(with_nan) is None
    with_inf = _arc(np.random.default_rng(1), 0.5)
    with_inf[2, 0] = np.inf
    assert fit_ellipse_direct(with_inf) is None
    th = np.linspace(0.0, 2.0 * np.pi, 5, endpoint=False)
    circle = np.stack([10.0 + 4.0 * np.cos(th), -3.0 + 4.0 * np.sin(th)], axis=1)
    ell = fit_ellipse_direct(circle)
    assert ell is not None
    np.testing.assert_allclose(ell.center, [10.0, -3.0], atol=1e-9)
    np.testing.assert_allclose(ell.axes, [4.0, 4.0], atol=1e-9)
    with pytest.raises(ValueError, match="points"):
        fit_ellipse_direct(circle[:4])


def test_cubic_roots_hand_worked():
    """(x - 1)(x - 2)(x + 3), a double root and a triple one; and random real-rooted
    cubics to 1e-9 of their largest root."""
    assert sorted(_cubic_roots(-0.0, -7.0, 6.0)) == pytest.approx([-3.0, 1.0, 2.0], abs=1e-12)
    assert sorted(_cubic_roots(-4.0, 5.0, -2.0)) == pytest.approx([1.0, 1.0, 2.0], abs=1e-7)
    assert _cubic_roots(-3.0, 3.0, -1.0) == pytest.approx((1.0, 1.0, 1.0), abs=1e-5)
    rng = np.random.default_rng(3)
    for _ in range(200):
        r = np.sort(rng.normal(0.0, 10.0, 3))
        k2, k1, k0 = -r.sum(), r[0] * r[1] + r[0] * r[2] + r[1] * r[2], -r.prod()
        got = np.sort(_cubic_roots(k2, k1, k0))
        np.testing.assert_allclose(got, r, rtol=0, atol=1e-9 * max(1.0, np.abs(r).max()))


def _stats_by_numpy(p: np.ndarray, ell: Ellipse, query: np.ndarray):
    """What :func:`tangent_at` computed in NumPy from a fitted ellipse."""
    local = (p - ell.center) @ ell.rotation
    a2, b2 = ell.axes[0] ** 2, ell.axes[1] ** 2
    f = local[:, 0] ** 2 / a2 + local[:, 1] ** 2 / b2 - 1.0
    grad = 2.0 * np.hypot(local[:, 0] / a2, local[:, 1] / b2)
    rms = math.sqrt(float(((f / np.maximum(grad, 1e-12)) ** 2).sum()) / len(p))
    theta = np.arctan2(local[:, 1] / ell.axes[1], local[:, 0] / ell.axes[0])
    unwrapped = np.unwrap(theta)
    span = float(np.degrees(abs(float(unwrapped[-1]) - float(unwrapped[0]))))
    extent = float(np.linalg.norm(p.max(axis=0) - p.min(axis=0)))
    at, _ = _closest_point_scalar(ell, query, 60)
    loc = (at - ell.center) @ ell.rotation
    t = ell.rotation @ np.array([-loc[1] / b2, loc[0] / a2])
    return rms, span, extent, at, t / np.linalg.norm(t)


def test_ellipse_stats_match_numpy():
    """Residual, arc span (arcs past a half turn included: np.unwrap's corrections),
    extent, closest point and tangent agree with the NumPy formulas, also for queries on
    the ellipse's axes and at its centre."""
    rng = np.random.default_rng(11)
    for it in range(300):
        a = rng.uniform(5.0, 100.0)
        ell = Ellipse(center=rng.uniform(0, 640, 2), axes=np.array([a, rng.uniform(1.0, a)]),
                      angle=rng.uniform(-np.pi / 2, np.pi / 2))
        th = np.sort(rng.uniform(0.0, rng.uniform(0.2, 2.0 * np.pi), int(rng.integers(5, 40))))
        p = ell.points(400)[(th / (2 * np.pi) * 400).astype(int) % 400]
        p = p + rng.normal(0.0, 0.5, p.shape)
        query = [p[len(p) // 2], ell.center,
                 ell.center + ell.rotation @ [0.3 * ell.axes[0], 0.0],
                 ell.center + ell.rotation @ [2.0 * ell.axes[0], 0.0]][it % 4]
        ref = _stats_by_numpy(p, ell, query)
        got = _ellipse_stats(np.ascontiguousarray(p), *map(float, ell.center),
                             *map(float, ell.axes), float(ell.angle), *map(float, query))
        assert got[0] == pytest.approx(ref[0], rel=1e-9, abs=1e-12)
        assert got[1] == pytest.approx(ref[1], rel=1e-9, abs=1e-9)
        assert got[2] == pytest.approx(ref[2], rel=1e-12)
        np.testing.assert_allclose(got[3:5], ref[3], rtol=0, atol=1e-8)
        if not (query == ell.center).all():  # (at the centre: either end of the minor axis)
            np.testing.assert_allclose(got[5:7], ref[4], rtol=0, atol=1e-8)


def test_ellipse_stats_unwraps_like_numpy():
    """Angles that step by pi or more wrap as ``np.unwrap`` wraps them."""
    for th in itertools.product([-3.0, -1.0, 0.5, 3.1], repeat=3):
        th = np.array([*th, 2.0, -2.9])
        p = np.stack([10.0 * np.cos(th), 5.0 * np.sin(th)], axis=1)
        got = _ellipse_stats(p, 0.0, 0.0, 10.0, 5.0, 0.0, 1.0, 1.0)[1]
        u = np.unwrap(np.arctan2(p[:, 1] / 5.0, p[:, 0] / 10.0))
        assert got == pytest.approx(math.degrees(abs(u[-1] - u[0])), abs=1e-9)


def _profile(rng: np.random.Generator, dtype) -> np.ndarray:
    n = int(rng.integers(4, 70))
    level = rng.uniform(10, 80)
    cut = int(rng.integers(1, n))
    p = np.where(np.arange(n) < cut, level, rng.uniform(0, 0.5) * level)
    p = p + rng.normal(0, rng.choice([0.5, 5.0, 20.0]), n)
    return np.abs(p).astype(dtype)


def _plug_columns_by_lists(lo_all, hi_all, seam):
    """The plug's columns in :func:`_plug_beyond` as they were found with lists."""
    cols = [(lo, hi) if lo >= 0 else None
            for lo, hi in zip(lo_all.tolist(), hi_all.tolist(), strict=True)]
    best, runs = 0, []
    for j0 in range(min(seam + 1, len(cols))):
        if cols[j0] is None or (j0 > 0 and cols[j0 - 1] is not None):
            continue
        j1 = j0
        while j1 < len(cols) and cols[j1] is not None:
            j1 += 1
        if j1 - j0 > len(runs):
            best, runs = j1, [c for c in cols[j0:j1] if c is not None]
    return best, runs


def test_plug_columns_match_the_lists():
    """Runs starting before and after the seam, ties, none, all columns on, empty."""
    rng = np.random.default_rng(17)
    cases = [np.full(0, -1), np.full(9, -1), np.full(9, 2), np.array([-1, 3, 3, -1, 4, 4])]
    for _ in range(2000):
        n = int(rng.integers(1, 70))
        on = rng.random(n) < rng.choice([0.3, 0.7, 0.95])
        cases.append(np.where(on, rng.integers(0, 9, n), -1))
    for lo_all in cases:
        hi_all = np.where(lo_all >= 0, lo_all + 3, -1)
        for seam in (3, 5, 12):
            best, n_runs = _plug_columns(lo_all, seam)
            ref_best, ref_runs = _plug_columns_by_lists(lo_all, hi_all, seam)
            assert (best, n_runs) == (ref_best, len(ref_runs))
            runs = list(zip(lo_all[best - n_runs:best].tolist(),
                            hi_all[best - n_runs:best].tolist(), strict=True))
            assert runs == ref_runs
