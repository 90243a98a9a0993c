"""Export trained weights to ONNX for torch-free CPU inference with ONNX Runtime.

The exported graph takes ``input`` of shape (N, C, S, S) float32 (N dynamic, S fixed at
export) and returns ``maps`` of shape (N, 4, S, S). The network configuration and the
input size travel in the ONNX metadata (``graspnet_config``, ``input_size``), so
:mod:`sensorimotor.graspnet.infer` needs nothing else.

Export-time optimization (:func:`fuse_tail`, on by default): the network's last two
layers, the k x k convolution ``conv6`` and the 2x2 ``head`` on its replicate-padded
output, are linear with nothing between them, so they compose into one (k+1) x (k+1)
convolution with 4 output channels (0.32 instead of 1.05 GMAC at 224 x 224 for k = 9).
ONNX Runtime's blocked (NCHWc) CPU kernels pad output channels to a block of 8 or 16,
which would eat the gain on 4 channels, so the composed convolution runs as a stride-2
convolution whose 16 output channels are the four 2x2 output phases, then a pixel
shuffle (0.39 GMAC). The replicate padding is honoured exactly by recomputing the last
two rows and columns with the original layers.

Second rewrite (:func:`with_phase_upsampling`, on by default): each 4x4 stride-2 transposed
convolution of the decoder runs as one 2x2 convolution giving its four output phases,
interleaved by a pixel shuffle. ONNX Runtime's CPU ConvTranspose is a GEMM plus col2im
outside its blocked kernels and stays float in an int8 model; as a convolution it is
quantized too.

Both rewrites equal the original network up to float rounding (checked at every export).
Measured on the shipped model at 224 x 224 on the 2-core development CPU (interleaved
A/B, frame/s with 1 / 2 threads): plain export 16.6 / 28.8, fused tail 20.4 / 34.2,
both rewrites 20.7 / 35.4; int8 (:func:`quantize_int8`) of the plain export 30.5 / 43.6,
of the rewritten one 43.6 / 53.1.
"""

from __future__ import annotations

import copy
import json
import warnings
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from sensorimotor.graspnet.checkpoint import load_model
from sensorimotor.graspnet.model import GraspNet

__all__ = [
    "FusedTail",
    "PhaseConvTranspose",
    "export_model",
    "export_onnx",
    "fuse_tail",
    "quantize_int8",
    "with_phase_upsampling",
]

# Largest |fused - original| accepted at export, relative to 1 + max |original output|.
_FUSION_TOLERANCE = 1e-4


