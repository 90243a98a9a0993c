"""Pictures of the grasp network: rectangles on images and the four output maps."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

__all__ = ["draw_grasps", "maps_figure", "write_detection_overlay"]

_JAW = (255, 40, 40)  # jaw edges, RGB
_OPEN = (40, 120, 255)  # opening edges, RGB
_TRUTH = (40, 200, 40)


def draw_grasps(rgb: np.ndarray, grasps: Sequence, *, truth: Sequence = (),
                thickness: int = 2, label: bool = True) -> np.ndarray:
    """A copy of ``rgb`` (H, W, 3) uint8 with grasp rectangles drawn.

    Jaw edges (where the fingers are) in red, opening edges in blue, ground truth thin
    green; the best grasp is numbered 1.
    """
    out = np.ascontiguousarray(rgb.copy())
    for t in truth:
        cv2.polylines(out, [np.round(t.corners()).astype(np.int32)], True, _TRUTH, 1,
                      cv2.LINE_AA)
    for i, g in enumerate(grasps):
        p = np.round(g.corners()).astype(np.int32)
        cv2.line(out, tuple(p[0]), tuple(p[1]), _OPEN, max(thickness - 1, 1), cv2.LINE_AA)
        cv2.line(out, tuple(p[2]), tuple(p[3]), _OPEN, max(thickness - 1, 1), cv2.LINE_AA)
        cv2.line(out, tuple(p[1]), tuple(p[2]), _JAW, thickness, cv2.LINE_AA)
        cv2.line(out, tuple(p[3]), tuple(p[0]), _JAW, thickness, cv2.LINE_AA)
        if label:
            c = np.round(g.center_uv).astype(int)
            cv2.putText(out, str(i + 1), (int(c[0]) + 3, int(c[1]) - 3),
                        cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 0), 1, cv2.LINE_AA)
    return out


def maps_figure(crop_rgb: np.ndarray, maps: np.ndarray, grasps: Sequence, path: Path, *,
                truth: Sequence = (), title: str = "") -> Path:
    """Save a 5-panel picture: the input crop with grasps, quality, angle, width, cos/sin.

    ``maps`` is the raw network output (4, S, S); ``grasps`` and ``truth`` are in crop
    pixels.
    """
    from matplotlib.figure import Figure

    from sensorimotor.graspnet.targets import smooth_maps

    quality, angle, width = smooth_maps(maps)
    fig = Figure(figsize=(15, 3.3), dpi=90)
    axes = fig.subplots(1, 5)
    axes[0].imshow(draw_grasps(crop_rgb, grasps, truth=truth))
    axes[0].set_title(title or "input + best grasps", fontsize=9)
    panels = [(quality, "grasp quality", "viridis", (0, 1)),
              (np.degrees(angle), "angle (deg)", "twilight", (-90, 90)),
              (width, "opening width (px)", "magma", (0, max(float(width.max()), 1.0))),
              (maps[1], "cos 2θ (raw)", "RdBu", (-1, 1))]
    for ax, (img, name, cmap, (lo, hi)) in zip(axes[1:], panels, strict=True):
        im = ax.imshow(img, cmap=cmap, vmin=lo, vmax=hi)
        ax.set_title(name, fontsize=9)
        fig.colorbar(im, ax=ax, fraction=0.046, pad=0.02)
    for ax in axes:
        ax.set_xticks([])
        ax.set_yticks([])
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    return path


def write_detection_overlay(out_dir: Path, stem: str, rgb: np.ndarray, result, *,
                            force: bool = False) -> Path:
    """Write ``out_dir/<stem>_grasps.png``: the source image (H, W, 3) with the grasps of
    a :class:`~sensorimotor.graspnet.infer.DetectionResult` and the crop's outline.

    Refuses to overwrite an existing file unless ``force``.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"{stem}_grasps.png"
    if path.exists() and not force:
        raise ValueError(f"--overlay: {path} exists (use --force to overwrite)")
    image = draw_grasps(rgb, result.grasps)
    s = result.crop_rgb.shape[0] - 1
    box = np.array([[0, 0], [s, 0], [s, s], [0, s]], float)
    box = box @ result.crop2image[:, :2].T + result.crop2image[:, 2]
    cv2.polylines(image, [np.round(box).astype(np.int32)], True, (255, 255, 255), 1)
    cv2.imwrite(str(path), cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    return path
