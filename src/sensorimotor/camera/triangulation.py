"""Triangulation of points seen by two or more calibrated cameras.

Two methods, and the test that tells a good triangulation from an outlier:

- :func:`triangulate_midpoint` -- the midpoint of the shortest segment between two
  viewlines, with the segment's length (the dart tracker of Linderoth et al. rejects
  stereo pairs whose segment is too long);
- :func:`triangulate_dlt` -- the linear N-view method (Hartley and Zisserman, *Multiple
  View Geometry*, 2nd ed., section 12.2), on undistorted normalised coordinates with
  each row scaled to unit length for conditioning;
- :func:`reprojection_errors` -- the distance in pixels between where a 3D point
  projects and where it was seen, per camera: a better outlier test than the midpoint
  gap, because it is in the unit in which the measurement noise is known.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sensorimotor.camera.model import _as_points
from sensorimotor.camera.rig import CameraRig

__all__ = ["Midpoint", "reprojection_errors", "triangulate_dlt", "triangulate_midpoint"]


@dataclass(frozen=True)
class Midpoint:
    """The result of :func:`triangulate_midpoint` for N pairs of lines.

    Attributes
    ----------
    point : ndarray of shape (N, 3)
        Midpoints; NaN where the two lines are parallel.
    gap : ndarray of shape (N,)
        Length of the shortest segment between the lines (the distance between them).
    s1, s2 : ndarray of shape (N,)
        Line parameters of the segment's ends: ``o1 + s1 d1`` and ``o2 + s2 d2``.
        A negative value means the point lies behind that camera.
    """

    point: NDArray[np.float64]
    gap: NDArray[np.float64]
    s1: NDArray[np.float64]
    s2: NDArray[np.float64]

    @property
    def in_front(self) -> NDArray[np.bool_]:
        """Whether the point lies in front of both cameras."""
        return (self.s1 > 0) & (self.s2 > 0)


def triangulate_midpoint(o1: ArrayLike, d1: ArrayLike, o2: ArrayLike, d2: ArrayLike,
                         *, parallel_tol: float = 1e-12) -> Midpoint:
    """Midpoint of the shortest segment between lines ``o1 + s d1`` and ``o2 + t d2``.

    Parameters
    ----------
    o1, d1, o2, d2 : array_like of shape (N, 3) or (3,)
        Origins and directions (any length, not zero) of the two lines.
    parallel_tol : float
        Lines whose ``1 - cos^2`` of the angle between them is below this are parallel:
        their midpoint is NaN and their gap the distance between them.
    """
    o1, d1, o2, d2 = (_as_points(a, 3, n) for a, n in
                      ((o1, "o1"), (d1, "d1"), (o2, "o2"), (d2, "d2")))
    n = max(len(o1), len(d1), len(o2), len(d2))
    o1, d1, o2, d2 = (np.broadcast_to(a, (n, 3)) for a in (o1, d1, o2, d2))
    w0 = o1 - o2
    a = np.einsum("ij,ij->i", d1, d1)
    b = np.einsum("ij,ij->i", d1, d2)
    c = np.einsum("ij,ij->i", d2, d2)
    d = np.einsum("ij,ij->i", d1, w0)
    e = np.einsum("ij,ij->i", d2, w0)
    if np.any(a == 0) or np.any(c == 0):
        raise ValueError("d1, d2: directions must not be zero")
    denom = a * c - b * b
    parallel = denom <= parallel_tol * a * c
    safe = np.where(parallel, 1.0, denom)
    s1 = np.where(parallel, np.nan, (b * e - c * d) / safe)
    s2 = np.where(parallel, np.nan, (a * e - b * d) / safe)
    p1 = o1 + s1[:, None] * d1
    p2 = o2 + s2[:, None] * d2
    gap = np.linalg.norm(p1 - p2, axis=1)
    # parallel lines: the distance from o2 to line 1
    perp = w0 - (d / a)[:, None] * d1
    gap = np.where(parallel, np.linalg.norm(perp, axis=1), gap)
    return Midpoint(point=0.5 * (p1 + p2), gap=gap, s1=s1, s2=s2)


def _observations(rig: CameraRig, uv_per_camera: Sequence[ArrayLike | None]
                  ) -> list[NDArray[np.float64] | None]:
    if len(uv_per_camera) != len(rig):
        raise ValueError(f"uv_per_camera: expected {len(rig)} entries (one per camera, None "
                         f"for a camera that saw nothing), got {len(uv_per_camera)}")
    obs = [None if uv is None else _as_points(uv, 2, f"uv_per_camera[{i}]")
           for i, uv in enumerate(uv_per_camera)]
    sizes = {len(o) for o in obs if o is not None}
    if len(sizes) > 1:
        raise ValueError(f"uv_per_camera: every camera needs the same number of rows, got "
                         f"{sorted(sizes)}")
    return obs


def triangulate_dlt(rig: CameraRig, uv_per_camera: Sequence[ArrayLike | None]
                    ) -> NDArray[np.float64]:
    """Linear N-view triangulation of N points.

    Parameters
    ----------
    rig : CameraRig
    uv_per_camera : sequence of (N, 2) arrays or None, one per camera
        Distorted pixels as the cameras saw them; a NaN row (or a None entry) means that
        camera did not see the point.

    Returns
    -------
    ndarray of shape (N, 3)
        World points; NaN rows for points seen by fewer than two cameras.
    """
    obs = _observations(rig, uv_per_camera)
    n = next((len(o) for o in obs if o is not None), 0)
    rows = np.zeros((n, 2 * len(rig), 4))
    seen = np.zeros(n, dtype=int)
    for i, uv in enumerate(obs):
        if uv is None:
            continue
        ok = np.all(np.isfinite(uv), axis=1)
        xy = np.full_like(uv, np.nan)
        if ok.any():
            xy[ok] = rig.cameras[i].normalize(uv[ok])
        P = rig.projection_matrix(i, normalized=True)
        r1 = xy[:, :1] * P[2] - P[0]
        r2 = xy[:, 1:] * P[2] - P[1]
        for j, r in enumerate((r1, r2)):
            r = r / np.linalg.norm(r, axis=1, keepdims=True)
            rows[:, 2 * i + j] = np.where(ok[:, None], r, 0.0)
        seen += ok
    out = np.full((n, 3), np.nan)
    good = seen >= 2
    if good.any():
        _, _, vt = np.linalg.svd(rows[good])
        X = vt[:, -1]
        with np.errstate(divide="ignore", invalid="ignore"):
            out[good] = X[:, :3] / X[:, 3:]
    return out


def reprojection_errors(rig: CameraRig, points_world: ArrayLike,
                        uv_per_camera: Sequence[ArrayLike | None]) -> NDArray[np.float64]:
    """Pixel distance between each point's projection and its observation, per camera.

    Returns
    -------
    ndarray of shape (C, N)
        NaN where a camera did not see the point (or the point is behind it).
    """
    pts = _as_points(points_world, 3, "points_world")
    obs = _observations(rig, uv_per_camera)
    out = np.full((len(rig), len(pts)), np.nan)
    for i, uv in enumerate(obs):
        if uv is None:
            continue
        if len(uv) != len(pts):
            raise ValueError(f"uv_per_camera[{i}]: expected {len(pts)} rows, got {len(uv)}")
        out[i] = np.linalg.norm(rig.project(i, pts) - uv, axis=1)
    return out
