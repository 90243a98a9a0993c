"""Camera geometry shared by every skill that looks at the world.

Pinhole model with OpenCV distortion (:class:`CameraModel`), rigs of N cameras with
poses (:class:`CameraRig`), triangulation, image and calibration file I/O, and automatic
chessboard calibration (:mod:`sensorimotor.camera.calibration`).

Conventions: pixels ``uv`` = (column, row) with the origin at the centre of the top-left
pixel; camera frame x right, y down, z forward; ``cam2world`` maps camera coordinates
into the world frame.
"""

from sensorimotor._lazy import lazy_exports

# Public names and the submodule defining each: imported on first use, so that
# `import sensorimotor.camera` (and the command line's start-up) stays light.
_EXPORTS = {
    "BoardSpec": "calibration",
    "Detection": "calibration",
    "DetectionReport": "calibration",
    "DetectionOptions": "calibration",
    "CalibrationOptions": "calibration",
    "MonoCalibration": "calibration",
    "StereoCalibration": "calibration",
    "ExtrinsicsEstimate": "calibration",
    "detect_chessboard": "calibration",
    "detect_all": "calibration",
    "calibrate_mono": "calibration",
    "calibrate_stereo": "calibration",
    "extrinsics_kabsch": "calibration",
    "extrinsics_nelder_mead": "calibration",
    "CameraModel": "model",
    "CameraRig": "rig",
    "Midpoint": "triangulation",
    "Viewline": "model",
    "distort_normalized": "model",
    "invert_transform": "rig",
    "read_image": "io",
    "reprojection_errors": "triangulation",
    "triangulate_dlt": "triangulation",
    "triangulate_midpoint": "triangulation",
    "undistort_normalized": "model",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
