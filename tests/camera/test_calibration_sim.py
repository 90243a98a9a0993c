"""End to end on simulated stereo views: the issue's figures against the exact truth."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from sensorimotor.camera.calibration import BoardSpec, calibrate_stereo
from sensorimotor.sim.chessboard import (
    ChessboardRenderOptions,
    default_stereo_rig,
    render_stereo_views,
)

BOARD = BoardSpec(9, 6, 0.025)  # 25 mm squares: results in metres
BASELINE = 0.09


@functools.cache
def _run(seed: int):
    rig = default_stereo_rig(baseline=BASELINE)
    views = render_stereo_views(rig, BOARD, 12, np.random.default_rng(seed),
                                ChessboardRenderOptions(supersample=2))
    result = calibrate_stereo([v.image for v in views.left], [v.image for v in views.right],
                              BOARD)
    return rig, views, result


@pytest.fixture(params=[0])
def run(request):
    return _run(request.param)


def test_focal_lengths_within_half_a_percent(run):
    rig, _, result = run
    for true, got in zip(rig.cameras, result.rig.cameras, strict=True):
        assert abs(got.fx / true.fx - 1) < 0.005, (got.fx, true.fx)
        assert abs(got.fy / true.fy - 1) < 0.005, (got.fy, true.fy)


def test_principal_point_within_2_px(run):
    rig, _, result = run
    for true, got in zip(rig.cameras, result.rig.cameras, strict=True):
        assert abs(got.cx - true.cx) < 2 and abs(got.cy - true.cy) < 2


def test_baseline_within_half_a_percent_by_every_method(run):
    rig, _, result = run
    assert abs(result.baseline / rig.baseline() - 1) < 0.005
    for e in result.estimates:
        assert abs(e.baseline / BASELINE - 1) < 0.005, (e.method, e.baseline)


def test_rotation_recovered(run):
    rig, _, result = run
    true = np.linalg.inv(rig.cam2world[1])[:3, :3]
    got = np.linalg.inv(result.rig.cam2world[1])[:3, :3]
    angle = np.degrees(np.arccos(np.clip((np.trace(true.T @ got) - 1) / 2, -1, 1)))
    assert angle < 0.3  # a pixel of principal point is 0.1 degree


def test_detected_corners_match_truth(run):
    _, views, result = run
    errors = [np.linalg.norm(det.corners - view.corners, axis=1)
              for det, view in zip(result.left.detections, views.left, strict=True)]
    assert max(np.sqrt(np.mean(e**2)) for e in errors) < 0.25
    assert np.sqrt(np.mean(np.concatenate(errors) ** 2)) < 0.15


def test_stereo_rms_and_adjacent_corners(run):
    _, _, result = run
    assert result.rms_px < 0.2
    assert result.adjacent_error < 0.002
    assert result.nm_vs_kabsch < 1e-6


def test_renumbered_right_views_are_put_back():
    # Hand the right camera its corners numbered from the other end: the stereo step must
    # notice from the poses and renumber, and get the same rig.
    from sensorimotor.camera.calibration import Detection

    _, _, result = _run(0)
    flipped = [Detection(d.corners[::-1].copy() if i % 3 == 0 else d.corners, d.image_size,
                         name=d.name) for i, d in enumerate(result.right.detections)]
    again = calibrate_stereo(result.left.detections, flipped, BOARD)
    assert len(again.renumbered) == len(range(0, len(flipped), 3))
    assert again.baseline == pytest.approx(result.baseline, rel=1e-6)


def test_stereo_bad_inputs():
    _, views, result = _run(0)
    left = [v.image for v in views.left]
    right = [v.image for v in views.right]
    with pytest.raises(ValueError, match="as many images"):
        calibrate_stereo(left, right[:-1], BOARD)
    with pytest.raises(ValueError, match="method"):
        calibrate_stereo(left, right, BOARD, method="best")
    blank = [np.zeros_like(right[0])] * len(right)
    with pytest.raises(ValueError, match="found in 0 of"):
        calibrate_stereo(result.left.detections, blank, BOARD)
