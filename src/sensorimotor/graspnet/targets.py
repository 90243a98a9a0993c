"""Training maps drawn from grasp rectangles, and grasp rectangles decoded from maps.

The GG-CNN representation (Morrison, Corke and Leitner, RSS 2018), used by GR-ConvNet
and by Wang et al. 2023: for every pixel a grasp quality, the angle as cos 2θ and sin 2θ
(continuous across the ±90° wrap of a parallel jaw) and the opening width. The quality is
1 on the central part of each labelled rectangle (the middle ``center_fraction`` of the
opening, the full jaw size); the width is divided by
:data:`~sensorimotor.graspnet.config.WIDTH_SCALE_PX` when encoding and multiplied by the
same constant when decoding.

Decoding smooths the quality and the cos/sin maps with Gaussians (never the angle itself,
which wraps at ±90°), finds local maxima of the quality and returns the best rectangles.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

from sensorimotor.graspnet.config import WIDTH_SCALE_PX
from sensorimotor.graspnet.rectangles import GraspRectangle, wrap_angle

__all__ = ["DecodeOptions", "decode_grasps", "draw_targets", "smooth_maps"]

_SUBPIXEL_SHIFT = 4  # cv2.fillPoly fractional bits for sub-pixel polygon corners


def draw_targets(rects: Sequence[GraspRectangle], shape: tuple[int, int], *,
                 center_fraction: float = 1.0 / 3.0,
                 width_scale_px: float = WIDTH_SCALE_PX) -> np.ndarray:
    """Training maps for the rectangles of one image.

    Parameters
    ----------
    rects : sequence of GraspRectangle
        Ground-truth grasps in image pixels.
    shape : (H, W)
        Size of the maps.
    center_fraction : float
        Fraction of the opening, around the centre, marked as a good grasp.
    width_scale_px : float
        Opening (px) encoded as 1.0.

    Returns
    -------
    ndarray of shape (4, H, W), float32
        Quality (0 or 1), cos 2θ, sin 2θ, width / ``width_scale_px``; zero off the grasps.
    """
    if len(shape) != 2 or min(shape) < 1:
        raise ValueError(f"shape must be (H, W) with positive sizes, got {shape}")
    if not 0 < center_fraction <= 1:
        raise ValueError(f"center_fraction must be in (0, 1], got {center_fraction}")
    h, w = int(shape[0]), int(shape[1])
    maps = np.zeros((4, h, w), np.float32)
    mask = np.zeros((h, w), np.uint8)
    scale = 1 << _SUBPIXEL_SHIFT
    for rect in rects:
        inner = GraspRectangle(rect.center_uv, rect.angle, rect.width_px * center_fraction,
                               rect.jaw_px)
        # cv2 pixel centres sit at integer coordinates, like the uv convention
        pts = np.round(inner.corners() * scale).astype(np.int32)
        mask[:] = 0
        cv2.fillPoly(mask, [pts], 1, lineType=cv2.LINE_8, shift=_SUBPIXEL_SHIFT)
        inside = mask.astype(bool)
        if not inside.any():  # smaller than a pixel: mark the centre pixel
            u, v = np.round(rect.center_uv).astype(int)
            if 0 <= u < w and 0 <= v < h:
                inside[v, u] = True
        maps[0][inside] = 1.0
        maps[1][inside] = np.cos(2 * rect.angle)
        maps[2][inside] = np.sin(2 * rect.angle)
        maps[3][inside] = rect.width_px / width_scale_px
    return maps


@dataclass(frozen=True)
class DecodeOptions:
    """How network maps become grasp rectangles."""

    quality_sigma_px: float = 3.0  # Gaussian smoothing of the quality map, pixels
    angle_sigma_px: float = 4.0  # Gaussian smoothing of the cos 2θ and sin 2θ maps, pixels
    width_sigma_px: float = 4.0  # Gaussian smoothing of the width map, pixels
    # width as the quality-weighted mean around each pixel, sum(G w q) / sum(G q) (exact on
    # an ideal map, where a plain blur mixes in the zeros off the grasps); False: plain blur
    weighted_width: bool = True
    min_distance_px: int = 10  # minimum distance between two returned grasps, pixels
    min_quality: float = 0.1  # smoothed quality below which no grasp is returned
    jaw_ratio: float = 0.5  # jaw size of a decoded rectangle as a fraction of its opening
    width_scale_px: float = WIDTH_SCALE_PX  # opening (px) that a width value of 1.0 means

    def __post_init__(self) -> None:
        for name in ("quality_sigma_px", "angle_sigma_px", "width_sigma_px"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.min_distance_px < 1:
            raise ValueError(f"min_distance_px must be >= 1, got {self.min_distance_px}")
        if self.jaw_ratio <= 0 or self.width_scale_px <= 0:
            raise ValueError("jaw_ratio and width_scale_px must be positive")


def smooth_maps(maps: np.ndarray, options: DecodeOptions = DecodeOptions()) -> np.ndarray:
    """Smoothed (quality, angle, width_px) maps of shape (3, H, W) from raw maps (4, H, W).

    The angle (radians, [-π/2, π/2)) is 0.5 atan2 of the smoothed sin 2θ and cos 2θ.
    """
    maps = np.asarray(maps, dtype=np.float32)
    if maps.ndim != 3 or maps.shape[0] != 4:
        raise ValueError(f"maps must have shape (4, H, W), got {maps.shape}")
    if not np.all(np.isfinite(maps)):
        raise ValueError("maps contain NaN or infinite values")

    def blur(a: np.ndarray, sigma: float) -> np.ndarray:
        return ndimage.gaussian_filter(a, sigma, mode="nearest") if sigma > 0 else a

    quality = blur(maps[0], options.quality_sigma_px)
    cos2 = blur(maps[1], options.angle_sigma_px)
    sin2 = blur(maps[2], options.angle_sigma_px)
    angle = wrap_angle(0.5 * np.arctan2(sin2, cos2))
    if options.weighted_width and options.width_sigma_px > 0:
        # normalised convolution: the raw width map is noisy where the quality is low, and
        # zero off the grasps, so a plain blur would shrink every opening near an edge
        q = np.clip(maps[0], 0.0, None)
        den = blur(q, options.width_sigma_px)
        width = blur(maps[3] * q, options.width_sigma_px) / np.maximum(den, 1e-6)
    else:
        width = blur(maps[3], options.width_sigma_px)
    width = width * options.width_scale_px
    return np.stack([quality, angle, width]).astype(np.float32)


def decode_grasps(maps: np.ndarray, n_grasps: int = 1,
                  options: DecodeOptions = DecodeOptions()) -> list[GraspRectangle]:
    """The best ``n_grasps`` rectangles from raw network maps (4, H, W), best first.

    Returns an empty list (nothing graspable) when no smoothed quality reaches
    ``options.min_quality``.
    """
    if n_grasps < 1:
        raise ValueError(f"n_grasps must be >= 1, got {n_grasps}")
    quality, angle, width = smooth_maps(maps, options)
    size = 2 * options.min_distance_px + 1
    peaks = (quality == ndimage.maximum_filter(quality, size=size, mode="constant",
                                               cval=-np.inf))
    peaks &= quality >= options.min_quality
    rows, cols = np.nonzero(peaks)
    order = np.argsort(-quality[rows, cols], kind="stable")
    out: list[GraspRectangle] = []
    taken: list[np.ndarray] = []
    for i in order:
        uv = _plateau_centroid(quality, rows[i], cols[i], options.min_distance_px)
        # plateaus give several equal maxima: keep those far enough apart
        if any(np.hypot(*(uv - t)) < options.min_distance_px for t in taken):
            continue
        r, c = round(uv[1]), round(uv[0])
        w = max(float(width[r, c]), 1.0)
        out.append(GraspRectangle(uv, float(angle[r, c]), w,
                                  max(w * options.jaw_ratio, 1.0),
                                  float(quality[rows[i], cols[i]])))
        taken.append(uv)
        if len(out) == n_grasps:
            break
    return out


def _plateau_centroid(quality: np.ndarray, row: int, col: int, radius: int) -> np.ndarray:
    """Quality-weighted centroid (u, v) of the half-maximum blob holding a peak: a flat
    or ridge-shaped top has no single maximum. The peak itself when the centroid lies
    on a pixel below 90 % of the peak or further than ``2 * radius`` from it."""
    peak = float(quality[row, col])
    top = quality >= 0.5 * peak
    labels, _ = ndimage.label(top)
    rr, cc = np.nonzero(labels == labels[row, col])
    wts = quality[rr, cc]
    uv = np.array([cc @ wts, rr @ wts]) / wts.sum()
    r, c = round(uv[1]), round(uv[0])
    if quality[r, c] < 0.9 * peak or np.hypot(uv[0] - col, uv[1] - row) > 2 * radius:
        uv = np.array([col, row], dtype=float)
    return uv
