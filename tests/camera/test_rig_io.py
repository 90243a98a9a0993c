"""Cameras and rigs on disk: YAML, JSON, OpenCV FileStorage, malformed files."""

import cv2
import numpy as np
import pytest

from sensorimotor.camera import CameraModel, CameraRig, read_image
from sensorimotor.errors import InputError


def example_rig():
    cam0 = CameraModel.from_intrinsics(700.0, 705.0, 330.0, 250.0, (640, 480),
                                       dist=[-0.2, 0.05, 0.0, 0.0, 0.0])
    cam1 = CameraModel.from_intrinsics(690.0, 695.0, 310.0, 235.0, (640, 480),
                                       dist=[-0.1, 0.02, 0.001, 0.0, 0.0])
    R = cv2.Rodrigues(np.array([0.01, -0.05, 0.002]))[0]
    return CameraRig.stereo(cam0, cam1, R, [-3.3, 0.02, 0.1])


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_rig_round_trip(tmp_path, suffix):
    rig = example_rig()
    path = tmp_path / f"rig{suffix}"
    rig.save(path)
    back = CameraRig.load(path)
    assert back.names == ("left", "right")
    np.testing.assert_allclose(back.cam2world, rig.cam2world)
    for a, b in zip(back.cameras, rig.cameras, strict=True):
        np.testing.assert_allclose(a.K, b.K)
        np.testing.assert_allclose(a.dist, b.dist)
    assert back.baseline() == pytest.approx(np.linalg.norm([-3.3, 0.02, 0.1]))


def test_camera_round_trip(tmp_path):
    cam = example_rig().cameras[1]
    cam.save(tmp_path / "cam.yaml")
    back = CameraModel.load(tmp_path / "cam.yaml")
    np.testing.assert_allclose(back.K, cam.K)
    assert back.image_size == (640, 480)


def test_reads_opencv_stereo_storage(tmp_path):
    rig = example_rig()
    path = tmp_path / "extrinsics.yml"
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    left2right = np.linalg.inv(rig.cam2world[1])
    for name, value in (("K1", rig.cameras[0].K), ("D1", rig.cameras[0].dist),
                        ("K2", rig.cameras[1].K), ("D2", rig.cameras[1].dist),
                        ("R", left2right[:3, :3]), ("T", left2right[:3, 3])):
        fs.write(name, np.asarray(value))
    fs.release()
    with pytest.raises(InputError, match="no image size"):
        CameraRig.load(path)
    back = CameraRig.load(path, image_size=(640, 480))
    np.testing.assert_allclose(back.cam2world, rig.cam2world, atol=1e-12)
    # a point seen by both rigs projects to the same pixels
    p = np.array([[0.2, -0.1, 4.0]])
    np.testing.assert_allclose(back.project(1, p), rig.project(1, p))


@pytest.mark.parametrize(("text", "message"), [
    ("cameras: [", "malformed YAML"),
    ("cameras: 3", "list 'cameras'"),
    ("cameras:\n  - K: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n", "missing image_size"),
    ("cameras:\n  - K: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n    image_size: [4, 4]\n",
     "missing cam2world"),
    ("cameras:\n  - K: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n    image_size: [4, 4]\n"
     "    cam2world: [[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]\n",
     "not a rotation matrix"),
])
def test_malformed_rig_files_name_the_file_and_the_problem(tmp_path, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match=message) as info:
        CameraRig.load(path)
    assert "bad.yaml" in str(info.value)


def test_missing_and_unreadable_images(tmp_path):
    with pytest.raises(InputError, match="no such image file"):
        read_image(tmp_path / "nope.png")
    (tmp_path / "empty.png").write_bytes(b"")
    with pytest.raises(InputError, match="empty"):
        read_image(tmp_path / "empty.png")
    (tmp_path / "junk.png").write_bytes(b"not an image at all")
    with pytest.raises(InputError, match="not a readable image"):
        read_image(tmp_path / "junk.png")
    good = tmp_path / "ok.png"
    cv2.imwrite(str(good), np.full((4, 5, 3), 7, np.uint8))
    assert read_image(good).shape == (4, 5, 3)
    assert read_image(good, "gray").shape == (4, 5)
