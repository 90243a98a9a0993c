"""The spline fallback is quadratic: over the grasp window's 10-30 samples FITPACK's
smoothing spline is one polynomial piece, and a cubic piece's slope (its linear term,
nearly collinear with its cubic one over the window) follows the samples' scatter (a
crossing's or a plug's blur moving the re-centred samples by a pixel or two)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sensorimotor.cable import angle_difference_deg, estimate_grasps
from sensorimotor.cable.ellipse import spline_tangent


def _arc_errors(degree: int, s0: float, trials: int = 300) -> np.ndarray:
    # samples every 2 px over 40 px of an arc of radius 60 px, scattered by 0.7 px
    radius = 60.0
    s = np.arange(0.0, 40.1, 2.0)
    th = s / radius
    pts = np.column_stack([radius * np.sin(th), radius * (1.0 - np.cos(th))])
    rng = np.random.default_rng(3)
    errs = []
    for _ in range(trials):
        _, d, _ = spline_tangent(pts + rng.normal(0.0, 0.7, pts.shape), s, s0, degree=degree)
        errs.append(abs(math.degrees(math.atan2(d[1], d[0]) - s0 / radius)))
    return np.array(errs)


def test_the_quadratic_spline_scatters_less_than_the_cubic_at_the_window_middle():
    quadratic, cubic = _arc_errors(2, 20.0), _arc_errors(3, 20.0)
    # (measured: p95 1.4 against 3.6 deg, median 0.5 against 1.3)
    assert np.percentile(quadratic, 95) < 2.0
    assert np.percentile(cubic, 95) > 1.8 * np.percentile(quadratic, 95)
    assert np.median(quadratic) < 0.5 * np.median(cubic)


def test_the_quadratic_spline_still_follows_a_bend_at_the_window_edge():
    # off the middle a line would lag the bend: at 16 px from the middle of a 60 px
    # radius arc, 15 deg; the quadratic follows it (measured p95 4.7 deg, the cubic 7.7)
    quadratic, cubic = _arc_errors(2, 36.0), _arc_errors(3, 36.0)
    assert np.median(quadratic) < 2.5
    assert np.percentile(quadratic, 95) < np.percentile(cubic, 95)


def test_the_default_spline_is_quadratic_and_the_degree_is_checked():
    s = np.arange(0.0, 20.1, 2.0)
    pts = np.column_stack([s, 0.01 * (s - 10.0) ** 3])  # a cubic path
    # (a loose smoothing bound: each spline is one polynomial piece, no knots added)
    _, d_default, res_default = spline_tangent(pts, s, 10.0, noise_px=5.0)
    _, d2, res2 = spline_tangent(pts, s, 10.0, noise_px=5.0, degree=2)
    _, _, res3 = spline_tangent(pts, s, 10.0, noise_px=5.0, degree=3)
    assert np.array_equal(d_default, d2) and res_default == res2
    assert res3 < 1e-6 < 0.1 < res2  # only the cubic piece holds a cubic path exactly
    for bad in (0, 6):
        with pytest.raises(ValueError, match="degree"):
            spline_tangent(pts, s, 10.0, degree=bad)


def test_the_bench_spline_end(bench_cable_scene, end_near):
    # bench draw: normal (condition 0), seed 0, image 92, end at (454, 432), a red plug:
    # the ellipse around its grasp point is refused (residual), and the cubic spline's
    # tangent, bent by samples moved where the centerline leaves a crossing, lay 10.7 deg
    # off the cable's direction (the one end that kept normal light on seed 0 under 99 %)
    from sensorimotor.cable.grasp import GraspOptions
    from sensorimotor.sim.cables import true_grasps

    scene = bench_cable_scene(0, 0, 92, "normal")
    truth = true_grasps(scene, GraspOptions().grasp_distance_px)
    result = estimate_grasps(scene.image)
    k = int(np.argmin(np.hypot(*(scene.ends_uv - (454.0, 432.0)).T)))
    end = end_near(result, scene.ends_uv[k])
    assert np.hypot(*(end.end_uv - scene.ends_uv[k])) < 5.0
    assert end.tangent_method == "spline"
    assert angle_difference_deg(end.cable_angle_deg, truth.angle_deg[k]) < 5.0