class FusedTail(nn.Module):
    """``head(pad_replicate(conv(z), bottom=1, right=1))`` as one exact, cheaper module.

    Parameters
    ----------
    conv : nn.Conv2d
        k x k convolution (k odd, stride 1, zero padding k // 2), C -> C' channels.
    head : nn.Conv2d
        2 x 2 convolution (stride 1, no padding), C' -> P channels, applied to ``conv``'s
        output padded by one replicated row and column at the bottom and right.

    Notes
    -----
    ``forward(z)`` takes z of shape (N, C, H, W), H, W >= 3, and returns (N, P, H, W).
    Away from the last row and column the two layers are one (k+1) x (k+1) convolution
    with zero padding, kernel ``Wc[p, c] = sum_o sum_(a,b) head[p, o, a, b] conv[o, c]``
    shifted by (a, b) (the full correlation composition), bias ``head_b + sum head *
    conv_b``. It runs as a stride-2 convolution with a (k+2) x (k+2) kernel and 4 P output
    channels, one per output phase (row parity, column parity), followed by a pixel
    shuffle: P C (k+2)^2 multiply-adds per output pixel instead of C' C k^2 + 4 P C'
    (7,744 instead of 20,992 for the paper's k = 9, C = C' = 16, P = 4), on channel
    counts that suit blocked CPU kernels.
    With symmetric padding k // 2 that convolution covers the first 2 floor((H - 1) / 2)
    rows (and likewise columns); the remaining one or two last rows and columns, where
    the replicate padding matters, are computed by ``conv`` on thin strips of z and then
    ``head`` on the replicate-padded strips, as the original network does.
    """

    def __init__(self, conv: nn.Conv2d, head: nn.Conv2d) -> None:
        super().__init__()
        k = conv.kernel_size[0]
        if (conv.kernel_size != (k, k) or k % 2 == 0 or conv.stride != (1, 1)
                or conv.padding != (k // 2, k // 2) or conv.dilation != (1, 1)
                or conv.groups != 1 or conv.padding_mode != "zeros"):
            raise ValueError(f"conv must be an odd square stride-1 'same' convolution, "
                             f"got {conv}")
        if (head.kernel_size != (2, 2) or head.stride != (1, 1) or head.padding != (0, 0)
                or head.dilation != (1, 1) or head.groups != 1
                or head.in_channels != conv.out_channels):
            raise ValueError(f"head must be a 2x2 stride-1 convolution without padding on "
                             f"conv's {conv.out_channels} channels, got {head}")
        self.radius = k // 2
        w6, wh = conv.weight.detach().double(), head.weight.detach().double()
        b6 = (conv.bias.detach().double() if conv.bias is not None
              else torch.zeros(conv.out_channels, dtype=torch.float64))
        bh = (head.bias.detach().double() if head.bias is not None
              else torch.zeros(head.out_channels, dtype=torch.float64))
        p, c = wh.shape[0], w6.shape[1]
        composed = torch.zeros(p, c, k + 1, k + 1, dtype=torch.float64)
        for a in range(2):
            for b in range(2):
                composed[:, :, a:a + k, b:b + k] += torch.einsum("po,ocuv->pcuv",
                                                                 wh[:, :, a, b], w6)
        phases = torch.zeros(p, 2, 2, c, k + 2, k + 2, dtype=torch.float64)
        for a in range(2):  # output (2m + a, 2n + b) = phase (a, b) at (m, n)
            for b in range(2):
                phases[:, a, b, :, a:a + k + 1, b:b + k + 1] = composed
        bias = bh + torch.einsum("poab,o->p", wh, b6)
        dtype = conv.weight.dtype
        self.register_buffer("phase_weight", phases.reshape(4 * p, c, k + 2, k + 2).to(dtype))
        self.register_buffer("phase_bias", bias.repeat_interleave(4).to(dtype))
        self.register_buffer("conv_weight", conv.weight.detach().clone())
        self.register_buffer("conv_bias", b6.to(dtype))
        self.register_buffer("head_weight", head.weight.detach().clone())
        self.register_buffer("head_bias", bh.to(dtype))

    def _edge(self, z: torch.Tensor, rows: int, cols: int) -> torch.Tensor:
        """The original two layers on the last ``rows`` rows (all columns) if ``rows``,
        else on the last ``cols`` columns (all rows): z's strip with the zeros the
        convolution's padding would read, ``conv`` without padding, then ``head``."""
        r = self.radius
        if rows:
            strip = z[..., max(z.shape[-2] - rows - r, 0):, :]
            need = rows + r - strip.shape[-2]  # rows above z the padding supplies
            strip = F.pad(strip, (r, r, need, r))
        else:
            strip = z[..., :, max(z.shape[-1] - cols - r, 0):]
            need = cols + r - strip.shape[-1]
            strip = F.pad(strip, (need, r, r, r))
        y = F.conv2d(strip, self.conv_weight, self.conv_bias)
        return F.conv2d(F.pad(y, (0, 1, 0, 1), mode="replicate"), self.head_weight,
                        self.head_bias)

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        height, width = z.shape[-2], z.shape[-1]
        if height < 3 or width < 3:
            raise ValueError(f"z must be at least 3x3, got {tuple(z.shape)}")
        inner = F.pixel_shuffle(F.conv2d(z, self.phase_weight, self.phase_bias, stride=2,
                                         padding=self.radius), 2)
        rows, cols = height - inner.shape[-2], width - inner.shape[-1]  # 1 or 2 each
        right = self._edge(z, 0, cols)[..., : height - rows, :]
        return torch.cat([torch.cat([inner, right], dim=-1), self._edge(z, rows, 0)],
                         dim=-2)


class _DropReplicatePad(nn.Module):
    """Stands in for ``GraspNet.head``, which receives ``conv6``'s output padded by one
    replicated row and column (``conv6`` itself replaced by the identity): undoes that
    padding and runs the fused tail."""

    def __init__(self, tail: FusedTail) -> None:
        super().__init__()
        self.tail = tail

    def forward(self, padded: torch.Tensor) -> torch.Tensor:
        return self.tail(padded[..., :-1, :-1])


def fuse_tail(model: GraspNet) -> GraspNet:
    """A copy of ``model`` (eval mode) whose ``conv6`` and ``head`` run as one
    :class:`FusedTail`; same outputs up to float rounding, about a third of the work of
    those two layers.

    The copy keeps :meth:`GraspNet.forward` (so input padding, normalization and cropping
    stay the model's own): its ``conv6`` becomes the identity and its ``head`` takes the
    replicate-padded input of the old ``conv6`` and drops the padding again (one cheap
    slice). Building the fusion in PyTorch rather than by surgery on the exported ONNX
    graph keeps it independent of the exporter's node names and lets
    :func:`export_model` check it against the original before writing anything.
    """
    fused = copy.deepcopy(model).eval()
    fused.head = _DropReplicatePad(FusedTail(model.conv6, model.head))
    fused.conv6 = nn.Identity()
    return fused


class PhaseConvTranspose(nn.Module):
    """A 4x4, stride-2, padding-1 ``nn.ConvTranspose2d`` as a convolution and a pixel shuffle.

    Parameters
    ----------
    up : nn.ConvTranspose2d
        C -> C' channels, kernel 4, stride 2, padding 1, no output padding or groups.

    Notes
    -----
    ``forward(x)`` takes (N, C, h, w) and returns (N, C', 2h, 2w), as ``up`` does.
    Output pixel (2m + a, 2n + b) of the transposed convolution reads the inputs at rows
    m - 1 + a + d and columns n - 1 + b + e, d, e in {0, 1}, through the kernel tap
    (3 - a - 2d, 3 - b - 2e). One 2x2 convolution with padding 1 and 4 C' output channels
    (one group per phase (a, b)) computes them all at (m + a, n + b); the phases are cut
    out with their offsets and interleaved. Same multiply-adds as ``up``.
    """

    def __init__(self, up: nn.ConvTranspose2d) -> None:
        super().__init__()
        if (up.kernel_size != (4, 4) or up.stride != (2, 2) or up.padding != (1, 1)
                or up.output_padding != (0, 0) or up.dilation != (1, 1) or up.groups != 1):
            raise ValueError(f"up must be a 4x4 stride-2 padding-1 transposed convolution, "
                             f"got {up}")
        w = up.weight.detach()  # (C, C', 4, 4)
        c, c_out = w.shape[:2]
        kernel = torch.zeros(c_out, 2, 2, c, 2, 2, dtype=w.dtype)
        for a in range(2):
            for b in range(2):
                for d in range(2):
                    for e in range(2):
                        kernel[:, a, b, :, d, e] = w[:, :, 3 - a - 2 * d, 3 - b - 2 * e].T
        bias = up.bias.detach() if up.bias is not None else torch.zeros(c_out, dtype=w.dtype)
        self.out_channels = c_out
        self.register_buffer("weight", kernel.reshape(4 * c_out, c, 2, 2))
        self.register_buffer("bias", bias.repeat_interleave(4).clone())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        n, h, w = x.shape[0], x.shape[-2], x.shape[-1]  # n: not -1, so the exporter
        y = F.conv2d(x, self.weight, self.bias, padding=1)  # keeps the channel count
        y = y.reshape(n, self.out_channels, 2, 2, h + 1, w + 1)  # (N, 4 C', h + 1, w + 1)
        phases = torch.stack([y[:, :, a, b, a:a + h, b:b + w] for a in range(2)
                              for b in range(2)], dim=2)
        return F.pixel_shuffle(phases.reshape(n, 4 * self.out_channels, h, w), 2)


def with_phase_upsampling(model: GraspNet) -> GraspNet:
    """A copy of ``model`` (eval mode) whose transposed convolutions ``up1``, ``up2`` run
    as :class:`PhaseConvTranspose`; same outputs up to float rounding."""
    out = copy.deepcopy(model).eval()
    out.up1, out.up2 = PhaseConvTranspose(model.up1), PhaseConvTranspose(model.up2)
    return out


def _check_fusion(model: GraspNet, fused: GraspNet, size_px: int) -> float:
    """Largest |fused - model| on a seeded random input; RuntimeError if not rounding."""
    gen = torch.Generator().manual_seed(0)
    x = torch.randn(2, model.config.in_channels, size_px, size_px, generator=gen)
    with torch.no_grad():
        ref, got = model(x), fused(x)
    error = float((got - ref).abs().max())
    if not error <= _FUSION_TOLERANCE * (1.0 + float(ref.abs().max())):
        raise RuntimeError(f"rewritten network differs from the original by {error:.3g}; "
                           "export with fuse=False, phase_upsampling=False and report this")
    return error


def export_model(model: GraspNet, out: Path, *, size_px: int = 224,
                 metadata: dict | None = None, fuse: bool = True,
                 phase_upsampling: bool = True) -> Path:
    """Write ``model`` as ONNX (opset 17) to ``out``; return the path.

    With ``fuse`` (default) the last two layers are exported as one :class:`FusedTail`
    (see :func:`fuse_tail`), with ``phase_upsampling`` (default) the transposed
    convolutions as :class:`PhaseConvTranspose`; the rewritten network is checked against
    the original on a random input first, and the metadata keys ``fused_tail`` and
    ``phase_upsampling`` record what was done.
    """
    import onnx

    if size_px < 4 or size_px % 4:
        raise ValueError(f"size_px must be a positive multiple of 4, got {size_px}")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    model = model.eval()
    net = with_phase_upsampling(model) if phase_upsampling else model
    net = fuse_tail(net) if fuse else net
    if net is not model:
        _check_fusion(model, net, size_px)
    x = torch.zeros(1, model.config.in_channels, size_px, size_px)
    tmp = out.with_suffix(".tmp.onnx")
    with warnings.catch_warnings():  # the TorchScript exporter's notes on constant folding
        warnings.simplefilter("ignore")
        torch.onnx.export(net, (x,), str(tmp), input_names=["input"],
                          output_names=["maps"],
                          dynamic_axes={"input": {0: "batch"}, "maps": {0: "batch"}},
                          opset_version=17, dynamo=False)
    proto = onnx.load(str(tmp))
    meta = {"graspnet_config": json.dumps(model.config.to_dict()),
            "input_size": str(size_px), "fused_tail": json.dumps(bool(fuse)),
            "phase_upsampling": json.dumps(bool(phase_upsampling)),
            **{k: json.dumps(v) for k, v in
                                           (metadata or {}).items()}}
    for key, value in meta.items():
        entry = proto.metadata_props.add()
        entry.key, entry.value = key, value
    onnx.save(proto, str(out))
    tmp.unlink(missing_ok=True)
    return out


def export_onnx(weights: Path, out: Path, *, size_px: int = 224) -> Path:
    """Export a safetensors weights file (config from its metadata) to ONNX."""
    return export_model(load_model(Path(weights)), out, size_px=size_px)


def quantize_int8(onnx_path: Path, out: Path, calibration: np.ndarray, *,
                  float_first_conv: bool = True) -> Path:
    """Static int8 quantization (QDQ, per-channel weights) calibrated on inputs (N, C, S, S).

    Uses :mod:`onnxruntime.quantization`; the metadata of ``onnx_path`` is kept. With
    ``float_first_conv`` (default) the convolution reading the network input stays float:
    ONNX Runtime's int8 kernel over only 4 input channels is slower than the float one
    (shipped model, 1 thread: 1.87x the float model's speed with it quantized, 2.07x
    without), and 8-bit RGB-D input loses a little more (mean map error against float
    0.0144 vs 0.0140 on held-out synthetic scenes; on random-normal input, largest error
    0.41 vs 0.09).
    """
    import onnx
    from onnxruntime.quantization import (
        CalibrationDataReader,
        QuantFormat,
        QuantType,
        quantize_static,
    )
    from onnxruntime.quantization.shape_inference import quant_pre_process

    class _Reader(CalibrationDataReader):
        def __init__(self, data: np.ndarray) -> None:
            self._it = iter([{"input": d[None].astype(np.float32)} for d in data])

        def get_next(self):
            return next(self._it, None)

    out = Path(out)
    pre = out.with_suffix(".pre.onnx")
    quant_pre_process(str(onnx_path), str(pre))
    graph = onnx.load(str(pre)).graph
    first = [n.name for n in graph.node if n.op_type == "Conv"
             and n.input[0] == graph.input[0].name] if float_first_conv else []
    quantize_static(str(pre), str(out), _Reader(calibration), quant_format=QuantFormat.QDQ,
                    per_channel=True, weight_type=QuantType.QInt8,
                    activation_type=QuantType.QUInt8, nodes_to_exclude=first)
    pre.unlink(missing_ok=True)
    src, dst = onnx.load(str(onnx_path)), onnx.load(str(out))
    del dst.metadata_props[:]
    for p in src.metadata_props:
        entry = dst.metadata_props.add()
        entry.key, entry.value = p.key, p.value
    onnx.save(dst, str(out))
    return out


def write_release(weights: Path, out_dir: Path, *, info: dict, crop_px: float = 320.0,
                  size_px: int = 224, name: str = "graspnet") -> dict[str, Path]:
    """Write the files shipped in the package: ``<name>.onnx`` (with the crop in its
    metadata), ``<name>.safetensors`` and ``<name>.json`` (``info``: how the weights were
    made and what they scored)."""
    out_dir = Path(out_dir)
    model = load_model(Path(weights))
    onnx_path = export_model(model, out_dir / f"{name}.onnx", size_px=size_px,
                             metadata={"crop_px": crop_px})
    from sensorimotor.graspnet.checkpoint import save_weights
    from sensorimotor.graspnet.model import count_parameters

    st_path = save_weights(model, out_dir / f"{name}.safetensors")
    st_path.chmod(0o644)
    meta = {"config": model.config.to_dict(), "parameters": count_parameters(model),
            "crop_px": crop_px, "input_size": size_px, **info}
    json_path = out_dir / f"{name}.json"
    json_path.write_text(json.dumps(meta, indent=2) + "\n")
    return {"onnx": onnx_path, "safetensors": st_path, "json": json_path}
