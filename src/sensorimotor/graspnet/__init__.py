"""The grasp detection network: model, grasp rectangles, data, training, evaluation, export.

Wang et al., "Robot grasp detection based on a stable lightweight network", Chinese
Journal of Lasers 2023, and its GR-ConvNet baseline (Kumra et al., IROS 2020). Only the
network itself (:class:`GraspNet`, training, export) needs PyTorch (the ``train`` extra);
detection (:func:`detect`, :class:`~sensorimotor.graspnet.infer.GraspDetector`) needs only
ONNX Runtime.
"""

from sensorimotor._lazy import lazy_exports

# Public names and the submodule defining each: imported on first use, so that
# `import sensorimotor.graspnet` (and the command line's start-up) stays light.
_EXPORTS = {
    "DecodeOptions": "targets",
    "GRCONVNET16": "config",
    "GraspDetector": "infer",
    "GraspNet": "model",
    "GraspNetConfig": "config",
    "GraspPose": "rectangles",
    "GraspRectangle": "rectangles",
    "PAPER": "config",
    "PRESETS": "config",
    "WIDTH_SCALE_PX": "config",
    "decode_grasps": "targets",
    "detect": "infer",
    "draw_targets": "targets",
    "grasp_pose_from_rectangle": "rectangles",
    "rectangle_iou": "rectangles",
    "rectangle_matches": "rectangles",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
