"""Camera geometry shared by every skill that looks at the world.

Pinhole model with OpenCV distortion (:class:`CameraModel`), rigs of N cameras with
poses (:class:`CameraRig`), triangulation, image and calibration file I/O, and automatic
chessboard calibration (:mod:`sensorimotor.camera.calibration`).

Conventions: pixels ``uv`` = (column, row) with the origin at the centre of the top-left
pixel; camera frame x right, y down, z forward; ``cam2world`` maps camera coordinates
into the world frame.
"""

from sensorimotor.camera.io import read_image
from sensorimotor.camera.model import (
    CameraModel,
    Viewline,
    distort_normalized,
    undistort_normalized,
)
from sensorimotor.camera.rig import CameraRig, invert_transform
from sensorimotor.camera.triangulation import (
    Midpoint,
    reprojection_errors,
    triangulate_dlt,
    triangulate_midpoint,
)

__all__ = [
    "CameraModel",
    "CameraRig",
    "Midpoint",
    "Viewline",
    "distort_normalized",
    "invert_transform",
    "read_image",
    "reprojection_errors",
    "triangulate_dlt",
    "triangulate_midpoint",
    "undistort_normalized",
]
