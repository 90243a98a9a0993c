"""The weights shipped in the package: present, documented, ONNX = PyTorch, accurate."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from sensorimotor.graspnet.infer import GraspDetector, default_weights


def _meta() -> dict:
    return json.loads(default_weights().with_suffix(".json").read_text())


def test_shipped_files_are_small_and_documented():
    onnx_path = default_weights()
    st_path = onnx_path.with_suffix(".safetensors")
    assert onnx_path.is_file() and st_path.is_file()
    assert onnx_path.stat().st_size < 5e6 and st_path.stat().st_size < 5e6
    meta = _meta()
    assert meta["command"].startswith("sensorimotor grasp train")
    assert "pcd014*" in meta["command"]  # the held-out images were excluded
    assert abs(meta["parameters"] - 478_900) / 478_900 < 0.01
    assert set(meta["heldout_cornell"]["accuracy"]) == {"0.25", "0.30", "0.35", "0.40",
                                                        "0.45", "0.50"}


def test_shipped_onnx_matches_pytorch():
    torch = pytest.importorskip("torch")
    from sensorimotor.graspnet.checkpoint import load_model

    torch.set_num_threads(1)
    model = load_model(default_weights().with_suffix(".safetensors"))
    det = GraspDetector(threads=1)
    x = np.random.default_rng(0).normal(size=(4, 224, 224)).astype(np.float32)
    with torch.no_grad():
        ref = model(torch.from_numpy(x)[None])[0].numpy()
    np.testing.assert_allclose(det.predict(x), ref, atol=2e-4, rtol=1e-3)


def test_shipped_model_on_held_out_cornell_images(shared_data):
    from sensorimotor.graspnet.data import CropOptions, find_cornell, load_cornell
    from sensorimotor.graspnet.evaluate import evaluate

    root = shared_data("cornell", "01")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        samples = [load_cornell(f) for f in find_cornell(root) if f.name.startswith("pcd014")]
    det = GraspDetector(threads=1)
    result = evaluate(det.predict, samples, crop=CropOptions(crop_px=det.crop_px))
    assert result.n_images == 10
    # the figure stated in the shipped metadata is reproduced exactly
    assert result.to_dict()["accuracy"] == pytest.approx(_meta()["heldout_cornell"]["accuracy"])


def test_shipped_int8_model_on_held_out_cornell_images(shared_data):
    """The int8 model reproduces its documented held-out accuracy (to one image of ten:
    int8 kernels may round differently on another CPU) and stays near the float model."""
    from sensorimotor.graspnet.data import CropOptions, find_cornell, load_cornell
    from sensorimotor.graspnet.evaluate import evaluate

    path = default_weights(int8=True)
    assert path.is_file() and path.stat().st_size < 5e6
    meta = _meta()["int8"]
    assert meta["file"] == path.name
    root = shared_data("cornell", "01")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        samples = [load_cornell(f) for f in find_cornell(root) if f.name.startswith("pcd014")]
    det = GraspDetector(path, threads=1)
    got = evaluate(det.predict, samples, crop=CropOptions(crop_px=det.crop_px)).to_dict()
    for iou, want in meta["heldout_cornell"]["accuracy"].items():
        assert abs(got["accuracy"][iou] - want) <= 0.1 + 1e-9
    from sensorimotor.graspnet.data import prepare_sample
    from sensorimotor.graspnet.train import synthetic_samples

    x = prepare_sample(synthetic_samples(1, seed=30_000)[0], CropOptions(crop_px=320))[0]
    float_maps = GraspDetector(threads=1).predict(x)
    assert np.abs(det.predict(x)[0] - float_maps[0]).mean() < 0.05  # quality maps agree
