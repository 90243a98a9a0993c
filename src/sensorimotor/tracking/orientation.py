"""The dart's axis from its segmented pixels in two or more views (the paper's future work).

Linderoth et al. (Sec. 6) note that the tracked point is the dart's tail, which wobbles
around the centre of mass and spoils the velocity. Here each view gives the image line
of the dart (principal axis of its segmented pixels, :func:`image_axis`); that line and
the camera centre span a plane holding the 3D axis, so two or more views fix the axis as
the direction perpendicular to every plane normal (:func:`axis_from_views`). The measured
tail point is then moved along the axis to the centre of mass
(:func:`correct_to_centre`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["axis_from_views", "correct_to_centre", "image_axis"]


def image_axis(mask: NDArray[np.uint8], offset: tuple[int, int], uv: NDArray[np.float64],
               radius_px: float = 40.0, min_pixels: int = 12, min_elongation: float = 1.5
               ) -> NDArray[np.float64]:
    """The image direction of the dart around ``uv`` from the principal axis of its pixels.

    Parameters
    ----------
    mask : ndarray of shape (h, w), uint8 0/1
        Filtered dart mask of a region whose top-left pixel is ``offset`` = (col, row).
    uv : ndarray of shape (2,)
        The dart position (full-frame pixels).
    radius_px : float
        Half side of the window analysed.
    min_pixels, min_elongation : int, float
        Fewer pixels, or a ratio of principal standard deviations below this, give NaN.

    Returns
    -------
    ndarray of shape (2,)
        Unit direction (du, dv) of the axis (sign arbitrary), or NaN.
    """
    cu, cv = float(uv[0]) - offset[0], float(uv[1]) - offset[1]
    h, w = mask.shape[:2]
    r = int(np.ceil(radius_px))
    x0, x1 = max(0, int(cu) - r), min(w, int(cu) + r + 1)
    y0, y1 = max(0, int(cv) - r), min(h, int(cv) + r + 1)
    if x1 <= x0 or y1 <= y0:
        return np.full(2, np.nan)
    ys, xs = np.nonzero(mask[y0:y1, x0:x1])
    if xs.size < min_pixels:
        return np.full(2, np.nan)
    xs = xs - xs.mean()
    ys = ys - ys.mean()
    cxx, cyy, cxy = float(xs @ xs), float(ys @ ys), float(xs @ ys)
    tr, det = cxx + cyy, cxx * cyy - cxy * cxy
    disc = np.sqrt(max(tr * tr / 4 - det, 0.0))
    l1, l2 = tr / 2 + disc, tr / 2 - disc
    if l1 <= 0 or (l2 > 0 and np.sqrt(l1 / l2) < min_elongation):
        return np.full(2, np.nan)
    theta = 0.5 * np.arctan2(2 * cxy, cxx - cyy)
    return np.array([np.cos(theta), np.sin(theta)])


def axis_from_views(centers: NDArray[np.float64], rays_a: NDArray[np.float64],
                    rays_b: NDArray[np.float64], min_angle: float = 0.05
                    ) -> NDArray[np.float64]:
    """The 3D axis direction lying in every view's plane.

    View ``i``'s plane contains its camera centre and the world-frame rays ``rays_a[i]``
    (through the dart point) and ``rays_b[i]`` (through a second point on the image
    line of the dart). The axis is the unit vector most nearly perpendicular to all plane
    normals (the smallest right singular vector).

    Parameters
    ----------
    centers : ndarray of shape (C, 3)
        Camera centres (unused by the direction, kept for the plane definition).
    rays_a, rays_b : ndarray of shape (C, 3)
        World-frame ray directions.
    min_angle : float
        Views whose planes meet at less than this angle [rad] cannot fix the axis: NaN.

    Returns
    -------
    ndarray of shape (3,)
        Unit axis (sign arbitrary) or NaN.
    """
    normals = np.cross(rays_a, rays_b)
    norms = np.linalg.norm(normals, axis=1, keepdims=True)
    ok = norms[:, 0] > 1e-12
    if np.count_nonzero(ok) < 2 or not np.all(np.isfinite(normals)):
        return np.full(3, np.nan)
    normals = normals[ok] / norms[ok]
    _, s, vt = np.linalg.svd(normals)
    # the two largest singular values say how far apart the planes are
    if s.shape[0] < 2 or s[1] < np.sin(min_angle):
        return np.full(3, np.nan)
    return vt[-1]


def correct_to_centre(point: NDArray[np.float64], axis: NDArray[np.float64],
                      offset_m: float, velocity: NDArray[np.float64]) -> NDArray[np.float64]:
    """Move a measured tail point ``offset_m`` along the axis towards the tip.

    The tip points along the flight, so the axis sign is chosen with a positive dot
    product with ``velocity`` (3,). Returns the centre-of-mass estimate (3,), or
    ``point`` unchanged where the axis is NaN.
    """
    if not np.all(np.isfinite(axis)):
        return point
    a = axis if float(axis @ velocity) >= 0 else -axis
    return point + offset_m * a
