"""The network, training, checkpoints, ONNX export/parity and the command line."""

from __future__ import annotations

import json
import pickle
from dataclasses import replace

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from sensorimotor.cli import main  # noqa: E402
from sensorimotor.errors import InputError  # noqa: E402
from sensorimotor.graspnet.checkpoint import load_model, save_weights  # noqa: E402
from sensorimotor.graspnet.config import (  # noqa: E402
    ABLATIONS,
    GRCONVNET16,
    PAPER,
    GraspNetConfig,
)
from sensorimotor.graspnet.model import GraspNet, count_parameters  # noqa: E402

TINY = GraspNetConfig(channels=4, residual_blocks=1, first_kernel=3)


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def test_parameter_counts():
    assert abs(count_parameters(GraspNet(PAPER)) - 478_900) / 478_900 < 0.01
    assert count_parameters(GraspNet(GRCONVNET16)) == 479_156  # GR-ConvNet at 16 channels
    assert count_parameters(GraspNet(ABLATIONS["instance-nofpn"])) < \
        count_parameters(GraspNet(PAPER)) < count_parameters(GraspNet(ABLATIONS["batch-fpn"]))


@pytest.mark.parametrize("size", [(32, 32), (37, 50), (64, 48), (17, 23)])
@pytest.mark.parametrize("inputs", ["rgbd", "rgb", "depth"])
def test_output_shapes(size, inputs):
    config = replace(TINY, inputs=inputs)
    model = GraspNet(config).eval()
    x = torch.zeros(2, config.in_channels, *size)
    with torch.no_grad():
        y = model(x)
    assert y.shape == (2, 4, *size)


def test_default_network_output_shape():
    with torch.no_grad():
        y = GraspNet(PAPER).eval()(torch.zeros(1, 4, 48, 40))
    assert y.shape == (1, 4, 48, 40)


def test_bad_configs():
    with pytest.raises(ValueError, match="norm"):
        GraspNetConfig(norm="group")
    with pytest.raises(ValueError, match="inputs"):
        GraspNetConfig(inputs="rgbdd")
    with pytest.raises(ValueError, match="unknown keys"):
        GraspNetConfig.from_dict({"channels": 8, "colour": 1})


def test_a_few_training_steps_reduce_the_loss():
    from sensorimotor.graspnet.data import CropOptions, GraspSample, prepare_sample
    from sensorimotor.graspnet.targets import draw_targets
    from sensorimotor.graspnet.train import grasp_loss
    from sensorimotor.sim.grasp_scenes import render_grasp_scene

    torch.manual_seed(0)
    crop = CropOptions(crop_px=320, size_px=48)
    xs, ys = [], []
    for seed in range(4):
        s = render_grasp_scene(np.random.default_rng(seed))
        x, c = prepare_sample(GraspSample(s.rgb, s.depth, s.rects), crop)
        xs.append(x)
        ys.append(draw_targets(c.rects, (48, 48)))
    x, y = torch.from_numpy(np.stack(xs)), torch.from_numpy(np.stack(ys))
    model = GraspNet(replace(TINY, channels=8))
    opt = torch.optim.Adam(model.parameters(), lr=3e-3)
    losses = []
    for _ in range(25):
        loss = grasp_loss(model(x), y)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    assert losses[-1] < 0.5 * losses[0]


def test_train_run_is_resumable_and_refuses_to_overwrite(tmp_path):
    from sensorimotor.graspnet.train import DataSource, TrainOptions, train

    sources = [DataSource("synthetic", count=6, seed=1)]
    options = TrainOptions(steps=4, batch_size=2, eval_every=2, val_fraction=0.2,
                           window_px=64, threads=1)
    run = tmp_path / "run"
    first = train(sources, run, config=TINY, options=options, progress=False)
    assert first.step == 4 and first.finished
    saved = json.loads((run / "config.json").read_text())
    assert saved["model"] == TINY.to_dict() and saved["train"]["steps"] == 4
    assert len(saved["split"]["synthetic"]) == 1  # image-wise validation split
    assert (run / "model.safetensors").is_file() and (run / "best.safetensors").is_file()
    with pytest.raises(InputError, match="already holds a run"):
        train(sources, run, config=TINY, options=options, progress=False)
    more = train(sources, run, options=replace(options, steps=6), resume=True,
                 progress=False)
    assert more.step == 6 and len(more.history) == 3
    # the same seed gives the same weights when run straight through
    straight = train(sources, tmp_path / "straight", config=TINY,
                     options=replace(options, steps=6), progress=False)
    a = load_model(run / "model.safetensors").state_dict()
    b = load_model(straight.run_dir / "model.safetensors").state_dict()
    assert all(torch.allclose(a[k], b[k], atol=1e-5) for k in a)


