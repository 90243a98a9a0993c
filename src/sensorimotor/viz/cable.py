"""Overlay pictures of the cable pipeline, like the paper's figures.

The sliding windows of the trace, the centerline, the fitted ellipse at each end, the
grasp points with the gripper's closing direction, each end's angle in text, and (for a
simulated scene) the true ends and directions.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import numpy as np

__all__ = ["draw_cable_overlay", "save_cable_overlay"]

_WINDOW = (255, 200, 0)
_LINE = (0, 255, 255)
_ELLIPSE = (255, 0, 255)
_GRASP = (0, 0, 255)
_END = (0, 255, 0)
_TRUTH = (255, 255, 255)


def _pt(p: np.ndarray) -> tuple[int, int]:
    return round(float(p[0]) * 16), round(float(p[1]) * 16)


def draw_cable_overlay(image: np.ndarray, result: Any, truth: Any = None,
                       truth_grasps: Any = None, scale: float = 1.0) -> np.ndarray:
    """Draw a result of :func:`sensorimotor.cable.estimate_grasps` over its image.

    Parameters
    ----------
    image : ndarray of uint8, shape (H, W, 3) or (H, W)
        The input image (BGR or grey).
    result : CableGrasps or NoCable
    truth : sensorimotor.sim.cables.CableScene, optional
        Draws the true ends (white rings) where given.
    truth_grasps : sensorimotor.sim.cables.TrueGrasps, optional
        Draws the true directions (white lines) at the true grasp points.
    scale : float
        Resize factor of the picture.

    Returns
    -------
    ndarray of uint8, shape (round(H * scale), round(W * scale), 3)
    """
    from sensorimotor.cable.segment import as_bgr_uint8

    canvas = as_bgr_uint8(image).copy()
    if scale != 1.0:
        canvas = cv2.resize(canvas, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)

    def s(p: np.ndarray) -> np.ndarray:
        return np.asarray(p, dtype=np.float64) * scale

    aa = cv2.LINE_AA
    if not result:
        cv2.putText(canvas, str(result)[:90], (10, 25), cv2.FONT_HERSHEY_SIMPLEX, 0.55,
                    (0, 0, 255), 2, aa)
        return canvas
    tint = canvas.copy()
    mask = result.mask
    if scale != 1.0:
        mask = cv2.resize(mask.astype(np.uint8), (canvas.shape[1], canvas.shape[0]),
                          interpolation=cv2.INTER_NEAREST) > 0
    tint[mask] = (0.5 * tint[mask] + np.array([0, 90, 0])).astype(np.uint8)
    canvas = cv2.addWeighted(canvas, 0.4, tint, 0.6, 0)
    length, width = result.trace.window_size
    for c, d in zip(result.trace.window_centers, result.trace.window_directions,
                    strict=True):
        n = np.array([-d[1], d[0]])
        corners = np.array([c + d * length / 2 + n * width / 2, c + d * length / 2 - n * width / 2,
                            c - d * length / 2 - n * width / 2, c - d * length / 2 + n * width / 2])
        cv2.polylines(canvas, [np.round(s(corners) * 16).astype(np.int32)], True, _WINDOW,
                      1, aa, 4)
    line = np.round(s(result.trace.centerline) * 16).astype(np.int32)
    cv2.polylines(canvas, [line], False, _LINE, 1, aa, 4)
    cv2.circle(canvas, _pt(s(result.trace.start_uv)), 4 * 16, _LINE, 1, aa, 4)
    for label, end in zip("AB", result.ends, strict=True):
        if end.ellipse is not None and end.tangent_method == "ellipse":
            e = end.ellipse
            if e.axes[0] < 5 * max(canvas.shape):
                cv2.polylines(canvas, [np.round(s(e.points(180)) * 16).astype(np.int32)], True,
                              _ELLIPSE, 1, aa, 4)
        cv2.circle(canvas, _pt(s(end.end_uv)), 5 * 16, _END, 2, aa, 4)
        if end.has_connector:
            cv2.drawMarker(canvas, tuple(round(x) for x in s(end.connector_uv)), _END,
                           cv2.MARKER_CROSS, 12, 2)
        g = s(end.grasp_uv)
        d = end.direction
        n = np.array([-d[1], d[0]])
        cv2.line(canvas, _pt(g - 25 * d * scale), _pt(g + 25 * d * scale), _GRASP, 2, aa, 4)
        cv2.line(canvas, _pt(g - 12 * n * scale), _pt(g + 12 * n * scale), (0, 140, 255), 2,
                 aa, 4)
        cv2.circle(canvas, _pt(g), 4 * 16, _GRASP, -1, aa, 4)
        text = f"{label}: {end.cable_angle_deg:+.1f} deg ({end.tangent_method}, " \
               f"conf {end.confidence:.2f})" + (" cut" if end.truncated else "")
        org = (int(g[0]) + 8, int(g[1]) - 8)
        org = (min(max(org[0], 2), canvas.shape[1] - 300), min(max(org[1], 14),
                                                               canvas.shape[0] - 4))
        cv2.putText(canvas, text, org, cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 3, aa)
        cv2.putText(canvas, text, org, cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, aa)
    if truth is not None:
        for p in truth.ends_uv:
            cv2.circle(canvas, _pt(s(p)), 8 * 16, _TRUTH, 1, aa, 4)
    if truth_grasps is not None:
        for g, d in zip(truth_grasps.grasp_uv, truth_grasps.direction, strict=True):
            cv2.line(canvas, _pt(s(g) - 18 * d * scale), _pt(s(g) + 18 * d * scale), _TRUTH, 1,
                     aa, 4)
    return canvas


def save_cable_overlay(path: Path, image: np.ndarray, result: Any, truth: Any = None,
                       truth_grasps: Any = None, scale: float = 1.0) -> Path:
    """Draw :func:`draw_cable_overlay` and write it to ``path`` (PNG); return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    picture = draw_cable_overlay(image, result, truth, truth_grasps, scale)
    if not cv2.imwrite(str(path), picture):
        raise OSError(f"could not write {path}")
    return path
