"""The chessboard renderer: exact truth, anti-aliasing, poses in view, seeded noise."""

from __future__ import annotations

import numpy as np
import pytest

from sensorimotor.camera import CameraModel
from sensorimotor.camera.calibration import BoardSpec
from sensorimotor.sim.chessboard import (
    ChessboardRenderOptions,
    board_outline,
    default_stereo_rig,
    pixel_rays,
    random_board_poses,
    render_chessboard,
    render_stereo_views,
)

BOARD = BoardSpec(9, 6, 1.0)
CAM = CameraModel.from_intrinsics(300.0, 300.0, 79.5, 59.5, (160, 120))
CLEAN = ChessboardRenderOptions(supersample=1, blur_sigma_px=0, noise_sigma=0)


def _frontal(z: float = 30.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = [-4.0, -2.5, z]  # board centre on the optical axis
    return T


def test_frontal_board_hand_worked():
    # Board centre (4, 2.5) on the axis at z = 30, f = 300: one square is 10 px, corner 0
    # at the principal point minus (40, 25) px.
    view = render_chessboard(CAM, BOARD, _frontal(), np.random.default_rng(0), CLEAN)
    np.testing.assert_allclose(view.corners[0], [39.5, 34.5], atol=1e-9)
    np.testing.assert_allclose(view.corners[1] - view.corners[0], [10.0, 0.0], atol=1e-9)
    assert view.visible.all()
    img = view.image.astype(int)
    # Squares (0, 0) and (-1, -1) (diagonal neighbours at corner 0) are black, (-1, 0) white;
    # img is indexed [v, u].
    assert img[40, 45] == CLEAN.black and img[30, 35] == CLEAN.black
    assert img[40, 35] == CLEAN.white
    assert img[2, 2] == CLEAN.background  # outside the board and its border


def test_supersampling_gives_partial_coverage_at_edges():
    T = _frontal()
    T[0, 3] += 0.05  # shift half a pixel: edges now cut pixels in two
    opts = ChessboardRenderOptions(supersample=4, blur_sigma_px=0, noise_sigma=0)
    img = render_chessboard(CAM, BOARD, T, np.random.default_rng(0), opts).image
    mid = (CLEAN.white + CLEAN.black) / 2
    assert np.any(np.abs(img.astype(float) - mid) < 10)
    hard = render_chessboard(CAM, BOARD, T, np.random.default_rng(0), CLEAN).image
    assert not np.any(np.abs(hard.astype(float) - mid) < 10)


def test_truth_is_projection_with_distortion():
    cam = CameraModel.from_intrinsics(400.0, 396.0, 160.0, 120.0, (320, 240),
                                      dist=[-0.3, 0.12, 0.001, -0.0005, -0.02])
    rng = np.random.default_rng(1)
    for T in random_board_poses(cam, BOARD, 5, rng):
        view = render_chessboard(cam, BOARD, T, rng, ChessboardRenderOptions(supersample=1))
        pts = BOARD.object_points() @ T[:3, :3].T + T[:3, 3]
        np.testing.assert_allclose(view.corners, cam.project(pts), atol=1e-12)
        assert view.visible.all()
        # Each truth corner is where the rendered rays cross: undistorting it and
        # intersecting with the board plane gives the board point back.
        line = cam.viewline(view.corners, np.linalg.inv(T))
        s = -line.origin[:, 2] / line.direction[:, 2]
        back = line.origin + s[:, None] * line.direction
        np.testing.assert_allclose(back, BOARD.object_points(), atol=1e-8)


def test_random_poses_keep_the_board_in_view_and_are_seeded():
    a = random_board_poses(CAM, BOARD, 6, np.random.default_rng(5))
    b = random_board_poses(CAM, BOARD, 6, np.random.default_rng(5))
    np.testing.assert_array_equal(a, b)
    for T in a:
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
        pts = board_outline(BOARD, 0.6) @ T[:3, :3].T + T[:3, 3]
        assert CAM.in_image(CAM.project(pts)).all()
        tilt = np.degrees(np.arccos(T[2, 2]))
        assert 15 - 1e-9 <= tilt <= 50 + 1e-9


def test_noise_is_seeded():
    opts = ChessboardRenderOptions(supersample=1)
    a = render_chessboard(CAM, BOARD, _frontal(), np.random.default_rng(9), opts).image
    b = render_chessboard(CAM, BOARD, _frontal(), np.random.default_rng(9), opts).image
    c = render_chessboard(CAM, BOARD, _frontal(), np.random.default_rng(10), opts).image
    np.testing.assert_array_equal(a, b)
    assert np.any(a != c)


def test_stereo_views_share_the_board_pose():
    rig = default_stereo_rig(baseline=3.0)
    views = render_stereo_views(rig, BOARD, 2, np.random.default_rng(2),
                                ChessboardRenderOptions(supersample=1))
    world2right = np.linalg.inv(rig.cam2world[1])
    for left, right in zip(views.left, views.right, strict=True):
        np.testing.assert_allclose(right.board2cam, world2right @ left.board2cam, atol=1e-12)
        assert left.visible.all() and right.visible.all()


def test_precomputed_rays_must_match():
    rays = pixel_rays(CAM, 2)
    with pytest.raises(ValueError, match="rays"):
        render_chessboard(CAM, BOARD, _frontal(), np.random.default_rng(0),
                          ChessboardRenderOptions(supersample=3), rays=rays)


@pytest.mark.parametrize("kwargs", [{"supersample": 0}, {"supersample": 1.5},
                                    {"blur_sigma_px": -1}, {"white": 300}])
def test_bad_options(kwargs):
    with pytest.raises(ValueError):
        ChessboardRenderOptions(**kwargs)


def test_bad_pose_and_impossible_fill():
    with pytest.raises(ValueError, match="board2cam"):
        render_chessboard(CAM, BOARD, np.eye(3), np.random.default_rng(0))
    with pytest.raises(ValueError, match="fill"):
        random_board_poses(CAM, BOARD, 2, np.random.default_rng(0), fill=(1.4, 1.5),
                           max_tries=50)
