"""A rig of N calibrated cameras with their poses in one world frame."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sensorimotor.camera.model import CameraModel, Viewline, _as_points, _as_transform

__all__ = ["CameraRig", "invert_transform"]


def invert_transform(T: ArrayLike) -> NDArray[np.float64]:
    """The inverse of a rigid transform (4, 4): ``B2A`` from ``A2B``."""
    T = np.asarray(T, dtype=np.float64)
    out = np.eye(4)
    out[:3, :3] = T[:3, :3].T
    out[:3, 3] = -T[:3, :3].T @ T[:3, 3]
    return out


@dataclass(frozen=True)
class CameraRig:
    """N cameras with poses.

    Attributes
    ----------
    cameras : tuple of CameraModel
    cam2world : ndarray of shape (N, 4, 4)
        ``cam2world[i]`` maps camera ``i`` coordinates into the world frame.
    names : tuple of str
        One unique name per camera (default ``cam0``, ``cam1``, ...).
    """

    cameras: tuple[CameraModel, ...]
    cam2world: NDArray[np.float64]
    names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        cams = tuple(self.cameras)
        if not cams or not all(isinstance(c, CameraModel) for c in cams):
            raise ValueError("cameras: expected one or more CameraModel")
        poses = np.asarray(self.cam2world, dtype=np.float64)
        if poses.shape != (len(cams), 4, 4):
            raise ValueError(f"cam2world: expected shape ({len(cams)}, 4, 4), got {poses.shape}")
        for i, T in enumerate(poses):
            _as_transform(T, f"cam2world[{i}]")
        names = tuple(self.names) or tuple(f"cam{i}" for i in range(len(cams)))
        if len(names) != len(cams) or len(set(names)) != len(names):
            raise ValueError(f"names: expected {len(cams)} unique names, got {names}")
        poses.setflags(write=False)
        object.__setattr__(self, "cameras", cams)
        object.__setattr__(self, "cam2world", poses)
        object.__setattr__(self, "names", names)

    def __len__(self) -> int:
        return len(self.cameras)

    @classmethod
    def stereo(cls, left: CameraModel, right: CameraModel, R: ArrayLike, T: ArrayLike,
               names: Sequence[str] = ("left", "right")) -> CameraRig:
        """A stereo rig from OpenCV's ``stereoCalibrate`` convention.

        ``R`` (3, 3) and ``T`` (3,) map left-camera coordinates into the right camera's
        (``x_right = R @ x_left + T``); the world frame is the left camera's.
        """
        left2right = np.eye(4)
        left2right[:3, :3] = np.asarray(R, dtype=np.float64).reshape(3, 3)
        left2right[:3, 3] = np.asarray(T, dtype=np.float64).ravel()
        poses = np.stack([np.eye(4), invert_transform(left2right)])
        return cls(cameras=(left, right), cam2world=poses, names=tuple(names))

    def index(self, camera: int | str) -> int:
        if isinstance(camera, str):
            if camera not in self.names:
                raise ValueError(f"camera: no camera named {camera!r} (have {self.names})")
            return self.names.index(camera)
        if not 0 <= int(camera) < len(self):
            raise ValueError(f"camera: index {camera} out of range for {len(self)} cameras")
        return int(camera)

    def world2cam(self, camera: int | str) -> NDArray[np.float64]:
        return invert_transform(self.cam2world[self.index(camera)])

    def center(self, camera: int | str) -> NDArray[np.float64]:
        """The optical centre of a camera in the world frame, shape (3,)."""
        return self.cam2world[self.index(camera)][:3, 3].copy()

    def to_camera(self, camera: int | str, points_world: ArrayLike) -> NDArray[np.float64]:
        p = _as_points(points_world, 3, "points_world")
        T = self.world2cam(camera)
        return p @ T[:3, :3].T + T[:3, 3]

    def project(self, camera: int | str, points_world: ArrayLike) -> NDArray[np.float64]:
        """Pixels (N, 2) of world points (N, 3) in a camera, with distortion."""
        return self.cameras[self.index(camera)].project(self.to_camera(camera, points_world))

    def viewline(self, camera: int | str, uv: ArrayLike) -> Viewline:
        """World-frame rays through pixels (N, 2) of a camera."""
        i = self.index(camera)
        return self.cameras[i].viewline(uv, self.cam2world[i])

    def projection_matrix(self, camera: int | str, *, normalized: bool = False
                          ) -> NDArray[np.float64]:
        """The 3x4 matrix mapping world points to undistorted pixels (``K [R | t]``), or to
        undistorted normalised coordinates when ``normalized``."""
        i = self.index(camera)
        Rt = self.world2cam(i)[:3]
        return Rt if normalized else self.cameras[i].K @ Rt

    def baseline(self, a: int | str = 0, b: int | str = 1) -> float:
        """Distance between two optical centres (world units)."""
        return float(np.linalg.norm(self.center(a) - self.center(b)))

    # -- file I/O -------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {"cameras": [{"name": n, **c.to_dict(), "cam2world": T.tolist()}
                            for n, c, T in zip(self.names, self.cameras, self.cam2world,
                                               strict=True)]}

    @classmethod
    def from_dict(cls, data: Any, source: str = "rig") -> CameraRig:
        from sensorimotor.errors import InputError

        if not isinstance(data, dict) or not isinstance(data.get("cameras"), list):
            raise InputError(f"{source}: expected a mapping with a list 'cameras'")
        cams, poses, names = [], [], []
        for i, entry in enumerate(data["cameras"]):
            where = f"{source}: cameras[{i}]"
            cams.append(CameraModel.from_dict(entry, where))
            if "cam2world" not in entry:
                raise InputError(f"{where}: missing cam2world")
            poses.append(np.asarray(entry["cam2world"], dtype=np.float64))
            names.append(str(entry.get("name", f"cam{i}")))
        try:
            return cls(cameras=tuple(cams), cam2world=np.stack(poses) if poses else
                       np.zeros((0, 4, 4)), names=tuple(names))
        except ValueError as exc:
            raise InputError(f"{source}: {exc}") from exc

    def save(self, path: str | Path) -> None:
        """Write the rig as YAML (``.yaml``/``.yml``) or JSON (``.json``)."""
        from sensorimotor.camera.io import write_mapping

        write_mapping(Path(path), self.to_dict())

    @classmethod
    def load(cls, path: str | Path, image_size: tuple[int, int] | None = None) -> CameraRig:
        """Read a rig written by :meth:`save`, or an OpenCV FileStorage stereo file with
        K1, D1, K2, D2, R, T (as ``cv2.stereoCalibrate`` users write them); such a file
        may lack the image size, which ``image_size`` (width, height) then supplies."""
        from sensorimotor.camera.io import read_rig

        return read_rig(Path(path), image_size=image_size)