def test_fine_tuning_starts_from_the_given_weights_and_refuses_a_mismatch(tmp_path):
    from sensorimotor.graspnet.config import GRCONVNET16
    from sensorimotor.graspnet.train import DataSource, TrainOptions, train

    sources = [DataSource("synthetic", count=6, seed=1)]
    options = TrainOptions(steps=2, batch_size=2, eval_every=2, val_fraction=0.2,
                           window_px=64, threads=1, lr=1e-9, warmup_steps=0)
    first = train(sources, tmp_path / "first", config=TINY, options=options, progress=False)
    weights = first.run_dir / "model.safetensors"
    # another seed: a run that ignored init_weights would start from other weights
    tuned = train(sources, tmp_path / "tuned", config=TINY, options=replace(options, seed=5),
                  init_weights=weights, progress=False)
    a = load_model(weights).state_dict()
    b = load_model(tuned.run_dir / "model.safetensors").state_dict()
    # a vanishing learning rate leaves the given weights (a fresh start would not match)
    assert all(torch.allclose(a[k], b[k], atol=1e-4) for k in a if a[k].is_floating_point())
    assert json.loads((tuned.run_dir / "config.json").read_text())["init_weights"] == \
        str(weights)
    with pytest.raises(InputError, match="do not fit the configuration"):
        train(sources, tmp_path / "bad", config=GRCONVNET16, options=options,
              init_weights=weights, progress=False)


class _Evil:
    def __reduce__(self):
        return (print, ("this must never run",))


def test_weights_files_are_checked(tmp_path, capsys):
    model = GraspNet(TINY)
    path = save_weights(model, tmp_path / "tiny.safetensors")
    loaded = load_model(path)
    assert loaded.config == TINY
    with pytest.raises(InputError, match="do not match the configuration"):
        load_model(path, replace(TINY, channels=8))
    with pytest.raises(InputError, match="do not match"):
        load_model(path, replace(TINY, fpn=False))
    evil = tmp_path / "evil.pt"
    torch.save({"model": _Evil()}, evil)
    with pytest.raises(InputError, match="refused: not a plain weights-only state dict"):
        load_model(evil, TINY)
    raw = tmp_path / "raw.pth"
    raw.write_bytes(pickle.dumps(_Evil()))
    with pytest.raises(InputError, match="refused"):
        load_model(raw, TINY)
    assert "must never run" not in capsys.readouterr().out
    junk = tmp_path / "junk.safetensors"
    junk.write_bytes(b"\x00" * 64)
    with pytest.raises(InputError, match="not a valid safetensors"):
        load_model(junk)
    plain = tmp_path / "plain.pt"
    torch.save(model.state_dict(), plain)
    assert load_model(plain, TINY).config == TINY


@pytest.fixture(scope="module")
def tiny_onnx(tmp_path_factory):
    from sensorimotor.graspnet.export import export_model

    torch.manual_seed(3)
    model = GraspNet(TINY).eval()
    path = export_model(model, tmp_path_factory.mktemp("onnx") / "tiny.onnx", size_px=64)
    return model, path


def test_onnx_parity(tiny_onnx):
    from sensorimotor.graspnet.infer import GraspDetector

    model, path = tiny_onnx
    det = GraspDetector(path, threads=1)
    assert det.config == TINY and det.size_px == 64
    x = np.random.default_rng(0).normal(size=(3, 4, 64, 64)).astype(np.float32)
    with torch.no_grad():
        ref = model(torch.from_numpy(x)).numpy()
    np.testing.assert_allclose(det.predict(x), ref, atol=1e-4, rtol=1e-4)


