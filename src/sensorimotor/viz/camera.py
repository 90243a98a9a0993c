"""Pictures of calibrations: detected corners, per-view errors, the rig and its boards.

Everything here draws; nothing in the library imports it. Figures use matplotlib's
object-oriented API (no display needed).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

__all__ = ["draw_corner_zoom", "draw_corners", "plot_parameter_table",
           "plot_reprojection_errors", "plot_rig", "save_png"]


def save_png(image: NDArray[np.uint8], path: str | Path) -> Path:
    """Write a BGR or gray image as PNG; return the path."""
    import cv2

    path = Path(path)
    if not cv2.imwrite(str(path), image):
        raise OSError(f"{path}: could not write the image")
    return path


def draw_corners(image: NDArray[np.uint8], corners: NDArray[np.float64] | None,
                 pattern_size: tuple[int, int], truth: NDArray[np.float64] | None = None,
                 *, scale: int = 2) -> NDArray[np.uint8]:
    """The image (upscaled by ``scale``) with the detected corners in OpenCV's coloured
    rows and, when given, the true corners as small white crosses.

    Parameters
    ----------
    image : ndarray of shape (H, W) or (H, W, 3)
    corners : ndarray of shape (N, 2) or None
        Detected ``uv``; None draws the "not found" overlay.
    pattern_size : (cols, rows)
    truth : ndarray of shape (N, 2), optional
    """
    import cv2

    img = image if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    img = cv2.resize(img, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)

    def px(uv: NDArray[np.float64]) -> NDArray[np.float64]:
        return (uv + 0.5) * scale - 0.5  # pixel centres stay pixel centres

    if corners is None:
        cv2.putText(img, "board not found", (10, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.9,
                    (0, 0, 255), 2)
        return img
    cv2.drawChessboardCorners(img, pattern_size, px(corners).astype(np.float32).reshape(-1, 1, 2),
                              True)
    if truth is not None:
        for u, v in px(truth):
            if np.isfinite(u) and np.isfinite(v):
                cv2.drawMarker(img, (round(u), round(v)), (255, 255, 255),
                               cv2.MARKER_CROSS, 6, 1)
    return img


def draw_corner_zoom(image: NDArray[np.uint8], detected: NDArray[np.float64],
                     truth: NDArray[np.float64], centre: int, *, half_px: int = 12,
                     scale: int = 16) -> NDArray[np.uint8]:
    """A ``2 half_px`` pixel crop around corner ``centre``, enlarged ``scale`` times, with
    every detected corner in it as a red dot and the true corner as a green cross.

    Parameters
    ----------
    image : ndarray of shape (H, W) or (H, W, 3)
    detected, truth : ndarray of shape (N, 2)
        ``uv`` of the corners.
    centre : int
        Index of the corner to centre the crop on.
    """
    import cv2

    img = image if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    u0 = int(np.round(truth[centre, 0])) - half_px
    v0 = int(np.round(truth[centre, 1])) - half_px
    h, w = img.shape[:2]
    u0 = min(max(u0, 0), w - 2 * half_px)
    v0 = min(max(v0, 0), h - 2 * half_px)
    crop = img[v0:v0 + 2 * half_px, u0:u0 + 2 * half_px]
    big = cv2.resize(crop, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)

    def px(uv: NDArray[np.float64]) -> tuple[int, int]:
        return (round((uv[0] - u0 + 0.5) * scale - 0.5), round((uv[1] - v0 + 0.5) * scale - 0.5))

    for d, t in zip(detected, truth, strict=True):
        if not (u0 <= t[0] < u0 + 2 * half_px and v0 <= t[1] < v0 + 2 * half_px):
            continue
        cv2.drawMarker(big, px(t), (0, 200, 0), cv2.MARKER_CROSS, 3 * scale, 2)
        cv2.circle(big, px(d), max(3, scale // 3), (0, 0, 255), -1)
    cv2.putText(big, f"x{scale}: red detected, green truth", (8, 24),
                cv2.FONT_HERSHEY_SIMPLEX, 0.7, (255, 80, 0), 2)
    return big


def plot_reprojection_errors(per_view: Sequence[NDArray[np.float64]], labels: Sequence[str],
                             path: str | Path, title: str = "per-view RMS reprojection error"
                             ) -> Path:
    """Grouped bars of each view's RMS reprojection error (pixels), one group per camera."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 3.2), dpi=110)
    ax = fig.add_subplot()
    n = max(len(v) for v in per_view)
    width = 0.8 / len(per_view)
    for k, (values, label) in enumerate(zip(per_view, labels, strict=True)):
        x = np.arange(len(values)) + (k - (len(per_view) - 1) / 2) * width
        ax.bar(x, values, width=width, label=f"{label} (RMS {np.sqrt(np.mean(values**2)):.3f})")
    ax.set_xticks(np.arange(n), [str(i + 1) for i in range(n)])
    ax.set_xlabel("view")
    ax.set_ylabel("RMS error [px]")
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    return Path(path)


