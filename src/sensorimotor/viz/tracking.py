"""Pictures of dart tracking: hit estimates converging on the board, per-camera overlays.

The board picture follows the result figures of Linderoth et al. ("Vision Based Tracker
for Dart-Catching Robot", Figs. 6-8): every prediction made during a throw as a point on
the board with its 1-sigma ellipse, coloured by the time left to impact, and the true hit.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Ellipse

__all__ = ["draw_overlay", "plot_hit_convergence", "save_overlays"]


def _ellipse(mean, cov, **kw) -> Ellipse:
    vals, vecs = np.linalg.eigh(cov)
    vals = np.sqrt(np.maximum(vals, 0))
    ang = np.degrees(np.arctan2(vecs[1, 1], vecs[0, 1]))
    return Ellipse(mean, 2 * vals[1], 2 * vals[0], angle=ang, **kw)


def plot_hit_convergence(path: str | Path, series: Sequence[dict], board_radius_m: float = 0.225,
                         title: str = "") -> Path:
    """Hit estimates over throws, on the board (cm) and their error against time to impact.

    Parameters
    ----------
    path : path of the PNG to write
    series : sequence of dict
        One per dart/run: ``t`` (K,) prediction times [s], ``hit`` (K, 2) board
        coordinates [m], ``cov`` (K, 2, 2), ``truth`` (2,), ``t_impact`` [s] and ``label``.
    """
    fig = Figure(figsize=(11, 5), dpi=110)
    ax, ax2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.1, 1]})
    for r_cm, col in ((board_radius_m * 100, "#f3ead7"), (17.0, "#e8dcc0"), (10.7, "#f3ead7"),
                      (1.6, "#8fbf8f"), (0.64, "#d44")):
        ax.add_patch(Circle((0, 0), r_cm, color=col, zorder=0))
    cmap = __import__("matplotlib").colormaps["viridis"]
    markers = ["o", "s", "^", "D"]
    all_pts = []
    for i, s in enumerate(series):
        t, hit, cov = np.asarray(s["t"]), np.asarray(s["hit"]), np.asarray(s["cov"])
        if t.size == 0:
            continue
        left = s["t_impact"] - t
        c = cmap(np.clip(1 - left / max(left.max(), 1e-9), 0, 1))
        step = max(1, t.size // 25)
        for k in range(0, t.size, step):
            ax.add_patch(_ellipse(hit[k] * 100, cov[k] * 1e4, fill=False, lw=0.8,
                                  ec=c[k], alpha=0.8))
        ax.scatter(hit[:, 0] * 100, hit[:, 1] * 100, s=10, c=c, marker=markers[i % 4],
                   zorder=3, label=f"{s['label']} estimates")
        tr = np.asarray(s["truth"]) * 100
        ax.plot(*tr, "x", color="k", ms=11, mew=2.5, zorder=4)
        near = np.linalg.norm(hit * 100 - tr, axis=1) < 25.0  # zoom past the first guesses
        all_pts.append(hit[near] * 100)
        all_pts.append(tr[None])
        err = np.linalg.norm(hit - s["truth"], axis=1) * 100
        sig = np.sqrt(np.maximum(np.linalg.eigvalsh(cov)[:, 1], 0)) * 100
        ln, = ax2.plot(left * 1000, err, marker=markers[i % 4], ms=3, lw=1, label=s["label"])
        ax2.fill_between(left * 1000, 0, sig, color=ln.get_color(), alpha=0.15)
    pts = np.concatenate(all_pts) if all_pts else np.zeros((1, 2))
    lo, hi = pts.min(axis=0) - 4, pts.max(axis=0) + 4
    span = max(hi - lo) / 2
    mid = (lo + hi) / 2
    ax.set_xlim(mid[0] - span, mid[0] + span)
    ax.set_ylim(mid[1] - span, mid[1] + span)
    ax.set_aspect("equal")
    ax.set_xlabel("board x [cm] (right)")
    ax.set_ylabel("board y [cm] (up)")
    ax.set_title("predicted hits with 1-sigma ellipses (x: true hit;\n"
                 "colour: dark = early, yellow = late)", fontsize=9)
    ax.legend(fontsize=7, loc="lower left")
    ax2.axhline(2.0, color="grey", ls="--", lw=0.8)
    ax2.axhline(1.0, color="grey", ls=":", lw=0.8)
    ax2.invert_xaxis()
    ax2.set_xlabel("time to impact [ms]")
    ax2.set_ylabel("hit error [cm] (band: predicted 1-sigma)")
    top = ax2.get_ylim()[1]
    ax2.set_ylim(0, min(top, 20.0))
    ax2.set_title("error of the hit prediction over the flight", fontsize=9)
    ax2.legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    return path


def draw_overlay(image_bgr: np.ndarray, detections_uv: np.ndarray,
                 track_uv: Sequence[np.ndarray] = (), truth_uv: np.ndarray | None = None,
                 windows: Sequence[tuple[int, int, int, int]] = (), label: str = ""
                 ) -> np.ndarray:
    """A BGR copy of a frame with detections (circles), trajectory paths (polylines, one
    colour each), ROI windows (rectangles) and the true tail (cross)."""
    img = image_bgr.copy()
    colours = [(255, 200, 0), (255, 0, 255), (0, 255, 255), (0, 128, 255)]
    for w in windows:
        cv2.rectangle(img, (int(w[0]), int(w[1])), (int(w[2]), int(w[3])), (255, 255, 255), 1)
    for i, path in enumerate(track_uv):
        path = np.asarray(path, dtype=np.float64)
        ok = np.all(np.isfinite(path), axis=1) & np.all(np.abs(path) < 1e4, axis=1)
        if ok.sum() >= 2:
            cv2.polylines(img, [np.round(path[ok]).astype(np.int32)], False,
                          colours[i % 4], 1, cv2.LINE_AA)
    for uv in np.asarray(detections_uv).reshape(-1, 2):
        c = (int(np.round(uv[0])), int(np.round(uv[1])))
        cv2.circle(img, c, 7, (0, 255, 0), 1, cv2.LINE_AA)
    if truth_uv is not None:
        for uv in np.asarray(truth_uv).reshape(-1, 2):
            if np.all(np.isfinite(uv)):
                p = (int(np.round(uv[0])), int(np.round(uv[1])))
                cv2.drawMarker(img, p, (0, 0, 255), cv2.MARKER_CROSS, 9, 1)
    if label:
        cv2.putText(img, label, (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1,
                    cv2.LINE_AA)
    return img


def save_overlays(path: str | Path, panels: Sequence[np.ndarray]) -> Path:
    """Write overlay panels (BGR images of equal height) side by side as one PNG."""
    h = max(p.shape[0] for p in panels)
    row = [cv2.copyMakeBorder(p, 0, h - p.shape[0], 0, 4, cv2.BORDER_CONSTANT) for p in panels]
    path = Path(path)
    cv2.imwrite(str(path), np.concatenate(row, axis=1))
    return path
