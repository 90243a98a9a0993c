"""An ellipse tangent is refused where the ellipse bends, at the point closest to the
grasp point, tighter than a cable can (a radius under half its width): a fit squashed
into a needle whose tip lies at the grasp point, on a path that does not bend there."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sensorimotor.cable import angle_difference_deg, estimate_grasps
from sensorimotor.cable.ellipse import Ellipse, TangentOptions, _ellipse_stats, tangent_at


@pytest.mark.parametrize(("a", "b", "query", "radius"), [
    (20.0, 20.0, (35.0, 4.0), 20.0),  # a circle: its radius everywhere
    (20.0, 5.0, (30.0, 0.0), 5.0 ** 2 / 20.0),  # at the major axis's vertex: b^2 / a
    (20.0, 5.0, (0.0, 9.0), 20.0 ** 2 / 5.0),  # at the minor axis's vertex: a^2 / b
])
def test_the_radius_of_curvature_at_the_closest_point(a, b, query, radius):
    pts = Ellipse(np.zeros(2), np.array([a, b]), 0.0).points(40)
    got = _ellipse_stats(np.ascontiguousarray(pts), 0.0, 0.0, a, b, 0.0, *query)
    assert got[7] == pytest.approx(radius, rel=1e-6)


def test_the_radius_between_the_vertices_matches_the_parametric_curvature():
    a, b, angle = 30.0, 12.0, 0.7
    ell = Ellipse(np.array([100.0, 50.0]), np.array([a, b]), angle)
    t = 0.9  # eccentric anomaly of a point on the ellipse: queried from outside it
    local = np.array([a * math.cos(t), b * math.sin(t)])
    normal = np.array([local[0] / a ** 2, local[1] / b ** 2])
    q = ell.rotation @ (local + 4.0 * normal / np.linalg.norm(normal)) + ell.center
    got = _ellipse_stats(np.ascontiguousarray(ell.points(40)), 100.0, 50.0, a, b, angle,
                         *map(float, q))
    expect = (a * a * math.sin(t) ** 2 + b * b * math.cos(t) ** 2) ** 1.5 / (a * b)
    assert got[7] == pytest.approx(expect, rel=1e-6)


def test_an_ellipse_bending_tighter_than_the_bound_falls_back_to_the_spline():
    # an arc of radius 30 px: accepted under a bound of 10 px, refused under 40 px
    th = np.linspace(-0.6, 0.6, 31)
    pts = np.column_stack([30.0 * np.cos(th), 30.0 * np.sin(th)]) + 100.0
    s = 30.0 * (th - th[0])
    ok = tangent_at(pts, s, float(s[15]), pts[15], TangentOptions(), min_radius_px=10.0)
    assert ok.method == "ellipse"
    refused = tangent_at(pts, s, float(s[15]), pts[15], TangentOptions(),
                         min_radius_px=40.0)
    assert refused.method == "spline"
    assert "bends tighter than the cable can" in refused.note
    assert abs(refused.direction[0]) < 0.05  # the spline's tangent: along v at the middle


def test_the_bench_needle_ellipse(bench_cable_scene, end_near):
    # bench draw: shadow (condition 4), seed 5, image 45, end at (199, 139): the direct
    # fit around its grasp point is a needle (semi-axes 10.7 and 0.76 px, its radius of
    # curvature 3 px at the closest point, the cable 13 px wide), and its tangent lay
    # 86 degrees off the cable's direction; the cubic spline's lay 11 degrees off (the
    # centerline there comes out of a crossing), the quadratic one's lies 3 degrees off
    from sensorimotor.cable.grasp import GraspOptions
    from sensorimotor.sim.cables import true_grasps

    scene = bench_cable_scene(5, 4, 45, "shadow")
    truth = true_grasps(scene, GraspOptions().grasp_distance_px)
    result = estimate_grasps(scene.image)
    k = int(np.argmin(np.hypot(*(scene.ends_uv - (199.0, 139.0)).T)))
    end = end_near(result, scene.ends_uv[k])
    assert np.hypot(*(end.end_uv - scene.ends_uv[k])) < 5.0
    assert end.tangent_method != "ellipse"
    assert angle_difference_deg(end.cable_angle_deg, truth.angle_deg[k]) < 5.0
