"""The issue's figures on the real stereo set in ../shared/data/stereo-chessboard."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

from sensorimotor.camera.calibration import BoardSpec, StereoCalibration, calibrate_stereo

BOARD = BoardSpec(9, 6, 1.0)  # the square size is unknown: work in squares


@functools.cache
def _calibrate(root: str) -> StereoCalibration:
    left = sorted(Path(root).glob("left*.jpg"))
    right = sorted(Path(root).glob("right*.jpg"))
    assert len(left) == len(right) == 13
    return calibrate_stereo(left, right, BOARD)


@pytest.fixture
def real(shared_data) -> StereoCalibration:
    return _calibrate(str(shared_data("stereo-chessboard")))


def test_all_26_views_detected(real):
    assert real.left.detections.n_found == 13, real.left.detections.summary()
    assert real.right.detections.n_found == 13, real.right.detections.summary()
    assert len(real.pairs) == 13


def test_mono_rms_at_most_0_30_px(real):
    assert real.left.rms_px <= 0.30
    assert real.right.rms_px <= 0.30
    assert np.all(real.left.per_view_rms_px < 0.5) and np.all(real.right.per_view_rms_px < 0.5)


def test_stereo_rms_at_most_0_45_px(real):
    assert real.rms_px <= 0.45


def test_adjacent_triangulated_corners_within_half_a_percent_of_a_square(real):
    assert real.adjacent_error < 0.005, real.adjacent_distance


def test_nelder_mead_agrees_with_closed_form_to_1e_3_squares(real):
    assert real.nm_vs_kabsch < 1e-3
    nm, kabsch = real.estimate("nelder-mead"), real.estimate("kabsch")
    assert np.linalg.norm(nm.left2right[:3, 3] - kabsch.left2right[:3, 3]) < 1e-3
    assert nm.evaluations > 100  # searched from the identity, not started at the answer


def test_three_methods_agree_on_the_rig(real):
    # OpenCV's reference: baseline about 3.34 squares.
    for e in real.estimates:
        assert 3.2 < e.baseline < 3.45, (e.method, e.baseline)
        assert e.rms_3d < 0.05 and e.rms_px < 0.45
    base = [e.baseline for e in real.estimates]
    assert max(base) - min(base) < 0.02


def test_rig_round_trips_through_yaml(real, tmp_path):
    from sensorimotor.camera import CameraRig

    path = tmp_path / "rig.yaml"
    real.rig.save(path)
    back = CameraRig.load(path)
    np.testing.assert_allclose(back.cam2world, real.rig.cam2world, atol=1e-12)
    assert back.baseline() == pytest.approx(real.baseline)
