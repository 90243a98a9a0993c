"""``sensorimotor cable`` / ``sensorimotor sim cable`` in-process, and the simulator's truth."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from sensorimotor.cli import main
from sensorimotor.sim.cables import (
    LIGHTING,
    CableSceneOptions,
    render_cable,
    simulate_cable_scene,
    true_grasps,
)


@pytest.fixture
def cable_png(tmp_path):
    t = np.linspace(0, 1, 200)
    image, _ = render_cable(np.stack([120 + 400 * t, 200 + 60 * t], axis=1), 8)
    path = tmp_path / "bar.png"
    cv2.imwrite(str(path), image)
    return path


def test_cli_json_one_object_per_image(cable_png, tmp_path, capsys):
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((100, 100, 3), 90, np.uint8))
    assert main(["cable", str(cable_png), str(blank), "--json"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 2
    first, second = (json.loads(x) for x in lines)
    assert first["found"] and len(first["ends"]) == 2
    assert first["image"] == str(cable_png)
    assert not second["found"] and second["reason"].startswith("no cable found")


def test_cli_overlay_and_no_overwrite(cable_png, tmp_path, capsys):
    out = tmp_path / "ov"
    assert main(["cable", str(cable_png), "--overlay", str(out)]) == 0
    picture = out / "bar_cable.png"
    assert picture.is_file() and cv2.imread(str(picture)).shape == (480, 640, 3)
    assert "end A" in capsys.readouterr().out
    assert main(["cable", str(cable_png), "--overlay", str(out)]) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["cable", str(cable_png), "--overlay", str(out), "--force"]) == 0


def test_cli_world_pose_with_a_camera_file(cable_png, tmp_path, capsys):
    from sensorimotor.camera import CameraModel

    cam = tmp_path / "cam.yaml"
    CameraModel.from_intrinsics(600.0, 600.0, 319.5, 239.5, image_size=(640, 480)).save(cam)
    assert main(["cable", str(cable_png), "--camera", str(cam), "--table-z", "0.7",
                 "--json"]) == 0
    record = json.loads(capsys.readouterr().out)
    assert abs(record["ends"][0]["world"]["position"][2] - 0.7) < 1e-9
    assert main(["cable", str(cable_png), "--camera", str(cam)]) == 2
    assert "table-z" in capsys.readouterr().err


def test_cli_bad_files_end_with_one_line(tmp_path, capsys):
    broken = tmp_path / "broken.png"
    broken.write_bytes(b"not an image")
    assert main(["cable", str(broken)]) == 2
    assert main(["cable", str(tmp_path / "missing.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("sensorimotor: error:") for line in err)


def test_sim_cable_writes_images_and_truth(tmp_path, capsys):
    out = tmp_path / "sim"
    assert main(["sim", "cable", "--out", str(out), "--count", "2", "--seed", "3"]) == 0
    truth = json.loads((out / "cable_0001.json").read_text())
    assert len(truth["ends_uv"]) == 2 and truth["lighting"] in LIGHTING
    assert cv2.imread(str(out / "cable_0000.png")).shape == (480, 640, 3)
    assert main(["sim", "cable", "--out", str(out), "--count", "2"]) == 2
    capsys.readouterr()


@pytest.mark.parametrize("lighting", LIGHTING)
def test_simulator_truth_is_consistent(lighting):
    rng = np.random.default_rng(11)
    opts = CableSceneOptions(lighting=lighting, p_leave=0.5, distractors=(0, 3))
    for _ in range(3):
        scene = simulate_cable_scene(rng, opts)
        h, w = scene.mask.shape
        steps = np.hypot(*np.diff(scene.centerline, axis=0).T)
        np.testing.assert_allclose(steps, 1.0, atol=1e-6)
        for k in (0, 1):
            u, v = scene.ends_uv[k]
            if scene.truncated[k]:
                assert min(u + 0.5, v + 0.5, w - 0.5 - u, h - 0.5 - v) < 1e-6
                assert np.isnan(scene.connector_uv[k]).all()
            else:
                assert 0 <= u < w and 0 <= v < h
            if not np.isnan(scene.connector_uv[k, 0]):
                c = np.round(scene.connector_uv[k]).astype(int)
                assert scene.mask[c[1], c[0]]
        truth = true_grasps(scene, 40.0)
        np.testing.assert_allclose(np.hypot(*truth.direction.T), 1.0)
        assert np.all((truth.angle_deg > -90) & (truth.angle_deg <= 90))


def test_simulator_is_deterministic_for_a_seed():
    a = simulate_cable_scene(np.random.default_rng(5))
    b = simulate_cable_scene(np.random.default_rng(5))
    np.testing.assert_array_equal(a.image, b.image)
    np.testing.assert_array_equal(a.centerline, b.centerline)
    with pytest.raises(ValueError, match="rng"):
        simulate_cable_scene(5)
    with pytest.raises(ValueError, match="lighting"):
        CableSceneOptions(lighting="disco")


def test_cli_says_so_when_the_first_image_is_slow_and_keeps_json_clean(
        cable_png, monkeypatch, capsys):
    """A first run that compiles the kernels is minutes of silence otherwise; the notice
    goes to stderr, once, and stdout stays one JSON object per image."""
    import time

    import sensorimotor.cable.cli as cable_cli
    import sensorimotor.cable.pipeline as pipeline

    real = pipeline.estimate_grasps
    calls = []

    def slow_first(*a, **k):
        calls.append(1)
        if len(calls) == 1:
            time.sleep(0.5)  # (as a compile would)
        return real(*a, **k)

    monkeypatch.setattr(pipeline, "estimate_grasps", slow_first)
    monkeypatch.setattr(cable_cli, "COMPILE_NOTICE_AFTER_S", 0.05)
    assert main(["cable", str(cable_png), str(cable_png), "--json"]) == 0
    out, err = capsys.readouterr()
    assert err.count("compiling its kernels") == 1
    assert [json.loads(x)["found"] for x in out.strip().splitlines()] == [True, True]
