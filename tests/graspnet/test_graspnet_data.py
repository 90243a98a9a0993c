"""Cornell/Jacquard loaders, bad input, augmentation and the synthetic grasp scenes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sensorimotor.errors import InputError
from sensorimotor.graspnet.data import (
    AugmentOptions,
    CropOptions,
    GraspSample,
    clean_depth,
    find_cornell,
    height_above_table,
    load_cornell,
    network_input,
    prepare_sample,
    read_cornell_rectangles,
    read_depth,
    read_jacquard_rectangles,
)
from sensorimotor.graspnet.rectangles import GraspRectangle, angle_difference
from sensorimotor.sim.grasp_scenes import GraspSceneOptions, render_grasp_scene


def test_cornell_loader_on_the_real_files(shared_data):
    root = shared_data("cornell", "01")
    files = find_cornell(root)
    assert len(files) == 50 and files[0].name == "pcd0100cpos.txt"
    sample = load_cornell(files[0])
    assert sample.rgb.shape == (480, 640, 3) and sample.depth.shape == (480, 640)
    assert np.all(np.isfinite(sample.depth))
    lines = [ln for ln in files[0].read_text().splitlines() if ln.strip()]
    assert len(sample.rects) == len(lines) // 4
    first = np.array([[float(t) for t in ln.split()] for ln in lines[:4]])
    # the labels are near-rectangles
    np.testing.assert_allclose(sample.rects[0].corners(), first, atol=0.01)
    for rect in sample.rects:  # the labels lie on the table in the middle of the image
        assert 100 < rect.center_uv[0] < 540 and 80 < rect.center_uv[1] < 400
        assert 5 < rect.width_px < 200


def test_cornell_nan_rectangles_are_skipped_with_a_warning(shared_data):
    path = shared_data("cornell", "01", "pcd0132cpos.txt")
    n_lines = len([ln for ln in path.read_text().splitlines() if ln.strip()])
    with pytest.warns(UserWarning, match=r"skipped 2 rectangle\(s\) with NaN"):
        rects = read_cornell_rectangles(path)
    assert len(rects) == n_lines // 4 - 2
    assert all(np.all(np.isfinite(r.corners())) for r in rects)


def test_corrupt_label_files_name_file_and_line(tmp_path):
    bad = tmp_path / "pcd9999cpos.txt"
    bad.write_text("1 2\n3 4\n5 six\n7 8\n")
    with pytest.raises(InputError, match=r"pcd9999cpos\.txt:3: expected two numbers"):
        read_cornell_rectangles(bad)
    bad.write_text("1 2\n3 4\n5 6\n")
    with pytest.raises(InputError, match="not a multiple of 4"):
        read_cornell_rectangles(bad)
    bad.write_text("1 2\n1 2\n1 2\n1 2\n")
    with pytest.raises(InputError, match=r":1: corners are degenerate"):
        read_cornell_rectangles(bad)
    bad.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(InputError):
        read_cornell_rectangles(bad)
    with pytest.raises(InputError, match="not found"):
        read_cornell_rectangles(tmp_path / "missing.txt")


@settings(max_examples=40, deadline=None)
@given(text=st.text(alphabet="0123456789 .-+eNa\n\tx;", max_size=120))
def test_fuzzed_label_files_load_or_fail_clearly(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("labels") / "pcd0000cpos.txt"
    path.write_text(text)
    try:
        with pytest.warns(UserWarning) if "nan" in text.lower() else _nothing():
            rects = read_cornell_rectangles(path)
    except InputError as exc:
        assert "pcd0000cpos.txt" in str(exc)
    except pytest.fail.Exception:  # "nan" text that was not a NaN coordinate
        return
    else:
        assert all(isinstance(r, GraspRectangle) for r in rects)


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def test_jacquard_labels(tmp_path):
    path = tmp_path / "0_abc_grasps.txt"
    path.write_text("100;50;30;40;10\n20;30;-45.5;25;8\n")
    rects = read_jacquard_rectangles(path)
    assert len(rects) == 2
    np.testing.assert_allclose(rects[0].center_uv, [100, 50])
    assert rects[0].angle == pytest.approx(np.radians(30))
    assert rects[0].width_px == 40 and rects[0].jaw_px == 10
    path.write_text("100;50;30;40\n")
    with pytest.raises(InputError, match=r"_grasps\.txt:1"):
        read_jacquard_rectangles(path)


def test_missing_and_nan_depth(tmp_path):
    import cv2

    with pytest.raises(InputError, match="depth file not found"):
        read_depth(tmp_path / "none.tiff")
    nan = np.full((40, 50), np.nan, np.float32)
    cv2.imwrite(str(tmp_path / "nan.tiff"), nan)
    with pytest.raises(InputError, match=r"nan\.tiff: 100% of the depth image is missing"):
        read_depth(tmp_path / "nan.tiff")
    partly = np.ones((40, 50), np.float32)
    partly[10:20, 10:20] = np.nan
    partly[0, 0] = -1
    filled = clean_depth(partly)
    assert np.all(np.isfinite(filled)) and np.all(filled == 1.0)
    (tmp_path / "junk.tiff").write_bytes(b"not an image")
    with pytest.raises(InputError, match=r"junk\.tiff"):
        read_depth(tmp_path / "junk.tiff")
    mm = (np.ones((30, 30)) * 750).astype(np.uint16)
    cv2.imwrite(str(tmp_path / "mm.png"), mm)
    assert read_depth(tmp_path / "mm.png")[0, 0] == pytest.approx(0.75)


def test_height_above_a_tilted_table():
    v, u = np.mgrid[0:100, 0:120]
    depth = 1.0 + 0.002 * u - 0.001 * v
    depth[40:60, 50:70] -= 0.05  # a 5 cm block
    h = height_above_table(depth)
    assert h[50, 60] == pytest.approx(0.05, abs=1e-4)
    assert np.abs(h[:30]).max() < 1e-4


def _scene_sample(seed: int = 0) -> GraspSample:
    scene = render_grasp_scene(np.random.default_rng(seed))
    return GraspSample(scene.rgb, scene.depth, scene.rects, scene.name)


def test_augmentation_moves_labels_with_the_image():
    sample = _scene_sample(3)
    rng = np.random.default_rng(0)
    for _ in range(5):
        x, crop = prepare_sample(sample, CropOptions(crop_px=320, size_px=160), rng=rng,
                                 augment=AugmentOptions(brightness=0, contrast=(1, 1),
                                                        color=0, depth_noise_m=0))
        assert x.shape == (4, 160, 160)
        assert crop.rects
        height = x[3]
        for r in crop.rects:  # each grasp centre lies on an object (above the table)
            u, v = np.round(r.center_uv).astype(int)
            assert height[v, u] > 0.05


def test_any_image_size_gives_the_network_size():
    rng = np.random.default_rng(0)
    for w, h in ((100, 80), (640, 480), (333, 517)):
        sample = GraspSample(rng.integers(0, 255, (h, w, 3), dtype=np.uint8),
                             np.ones((h, w), np.float32))
        x, _ = prepare_sample(sample, CropOptions(crop_px=min(w, h), size_px=64))
        assert x.shape == (4, 64, 64) and np.all(np.isfinite(x))
    with pytest.raises(ValueError, match="inputs"):
        network_input(np.zeros((8, 8, 3), np.uint8), np.ones((8, 8)), "rgbx")


def test_synthetic_scenes_have_antipodal_grasps():
    options = GraspSceneOptions()
    n_rects = 0
    for seed in range(6):
        scene = render_grasp_scene(np.random.default_rng(seed), options)
        assert scene.rgb.shape == (320, 320, 3) and scene.depth.dtype == np.float32
        assert np.all(np.isfinite(scene.depth))
        height = height_above_table(scene.depth)  # the table is tilted
        assert np.median(height[scene.labels > 0]) > 0.005
        assert abs(np.median(height[scene.labels == 0])) < 0.002
        for r in scene.rects:
            n_rects += 1
            u, v = np.round(r.center_uv).astype(int)
            obj = scene.labels[v, u]
            assert obj > 0  # centre on an object
            d = np.array([np.cos(r.angle), np.sin(r.angle)])
            for side in (-1, 1):  # finger positions on the table, just outside the object
                pu, pv = np.round(r.center_uv + side * r.width_px / 2 * d).astype(int)
                assert scene.labels[pv, pu] == 0
            assert r.width_px <= options.max_opening_px
    assert n_rects > 20
    # same seed, same scene
    a = render_grasp_scene(np.random.default_rng(5))
    b = render_grasp_scene(np.random.default_rng(5))
    np.testing.assert_array_equal(a.rgb, b.rgb)
    assert len(a.rects) == len(b.rects)


def test_box_grasps_close_across_a_side():
    from sensorimotor.sim.grasp_scenes import scene_grasps

    labels = np.zeros((120, 120), np.int32)
    labels[50:70, 30:90] = 1  # a 60 x 20 px box
    rects = scene_grasps(labels, 1, np.random.default_rng(0))
    assert rects
    for r in rects:  # closing across the 20 px side (vertical) or the 60 px one
        vertical = angle_difference(r.angle, np.pi / 2) < np.radians(16)
        horizontal = angle_difference(r.angle, 0.0) < np.radians(16)
        assert vertical or horizontal
        if vertical:
            assert 20 <= r.width_px <= 32
    assert any(angle_difference(r.angle, np.pi / 2) < np.radians(16) for r in rects)
