"""Chessboard detection, one-camera calibration and the three extrinsics methods."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sensorimotor.camera import CameraModel
from sensorimotor.camera.calibration import (
    BoardSpec,
    CalibrationOptions,
    Detection,
    DetectionReport,
    calibrate_mono,
    detect_all,
    detect_chessboard,
    extrinsics_kabsch,
    extrinsics_nelder_mead,
    rms_point_distance,
)
from sensorimotor.sim.chessboard import (
    ChessboardRenderOptions,
    pixel_rays,
    random_board_poses,
    render_chessboard,
)

BOARD = BoardSpec(9, 6, 1.0)
CAMERA = CameraModel.from_intrinsics(500.0, 498.0, 161.0, 119.0, (320, 240),
                                     dist=[-0.15, 0.05, 0.0, 0.0, 0.0])
OPTIONS = ChessboardRenderOptions(supersample=2)


@pytest.fixture(scope="module")
def views():
    rng = np.random.default_rng(7)
    # A 320x240 camera with a long lens keeps the tests fast.
    poses = random_board_poses(CAMERA, BOARD, 8, rng)
    rays = pixel_rays(CAMERA, OPTIONS.supersample)
    return [render_chessboard(CAMERA, BOARD, T, rng, OPTIONS, rays=rays) for T in poses]


def _random_rigid(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = rng.normal(scale=3.0, size=3)
    return T


# -- the board ---------------------------------------------------------------------------
def test_board_object_points_hand_worked():
    pts = BoardSpec(3, 2, 0.5).object_points()
    assert pts.shape == (6, 3)
    np.testing.assert_array_equal(pts[:, 2], 0)
    np.testing.assert_allclose(pts[[0, 1, 2, 3, 5]],
                               [[0, 0, 0], [0.5, 0, 0], [1.0, 0, 0], [0, 0.5, 0], [1.0, 0.5, 0]])


def test_board_flip_maps_corner_k_to_last_minus_k():
    b = BoardSpec(4, 3, 2.0)
    pts = b.object_points()
    F = b.flip_transform()
    np.testing.assert_allclose(pts @ F[:3, :3].T + F[:3, 3], pts[::-1], atol=1e-12)


@pytest.mark.parametrize("text", ["9x6", "9X6", " 9 x 6 ", "9×6"])
def test_board_parse(text):
    assert BoardSpec.parse(text, 0.02) == BoardSpec(9, 6, 0.02)


@pytest.mark.parametrize("text", ["9", "9x", "x6", "9x6x2", "ax6", "-9x6", "1x6", ""])
def test_board_parse_rejects(text):
    with pytest.raises(ValueError, match=r"board|cols|rows"):
        BoardSpec.parse(text)


@pytest.mark.parametrize("kwargs, name", [({"cols": 1, "rows": 6}, "cols"),
                                          ({"cols": 9, "rows": 2.5}, "rows"),
                                          ({"cols": 9, "rows": 6, "square": 0}, "square"),
                                          ({"cols": 9, "rows": 6, "square": np.nan}, "square")])
def test_board_rejects_bad_fields(kwargs, name):
    with pytest.raises(ValueError, match=name):
        BoardSpec(**kwargs)


# -- detection ---------------------------------------------------------------------------
def test_detect_finds_simulated_corners_to_a_fifth_of_a_pixel(views):
    errors = []
    for v in views:
        d = detect_chessboard(v.image, BOARD)
        assert d, d.reason
        errors.append(np.linalg.norm(d.corners - v.corners, axis=1))
    errors = np.concatenate(errors)
    # Squares of 15-30 px, blur and noise: a fifth of a pixel RMS, half a pixel at worst.
    assert np.sqrt(np.mean(errors**2)) < 0.2 and errors.max() < 0.5, errors.max()


def test_detect_color_and_float_images(views):
    img = views[0].image
    color = np.repeat(img[:, :, None], 3, axis=2)
    assert detect_chessboard(color, BOARD)
    assert detect_chessboard(img.astype(np.float32) / 255.0, BOARD)


def test_detect_blank_image_is_not_found_with_reason():
    d = detect_chessboard(np.full((240, 320), 128, np.uint8), BOARD, name="blank.png")
    assert not d and d.corners is None
    assert "no 9x6 chessboard" in d.reason and d.name == "blank.png"


@pytest.mark.parametrize("board", [BoardSpec(8, 6), BoardSpec(9, 5), BoardSpec(5, 4)])
def test_detect_wrong_board_size_is_not_found(views, board):
    found = [detect_chessboard(v.image, board) for v in views[:2]]
    assert not any(found), [d.name for d in found if d]
    assert all(d.reason for d in found)


def test_detect_rejects_bad_arguments():
    with pytest.raises(ValueError, match="board"):
        detect_chessboard(np.zeros((50, 50), np.uint8), (9, 6))
    with pytest.raises(ValueError, match="image"):
        detect_chessboard(np.zeros((4, 4), np.uint8), BOARD)
    with pytest.raises(ValueError, match="image"):
        detect_chessboard(np.zeros((10, 10, 2), np.uint8), BOARD)
    with pytest.raises(ValueError, match="NaN"):
        detect_chessboard(np.full((20, 20), np.nan), BOARD)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(h=st.integers(8, 60), w=st.integers(8, 60), seed=st.integers(0, 2**32 - 1),
       dtype=st.sampled_from([np.uint8, np.uint16, np.float32]))
def test_detect_fuzzed_images_never_crash(h, w, seed, dtype):
    rng = np.random.default_rng(seed)
    img = (rng.random((h, w)) * 255).astype(dtype)
    d = detect_chessboard(img, BOARD)
    assert isinstance(d, Detection) and not d and d.reason


def test_detect_all_report(views, tmp_path):
    import cv2

    path = tmp_path / "view.png"
    cv2.imwrite(str(path), views[0].image)
    report = detect_all([path, np.zeros((240, 320), np.uint8)], BOARD)
    assert len(report) == 2 and report.n_found == 1
    assert report[0].name == "view.png" and report[1].name == "image 1"
    assert list(report.found) == [True, False]
    assert "board found in 1 of 2 images" in report.summary()
    assert "NOT FOUND" in report.summary()


def test_detect_all_missing_file_names_it(tmp_path):
    from sensorimotor.errors import InputError

    with pytest.raises(InputError, match=r"nothere\.png"):
        detect_all([tmp_path / "nothere.png"], BOARD)


# -- one camera --------------------------------------------------------------------------
def test_calibrate_mono_recovers_the_camera(views):
    # The true lens has no k3; with a narrow field of view k3 would only soak up noise.
    result = calibrate_mono([v.image for v in views], BOARD, CalibrationOptions(n_dist=4))
    cam = result.camera
    assert result.rms_px < 0.15
    assert abs(cam.fx / CAMERA.fx - 1) < 0.01 and abs(cam.fy / CAMERA.fy - 1) < 0.01
    assert abs(cam.cx - CAMERA.cx) < 3 and abs(cam.cy - CAMERA.cy) < 3
    assert result.per_view_rms_px.shape == (len(views),)
    assert np.sqrt(np.mean(result.per_view_rms_px**2)) == pytest.approx(result.rms_px, rel=1e-3)
    for T, v in zip(result.board2cam, views, strict=True):
        gap = np.linalg.norm(T[:3, 3] - v.board2cam[:3, 3])
        assert gap < 0.01 * np.linalg.norm(v.board2cam[:3, 3]), gap


def test_calibrate_mono_skips_images_without_board(views):
    images = [v.image for v in views[:4]] + [np.zeros((240, 320), np.uint8)]
    result = calibrate_mono(images, BOARD)
    assert list(result.used) == [0, 1, 2, 3]
    assert result.detections.n_found == 4


def test_calibrate_mono_too_few_views(views):
    images = [views[0].image, np.zeros((240, 320), np.uint8)]
    with pytest.raises(ValueError, match=r"found in 1 of 2 images.*at least 3"):
        calibrate_mono(images, BOARD)


def test_calibrate_mono_images_of_different_sizes(views):
    import cv2

    big = cv2.resize(views[1].image, (640, 480))
    with pytest.raises(ValueError, match="different sizes"):
        calibrate_mono([views[0].image, big, views[2].image], BOARD)


def test_calibrate_mono_degenerate_views(views):
    with pytest.raises(ValueError, match="degenerate"):
        calibrate_mono([views[0].image] * 4, BOARD)


def test_calibrate_mono_accepts_detections(views):
    dets = DetectionReport(tuple(Detection(v.corners, (320, 240), name=str(i))
                                 for i, v in enumerate(views)))
    result = calibrate_mono(dets, BOARD)
    # Exact corners: the fit is exact up to the optimiser's tolerance.
    assert result.rms_px < 1e-4
    np.testing.assert_allclose(result.camera.K, CAMERA.K, rtol=1e-5, atol=1e-3)


# -- extrinsics --------------------------------------------------------------------------
def test_kabsch_recovers_a_known_transform():
    rng = np.random.default_rng(3)
    for _ in range(20):
        T = _random_rigid(rng)
        a = rng.normal(size=(30, 3))
        b = a @ T[:3, :3].T + T[:3, 3]
        np.testing.assert_allclose(extrinsics_kabsch(a, b), T, atol=1e-10)
        assert rms_point_distance(T, a, b) < 1e-12


def test_kabsch_hand_worked_rotation_about_z():
    a = np.array([[1.0, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0]])
    b = np.array([[0.0, 1, 0], [-1, 0, 0], [0, 0, 1], [-1, 1, 0]]) + np.array([1.0, 2, 3])
    T = extrinsics_kabsch(a, b)
    np.testing.assert_allclose(T[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], [1, 2, 3], atol=1e-12)


def test_kabsch_rejects_bad_points():
    with pytest.raises(ValueError, match="points_a"):
        extrinsics_kabsch(np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="points_a"):
        extrinsics_kabsch(np.zeros((5, 3)), np.zeros((4, 3)))
    line = np.outer(np.arange(5.0), [1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="collinear"):
        extrinsics_kabsch(line, line + 1)


def test_nelder_mead_matches_closed_form_on_noisy_points():
    rng = np.random.default_rng(11)
    for _ in range(3):
        T = _random_rigid(rng)
        T[:3, :3] = extrinsics_kabsch(np.eye(3), np.eye(3))[:3, :3] @ T[:3, :3]
        a = rng.normal(scale=5.0, size=(60, 3))
        b = a @ T[:3, :3].T + T[:3, 3] + rng.normal(scale=0.01, size=(60, 3))
        T_nm, evaluations = extrinsics_nelder_mead(a, b)
        T_k = extrinsics_kabsch(a, b)
        gap = np.linalg.norm((a @ T_nm[:3, :3].T + T_nm[:3, 3])
                             - (a @ T_k[:3, :3].T + T_k[:3, 3]), axis=1).max()
        assert gap < 1e-6, gap
        assert evaluations > 100  # it searched: it did not start at the answer
        assert rms_point_distance(T_nm, a, b) <= rms_point_distance(T_k, a, b) + 1e-9


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(0, 5),
       scale=st.sampled_from([0.0, 1e-3, 1.0, 300.0, 1e6]))
def test_calibrate_mono_fuzzed_corners_end_in_a_clear_error_or_a_camera(seed, n, scale):
    rng = np.random.default_rng(seed)
    dets = [Detection(rng.normal(160.0, 1.0, (54, 2)) + scale * rng.normal(size=(54, 2)),
                      (320, 240), name=f"v{i}") for i in range(n)]
    try:
        result = calibrate_mono(dets, BOARD)
    except ValueError as exc:
        assert str(exc).startswith("views:")
    else:
        assert np.all(np.isfinite(result.camera.K)) and np.isfinite(result.rms_px)