def test_detect_maps_grasps_back_to_the_image(tiny_onnx):
    from sensorimotor.graspnet.infer import GraspDetector
    from sensorimotor.sim.grasp_scenes import render_grasp_scene

    _, path = tiny_onnx
    det = GraspDetector(path, threads=1)
    scene = render_grasp_scene(np.random.default_rng(2))
    result = det.detect(scene.rgb, scene.depth, n_grasps=2, crop_px=320)
    assert result.maps.shape == (4, 64, 64)
    for g, c in zip(result.grasps, result.crop_grasps, strict=True):
        np.testing.assert_allclose(result.crop2image[:, :2] @ c.center_uv +
                                   result.crop2image[:, 2], g.center_uv, atol=1e-6)
        assert g.width_px == pytest.approx(c.width_px * 320 / 64)
    if not result.grasps:
        assert "quality" in result.reason
    with pytest.raises(InputError, match="give a depth image"):
        det.detect(scene.rgb, None)
    with pytest.raises(InputError, match="missing"):
        det.detect(scene.rgb, np.full(scene.depth.shape, np.nan))
    with pytest.raises(ValueError, match="rgb"):
        det.detect(scene.rgb[..., 0], scene.depth)


def test_cli_detect_and_bad_input(tiny_onnx, tmp_path, capsys):
    import cv2

    from sensorimotor.sim.grasp_scenes import render_grasp_scene

    _, path = tiny_onnx
    scene = render_grasp_scene(np.random.default_rng(4))
    image, depth = tmp_path / "scene.png", tmp_path / "scene.tiff"
    cv2.imwrite(str(image), cv2.cvtColor(scene.rgb, cv2.COLOR_RGB2BGR))
    cv2.imwrite(str(depth), scene.depth)
    overlay = tmp_path / "overlay"
    code = main(["grasp", "detect", str(image), "--depth", str(depth), "--weights", str(path),
                 "--json", "--overlay", str(overlay), "--threads", "1"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and "grasps" in out and (overlay / "scene_grasps.png").is_file()
    # the overlay exists now: refused without --force
    assert main(["grasp", "detect", str(image), "--depth", str(depth), "--weights",
                 str(path), "--overlay", str(overlay)]) == 2
    assert "--force" in capsys.readouterr().err
    assert main(["grasp", "detect", str(image), "--weights", str(path)]) == 2
    assert "depth" in capsys.readouterr().err
    assert main(["grasp", "detect", str(tmp_path / "none.png"), "--weights", str(path)]) == 2
    assert "not found" in capsys.readouterr().err
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"garbage")
    assert main(["grasp", "detect", str(image), "--depth", str(depth), "--weights",
                 str(bad)]) == 2
    assert "not a loadable ONNX model" in capsys.readouterr().err


def test_cli_detect_with_the_shipped_int8_model(tmp_path, capsys):
    import cv2

    from sensorimotor.sim.grasp_scenes import render_grasp_scene

    scene = render_grasp_scene(np.random.default_rng(5))
    image, depth = tmp_path / "scene.png", tmp_path / "scene.tiff"
    cv2.imwrite(str(image), cv2.cvtColor(scene.rgb, cv2.COLOR_RGB2BGR))
    cv2.imwrite(str(depth), scene.depth)
    assert main(["grasp", "detect", str(image), "--depth", str(depth), "--int8", "--json",
                 "--threads", "1"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["grasps"]
    assert main(["grasp", "detect", str(image), "--depth", str(depth), "--int8",
                 "--weights", str(tmp_path / "x.onnx")]) == 2
    assert "--int8 and --weights" in capsys.readouterr().err


def test_split_seed_keeps_the_validation_images_across_training_seeds(tmp_path):
    from sensorimotor.graspnet.train import DataSource, TrainOptions, train

    sources = [DataSource("synthetic", count=10, seed=1)]
    options = TrainOptions(steps=1, batch_size=2, eval_every=1, val_fraction=0.3,
                           window_px=64, threads=1)

    def split(name, **kw):
        run = train(sources, tmp_path / name, config=TINY, options=replace(options, **kw),
                    progress=False)
        return json.loads((run.run_dir / "config.json").read_text())["split"]

    assert split("a", seed=1, split_seed=0) == split("b", seed=2, split_seed=0)
    assert split("c", seed=1) != split("d", seed=2)  # without it the split follows the seed
