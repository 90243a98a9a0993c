"""The export-time rewrites: the fused last two layers (conv6 + replicate-padded 2x2 head)
and the transposed convolutions as phase convolutions."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("onnx")

import torch.nn.functional as F  # noqa: E402
from torch import nn  # noqa: E402

from sensorimotor.graspnet.config import GRCONVNET16, GraspNetConfig  # noqa: E402
from sensorimotor.graspnet.export import (  # noqa: E402
    FusedTail,
    PhaseConvTranspose,
    export_model,
    fuse_tail,
    with_phase_upsampling,
)
from sensorimotor.graspnet.model import GraspNet  # noqa: E402

SMALL = GraspNetConfig(channels=4, residual_blocks=1, first_kernel=9)


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _tail(conv: nn.Conv2d, head: nn.Conv2d, z: torch.Tensor) -> torch.Tensor:
    """What GraspNet.forward does after its last normalization."""
    return head(F.pad(conv(z), (0, 1, 0, 1), mode="replicate"))


def _randomized(model: GraspNet, seed: int) -> GraspNet:
    """Random weights and, for batch norm, non-trivial running statistics."""
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for p in model.parameters():
            p.copy_(torch.randn(p.shape, generator=gen) * 0.3)
        for m in model.modules():
            if isinstance(m, nn.BatchNorm2d):
                m.running_mean.copy_(torch.randn(m.num_features, generator=gen))
                m.running_var.copy_(torch.rand(m.num_features, generator=gen) + 0.5)
    return model.eval()


@pytest.mark.parametrize("kernel", [1, 3, 5, 9])
@pytest.mark.parametrize("size", [(3, 3), (4, 7), (9, 10), (16, 13), (3, 21)])
def test_fused_tail_equals_the_two_layers_everywhere(kernel, size):
    torch.manual_seed(kernel)
    conv, head = nn.Conv2d(5, 6, kernel, padding=kernel // 2), nn.Conv2d(6, 4, 2)
    fused = FusedTail(conv, head)
    z = torch.randn(2, 5, *size)
    with torch.no_grad():
        ref, got = _tail(conv, head, z), fused(z)
    assert got.shape == ref.shape == (2, 4, *size)
    scale = float(ref.abs().max())
    # the whole map, and the last row and column (where the replicate padding acts) alone
    assert float((got - ref).abs().max()) < 1e-5 * scale
    assert float((got - ref)[..., -1, :].abs().max()) < 1e-5 * scale
    assert float((got - ref)[..., :, -1].abs().max()) < 1e-5 * scale


def test_the_border_rows_need_their_own_treatment():
    """The plain composition (one (k+1)^2 convolution with zero padding) is wrong on the
    last row and column and right elsewhere, so the border checks above can fail."""
    torch.manual_seed(0)
    conv, head = nn.Conv2d(3, 3, 5, padding=2), nn.Conv2d(3, 4, 2)
    fused = FusedTail(conv, head)
    z = torch.randn(1, 3, 12, 12)
    composed = fused.phase_weight.reshape(4, 2, 2, 3, 7, 7)[:, 0, 0, :, :6, :6]
    bias = fused.phase_bias[::4]
    with torch.no_grad():
        plain = F.conv2d(F.pad(z, (2, 3, 2, 3)), composed, bias)
        ref = _tail(conv, head, z)
    np.testing.assert_allclose(plain[..., :-1, :-1], ref[..., :-1, :-1], atol=1e-5)
    assert float((plain - ref)[..., -1, :].abs().max()) > 1e-2
    assert float((plain - ref)[..., :, -1].abs().max()) > 1e-2


@pytest.mark.parametrize("config", [SMALL, replace(SMALL, first_kernel=5),
                                    replace(GRCONVNET16, channels=4, residual_blocks=1),
                                    replace(SMALL, inputs="depth", fpn=False)])
@pytest.mark.parametrize("size", [(32, 32), (37, 50), (17, 23)])
def test_rewritten_network_equals_the_network(config, size):
    model = _randomized(GraspNet(config), seed=len(size) + config.first_kernel)
    x = torch.randn(2, config.in_channels, *size, generator=torch.Generator().manual_seed(1))
    with torch.no_grad():
        ref = model(x)
        for net in (fuse_tail(model), with_phase_upsampling(model),
                    fuse_tail(with_phase_upsampling(model))):
            got = net(x)
            assert got.shape == ref.shape
            assert float((got - ref).abs().max()) < 1e-5 * (1 + float(ref.abs().max()))
    # the original is left alone
    assert isinstance(model.conv6, nn.Conv2d) and isinstance(model.up1, nn.ConvTranspose2d)


@pytest.mark.parametrize("size", [(1, 1), (3, 5), (8, 7)])
def test_phase_convolution_equals_the_transposed_convolution(size):
    torch.manual_seed(size[1])
    up = nn.ConvTranspose2d(6, 5, 4, stride=2, padding=1)
    x = torch.randn(2, 6, *size)
    with torch.no_grad():
        ref, got = up(x), PhaseConvTranspose(up)(x)
    assert got.shape == ref.shape == (2, 5, 2 * size[0], 2 * size[1])
    assert float((got - ref).abs().max()) < 1e-5 * float(ref.abs().max())
    with pytest.raises(ValueError, match="up must be"):
        PhaseConvTranspose(nn.ConvTranspose2d(6, 5, 3, stride=2, padding=1))


def test_fused_onnx_equals_pytorch_and_the_unfused_onnx(tmp_path):
    from sensorimotor.graspnet.infer import GraspDetector

    model = _randomized(GraspNet(SMALL), seed=7)
    fused = GraspDetector(export_model(model, tmp_path / "fused.onnx", size_px=48), threads=1)
    plain = GraspDetector(export_model(model, tmp_path / "plain.onnx", size_px=48,
                                       fuse=False, phase_upsampling=False), threads=1)
    meta = fused.session.get_modelmeta().custom_metadata_map
    assert meta["fused_tail"] == meta["phase_upsampling"] == "true"
    meta = plain.session.get_modelmeta().custom_metadata_map
    assert meta["fused_tail"] == meta["phase_upsampling"] == "false"
    import onnx

    ops = [n.op_type for n in onnx.load(str(fused.path)).graph.node]
    assert ops.count("DepthToSpace") == 3 and "ConvTranspose" not in ops  # rewritten
    assert "DepthToSpace" not in {n.op_type for n in onnx.load(str(plain.path)).graph.node}
    rng = np.random.default_rng(0)
    ramp = np.broadcast_to(np.linspace(-1, 1, 48), (1, 4, 48, 48)) * [[[[1]], [[2]], [[0.5]],
                                                                       [[-1]]]]
    # (not a constant image: instance norm of a constant map is 0/0, where ORT and torch
    # round differently whether fused or not)
    for x in (rng.normal(size=(2, 4, 48, 48)), rng.uniform(0, 1, size=(1, 4, 48, 48)),
              ramp.transpose(0, 1, 3, 2)):
        x = x.astype(np.float32)
        with torch.no_grad():
            ref = model(torch.from_numpy(x)).numpy()
        got = fused.predict(x)
        tol = 1e-5 * (1 + np.abs(ref).max())
        assert np.abs(got - ref).max() < tol
        assert np.abs(got - plain.predict(x)).max() < tol
        assert np.abs(got[..., -1, :] - ref[..., -1, :]).max() < tol
        assert np.abs(got[..., :, -1] - ref[..., :, -1]).max() < tol


def test_fusion_refuses_layers_it_does_not_cover():
    with pytest.raises(ValueError, match="conv must be"):
        FusedTail(nn.Conv2d(4, 4, 4, padding=2), nn.Conv2d(4, 4, 2))
    with pytest.raises(ValueError, match="conv must be"):
        FusedTail(nn.Conv2d(4, 4, 3, padding=1, stride=2), nn.Conv2d(4, 4, 2))
    with pytest.raises(ValueError, match="head must be"):
        FusedTail(nn.Conv2d(4, 4, 3, padding=1), nn.Conv2d(4, 4, 3))
    with pytest.raises(ValueError, match="head must be"):
        FusedTail(nn.Conv2d(4, 4, 3, padding=1), nn.Conv2d(5, 4, 2))
    with pytest.raises(ValueError, match="at least 3x3"):
        FusedTail(nn.Conv2d(4, 4, 3, padding=1), nn.Conv2d(4, 4, 2))(torch.zeros(1, 4, 2, 8))


def test_int8_of_the_rewritten_model_keeps_the_first_conv_float(tmp_path):
    import logging

    import onnx

    from sensorimotor.graspnet.export import quantize_int8
    from sensorimotor.graspnet.infer import GraspDetector

    model = _randomized(GraspNet(SMALL), seed=3)
    path = export_model(model, tmp_path / "fused.onnx", size_px=32)
    calib = np.random.default_rng(0).normal(size=(4, 4, 32, 32)).astype(np.float32)
    root = logging.getLogger()
    level = root.level
    root.setLevel(logging.ERROR)  # the quantizer logs a line per normalization
    try:
        q8 = quantize_int8(path, tmp_path / "int8.onnx", calib)
        q8_all = quantize_int8(path, tmp_path / "int8_all.onnx", calib, float_first_conv=False)
    finally:
        root.setLevel(level)

    def reads_input_quantized(p):
        graph = onnx.load(str(p)).graph
        return any(n.op_type == "QuantizeLinear" and n.input[0] == graph.input[0].name
                   for n in graph.node)

    assert not reads_input_quantized(q8) and reads_input_quantized(q8_all)
    det = GraspDetector(q8, threads=1)
    assert det.session.get_modelmeta().custom_metadata_map["fused_tail"] == "true"
    with torch.no_grad():
        ref = model(torch.from_numpy(calib)).numpy()
    got = det.predict(calib)
    assert got.shape == ref.shape
    # 8-bit activations: close, not equal. A wrong graph would be off by the output scale
    # nearly everywhere; a right one is off by a few quantization steps, with rare pixels
    # further out (the maximum depends on the runtime's rounding, so it is not asserted:
    # onnxruntime 1.32 put one pixel of 4096 at 0.21 x the output's peak).
    err = np.abs(got - ref)
    assert np.percentile(err, 99) < 0.05 * np.abs(ref).max()
    # and the float first convolution is what makes it closer than the all-int8 model
    err_all = np.abs(GraspDetector(q8_all, threads=1).predict(calib) - ref)
    assert err.mean() < 0.75 * err_all.mean()
