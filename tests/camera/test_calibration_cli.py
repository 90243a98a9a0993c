"""``sensorimotor calibrate mono|stereo`` and ``sensorimotor sim chessboard`` in-process."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sensorimotor.cli import main


@pytest.fixture(scope="module")
def simset(tmp_path_factory):
    out = tmp_path_factory.mktemp("simset")
    assert main(["sim", "chessboard", "--views", "5", "--seed", "3", "--supersample", "2",
                 "--out", str(out)]) == 0
    return out


def test_sim_chessboard_writes_images_and_truth(simset):
    truth = json.loads((simset / "truth.json").read_text())
    assert len(truth["files"]) == 5 and len(truth["corners_left"]) == 5
    assert (simset / "left_01.png").is_file() and (simset / "right_05.png").is_file()
    assert (simset / "rig_true.yaml").is_file()


def test_calibrate_mono_writes_camera(simset, tmp_path, capsys):
    from sensorimotor.camera import CameraModel, CameraRig

    out = tmp_path / "cam.yaml"
    images = sorted(str(p) for p in simset.glob("left_*.png"))
    assert main(["calibrate", "mono", "--board", "9x6", "--square", "1", *images,
                 "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "board found in 5 of 5 images" in text and "RMS reprojection error" in text
    cam = CameraModel.load(out)
    true = CameraRig.load(simset / "rig_true.yaml").cameras[0]
    assert abs(cam.fx / true.fx - 1) < 0.02


def test_calibrate_mono_json(simset, tmp_path, capsys):
    out = tmp_path / "cam.json"
    images = sorted(str(p) for p in simset.glob("right_*.png"))
    assert main(["calibrate", "mono", *images, "-o", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["detections"]["n_found"] == 5 and data["rms_px"] < 0.3
    assert data["output"] == str(out) and out.is_file()


def test_calibrate_refuses_to_overwrite(simset, tmp_path, capsys):
    out = tmp_path / "cam.yaml"
    out.write_text("mine")
    images = sorted(str(p) for p in simset.glob("left_*.png"))
    assert main(["calibrate", "mono", *images, "-o", str(out)]) == 2
    assert "already exists" in capsys.readouterr().err
    assert out.read_text() == "mine"
    assert main(["calibrate", "mono", *images, "-o", str(out), "--force"]) == 0
    assert out.read_text() != "mine"


def test_calibrate_stereo_writes_rig(simset, tmp_path, capsys):
    from sensorimotor.camera import CameraRig

    out = tmp_path / "rig.yaml"
    left = sorted(str(p) for p in simset.glob("left_*.png"))
    right = sorted(str(p) for p in simset.glob("right_*.png"))
    assert main(["calibrate", "stereo", "--board", "9x6", "--left", *left, "--right", *right,
                 "-o", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [e["method"] for e in data["estimates"]] == ["nelder-mead", "kabsch",
                                                        "stereo-calibrate"]
    rig = CameraRig.load(out)
    true = CameraRig.load(simset / "rig_true.yaml")
    assert rig.baseline() == pytest.approx(true.baseline(), rel=0.01)


@pytest.mark.parametrize("argv, message", [
    (["calibrate", "mono", "--board", "9by6", "x.png", "-o", "c.yaml"], "--board"),
    (["calibrate", "mono", "--square", "-1", "x.png", "-o", "c.yaml"], "square"),
    (["calibrate", "mono", "missing.png", "-o", "c.yaml"], "missing.png"),
    (["calibrate", "mono", "x.png", "-o", "c.txt"], ".yaml"),
    (["calibrate"], "choose a mode"),
])
def test_calibrate_bad_input_is_one_line_and_exit_2(argv, message, tmp_path, capsys,
                                                    monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and "Traceback" not in err[0]


def test_calibrate_images_without_board(tmp_path, capsys):
    import cv2

    paths = []
    for i in range(3):
        p = tmp_path / f"blank{i}.png"
        cv2.imwrite(str(p), np.full((120, 160), 90, np.uint8))
        paths.append(str(p))
    assert main(["calibrate", "mono", *paths, "-o", str(tmp_path / "c.yaml")]) == 2
    err = capsys.readouterr().err
    assert "found in 0 of 3 images" in err and "blank0.png" in err


def test_calibrate_unreadable_image(tmp_path, capsys):
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not an image")
    assert main(["calibrate", "mono", str(bad), "-o", str(tmp_path / "c.yaml")]) == 2
    assert "bad.png" in capsys.readouterr().err


def test_calibrate_help_is_quick_and_explains(capsys):
    assert main(["calibrate", "stereo", "--help"]) == 0
    text = capsys.readouterr().out
    assert "--left" in text and "Nelder-Mead" in text
