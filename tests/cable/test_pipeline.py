"""The entry point end to end: angles, world pose, bad input, fuzzing, simulated scenes."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sensorimotor.cable import (
    CableGrasps,
    CableOptions,
    GraspOptions,
    NoCable,
    angle_difference_deg,
    estimate_grasps,
    undirected_angle_deg,
)
from sensorimotor.camera import CameraModel
from sensorimotor.sim.cables import (
    CableSceneOptions,
    render_cable,
    simulate_cable_scene,
    true_grasps,
)

T = np.linspace(0.0, 1.0, 300)


def _bar(angle_deg: float, length: float = 320.0, centre=(320.0, 240.0)) -> np.ndarray:
    d = np.array([math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))])
    return np.asarray(centre) + (T[:, None] - 0.5) * length * d


@pytest.mark.parametrize("angle", [0.0, 30.0, -45.0, 89.0, 120.0])
def test_angles_follow_the_image_frame_convention(angle):
    image, _ = render_cable(_bar(angle), 8)
    result = estimate_grasps(image)
    assert result
    expected = undirected_angle_deg(np.array([math.cos(math.radians(angle)),
                                              math.sin(math.radians(angle))]))
    for end in result.ends:
        assert -90.0 < end.cable_angle_deg <= 90.0
        assert -90.0 < end.closing_angle_deg <= 90.0
        assert angle_difference_deg(end.cable_angle_deg, expected) < 1.0
        assert abs(float(angle_difference_deg(end.closing_angle_deg, end.cable_angle_deg))
                   - 90.0) < 1e-9
        assert end.tangent_method == "line"  # a straight bar
        # the direction points towards its own end
        assert np.dot(end.direction, end.end_uv - end.grasp_uv) > 0


def test_undirected_angle_range():
    assert undirected_angle_deg(np.array([0.0, -1.0])) == 90.0
    assert undirected_angle_deg(np.array([-1.0, 0.0])) == 0.0
    assert abs(undirected_angle_deg(np.array([-1.0, -1.0])) - 45.0) < 1e-12


def test_grasp_point_lies_the_configured_distance_behind_the_end():
    image, _ = render_cable(_bar(0.0), 8)
    for dist in (20.0, 60.0):
        result = estimate_grasps(image, CableOptions(grasp=GraspOptions(grasp_distance_px=dist)))
        for end in result.ends:
            assert abs(np.hypot(*(end.grasp_uv - end.end_uv)) - dist) < 1.5


def test_arc_gives_the_ellipse_tangent():
    centre = np.array([320.0, 330.0])
    th = np.radians(200 + 140 * T)
    arc = centre + 150.0 * np.stack([np.cos(th), np.sin(th)], axis=1)
    image, _ = render_cable(arc, 8)
    result = estimate_grasps(image)
    for end in result.ends:
        radial = (end.grasp_uv - centre) / np.linalg.norm(end.grasp_uv - centre)
        assert abs(float(np.dot(end.direction, radial))) < math.sin(math.radians(3.0))
    assert {e.tangent_method for e in result.ends} <= {"ellipse", "spline"}


def test_connector_centre_and_grasp_behind_it():
    rng = np.random.default_rng(3)
    opts = CableSceneOptions(p_connector=1.0, p_leave=0.0, p_crossing=0.0, jpeg_quality=None,
                             blur_sigma=(0.0, 0.0))
    hits = 0
    for _ in range(4):
        scene = simulate_cable_scene(rng, opts)
        result = estimate_grasps(scene.image)
        assert result
        for end in result.ends:
            k = int(np.argmin(np.hypot(*(scene.ends_uv - end.end_uv).T)))
            if end.has_connector and np.hypot(*(end.connector_uv
                                                - scene.connector_uv[k])) <= 5.0:
                hits += 1
    assert hits >= 6  # of 8 plugs


def test_world_pose_on_the_table_plane():
    image, _ = render_cable(_bar(30.0), 8)
    cam = CameraModel.from_intrinsics(600.0, 600.0, 319.5, 239.5, image_size=(640, 480))
    result = estimate_grasps(image, camera=cam, table_z=0.8)
    for end in result.ends:
        pose = end.world
        assert pose is not None
        assert abs(pose.position[2] - 0.8) < 1e-9
        u, v = end.grasp_uv
        np.testing.assert_allclose(pose.position[:2],
                                   [(u - 319.5) * 0.8 / 600.0, (v - 239.5) * 0.8 / 600.0],
                                   atol=1e-6)
        # top-down, no rotation: world yaw equals the image angle
        assert abs(math.degrees(pose.cable_yaw) - end.cable_angle_deg) < 0.5
        assert abs(float(angle_difference_deg(math.degrees(pose.yaw),
                                              end.closing_angle_deg))) < 0.5
    # a camera looking up: the table is behind it
    flip = np.diag([1.0, -1.0, -1.0, 1.0])
    behind = estimate_grasps(image, camera=cam, table_z=0.8, cam2world=flip)
    assert all(e.world is None for e in behind.ends)


def test_result_is_json_ready():
    image, _ = render_cable(_bar(10.0), 8)
    result = estimate_grasps(image)
    assert isinstance(result, CableGrasps)
    text = json.dumps(result.to_dict())
    back = json.loads(text)
    assert back["found"] and len(back["ends"]) == 2
    assert set(result.timings) >= {"segment", "trace", "grasp", "total"}


# ---- bad input -------------------------------------------------------------------------

@pytest.mark.parametrize("image, reason", [
    (np.zeros((480, 640, 3), np.uint8), "no contrast"),
    (np.full((480, 640, 3), 255, np.uint8), "no contrast"),
    (np.zeros((1, 1, 3), np.uint8), "too small"),
    (np.zeros((1, 1), np.uint8), "too small"),
])
def test_black_white_and_tiny_images_are_no_cable(image, reason):
    result = estimate_grasps(image)
    assert isinstance(result, NoCable)
    assert not result
    assert reason in result.reason
    assert str(result).startswith("no cable found: ")


@pytest.mark.parametrize("image, name", [
    (np.zeros((0, 0, 3), np.uint8), "empty"),
    (np.zeros((10, 10, 2), np.uint8), "shape"),
    (np.zeros((10, 10), np.int32), "dtype"),
    (np.zeros((10, 10), bool), "dtype"),
    (np.full((10, 10), np.nan, np.float32), "NaN"),
    (np.full((10, 10), 3.0), "[0, 1]"),
    ([[0, 1], [1, 0]], "NumPy"),
])
def test_caller_mistakes_raise_value_error_naming_the_image(image, name):
    with pytest.raises(ValueError, match="image") as info:
        estimate_grasps(image)
    assert name in str(info.value)


def test_grey_four_channel_uint16_and_float_images_are_accepted():
    image, _ = render_cable(_bar(20.0), 8)
    grey = image[:, :, 2]
    bgra = np.concatenate([image, np.full((*image.shape[:2], 1), 255, np.uint8)], axis=2)
    for variant in (grey, bgra, image.astype(np.uint16) * 257, image / 255.0):
        result = estimate_grasps(variant)
        assert result, str(result)
        assert abs(float(angle_difference_deg(result.ends[0].cable_angle_deg, 20.0))) < 1.5


def test_no_cable_and_two_cables():
    table = np.full((480, 640, 3), 140, np.uint8)
    assert not estimate_grasps(table)
    image, _ = render_cable(_bar(0.0, 400.0, (320.0, 300.0)), 8)
    other, _ = render_cable(_bar(0.0, 250.0, (320.0, 120.0)), 8)
    result = estimate_grasps(np.minimum(image, other))
    assert result and result.several_cables and result.n_cables == 2
    assert abs(result.ends[0].end_uv[1] - 300.0) < 3.0


def test_camera_without_table_is_a_caller_mistake():
    image, _ = render_cable(_bar(0.0), 8)
    cam = CameraModel.from_intrinsics(600.0, 600.0, 319.5, 239.5, image_size=(640, 480))
    with pytest.raises(ValueError, match="table_z"):
        estimate_grasps(image, camera=cam)
    with pytest.raises(ValueError, match="options"):
        estimate_grasps(image, options="fast")


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(h=st.integers(1, 120), w=st.integers(1, 160), channels=st.sampled_from([0, 1, 3, 4]),
       seed=st.integers(0, 2 ** 32 - 1), kind=st.sampled_from(["noise", "blobs", "lines"]))
def test_fuzzed_images_end_in_a_result_or_no_cable(h, w, channels, seed, kind):
    rng = np.random.default_rng(seed)
    shape = (h, w) if channels == 0 else (h, w, channels)
    if kind == "noise":
        image = rng.integers(0, 256, shape, dtype=np.uint8)
    else:
        image = np.full(shape, rng.integers(0, 256), np.uint8)
        for _ in range(int(rng.integers(1, 6))):
            a = rng.integers(0, [w, h])
            b = rng.integers(0, [w, h])
            colour = int(rng.integers(0, 256))
            if kind == "blobs":
                image[min(a[1], b[1]):max(a[1], b[1]) + 1,
                      min(a[0], b[0]):max(a[0], b[0]) + 1] = colour
            else:
                import cv2

                cv2.line(image, (int(a[0]), int(a[1])), (int(b[0]), int(b[1])),
                         (colour,) * max(1, channels), int(rng.integers(1, 12)))
    result = estimate_grasps(image)
    assert isinstance(result, CableGrasps | NoCable)
    if result:
        for end in result.ends:
            assert np.all(np.isfinite(end.end_uv)) and np.all(np.isfinite(end.grasp_uv))
            assert -90.0 < end.cable_angle_deg <= 90.0
    else:
        assert result.reason


def test_end_to_end_on_seeded_simulated_scenes():
    """Ends within 5 px and directions within 5 deg on most simulated ends."""
    rng = np.random.default_rng(7)
    opts = CableSceneOptions(p_crossing=0.3, p_leave=0.2)
    ok = total = 0
    for _ in range(10):
        scene = simulate_cable_scene(rng, opts)
        truth = true_grasps(scene, 40.0)
        result = estimate_grasps(scene.image)
        total += 2
        if not result:
            continue
        for end in result.ends:
            k = int(np.argmin(np.hypot(*(scene.ends_uv - end.end_uv).T)))
            near = np.hypot(*(scene.ends_uv[k] - end.end_uv)) <= 5.0
            angle = angle_difference_deg(end.cable_angle_deg, truth.angle_deg[k]) <= 5.0
            ok += bool(near and angle)
    assert ok / total >= 0.8  # 18 of 20 when written
