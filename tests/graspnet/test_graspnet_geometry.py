"""Grasp rectangles, the rectangle metric, targets and decoding."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sensorimotor.graspnet.config import WIDTH_SCALE_PX
from sensorimotor.graspnet.rectangles import (
    GraspRectangle,
    angle_difference,
    corners_to_rectangle,
    rectangle_iou,
    rectangle_matches,
)
from sensorimotor.graspnet.targets import DecodeOptions, decode_grasps, draw_targets


def test_corners_follow_the_cornell_order():
    rect = GraspRectangle([50.0, 40.0], 0.0, 20.0, 10.0)
    corners = rect.corners()
    np.testing.assert_allclose(corners, [[40, 35], [60, 35], [60, 45], [40, 45]])
    back = corners_to_rectangle(corners)
    np.testing.assert_allclose(back.center_uv, [50, 40])
    assert back.width_px == pytest.approx(20) and back.jaw_px == pytest.approx(10)
    assert back.angle == pytest.approx(0)


def test_corners_round_trip_seeded():
    rng = np.random.default_rng(1)
    for _ in range(50):
        rect = GraspRectangle(rng.uniform(0, 300, 2), rng.uniform(-4, 4),
                              rng.uniform(2, 100), rng.uniform(2, 50))
        back = corners_to_rectangle(rect.corners())
        np.testing.assert_allclose(back.center_uv, rect.center_uv, atol=1e-9)
        assert angle_difference(back.angle, rect.angle) < 1e-9
        assert back.width_px == pytest.approx(rect.width_px)
        assert back.jaw_px == pytest.approx(rect.jaw_px)


def test_angle_wraps_at_half_turn():
    a = GraspRectangle([0, 0], np.pi / 2 + 0.1, 10, 5)
    assert a.angle == pytest.approx(-np.pi / 2 + 0.1)
    assert angle_difference(np.radians(89), np.radians(-89)) == pytest.approx(np.radians(2))


def test_bad_rectangles_are_refused():
    with pytest.raises(ValueError, match="width_px"):
        GraspRectangle([0, 0], 0.0, 0.0, 5.0)
    with pytest.raises(ValueError, match="center_uv"):
        GraspRectangle([np.nan, 0], 0.0, 5.0, 5.0)
    with pytest.raises(ValueError, match="NaN"):
        corners_to_rectangle(np.full((4, 2), np.nan))
    with pytest.raises(ValueError, match="shape"):
        corners_to_rectangle(np.zeros((3, 2)))


def test_metric_on_hand_made_pairs():
    gt = GraspRectangle([100.0, 100.0], 0.3, 60.0, 30.0)
    assert rectangle_iou(gt, gt) == pytest.approx(1.0)
    assert rectangle_matches(gt, [gt], iou_threshold=0.5)
    rot29 = GraspRectangle(gt.center_uv, gt.angle + np.radians(29), 60.0, 30.0)
    rot31 = GraspRectangle(gt.center_uv, gt.angle + np.radians(31), 60.0, 30.0)
    assert rectangle_iou(rot29, gt) > 0.25 and rectangle_iou(rot31, gt) > 0.25
    assert rectangle_matches(rot29, [gt])
    assert not rectangle_matches(rot31, [gt])  # the angle test fails, not the IoU
    # half a jaw to the side: IoU = 1/3 (a third of the union overlaps)
    shifted = GraspRectangle(gt.center_uv + 15 * np.array([-np.sin(0.3), np.cos(0.3)]),
                             gt.angle, 60.0, 30.0)
    assert rectangle_iou(shifted, gt) == pytest.approx(1 / 3)
    assert rectangle_matches(shifted, [gt], iou_threshold=0.30)
    assert not rectangle_matches(shifted, [gt], iou_threshold=0.35)
    far = GraspRectangle([300.0, 300.0], 0.3, 60.0, 30.0)
    assert rectangle_iou(far, gt) == 0.0 and not rectangle_matches(far, [gt])
    assert rectangle_matches(gt, [far, gt])  # any of the ground truths


def _raster_iou(a: GraspRectangle, b: GraspRectangle, step: float = 0.25) -> float:
    lo = np.minimum(a.corners().min(0), b.corners().min(0)) - 1
    hi = np.maximum(a.corners().max(0), b.corners().max(0)) + 1
    u, v = np.meshgrid(np.arange(lo[0], hi[0], step), np.arange(lo[1], hi[1], step))
    pts = np.stack([u.ravel(), v.ravel()], 1)

    def inside(r: GraspRectangle) -> np.ndarray:
        d = pts - r.center_uv
        along = d @ np.array([np.cos(r.angle), np.sin(r.angle)])
        across = d @ np.array([-np.sin(r.angle), np.cos(r.angle)])
        return (np.abs(along) <= r.width_px / 2) & (np.abs(across) <= r.jaw_px / 2)

    ia, ib = inside(a), inside(b)
    return float((ia & ib).sum() / max((ia | ib).sum(), 1))


def test_iou_agrees_with_rasterized_iou():
    rng = np.random.default_rng(4)
    for _ in range(20):
        a = GraspRectangle(rng.uniform(40, 60, 2), rng.uniform(-1.6, 1.6),
                           rng.uniform(10, 40), rng.uniform(5, 20))
        b = GraspRectangle(a.center_uv + rng.normal(0, 6, 2), a.angle + rng.normal(0, 0.5),
                           rng.uniform(10, 40), rng.uniform(5, 20))
        assert rectangle_iou(a, b) == pytest.approx(_raster_iou(a, b), abs=0.02)


def test_targets_mark_the_central_third():
    rect = GraspRectangle([50.0, 50.0], 0.0, 60.0, 20.0)
    maps = draw_targets([rect], (100, 100))
    assert maps.shape == (4, 100, 100) and maps.dtype == np.float32
    assert maps[0, 50, 50] == 1 and maps[0, 50, 75] == 0  # 25 px out: beyond 60/6
    assert maps[0, 50, 41] == 1 and maps[0, 50, 59] == 1
    assert maps[3, 50, 50] == pytest.approx(60.0 / WIDTH_SCALE_PX)
    assert maps[1, 50, 50] == pytest.approx(1.0) and maps[2, 50, 50] == pytest.approx(0.0)
    assert np.all(maps[:, 0, 0] == 0)


@settings(max_examples=25, deadline=None)
@given(u=st.floats(40, 160), v=st.floats(40, 160), angle=st.floats(-np.pi, np.pi),
       width=st.floats(15, 120), jaw=st.floats(8, 40))
def test_encode_then_decode_returns_the_rectangle(u, v, angle, width, jaw):
    rect = GraspRectangle([u, v], angle, width, jaw)
    found = decode_grasps(draw_targets([rect], (200, 200)), 1)
    assert len(found) == 1
    g = found[0]
    assert np.hypot(*(g.center_uv - rect.center_uv)) < 1.5
    assert np.degrees(angle_difference(g.angle, rect.angle)) < 1.0
    assert g.width_px == pytest.approx(width, rel=0.02)


def test_decode_finds_separate_grasps_best_first_and_nothing_on_empty_maps():
    a = GraspRectangle([50.0, 50.0], 0.5, 40.0, 20.0)
    b = GraspRectangle([150.0, 120.0], -1.0, 60.0, 20.0)
    maps = draw_targets([a, b], (200, 200))
    maps[0] *= np.where(np.arange(200)[None, :] < 100, 1.0, 0.8)  # b scores lower
    found = decode_grasps(maps, 5)
    assert len(found) == 2
    assert np.hypot(*(found[0].center_uv - a.center_uv)) < 1.5
    assert np.hypot(*(found[1].center_uv - b.center_uv)) < 1.5
    assert found[0].quality > found[1].quality
    assert decode_grasps(np.zeros((4, 50, 50), np.float32), 3) == []
    with pytest.raises(ValueError, match="maps"):
        decode_grasps(np.zeros((3, 50, 50)), 1)
    with pytest.raises(ValueError, match="NaN"):
        decode_grasps(np.full((4, 50, 50), np.nan), 1)


def test_decode_smooths_cos_sin_not_the_angle():
    # two halves at +89° and -89°: the same grasp direction. Averaging angles gives 0°.
    maps = np.zeros((4, 60, 60), np.float32)
    maps[0, 20:40, 20:40] = 1.0
    for cols, deg in ((slice(20, 30), 89.0), (slice(30, 40), -89.0)):
        maps[1, 20:40, cols] = np.cos(2 * np.radians(deg))
        maps[2, 20:40, cols] = np.sin(2 * np.radians(deg))
    maps[3] = 0.2
    g = decode_grasps(maps, 1, DecodeOptions(angle_sigma_px=3.0))[0]
    assert abs(np.degrees(g.angle)) > 85


def test_grasp_pose_from_a_rectangle_and_depth():
    from sensorimotor.camera import CameraModel
    from sensorimotor.graspnet.rectangles import grasp_pose_from_rectangle

    cam = CameraModel.from_intrinsics(500.0, 500.0, 320.0, 240.0, image_size=(640, 480))
    depth = np.full((480, 640), 0.8)
    rect = GraspRectangle([420.0, 240.0], np.pi / 2, 50.0, 20.0)  # opening along +v
    pose = grasp_pose_from_rectangle(rect, depth, cam)
    np.testing.assert_allclose(pose.position, [0.16, 0.0, 0.8], atol=1e-9)  # 100 px * 0.8/500
    assert pose.width == pytest.approx(50 * 0.8 / 500)
    # opening axis along ±y (a parallel jaw is symmetric)
    np.testing.assert_allclose(np.abs(pose.rotation[:, 0]), [0, 1, 0], atol=1e-9)
    np.testing.assert_allclose(pose.rotation[:, 2], [0, 0, 1], atol=1e-9)  # approach
    assert np.linalg.det(pose.rotation) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="no valid depth"):
        grasp_pose_from_rectangle(rect, np.full((480, 640), np.nan), cam)


def test_quality_weighted_width_is_exact_where_a_plain_blur_shrinks_it():
    # a short, narrow grasp region (15 px opening: a 5 px central third): a plain width
    # blur mixes in the zeros around it; the quality-weighted mean does not
    rect = GraspRectangle([50.0, 50.0], 0.3, 15.0, 8.0)
    maps = draw_targets([rect], (100, 100))
    weighted = decode_grasps(maps, 1, DecodeOptions(width_sigma_px=6.0))[0]
    plain = decode_grasps(maps, 1, DecodeOptions(width_sigma_px=6.0, weighted_width=False))[0]
    assert weighted.width_px == pytest.approx(15.0, rel=1e-3)
    assert plain.width_px < 0.7 * 15.0
    # noisy widths where the quality is low do not pull the opening
    noisy = maps.copy()
    noisy[3][noisy[0] == 0] = 5.0
    assert decode_grasps(noisy, 1)[0].width_px == pytest.approx(15.0, rel=0.05)
