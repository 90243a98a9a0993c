"""The grasp detection network: model, grasp rectangles, data, training, evaluation, export.

Wang et al., "Robot grasp detection based on a stable lightweight network", Chinese
Journal of Lasers 2023, and its GR-ConvNet baseline (Kumra et al., IROS 2020). The names
below import without PyTorch; the network itself (:class:`GraspNet`, training, export)
needs the ``train`` extra, and detection (:func:`detect`) needs only ONNX Runtime.
"""

from __future__ import annotations

from typing import Any

from sensorimotor.graspnet.config import (
    GRCONVNET16,
    PAPER,
    PRESETS,
    WIDTH_SCALE_PX,
    GraspNetConfig,
)
from sensorimotor.graspnet.rectangles import (
    GraspPose,
    GraspRectangle,
    grasp_pose_from_rectangle,
    rectangle_iou,
    rectangle_matches,
)
from sensorimotor.graspnet.targets import DecodeOptions, decode_grasps, draw_targets

__all__ = [
    "GRCONVNET16",
    "PAPER",
    "PRESETS",
    "WIDTH_SCALE_PX",
    "DecodeOptions",
    "GraspNet",
    "GraspNetConfig",
    "GraspPose",
    "GraspRectangle",
    "decode_grasps",
    "detect",
    "draw_targets",
    "grasp_pose_from_rectangle",
    "rectangle_iou",
    "rectangle_matches",
]

_LAZY = {"GraspNet": "sensorimotor.graspnet.model", "detect": "sensorimotor.graspnet.infer"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'sensorimotor.graspnet' has no attribute {name!r}")
