"""Grasp detection with ONNX Runtime on the CPU: no PyTorch needed.

:class:`GraspDetector` loads an ONNX model (by default the one shipped in
``sensorimotor/graspnet/weights/``), takes an RGB image and a depth image of any size,
crops the image-centre square of ``crop_px`` source pixels (default: the model's
training crop, clamped to the image's shorter side; never placed from labels), resizes
it to the network input, runs the network and decodes the best grasps, returned in
source-image pixels.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from sensorimotor.errors import InputError
from sensorimotor.graspnet.config import GraspNetConfig
from sensorimotor.graspnet.data import (
    CropOptions,
    GraspSample,
    clean_depth,
    crop_transform,
    find_cornell,
    find_jacquard,
    load_cornell,
    load_jacquard,
    network_input,
    read_depth,
    read_rgb,
    transform_rectangles,
    warp_sample,
)
from sensorimotor.graspnet.evaluate import EvalResult, evaluate
from sensorimotor.graspnet.rectangles import GraspRectangle
from sensorimotor.graspnet.targets import DecodeOptions, decode_grasps, smooth_maps

__all__ = [
    "DetectionResult",
    "GraspDetector",
    "default_weights",
    "detect",
    "detect_file",
    "evaluate_weights",
]

_SHIPPED = "graspnet.onnx"
_SHIPPED_INT8 = "graspnet_int8.onnx"


def default_weights(int8: bool = False) -> Path:
    """Path of the shipped ONNX model, or of its int8 quantization (faster, see
    ``graspnet.json`` for the accuracy of each)."""
    name = _SHIPPED_INT8 if int8 else _SHIPPED
    return Path(str(resources.files("sensorimotor.graspnet") / "weights" / name))


@dataclass(frozen=True)
class DetectionResult:
    """Grasps found in one image.

    Attributes
    ----------
    grasps : tuple of GraspRectangle
        Best first, in source-image pixels; empty when nothing is graspable.
    maps : ndarray of shape (4, S, S)
        Raw network output on the crop: quality, cos 2θ, sin 2θ, width / WIDTH_SCALE_PX.
    crop2image : ndarray of shape (2, 3)
        Affine map from crop pixels to source pixels.
    crop_rgb : ndarray of shape (S, S, 3), uint8
        The network's view.
    reason : str
        Why no grasp was found ("" when some were).
    """

    grasps: tuple[GraspRectangle, ...]
    maps: np.ndarray
    crop2image: np.ndarray
    crop_rgb: np.ndarray
    reason: str = ""
    crop_grasps: tuple[GraspRectangle, ...] = field(default_factory=tuple)

    def __bool__(self) -> bool:
        return bool(self.grasps)

    def to_dict(self) -> dict:
        """JSON-ready dictionary (grasps only)."""
        return {"grasps": [g.to_dict() for g in self.grasps], "reason": self.reason}


class GraspDetector:
    """An ONNX grasp network with its preprocessing and decoding.

    Parameters
    ----------
    weights : Path, optional
        ONNX file exported by :mod:`sensorimotor.graspnet.export` (default: shipped).
    threads : int
        ONNX Runtime intra-op threads.
    decode : DecodeOptions
        Peak finding settings.
    optimize : bool
        Enable all ONNX Runtime graph optimizations.
    """

    def __init__(self, weights: Path | None = None, *, threads: int = 2,
                 decode: DecodeOptions | None = None, optimize: bool = True) -> None:
        import onnxruntime as ort

        path = Path(weights) if weights is not None else default_weights()
        if not path.is_file():
            raise InputError(f"{path}: weights file not found")
        if path.suffix != ".onnx":
            raise InputError(f"{path}: detection needs an ONNX model (.onnx); export "
                             "safetensors weights with `sensorimotor grasp export`")
        if threads < 1:
            raise ValueError(f"threads must be >= 1, got {threads}")
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = threads
        opts.inter_op_num_threads = 1
        opts.graph_optimization_level = (ort.GraphOptimizationLevel.ORT_ENABLE_ALL if optimize
                                         else ort.GraphOptimizationLevel.ORT_DISABLE_ALL)
        opts.log_severity_level = 3
        try:
            self.session = ort.InferenceSession(str(path), opts,
                                                providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime raises its own exception types
            raise InputError(f"{path}: not a loadable ONNX model ({exc})") from None
        meta = self.session.get_modelmeta().custom_metadata_map
        if "graspnet_config" not in meta:
            raise InputError(f"{path}: ONNX model without graspnet metadata "
                             "(export it with `sensorimotor grasp export`)")
        self.path = path
        self.config = GraspNetConfig.from_dict(json.loads(meta["graspnet_config"]))
        self.size_px = int(meta.get("input_size", self.config.input_size))
        self.crop_px = float(json.loads(meta["crop_px"])) if "crop_px" in meta else 320.0
        self.decode = decode or DecodeOptions()
        self.input_name = self.session.get_inputs()[0].name

    def predict(self, x: np.ndarray) -> np.ndarray:
        """Raw maps (4, S, S) for one network input (C, S, S) (or (N, 4, S, S) batched)."""
        x = np.asarray(x, dtype=np.float32)
        single = x.ndim == 3
        if single:
            x = x[None]
        expected = (self.config.in_channels, self.size_px, self.size_px)
        if x.ndim != 4 or x.shape[1:] != expected:
            raise ValueError(f"x must have shape (N, *{expected}), got {x.shape}")
        out = self.session.run(None, {self.input_name: x})[0]
        return out[0] if single else out

    def crop_options(self, image_size: tuple[int, int], crop_px: float | None) -> CropOptions:
        """The crop for an image of (width, height)."""
        side = crop_px if crop_px is not None else min(self.crop_px, *image_size)
        return CropOptions(crop_px=float(side), size_px=self.size_px)

    def detect(self, rgb: np.ndarray, depth: np.ndarray | None = None, *,
               n_grasps: int = 3, crop_px: float | None = None) -> DetectionResult:
        """Detect grasps in an RGB image (H, W, 3) uint8 and a depth image (H, W) in m."""
        rgb = np.asarray(rgb)
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ValueError(f"rgb must be uint8 of shape (H, W, 3), got {rgb.dtype} "
                             f"{rgb.shape}")
        needs_depth = self.config.inputs in ("rgbd", "depth")
        if depth is None:
            if needs_depth:
                raise InputError(f"depth: the model takes {self.config.inputs.upper()} input; "
                                 "give a depth image (--depth)")
            depth = np.ones(rgb.shape[:2], np.float32)
        depth = clean_depth(np.asarray(depth, dtype=np.float32), name="depth")
        if depth.shape != rgb.shape[:2]:
            raise ValueError(f"depth must have the image's shape {rgb.shape[:2]}, "
                             f"got {depth.shape}")
        crop = self.crop_options((rgb.shape[1], rgb.shape[0]), crop_px)
        affine = crop_transform((rgb.shape[1], rgb.shape[0]), crop)
        view = warp_sample(GraspSample(rgb, depth), affine, crop.size_px)
        maps = self.predict(network_input(view.rgb, view.depth, self.config.inputs))
        found = decode_grasps(maps, n_grasps, self.decode)
        inverse = np.linalg.inv(np.vstack([affine, [0, 0, 1]]))[:2]
        grasps = []
        for g, back in zip(found, transform_rectangles(found, inverse), strict=True):
            grasps.append(GraspRectangle(back.center_uv, back.angle, back.width_px,
                                         back.jaw_px, g.quality))
        reason = "" if grasps else (f"no pixel's grasp quality reaches "
                                    f"{self.decode.min_quality} (max "
                                    f"{float(smooth_maps(maps, self.decode)[0].max()):.2f})")
        return DetectionResult(tuple(grasps), maps, inverse, view.rgb, reason, tuple(found))


def detect(rgb: np.ndarray, depth: np.ndarray | None = None, *, n_grasps: int = 3,
           weights: Path | None = None, threads: int = 2) -> DetectionResult:
    """One-shot :meth:`GraspDetector.detect` with the shipped (or given) model."""
    return GraspDetector(weights, threads=threads).detect(rgb, depth, n_grasps=n_grasps)


def detect_file(image: Path, *, depth: Path | None = None, weights: Path | None = None,
                n_grasps: int = 3, crop_px: float | None = None,
                threads: int = 2) -> DetectionResult:
    """Detect grasps in image files (for the command line)."""
    rgb = read_rgb(Path(image))
    d = read_depth(Path(depth)) if depth is not None else None
    if d is not None and d.shape != rgb.shape[:2]:
        raise InputError(f"{depth}: depth size {d.shape} differs from {image}'s "
                         f"{rgb.shape[:2]}")
    detector = GraspDetector(weights, threads=threads)
    return detector.detect(rgb, d, n_grasps=n_grasps, crop_px=crop_px)


def _predictor(weights: Path | None, threads: int):
    path = Path(weights) if weights is not None else default_weights()
    if path.suffix == ".safetensors":
        import torch

        from sensorimotor.graspnet.checkpoint import load_model

        torch.set_num_threads(threads)
        model = load_model(path)

        def predict(x: np.ndarray) -> np.ndarray:
            with torch.no_grad():
                return model(torch.from_numpy(x)[None])[0].numpy()

        return predict, model.config, 224
    det = GraspDetector(path, threads=threads)
    return det.predict, det.config, det.size_px


def evaluate_weights(data: Path, fmt: str = "cornell", *, weights: Path | None = None,
                     include: Sequence[str] = (), exclude: Sequence[str] = (),
                     crop_px: float | None = None, threads: int = 2) -> EvalResult:
    """Rectangle-metric accuracy of a model (ONNX or safetensors) on a data folder."""
    import fnmatch

    if fmt == "cornell":
        files, suffix, loader = find_cornell(data), "cpos.txt", load_cornell
    elif fmt == "jacquard":
        files, suffix, loader = find_jacquard(data), "_grasps.txt", load_jacquard
    else:
        raise ValueError(f"format must be cornell or jacquard, got {fmt!r}")
    samples = []
    for f in files:
        name = f.name[: -len(suffix)]
        if include and not any(fnmatch.fnmatch(name, p) for p in include):
            continue
        if any(fnmatch.fnmatch(name, p) for p in exclude):
            continue
        samples.append(loader(f))
    if not samples:
        raise InputError(f"{data}: no images left after --include/--exclude")
    predict, config, size = _predictor(weights, threads)
    side = crop_px if crop_px is not None else (320.0 if fmt == "cornell" else 1024.0)
    return evaluate(predict, samples, crop=CropOptions(crop_px=side, size_px=size),
                    inputs=config.inputs)
