"""Pictures of sensor-based arm planning: the workspace, configuration space and an animation.

The configuration-space panel follows Cheung and Lumelsky's figures: the obstacle images
(where the arm touches an obstacle) and their dilation by the nominal distance, the M-line,
the executed path, and its hit and leave points.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from sensorimotor.planning.arm import link_segments, wrap_angle
from sensorimotor.planning.oracle import clearance_grid
from sensorimotor.planning.world import arm_clearance

__all__ = ["animate_plan", "draw_cspace", "draw_plan", "draw_workspace"]


def _obstacles(ax, world) -> None:
    for o in world.obstacles:
        ax.add_patch(Polygon(o.vertices, closed=True, facecolor=(0.55, 0.55, 0.6),
                             edgecolor="k", alpha=0.35 + 0.5 * o.reflectivity, lw=1))


def _arm(ax, arm, theta, color, alpha=1.0, lw=3.0) -> None:
    base, elbow, tip = (p[0] for p in link_segments(arm, theta[None]))
    pts = np.stack([base, elbow, tip])
    ax.plot(pts[:, 0], pts[:, 1], "-", color=color, alpha=alpha, lw=lw, solid_capstyle="round")
    ax.plot(pts[:2, 0], pts[:2, 1], "o", color=color, alpha=alpha, ms=lw + 1)


def draw_workspace(ax, run, poses: int = 12) -> None:
    """The obstacles, the arm at start (blue), goal (green) and along the way, the tip's
    trace and the arm at hit points (red)."""
    arm, path = run.arm, run.result.path
    _obstacles(ax, run.world)
    reach = arm.l1 + arm.l2
    ax.add_patch(Polygon(reach * np.stack([np.cos(np.linspace(0, 2 * np.pi, 100)),
                                           np.sin(np.linspace(0, 2 * np.pi, 100))], 1),
                         fill=False, ls=":", ec="0.6"))
    tips = link_segments(arm, path)[2]
    ax.plot(tips[:, 0], tips[:, 1], "-", color="tab:orange", lw=1, label="tip trace")
    for k in np.linspace(0, len(path) - 1, poses).astype(int)[1:-1]:
        _arm(ax, arm, path[k], "0.4", alpha=0.25, lw=2)
    for e in run.result.events:
        if e.kind == "hit":
            _arm(ax, arm, path[e.index], "tab:red", alpha=0.6, lw=2)
    _arm(ax, arm, run.start, "tab:blue")
    _arm(ax, arm, run.goal, "tab:green", alpha=0.7)
    ax.set_xlim(-reach * 1.08, reach * 1.08)
    ax.set_ylim(-reach * 1.08, reach * 1.08)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("workspace: start (blue), goal (green), hits (red)")


def _split_wrapped(path: np.ndarray, periodic) -> list[np.ndarray]:
    w = np.where(periodic, wrap_angle(path), path)
    jumps = np.flatnonzero(np.any(np.abs(np.diff(w, axis=0)) > np.pi, axis=1))
    return np.split(w, jumps + 1)


def draw_cspace(ax, run, nominal: float = 0.04, resolution: int = 256) -> None:
    """Obstacle images (dark: contact, light: within the nominal distance), the M-lines
    tried, the path and its hit (x) and leave (o) points, in degrees."""
    arm, res = run.arm, run.result
    grid = clearance_grid(run.world, arm, resolution=resolution, coarse=64,
                          levels=(1e-9, nominal))
    est = grid.estimate
    img = np.full((*est.shape, 3), 1.0)
    img[est < nominal] = (0.82, 0.82, 0.9)
    # the obstacle images proper: cells whose centre configuration touches an obstacle
    ii, jj = np.nonzero(est < nominal)
    centers = grid.origin + (np.stack([ii, jj], axis=1) + 0.5) * grid.cell
    touching = arm_clearance(run.world, arm, centers) <= 0
    img[ii[touching], jj[touching]] = (0.35, 0.35, 0.45)
    extent = np.rad2deg([grid.origin[1], grid.origin[1] + grid.cell[1] * est.shape[1],
                         grid.origin[0], grid.origin[0] + grid.cell[0] * est.shape[0]])
    # rows are t1, columns t2: show t1 on x, t2 on y
    ax.imshow(np.transpose(img, (1, 0, 2)), origin="lower",
              extent=(extent[2], extent[3], extent[0], extent[1]), aspect="auto")
    periodic = arm.periodic
    used = sorted({e.mline for e in res.events} | {0})
    for m in used:
        seg = np.stack([run.start, res.mlines[m]])
        n = 200
        line = seg[0] + np.linspace(0, 1, n)[:, None] * (seg[1] - seg[0])
        for piece in _split_wrapped(line, periodic):
            ax.plot(*np.rad2deg(piece).T, "--", color="tab:purple", lw=1,
                    label="M-line" if m == used[0] else None)
    for i, piece in enumerate(_split_wrapped(res.path, periodic)):
        ax.plot(*np.rad2deg(piece).T, "-", color="tab:orange", lw=1.5,
                label="path" if i == 0 else None)
    marks = {"hit": ("x", "tab:red"), "leave": ("o", "tab:green"),
             "switch": ("s", "tab:purple"), "reverse": ("^", "tab:brown")}
    for kind, (marker, color) in marks.items():
        pts = [np.where(periodic, wrap_angle(e.theta), e.theta)
               for e in res.events if e.kind == kind]
        if pts:
            pts = np.rad2deg(np.array(pts))
            ax.plot(pts[:, 0], pts[:, 1], marker, color=color, ms=8, mfc="none", mew=2,
                    label=kind)
    for theta, color, name in ((run.start, "tab:blue", "S"), (run.goal, "tab:green", "T")):
        t = np.rad2deg(np.where(periodic, wrap_angle(theta), theta))
        ax.plot(*t, "*", color=color, ms=14, mec="k")
        ax.annotate(name, t, textcoords="offset points", xytext=(6, 6))
    ax.set_xlabel("t1 [deg]")
    ax.set_ylabel("t2 [deg]")
    ax.set_title(f"configuration space ({arm.topology}): {res.status}")
    ax.legend(loc="upper right", fontsize=7, framealpha=0.8)


def draw_plan(run, out: str | Path) -> Path:
    """Workspace and configuration-space panels side by side, written to ``out`` (PNG)."""
    fig = Figure(figsize=(12, 5.6), dpi=100)
    FigureCanvasAgg(fig)
    ax1, ax2 = fig.subplots(1, 2)
    draw_workspace(ax1, run)
    draw_cspace(ax2, run)
    fig.suptitle(run.result.reason, fontsize=9)
    fig.tight_layout()
    out = Path(out)
    fig.savefig(out)
    return out


def animate_plan(run, out: str | Path, frames: int = 60, size: int = 360) -> Path:
    """A GIF of the arm moving along its path (sliding along the obstacles it follows)."""
    from PIL import Image

    arm, path = run.arm, run.result.path
    idx = np.unique(np.linspace(0, len(path) - 1, frames).astype(int))
    tips = link_segments(arm, path)[2]
    reach = arm.l1 + arm.l2
    images = []
    for k in idx:
        fig = Figure(figsize=(size / 100, size / 100), dpi=100)
        canvas = FigureCanvasAgg(fig)
        ax = fig.add_axes((0, 0, 1, 1))
        _obstacles(ax, run.world)
        ax.plot(tips[: k + 1, 0], tips[: k + 1, 1], "-", color="tab:orange", lw=1)
        _arm(ax, arm, run.goal, "tab:green", alpha=0.3, lw=2)
        following = any(e.kind == "hit" and e.index <= k for e in run.result.events)
        _arm(ax, arm, path[k], "tab:red" if following else "tab:blue")
        ax.set_xlim(-reach * 1.05, reach * 1.05)
        ax.set_ylim(-reach * 1.05, reach * 1.05)
        ax.set_aspect("equal")
        ax.axis("off")
        canvas.draw()
        rgba = np.asarray(canvas.buffer_rgba())
        images.append(Image.fromarray(rgba[..., :3].copy()).convert("P", palette=Image.ADAPTIVE))
    out = Path(out)
    images[0].save(out, save_all=True, append_images=images[1:], duration=80, loop=0)
    return out