def plot_rig(cam2world_true: NDArray[np.float64] | None, cam2world: NDArray[np.float64],
             boards_world: Sequence[NDArray[np.float64]], path: str | Path,
             title: str = "rig and board poses") -> Path:
    """3D sketch of the cameras (true dashed, recovered solid) and the board corners
    (each (N, 3), world frame). x right, z forward (depth), y down drawn downwards."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.5, 4.5), dpi=110)
    ax = fig.add_subplot(projection="3d")
    def show(p: NDArray[np.float64]) -> NDArray[np.float64]:
        # Plot (x, z, -y): depth into the page, up on screen.
        q = np.asarray(p, dtype=np.float64)
        return np.stack([q[..., 0], q[..., 2], -q[..., 1]], axis=-1)

    base = float(np.linalg.norm(cam2world[1][:3, 3] - cam2world[0][:3, 3])) or 1.0
    for i, T in enumerate(cam2world):
        corners = np.array([[-1, -0.75, 1.5], [1, -0.75, 1.5], [1, 0.75, 1.5],
                            [-1, 0.75, 1.5]]) * 0.25 * base
        pts = show(corners @ T[:3, :3].T + T[:3, 3])
        o = show(T[:3, 3])
        for p in pts:
            ax.plot(*np.stack([o, p]).T, color=f"C{i}", lw=1)
        ax.plot(*np.vstack([pts, pts[:1]]).T, color=f"C{i}", lw=1.5,
                label=f"camera {i} (recovered)")
    if cam2world_true is not None:
        for i, T in enumerate(cam2world_true):
            o = show(T[:3, 3])
            ax.scatter(*o, marker="x", color="k", s=40,
                       label="true centres" if i == 0 else None)
    for k, pts in enumerate(boards_world):
        q = show(pts)
        ax.scatter(q[:, 0], q[:, 1], q[:, 2], s=2, color=f"C{2 + k % 6}")
    ax.set_xlabel("x")
    ax.set_ylabel("z (depth)")
    ax.set_zlabel("-y (up)")
    ax.set_title(title)
    ax.legend(loc="upper left", fontsize=7)
    allpts = np.vstack([show(np.vstack(boards_world))] + [show(T[:3, 3])[None]
                                                         for T in cam2world])
    lo, hi = allpts.min(axis=0), allpts.max(axis=0)
    mid, half = (lo + hi) / 2, (hi - lo).max() / 2
    ax.set_xlim(mid[0] - half, mid[0] + half)
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    fig.tight_layout()
    fig.savefig(path)
    return Path(path)


def plot_parameter_table(rows: Sequence[Sequence[str]], header: Sequence[str],
                         path: str | Path, title: str = "") -> Path:
    """A table as a picture (for the README and the report)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 0.3 * (len(rows) + 1) + 0.3), dpi=110)
    ax = fig.add_subplot()
    ax.axis("off")
    table = ax.table(cellText=[list(r) for r in rows], colLabels=list(header), loc="center",
                     cellLoc="right", colLoc="right")
    table.auto_set_font_size(False)
    table.set_fontsize(8.5)
    table.auto_set_column_width(list(range(len(header))))
    table.scale(1.0, 1.25)
    if title:
        ax.set_title(title, fontsize=10)
    fig.savefig(path, bbox_inches="tight", pad_inches=0.1)
    return Path(path)
