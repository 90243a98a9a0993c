"""Ellipse fitting, Eberly's closest point and the tangent fallbacks (stage 6)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sensorimotor.cable.ellipse import (
    ELLIPSE_METHODS,
    Ellipse,
    TangentOptions,
    closest_point_on_ellipse,
    ellipse_from_conic,
    fit_ellipse,
    fit_ellipse_direct,
    fit_line,
    tangent_at,
)


def _ellipse_points(ell: Ellipse, t0: float, t1: float, n: int) -> np.ndarray:
    th = np.linspace(t0, t1, n)
    local = np.stack([ell.axes[0] * np.cos(th), ell.axes[1] * np.sin(th)], axis=1)
    return local @ ell.rotation.T + ell.center


@pytest.mark.parametrize("method", ELLIPSE_METHODS)
def test_every_fitter_recovers_a_known_ellipse(method):
    truth = Ellipse(center=np.array([320.0, 200.0]), axes=np.array([90.0, 40.0]),
                    angle=math.radians(25.0))
    pts = _ellipse_points(truth, 0.0, 2 * np.pi, 60)
    ell = fit_ellipse(pts, method)
    assert ell is not None
    np.testing.assert_allclose(ell.center, truth.center, atol=0.05)
    np.testing.assert_allclose(ell.axes, truth.axes, atol=0.05)
    assert abs(math.degrees(ell.angle) - 25.0) < 0.05


def test_direct_fit_on_a_short_noisy_arc_stays_an_ellipse():
    rng = np.random.default_rng(0)
    truth = Ellipse(center=np.array([0.0, 0.0]), axes=np.array([100.0, 100.0]), angle=0.0)
    pts = _ellipse_points(truth, 0.2, 1.4, 30) + rng.normal(0, 0.3, (30, 2))
    ell = fit_ellipse_direct(pts)
    assert ell is not None and ell.axes[0] >= ell.axes[1] > 0
    _, dist = closest_point_on_ellipse(ell, pts)
    assert np.sqrt(np.mean(dist ** 2)) < 0.5


def test_direct_fit_refuses_collinear_points():
    pts = np.stack([np.arange(10.0), 2.0 * np.arange(10.0)], axis=1)
    assert fit_ellipse_direct(pts) is None


def test_conic_that_is_a_hyperbola_is_not_an_ellipse():
    assert ellipse_from_conic(np.array([1.0, 0.0, -1.0, 0.0, 0.0, -1.0])) is None


@pytest.mark.parametrize("seed", range(6))
def test_closest_point_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    a = rng.uniform(5, 80)
    b = rng.uniform(2, a)
    ell = Ellipse(center=rng.uniform(-50, 50, 2), axes=np.array([a, b]),
                  angle=rng.uniform(-np.pi / 2, np.pi / 2))
    queries = ell.center + rng.normal(0, a, (40, 2))
    # points on the axes and the centre: the degenerate cases of the bisection
    queries = np.vstack([queries, ell.center, ell.center + ell.rotation @ [0.3 * a, 0.0],
                         ell.center + ell.rotation @ [0.0, 0.5 * b],
                         ell.center + ell.rotation @ [2.0 * a, 0.0]])
    dense = ell.points(200000)
    closest, dist = closest_point_on_ellipse(ell, queries)
    for q, c, d in zip(queries, closest, dist, strict=True):
        brute = np.min(np.hypot(*(dense - q).T))
        assert d <= brute + 1e-3
        assert abs(d - brute) < 1e-3 * max(1.0, a)
        one, d_one = closest_point_on_ellipse(ell, q)  # the scalar path agrees
        np.testing.assert_allclose(one, c, atol=1e-8)
        assert abs(d_one - d) < 1e-8
        # the closest point lies on the ellipse
        local = (c - ell.center) @ ell.rotation
        assert abs((local[0] / a) ** 2 + (local[1] / b) ** 2 - 1.0) < 1e-9


def test_tangent_on_a_circle_arc_is_perpendicular_to_the_radius():
    centre = np.array([200.0, 200.0])
    th = np.radians(np.linspace(10, 70, 31))
    pts = centre + 120.0 * np.stack([np.cos(th), np.sin(th)], axis=1)
    s = 120.0 * (th - th[0])
    q = pts[15]
    tan = tangent_at(pts, s, float(s[15]), q, TangentOptions())
    assert tan.method == "ellipse"
    radius = (q - centre) / np.linalg.norm(q - centre)
    assert abs(float(np.dot(tan.direction, radius))) < 0.01
    assert np.dot(tan.direction, pts[16] - pts[14]) > 0  # along increasing s


def test_straight_points_fall_back_to_the_line():
    x = np.arange(0.0, 60.0, 2.0)
    pts = np.stack([x, 0.5 * x + 3.0], axis=1)
    s = x * math.hypot(1.0, 0.5)
    tan = tangent_at(pts, s, 30.0, pts[15])
    assert tan.method == "line"
    assert abs(abs(tan.direction[1] / tan.direction[0]) - 0.5) < 1e-9


def test_nearly_straight_arc_is_flagged_ill_conditioned_and_uses_the_spline():
    rng = np.random.default_rng(1)
    th = np.linspace(0.0, 0.02, 30)
    pts = 3000.0 * np.stack([np.cos(th), np.sin(th)], axis=1) + rng.normal(0, 0.5, (30, 2))
    s = 3000.0 * th
    tan = tangent_at(pts, s, float(s[15]), pts[15])
    assert tan.method in ("spline", "line")
    assert tan.method != "ellipse"
    # the true tangent at th = 0.01 is (-sin, cos)
    assert abs(abs(float(np.dot(tan.direction, [-math.sin(0.01), math.cos(0.01)]))) - 1) < 2e-3


def test_forced_modes_report_their_method():
    th = np.radians(np.linspace(0, 60, 25))
    pts = 80.0 * np.stack([np.cos(th), np.sin(th)], axis=1)
    s = 80.0 * th
    for mode in ("ellipse", "line", "spline"):
        assert tangent_at(pts, s, float(s[12]), pts[12], TangentOptions(mode=mode)).method == mode


def test_fit_line_residuals():
    pts = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 1.0]])
    c, d, res = fit_line(pts)
    np.testing.assert_allclose(c, [1.5, 0.5])
    assert abs(np.linalg.norm(d) - 1.0) < 1e-12
    assert res.shape == (4,)


def test_bad_arguments_raise_value_error_naming_them():
    with pytest.raises(ValueError, match="points"):
        fit_ellipse_direct(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="method"):
        fit_ellipse(np.zeros((6, 2)), "magic")
    with pytest.raises(ValueError, match="mode"):
        TangentOptions(mode="best")
    with pytest.raises(ValueError, match="axes"):
        Ellipse(center=np.zeros(2), axes=np.array([1.0, 2.0]), angle=0.0)
