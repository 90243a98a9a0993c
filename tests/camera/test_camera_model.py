"""CameraModel: agreement with OpenCV, invariants over a seeded sample, bad input."""

import cv2
import numpy as np
import pytest

from sensorimotor.camera import CameraModel, distort_normalized, undistort_normalized

DISTS = {
    "none": np.zeros(0),
    "four": np.array([-0.2, 0.05, 0.001, -0.001]),
    "five": np.array([-0.3, 0.1, 0.001, -0.002, 0.02]),
    "eight": np.array([0.1, -0.2, 0.0005, 0.001, 0.05, 0.4, -0.1, 0.06]),
}


def make_camera(dist):
    return CameraModel.from_intrinsics(520.0, 515.0, 318.3, 242.7, (640, 480), dist=dist)


def random_points(rng, n=500):
    return rng.uniform([-1.0, -0.8, 1.5], [1.0, 0.8, 5.0], (n, 3))


@pytest.mark.parametrize("name", DISTS)
def test_project_matches_opencv(name):
    rng = np.random.default_rng(1)
    cam = make_camera(DISTS[name])
    pts = random_points(rng)
    ref, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), cam.K, cam.dist)
    np.testing.assert_allclose(cam.project(pts), ref[:, 0], atol=1e-9)


@pytest.mark.parametrize("name", DISTS)
def test_undistort_inverts_distort(name):
    rng = np.random.default_rng(2)
    xy = rng.uniform(-0.6, 0.6, (2000, 2))
    d = DISTS[name]
    np.testing.assert_allclose(undistort_normalized(distort_normalized(xy, d), d), xy,
                               atol=1e-12)


@pytest.mark.parametrize("name", DISTS)
def test_viewline_passes_through_projected_point(name):
    rng = np.random.default_rng(3)
    cam = make_camera(DISTS[name])
    pts = random_points(rng)
    cam2world = np.eye(4)
    cam2world[:3, :3] = cv2.Rodrigues(np.array([0.1, -0.3, 0.2]))[0]
    cam2world[:3, 3] = [0.5, -1.0, 2.0]
    world = pts @ cam2world[:3, :3].T + cam2world[:3, 3]
    line = cam.viewline(cam.project(pts), cam2world)
    np.testing.assert_allclose(np.linalg.norm(line.direction, axis=1), 1.0, atol=1e-12)
    rel = world - line.origin
    along = np.einsum("ij,ij->i", rel, line.direction)
    np.testing.assert_allclose(line.origin + along[:, None] * line.direction, world,
                               atol=1e-9)


def test_backproject_inverts_project():
    rng = np.random.default_rng(4)
    cam = make_camera(DISTS["five"])
    pts = random_points(rng)
    np.testing.assert_allclose(cam.backproject(cam.project(pts), pts[:, 2]), pts, atol=1e-9)


def test_principal_point_is_on_the_axis_and_pixel_centres_are_integers():
    cam = CameraModel.from_intrinsics(100.0, 100.0, 2.0, 1.0, (5, 3))
    np.testing.assert_allclose(cam.project([[0.0, 0.0, 1.0]]), [[2.0, 1.0]])
    # one focal length to the right at unit depth is 100 px to the right
    np.testing.assert_allclose(cam.project([[1.0, 0.0, 1.0]]), [[102.0, 1.0]])
    assert cam.in_image([[-0.5, -0.5], [4.5, 2.5]]).all()
    assert not cam.in_image([[-0.6, 0.0]]).any()


def test_points_behind_the_camera_project_to_nan():
    uv = make_camera(DISTS["none"]).project([[0.0, 0.0, -1.0], [0.1, 0.0, 0.0]])
    assert np.isnan(uv).all()


def test_undistort_points_matches_opencv_where_it_converges():
    cam = make_camera(np.array([-0.1, 0.01, 0.0, 0.0, 0.0]))
    uv = np.array([[100.0, 80.0], [320.0, 240.0], [600.0, 400.0]])
    ref = cv2.undistortPoints(uv[:, None], cam.K, cam.dist, None, None, cam.K,
                                  (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-14))
    np.testing.assert_allclose(cam.undistort_points(uv), ref[:, 0], atol=1e-6)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"K": np.eye(2)}, "K: expected shape"),
    ({"K": np.diag([-1.0, 1.0, 1.0])}, "focal lengths must be positive"),
    ({"K": np.full((3, 3), np.nan)}, "finite"),
    ({"dist": np.zeros(3)}, "dist: expected 0, 4, 5 or 8"),
    ({"dist": np.array([np.inf, 0, 0, 0, 0])}, "dist: all coefficients must be finite"),
    ({"image_size": (0, 480)}, "image_size"),
])
def test_bad_parameters_name_the_argument(kwargs, message):
    args = {"K": np.diag([500.0, 500.0, 1.0]), "image_size": (640, 480), "dist": np.zeros(5)}
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        CameraModel(**args)


def test_wrong_point_shapes_raise():
    cam = make_camera(DISTS["none"])
    with pytest.raises(ValueError, match="points_cam"):
        cam.project(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="uv"):
        cam.viewline(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="depth"):
        cam.backproject(np.zeros((4, 2)), np.ones(3))
