"""Triangulation: noise-free exactness, the midpoint gap, DLT with N views, outliers."""

import cv2
import numpy as np
import pytest

from sensorimotor.camera import (
    CameraModel,
    CameraRig,
    reprojection_errors,
    triangulate_dlt,
    triangulate_midpoint,
)


def pose(rvec, t):
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(np.asarray(rvec, dtype=float))[0]
    T[:3, 3] = t
    return T


def three_camera_rig():
    cam = CameraModel.from_intrinsics(800.0, 800.0, 320.0, 240.0, (640, 480),
                                      dist=[-0.25, 0.08, 0.001, 0.0005, 0.0])
    poses = np.stack([pose([0, 0, 0], [0, 0, 0]), pose([0, -0.2, 0], [0.6, 0, 0.05]),
                      pose([0.15, 0.1, 0], [-0.3, 0.4, -0.1])])
    return CameraRig((cam, cam, cam), poses, ("a", "b", "c"))


def test_noise_free_triangulation_returns_the_point():
    rng = np.random.default_rng(10)
    rig = three_camera_rig()
    pts = rng.uniform([-0.5, -0.4, 2.5], [0.5, 0.4, 4.0], (300, 3))
    uvs = [rig.project(i, pts) for i in range(3)]
    np.testing.assert_allclose(triangulate_dlt(rig, uvs), pts, atol=1e-9)
    np.testing.assert_allclose(triangulate_dlt(rig, [uvs[0], None, uvs[2]]), pts, atol=1e-9)
    a, b = rig.viewline(0, uvs[0]), rig.viewline(1, uvs[1])
    mid = triangulate_midpoint(a.origin, a.direction, b.origin, b.direction)
    np.testing.assert_allclose(mid.point, pts, atol=1e-9)
    assert mid.gap.max() < 1e-9 and mid.in_front.all()
    assert np.nanmax(reprojection_errors(rig, pts, uvs)) < 1e-6


def test_midpoint_of_skew_lines_by_hand():
    # x-axis and a line parallel to y through (0, 0, 2): closest points (0,0,0) and (0,0,2)
    mid = triangulate_midpoint([0, 0, 0], [1, 0, 0], [0, 5, 2], [0, 3, 0])
    np.testing.assert_allclose(mid.point, [[0, 0, 1]])
    np.testing.assert_allclose(mid.gap, [2.0])
    np.testing.assert_allclose(mid.s1, [0.0], atol=1e-12)
    np.testing.assert_allclose(mid.s2, [-5 / 3])


def test_parallel_lines_have_no_midpoint_but_a_gap():
    mid = triangulate_midpoint([0, 0, 0], [0, 0, 1], [3, 4, 0], [0, 0, 2])
    assert np.isnan(mid.point).all()
    np.testing.assert_allclose(mid.gap, [5.0])


def test_points_seen_once_are_nan_and_an_outlier_shows_in_the_reprojection_error():
    rig = three_camera_rig()
    pts = np.array([[0.1, 0.0, 3.0], [0.0, 0.1, 3.5]])
    uvs = [rig.project(i, pts) for i in range(3)]
    uvs[1][1] = np.nan
    uvs[2][1] = np.nan
    out = triangulate_dlt(rig, uvs)
    assert np.isnan(out[1]).all() and np.allclose(out[0], pts[0])
    bad = [u.copy() for u in uvs]
    bad[2][0] += [25.0, 0.0]
    err = reprojection_errors(rig, triangulate_dlt(rig, bad)[:1],
                              [b[:1] for b in bad])
    assert err[:, 0].max() > 5.0


def test_wrong_number_of_cameras_raises():
    rig = three_camera_rig()
    with pytest.raises(ValueError, match="uv_per_camera: expected 3"):
        triangulate_dlt(rig, [np.zeros((1, 2))])
    with pytest.raises(ValueError, match="same number of rows"):
        triangulate_dlt(rig, [np.zeros((1, 2)), np.zeros((2, 2)), None])
