"""The rectangle metric over a data set, at the IoU thresholds of Wang et al. 2023 Table 1.

An image is a success at threshold t when its top decoded grasp is within 30° of some
ground-truth rectangle and their IoU (exact polygon intersection) exceeds t (Jiang et
al. 2011; Lenz et al. 2015). Images are cropped as in
:func:`sensorimotor.graspnet.data.prepare_sample` (a fixed image-centre crop that does
not look at the labels); ground truth is compared in the network-input pixels.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from sensorimotor.graspnet.data import CropOptions, GraspSample, prepare_sample
from sensorimotor.graspnet.rectangles import GraspRectangle, rectangle_matches
from sensorimotor.graspnet.targets import DecodeOptions, decode_grasps

__all__ = ["IOU_THRESHOLDS", "EvalResult", "evaluate", "image_success"]

IOU_THRESHOLDS = (0.25, 0.30, 0.35, 0.40, 0.45, 0.50)
_CROP = CropOptions()
_DECODE = DecodeOptions()


@dataclass(frozen=True)
class EvalResult:
    """Accuracy of the top grasp per image at each IoU threshold."""

    thresholds: tuple[float, ...]
    accuracy: tuple[float, ...]  # fraction of successful images, per threshold
    n_images: int
    names: tuple[str, ...] = field(default_factory=tuple)
    success: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), bool))  # (N, T)

    def at(self, threshold: float) -> float:
        """Accuracy at one of the thresholds."""
        for t, a in zip(self.thresholds, self.accuracy, strict=True):
            if abs(t - threshold) < 1e-9:
                return a
        raise ValueError(f"threshold {threshold} not evaluated (have {self.thresholds})")

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return {"n_images": self.n_images,
                "accuracy": {f"{t:.2f}": a for t, a in
                             zip(self.thresholds, self.accuracy, strict=True)},
                "failed_at_0.25": [n for n, s in zip(self.names, self.success[:, 0],
                                                     strict=True) if not s]
                if self.success.size else []}


def image_success(pred: Sequence[GraspRectangle], truth: Sequence[GraspRectangle],
                  thresholds: Sequence[float] = IOU_THRESHOLDS) -> np.ndarray:
    """Per-threshold success (T,) of the top predicted grasp (``pred[0]``)."""
    if not pred or not truth:
        return np.zeros(len(thresholds), bool)
    return np.array([rectangle_matches(pred[0], truth, iou_threshold=t) for t in thresholds])


def evaluate(predict: Callable[[np.ndarray], np.ndarray], samples: Sequence[GraspSample], *,
             crop: CropOptions = _CROP, inputs: str = "rgbd",
             decode: DecodeOptions = _DECODE,
             thresholds: Sequence[float] = IOU_THRESHOLDS) -> EvalResult:
    """Rectangle-metric accuracy of ``predict`` on ``samples``.

    Parameters
    ----------
    predict : callable
        Maps a network input (C, S, S) float32 to raw maps (4, S, S).
    samples : sequence of GraspSample
        Images with ground truth in source pixels (cropped here, no augmentation).
    """
    if not samples:
        raise ValueError("samples is empty")
    success, names = [], []
    for sample in samples:
        x, cropped = prepare_sample(sample, crop, inputs=inputs)
        maps = np.asarray(predict(x))
        pred = decode_grasps(maps, 1, decode)
        success.append(image_success(pred, cropped.rects, thresholds))
        names.append(sample.name)
    success_arr = np.array(success, bool).reshape(len(samples), len(thresholds))
    return EvalResult(tuple(float(t) for t in thresholds),
                      tuple(float(a) for a in success_arr.mean(axis=0)), len(samples),
                      tuple(names), success_arr)
