"""The pinhole camera with OpenCV's lens distortion.

Conventions, used everywhere in the package:

- Pixels are ``uv`` = (column, row), origin at the **centre** of the top-left pixel, so
  the pixel (0, 0) covers [-0.5, 0.5] x [-0.5, 0.5] (OpenCV's convention).
- The camera frame is OpenCV's: x to the right, y down, z forward along the optical axis.
- Normalised coordinates are ``xy`` = (x / z, y / z) of a camera-frame point, before
  distortion (``undistorted``) or after (``distorted``).
- Distortion follows OpenCV's rational model (Brown-Conrady radial and tangential, with
  the optional rational denominator): ``dist`` holds 0, 4, 5 or 8 coefficients
  ``k1 k2 p1 p2 [k3 [k4 k5 k6]]``. The forward model is written here in NumPy (it is
  checked against ``cv2.projectPoints``); the inverse has no closed form and is solved
  iteratively by ``cv2.undistortPoints`` run to convergence.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["CameraModel", "Viewline", "distort_normalized", "undistort_normalized"]

_DIST_SIZES = (0, 4, 5, 8)


def _as_points(a: ArrayLike, dim: int, name: str) -> NDArray[np.float64]:
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim == 1 and arr.shape[0] == dim:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != dim:
        raise ValueError(f"{name}: expected shape (N, {dim}), got {np.shape(a)}")
    return arr


def _padded_dist(dist: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.zeros(8)
    out[: dist.size] = dist
    return out


def distort_normalized(xy: ArrayLike, dist: ArrayLike) -> NDArray[np.float64]:
    """Apply OpenCV's lens distortion to undistorted normalised coordinates.

    Parameters
    ----------
    xy : array_like of shape (N, 2)
        Undistorted normalised coordinates (x/z, y/z).
    dist : array_like of shape (0,), (4,), (5,) or (8,)
        ``k1 k2 p1 p2 [k3 [k4 k5 k6]]``.

    Returns
    -------
    ndarray of shape (N, 2)
        Distorted normalised coordinates (OpenCV ``projectPoints`` before the matrix K).
    """
    xy = _as_points(xy, 2, "xy")
    d = np.asarray(dist, dtype=np.float64).ravel()
    if d.size == 0:
        return xy.copy()
    k1, k2, p1, p2, k3, k4, k5, k6 = _padded_dist(d).tolist()
    if xy.shape[0] <= 4:
        # a tracker projects one or two points per call: Python floats take 3 us where the
        # ~30 NumPy calls below take 25 (the same expressions, so the same result)
        out = np.empty_like(xy)
        for i, (x, y) in enumerate(xy.tolist()):
            r2 = x * x + y * y
            r4 = r2 * r2
            r6 = r4 * r2
            radial = (1 + k1 * r2 + k2 * r4 + k3 * r6) / (1 + k4 * r2 + k5 * r4 + k6 * r6)
            out[i, 0] = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
            out[i, 1] = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        return out
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    r4 = r2 * r2
    r6 = r4 * r2
    radial = (1 + k1 * r2 + k2 * r4 + k3 * r6) / (1 + k4 * r2 + k5 * r4 + k6 * r6)
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return np.stack([xd, yd], axis=1)


def undistort_normalized(xy_distorted: ArrayLike, dist: ArrayLike, *,
                         iterations: int = 50, tol: float = 1e-15) -> NDArray[np.float64]:
    """Invert :func:`distort_normalized`.

    OpenCV's ``undistortPoints`` with a termination criterion (``iterations``, ``tol``)
    rather than its default of five fixed-point iterations, which leaves errors of tenths
    of a pixel near the corners of strongly distorted images; with the criterion it
    inverts the 4, 5 and 8 coefficient models to 1e-14 (tested) at about 5 µs per call.

    Returns
    -------
    ndarray of shape (N, 2)
        NaN rows stay NaN.
    """
    import cv2

    target = _as_points(xy_distorted, 2, "xy_distorted")
    d = np.asarray(dist, dtype=np.float64).ravel()
    if d.size == 0 or not np.any(d) or target.shape[0] == 0:
        return target.copy()
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, iterations, tol)
    out = cv2.undistortPoints(np.ascontiguousarray(target).reshape(-1, 1, 2), _EYE3, d,
                              None, None, None, criteria)
    return out.reshape(-1, 2).astype(np.float64)


_EYE3 = np.eye(3)


@dataclass(frozen=True)
class Viewline:
    """Rays through pixels: ``origin + s * direction`` for s >= 0.

    Attributes
    ----------
    origin : ndarray of shape (N, 3)
        The camera's centre (the same for every row), in the frame asked for.
    direction : ndarray of shape (N, 3)
        Unit directions.
    """

    origin: NDArray[np.float64]
    direction: NDArray[np.float64]

    def __post_init__(self) -> None:
        if self.origin.shape != self.direction.shape or self.origin.shape[-1] != 3:
            raise ValueError("Viewline: origin and direction must both have shape (N, 3)")

    def __len__(self) -> int:
        return self.origin.shape[0]


@dataclass(frozen=True)
class CameraModel:
    """A pinhole camera with OpenCV distortion.

    Attributes
    ----------
    K : ndarray of shape (3, 3)
        Intrinsic matrix ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]`` in pixels.
    image_size : tuple of int
        (width, height) in pixels.
    dist : ndarray of shape (0,), (4,), (5,) or (8,)
        OpenCV distortion coefficients ``k1 k2 p1 p2 [k3 [k4 k5 k6]]``.
    """

    K: NDArray[np.float64]
    image_size: tuple[int, int]
    dist: NDArray[np.float64] = field(default_factory=lambda: np.zeros(5))

    def __post_init__(self) -> None:
        K = np.array(self.K, dtype=np.float64)
        if K.shape != (3, 3):
            raise ValueError(f"K: expected shape (3, 3), got {K.shape}")
        if not np.all(np.isfinite(K)):
            raise ValueError("K: all entries must be finite")
        if K[0, 0] <= 0 or K[1, 1] <= 0:
            raise ValueError(f"K: focal lengths must be positive, got fx={K[0, 0]}, "
                             f"fy={K[1, 1]}")
        if not np.allclose(K[2], [0.0, 0.0, 1.0]) or K[1, 0] != 0:
            raise ValueError("K: expected an upper-triangular matrix with last row [0, 0, 1]")
        dist = np.array(self.dist, dtype=np.float64).ravel()
        if dist.size not in _DIST_SIZES:
            raise ValueError(f"dist: expected 0, 4, 5 or 8 coefficients, got {dist.size}")
        if not np.all(np.isfinite(dist)):
            raise ValueError("dist: all coefficients must be finite")
        size = tuple(int(s) for s in self.image_size)
        if len(size) != 2 or min(size) <= 0:
            raise ValueError(f"image_size: expected (width, height) > 0, got {self.image_size}")
        K.setflags(write=False)
        dist.setflags(write=False)
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "dist", dist)
        object.__setattr__(self, "image_size", size)

    # -- construction -------------------------------------------------------------------
    @classmethod
    def from_intrinsics(cls, fx: float, fy: float, cx: float, cy: float,
                        image_size: tuple[int, int], dist: ArrayLike | None = None,
                        skew: float = 0.0) -> CameraModel:
        """A camera from its focal lengths and principal point (pixels)."""
        K = np.array([[fx, skew, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])
        return cls(K=K, image_size=image_size,
                   dist=np.zeros(5) if dist is None else np.asarray(dist, dtype=np.float64))

    @property
    def fx(self) -> float:
        return float(self.K[0, 0])

    @property
    def fy(self) -> float:
        return float(self.K[1, 1])

    @property
    def cx(self) -> float:
        return float(self.K[0, 2])

    @property
    def cy(self) -> float:
        return float(self.K[1, 2])

    @property
    def width(self) -> int:
        return self.image_size[0]

    @property
    def height(self) -> int:
        return self.image_size[1]

    # -- geometry -------------------------------------------------------------------------
    def normalized_to_pixels(self, xy: ArrayLike, *, distort: bool = True) -> NDArray[np.float64]:
        """Undistorted normalised coordinates (N, 2) to pixels (N, 2)."""
        xy = _as_points(xy, 2, "xy")
        if distort:
            xy = distort_normalized(xy, self.dist)
        K = self.K
        u = K[0, 0] * xy[:, 0] + K[0, 1] * xy[:, 1] + K[0, 2]
        v = K[1, 1] * xy[:, 1] + K[1, 2]
        return np.stack([u, v], axis=1)

    def project(self, points_cam: ArrayLike) -> NDArray[np.float64]:
        """Project camera-frame points to pixels, with distortion.

        Parameters
        ----------
        points_cam : array_like of shape (N, 3)

        Returns
        -------
        ndarray of shape (N, 2)
            ``uv``; rows are NaN for points on or behind the camera plane (z <= 0).
        """
        p = _as_points(points_cam, 3, "points_cam")
        z = p[:, 2:]
        # divide only in front of the camera (np.errstate would cost more than the division)
        xy = np.divide(p[:, :2], z, out=np.full((p.shape[0], 2), np.nan), where=z > 0)
        return self.normalized_to_pixels(xy)

    def normalize(self, uv: ArrayLike) -> NDArray[np.float64]:
        """Pixels (N, 2) to undistorted normalised coordinates (N, 2)."""
        uv = _as_points(uv, 2, "uv")
        K = self.K
        yd = (uv[:, 1] - K[1, 2]) / K[1, 1]
        xd = (uv[:, 0] - K[0, 2] - K[0, 1] * yd) / K[0, 0]
        return undistort_normalized(np.stack([xd, yd], axis=1), self.dist)

    def undistort_points(self, uv: ArrayLike) -> NDArray[np.float64]:
        """Pixels (N, 2) to the pixels an ideal, distortion-free camera with K would see."""
        return self.normalized_to_pixels(self.normalize(uv), distort=False)

    def viewline(self, uv: ArrayLike, cam2world: ArrayLike | None = None) -> Viewline:
        """The rays through pixels ``uv`` (N, 2), in the camera frame or, given
        ``cam2world`` (4, 4), in the world frame."""
        xy = self.normalize(uv)
        d = np.concatenate([xy, np.ones((xy.shape[0], 1))], axis=1)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        o = np.zeros_like(d)
        if cam2world is not None:
            T = _as_transform(cam2world, "cam2world")
            d = d @ T[:3, :3].T
            o = o + T[:3, 3]
        return Viewline(origin=o, direction=d)

    def backproject(self, uv: ArrayLike, depth: ArrayLike) -> NDArray[np.float64]:
        """Camera-frame points (N, 3) at pixels ``uv`` (N, 2) and depths (N,).

        ``depth`` is the z coordinate (distance along the optical axis), as depth cameras
        report it, not the distance along the ray.
        """
        xy = self.normalize(uv)
        z = np.asarray(depth, dtype=np.float64).ravel()
        if z.shape[0] != xy.shape[0]:
            raise ValueError(f"depth: expected {xy.shape[0]} values, got {z.shape[0]}")
        return np.concatenate([xy * z[:, None], z[:, None]], axis=1)

    def in_image(self, uv: ArrayLike, margin: float = 0.0) -> NDArray[np.bool_]:
        """Whether each pixel (N, 2) lies inside the image (``margin`` pixels inside)."""
        uv = _as_points(uv, 2, "uv")
        w, h = self.image_size
        lo = -0.5 + margin
        return ((uv[:, 0] >= lo) & (uv[:, 0] <= w - 0.5 - margin)
                & (uv[:, 1] >= lo) & (uv[:, 1] <= h - 0.5 - margin))

    # -- file I/O -------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {"image_size": list(self.image_size), "K": self.K.tolist(),
                "dist": self.dist.tolist()}

    @classmethod
    def from_dict(cls, data: Any, source: str = "camera") -> CameraModel:
        from sensorimotor.errors import InputError

        if not isinstance(data, dict):
            raise InputError(f"{source}: expected a mapping with K, dist and image_size")
        missing = [k for k in ("K", "image_size") if k not in data]
        if missing:
            raise InputError(f"{source}: missing {', '.join(missing)}")
        try:
            return cls(K=np.asarray(data["K"], dtype=np.float64),
                       image_size=tuple(data["image_size"]),
                       dist=np.asarray(data.get("dist", []), dtype=np.float64))
        except (TypeError, ValueError) as exc:
            raise InputError(f"{source}: {exc}") from exc

    def save(self, path: str | Path) -> None:
        """Write the camera as YAML (``.yaml``/``.yml``) or JSON (``.json``)."""
        from sensorimotor.camera.io import write_mapping

        write_mapping(Path(path), {"camera": self.to_dict()})

    @classmethod
    def load(cls, path: str | Path) -> CameraModel:
        """Read a camera written by :meth:`save`, or an OpenCV FileStorage file holding a
        camera matrix and distortion (``K``/``camera_matrix``/``cameraMatrix`` and
        ``D``/``dist``/``distortion_coefficients``/``distCoeffs``)."""
        from sensorimotor.camera.io import read_camera

        return read_camera(Path(path))


def _as_transform(T: ArrayLike, name: str) -> NDArray[np.float64]:
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4):
        raise ValueError(f"{name}: expected a 4x4 homogeneous transform, got shape {T.shape}")
    if not np.all(np.isfinite(T)):
        raise ValueError(f"{name}: all entries must be finite")
    R = T[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise ValueError(f"{name}: the rotation part is not a rotation matrix")
    if not np.allclose(T[3], [0, 0, 0, 1]):
        raise ValueError(f"{name}: the last row must be [0, 0, 0, 1]")
    return T
