"""Grasp rectangles, the Cornell 4-corner form, exact polygon IoU and the rectangle metric.

A grasp rectangle (Jiang, Moseson and Saxena, ICRA 2011) is a parallel-jaw grasp seen
from above: centre ``uv`` (column, row) in pixels, the angle of the opening direction
(radians, from the +u axis towards +v, wrapped to [-π/2, π/2)), the opening width and
the jaw size, both in pixels. The Cornell files give 4 corners: the first edge (p0 to
p1) runs along the opening, the second (p1 to p2) along the jaw.

The rectangle metric (Jiang et al. 2011; Lenz et al. 2015): a predicted grasp is correct
when its angle is within 30° of a ground-truth rectangle's and their Jaccard index
(intersection over union of the two polygons, computed exactly with shapely) exceeds a
threshold, 0.25 by convention.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from shapely.geometry import Polygon

__all__ = [
    "GraspPose",
    "GraspRectangle",
    "angle_difference",
    "corners_to_rectangle",
    "grasp_pose_from_rectangle",
    "rectangle_iou",
    "rectangle_matches",
    "rectangle_to_corners",
    "wrap_angle",
]


def wrap_angle(angle: np.ndarray | float) -> np.ndarray | float:
    """Wrap a grasp angle (a parallel jaw is symmetric under a half turn) to [-π/2, π/2)."""
    return (np.asarray(angle) + np.pi / 2) % np.pi - np.pi / 2


def angle_difference(a: np.ndarray | float, b: np.ndarray | float) -> np.ndarray | float:
    """Unsigned difference of two grasp angles modulo π, in [0, π/2] radians."""
    return np.abs(wrap_angle(np.asarray(a) - np.asarray(b)))


@dataclass(frozen=True)
class GraspRectangle:
    """A parallel-jaw grasp in an image.

    Attributes
    ----------
    center_uv : ndarray of shape (2,)
        Centre (column, row) in pixels.
    angle : float
        Direction of the opening from +u towards +v, radians in [-π/2, π/2).
    width_px : float
        Gripper opening (length of the edge p0-p1), pixels, > 0.
    jaw_px : float
        Jaw size (length of the edge p1-p2), pixels, > 0.
    quality : float
        Score of a predicted grasp (1.0 for a label).
    """

    center_uv: np.ndarray
    angle: float
    width_px: float
    jaw_px: float
    quality: float = 1.0

    def __post_init__(self) -> None:
        center = np.asarray(self.center_uv, dtype=float).reshape(-1)
        if center.shape != (2,) or not np.all(np.isfinite(center)):
            raise ValueError(f"center_uv must be 2 finite numbers, got {self.center_uv!r}")
        if not np.isfinite(self.angle):
            raise ValueError(f"angle must be finite, got {self.angle!r}")
        if not (np.isfinite(self.width_px) and self.width_px > 0):
            raise ValueError(f"width_px must be positive, got {self.width_px!r}")
        if not (np.isfinite(self.jaw_px) and self.jaw_px > 0):
            raise ValueError(f"jaw_px must be positive, got {self.jaw_px!r}")
        object.__setattr__(self, "center_uv", center)
        object.__setattr__(self, "angle", float(wrap_angle(float(self.angle))))
        object.__setattr__(self, "width_px", float(self.width_px))
        object.__setattr__(self, "jaw_px", float(self.jaw_px))
        object.__setattr__(self, "quality", float(self.quality))

    @classmethod
    def from_corners(cls, corners: np.ndarray) -> GraspRectangle:
        """From the Cornell 4-corner form, an array of shape (4, 2) of (u, v)."""
        return corners_to_rectangle(corners)

    def corners(self) -> np.ndarray:
        """The 4 corners (4, 2) in the Cornell order (p0-p1 along the opening)."""
        return rectangle_to_corners(self)

    def polygon(self) -> Polygon:
        """The rectangle as a shapely polygon."""
        return Polygon(self.corners())

    def to_dict(self) -> dict[str, float | list[float]]:
        """JSON-ready dictionary."""
        return {"center_uv": self.center_uv.tolist(), "angle": self.angle,
                "angle_deg": float(np.degrees(self.angle)), "width_px": self.width_px,
                "jaw_px": self.jaw_px, "quality": self.quality}


def corners_to_rectangle(corners: np.ndarray) -> GraspRectangle:
    """Grasp rectangle from 4 corners (4, 2) (u, v), p0-p1 along the opening.

    Raises ValueError if ``corners`` has the wrong shape, holds NaN, or is degenerate.
    """
    p = np.asarray(corners, dtype=float)
    if p.shape != (4, 2):
        raise ValueError(f"corners must have shape (4, 2), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("corners contain NaN or infinite coordinates")
    opening = p[1] - p[0]
    jaw = p[2] - p[1]
    width = float(np.hypot(*opening))
    jaw_px = float(np.hypot(*jaw))
    if width <= 0 or jaw_px <= 0:
        raise ValueError(f"corners are degenerate (opening {width} px, jaw {jaw_px} px)")
    angle = float(np.arctan2(opening[1], opening[0]))
    return GraspRectangle(p.mean(axis=0), angle, width, jaw_px)


def rectangle_to_corners(rect: GraspRectangle) -> np.ndarray:
    """The 4 corners (4, 2) of ``rect`` in the Cornell order (p0-p1 along the opening)."""
    d = 0.5 * rect.width_px * np.array([np.cos(rect.angle), np.sin(rect.angle)])
    n = 0.5 * rect.jaw_px * np.array([-np.sin(rect.angle), np.cos(rect.angle)])
    c = rect.center_uv
    return np.stack([c - d - n, c + d - n, c + d + n, c - d + n])


def rectangle_iou(a: GraspRectangle, b: GraspRectangle) -> float:
    """Jaccard index (intersection over union) of two rectangles, exact polygon areas."""
    pa, pb = a.polygon(), b.polygon()
    inter = pa.intersection(pb).area
    union = pa.area + pb.area - inter
    return float(inter / union) if union > 0 else 0.0


def rectangle_matches(pred: GraspRectangle, truth: Sequence[GraspRectangle], *,
                      iou_threshold: float = 0.25,
                      max_angle: float = np.radians(30.0)) -> bool:
    """Whether ``pred`` is correct under the rectangle metric.

    True when, for some ground-truth rectangle, the angle difference (mod π) is below
    ``max_angle`` (radians, default 30°) and the IoU is above ``iou_threshold``.
    """
    if not 0.0 <= iou_threshold < 1.0:
        raise ValueError(f"iou_threshold must be in [0, 1), got {iou_threshold}")
    for gt in truth:
        if angle_difference(pred.angle, gt.angle) < max_angle and \
                rectangle_iou(pred, gt) > iou_threshold:
            return True
    return False


@dataclass(frozen=True)
class GraspPose:
    """A parallel-jaw grasp for a robot, in the camera frame (x right, y down, z forward).

    Attributes
    ----------
    position : ndarray of shape (3,)
        Grasp centre in metres, camera frame.
    rotation : ndarray of shape (3, 3)
        Gripper orientation (gripper2cam): column 0 = opening direction, column 2 = approach
        (the camera's viewing direction, top-down).
    width : float
        Gripper opening, metres.
    quality : float
        Score of the grasp.
    """

    position: np.ndarray
    rotation: np.ndarray
    width: float
    quality: float = 1.0

    def __post_init__(self) -> None:
        position = np.asarray(self.position, dtype=float)
        rotation = np.asarray(self.rotation, dtype=float)
        if position.shape != (3,):
            raise ValueError(f"position must have shape (3,), got {position.shape}")
        if rotation.shape != (3, 3):
            raise ValueError(f"rotation must have shape (3, 3), got {rotation.shape}")
        if not np.isfinite(self.width) or self.width < 0:
            raise ValueError(f"width must be non-negative, got {self.width}")
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "rotation", rotation)

    def gripper2cam(self) -> np.ndarray:
        """The 4x4 homogeneous transform from the gripper frame to the camera frame."""
        t = np.eye(4)
        t[:3, :3] = self.rotation
        t[:3, 3] = self.position
        return t


def grasp_pose_from_rectangle(rect: GraspRectangle, depth: np.ndarray, camera) -> GraspPose:
    """3D grasp from an image rectangle, a depth image (H, W) in metres and a camera.

    ``camera`` is a :class:`sensorimotor.camera.CameraModel` (anything with ``backproject``
    and ``normalize``). The centre depth is the median of valid depth in a small window.
    """
    depth = np.asarray(depth, dtype=float)
    if depth.ndim != 2:
        raise ValueError(f"depth must have shape (H, W), got {depth.shape}")
    u, v = np.round(rect.center_uv).astype(int)
    h, w = depth.shape
    window = depth[max(v - 2, 0):min(v + 3, h), max(u - 2, 0):min(u + 3, w)]
    valid = window[np.isfinite(window) & (window > 0)]
    if valid.size == 0:
        raise ValueError(f"depth: no valid depth near the grasp centre {rect.center_uv}")
    z = float(np.median(valid))
    d = 0.5 * rect.width_px * np.array([np.cos(rect.angle), np.sin(rect.angle)])
    uv = np.stack([rect.center_uv, rect.center_uv - d, rect.center_uv + d])
    pts = camera.backproject(uv, np.full(3, z))
    x_axis = pts[2] - pts[1]
    width = float(np.linalg.norm(x_axis))
    x_axis = x_axis / width if width > 0 else np.array([1.0, 0.0, 0.0])
    z_axis = np.array([0.0, 0.0, 1.0])
    x_axis = x_axis - z_axis * (x_axis @ z_axis)
    x_axis /= np.linalg.norm(x_axis)
    rotation = np.stack([x_axis, np.cross(z_axis, x_axis), z_axis], axis=1)
    return GraspPose(pts[0], rotation, width, rect.quality)
