"""Export trained weights to ONNX for torch-free CPU inference with ONNX Runtime.

The exported graph takes ``input`` of shape (N, C, S, S) float32 (N dynamic, S fixed at
export) and returns ``maps`` of shape (N, 4, S, S). The network configuration and the
input size travel in the ONNX metadata (``graspnet_config``, ``input_size``), so
:mod:`sensorimotor.graspnet.infer` needs nothing else.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import torch

from sensorimotor.graspnet.checkpoint import load_model
from sensorimotor.graspnet.model import GraspNet

__all__ = ["export_model", "export_onnx", "quantize_int8"]


def export_model(model: GraspNet, out: Path, *, size_px: int = 224,
                 metadata: dict | None = None) -> Path:
    """Write ``model`` as ONNX (opset 17) to ``out``; return the path."""
    import onnx

    if size_px < 4 or size_px % 4:
        raise ValueError(f"size_px must be a positive multiple of 4, got {size_px}")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    model = model.eval()
    x = torch.zeros(1, model.config.in_channels, size_px, size_px)
    tmp = out.with_suffix(".tmp.onnx")
    with warnings.catch_warnings():  # the TorchScript exporter's notes on constant folding
        warnings.simplefilter("ignore")
        torch.onnx.export(model, (x,), str(tmp), input_names=["input"],
                          output_names=["maps"],
                          dynamic_axes={"input": {0: "batch"}, "maps": {0: "batch"}},
                          opset_version=17, dynamo=False)
    proto = onnx.load(str(tmp))
    meta = {"graspnet_config": json.dumps(model.config.to_dict()),
            "input_size": str(size_px), **{k: json.dumps(v) for k, v in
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


def quantize_int8(onnx_path: Path, out: Path, calibration: np.ndarray) -> Path:
    """Static int8 quantization (QDQ, per-channel weights) calibrated on inputs (N, C, S, S).

    Uses :mod:`onnxruntime.quantization`; the metadata of ``onnx_path`` is kept.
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
    quantize_static(str(pre), str(out), _Reader(calibration), quant_format=QuantFormat.QDQ,
                    per_channel=True, weight_type=QuantType.QInt8,
                    activation_type=QuantType.QUInt8)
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
