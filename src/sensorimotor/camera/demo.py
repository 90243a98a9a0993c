"""The report's calibration section: a simulated stereo rig calibrated from its images.

A rig of two 640x480 cameras with different intrinsics and barrel distortion looks at a
9x6 board of 25 mm squares in random poses; :mod:`sensorimotor.sim.chessboard` renders
the views (anti-aliased, blurred, noisy) and :func:`calibrate_stereo` recovers everything
from the pixels alone. The section shows the corners found on one view, the recovered
parameters beside the true ones, and the three extrinsics methods side by side.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["section"]

_SQUARE = 0.025  # m
_BASELINE = 0.09  # m
_VIEWS = 12


def section(out_dir: Path, rng: np.random.Generator):
    import cv2

    from sensorimotor.camera.calibration import BoardSpec, calibrate_stereo
    from sensorimotor.sim.chessboard import default_stereo_rig, render_stereo_views
    from sensorimotor.viz import camera as vizcam
    from sensorimotor.viz.report import Figure, Metric, Section

    out_dir = Path(out_dir)
    board = BoardSpec(9, 6, _SQUARE)
    true_rig = default_stereo_rig(baseline=_BASELINE)
    views = render_stereo_views(true_rig, board, _VIEWS, rng)
    result = calibrate_stereo([v.image for v in views.left], [v.image for v in views.right],
                              board)

    # 1. corners found on one view (detected in colour, truth as white crosses)
    k = int(np.argmax(result.left.per_view_rms_px))  # the hardest view
    det = result.left.detections[int(result.left.used[k])]
    img = vizcam.draw_corners(views.left[k].image, det.corners, board.pattern_size,
                              views.left[k].corners, scale=1)
    zoom = vizcam.draw_corner_zoom(views.left[k].image, det.corners, views.left[k].corners,
                                   centre=board.n_corners // 2, half_px=15, scale=16)
    zoom = cv2.resize(zoom, (img.shape[0], img.shape[0]), interpolation=cv2.INTER_AREA)
    vizcam.save_png(np.hstack([img, zoom]), out_dir / "camera_corners.png")
    err = np.linalg.norm(np.concatenate([d.corners - v.corners for d, v in
                                         zip(result.left.detections, views.left, strict=True)]),
                         axis=1)

    # 2. recovered vs true
    rows, metrics = [], []
    for name, true, got in zip(("left", "right"), true_rig.cameras, result.rig.cameras,
                               strict=True):
        for p, unit in (("fx", "px"), ("fy", "px"), ("cx", "px"), ("cy", "px")):
            t, g = getattr(true, p), getattr(got, p)
            rel = p in ("fx", "fy")
            e = abs(g / t - 1) if rel else abs(g - t)
            rows.append((f"{name} {p}", f"{t:.2f}", f"{g:.2f}",
                         f"{100 * e:.3f} %" if rel else f"{e:.2f} px"))
            metrics.append(Metric(f"{name} {p} (true {t:.1f} {unit})", f"{g:.2f} {unit}",
                                  target="within 0.5 %" if rel else "within 2 px",
                                  passed=bool(e < 0.005) if rel else bool(e < 2.0)))
        for j, dname in enumerate(("k1", "k2")):
            rows.append((f"{name} {dname}", f"{true.dist[j]:+.4f}", f"{got.dist[j]:+.4f}",
                         f"{abs(got.dist[j] - true.dist[j]):.4f}"))
    b_err = abs(result.baseline / true_rig.baseline() - 1)
    rows.append(("baseline [mm]", f"{1000 * true_rig.baseline():.2f}",
                 f"{1000 * result.baseline:.2f}", f"{100 * b_err:.3f} %"))
    metrics.append(Metric(f"baseline (true {1000 * true_rig.baseline():.2f} mm)",
                          f"{1000 * result.baseline:.2f} mm", target="within 0.5 %",
                          passed=bool(b_err < 0.005)))
    vizcam.plot_parameter_table(rows, ("parameter", "true", "recovered", "error"),
                                out_dir / "camera_parameters.png",
                                title="simulated stereo rig: recovered vs true")

    # 3. the three extrinsics methods
    true_l2r = np.linalg.inv(true_rig.cam2world[1])
    mrows = []
    for e in result.estimates:
        dt = 1000 * np.linalg.norm(e.left2right[:3, 3] - true_l2r[:3, 3])
        c = (np.trace(true_l2r[:3, :3].T @ e.left2right[:3, :3]) - 1) / 2
        dr = np.degrees(np.arccos(np.clip(c, -1, 1)))
        mrows.append((e.method, f"{1000 * e.baseline:.3f}", f"{dt:.3f}", f"{dr:.4f}",
                      f"{1000 * e.rms_3d:.3f}", f"{e.rms_px:.3f}", f"{1000 * e.seconds:.1f}"))
        metrics.append(Metric(f"extrinsics {e.method}: baseline, translation error",
                              f"{1000 * e.baseline:.2f} mm, {dt:.2f} mm off"))
    vizcam.plot_parameter_table(
        mrows, ("method", "baseline mm", "T error mm", "R error °", "RMS 3D mm", "RMS px",
                "time ms"), out_dir / "camera_extrinsics.png",
        title="stereo extrinsics three ways")
    metrics += [
        Metric("corner detection error (RMS vs exact truth)",
               f"{np.sqrt(np.mean(err**2)):.3f} px"),
        Metric("single-camera RMS reprojection (left / right)",
               f"{result.left.rms_px:.3f} / {result.right.rms_px:.3f} px"),
        Metric("stereo RMS (stereoCalibrate, intrinsics fixed)", f"{result.rms_px:.3f} px"),
        Metric("Nelder-Mead vs closed form (largest corner distance)",
               f"{1000 * result.nm_vs_kabsch:.2e} mm", target="< 1e-3 squares",
               passed=bool(result.nm_vs_kabsch < 1e-3 * _SQUARE)),
        Metric("adjacent triangulated corners (mean, true 25 mm)",
               f"{1000 * result.adjacent_distance:.3f} mm", target="within 0.5 %",
               passed=bool(result.adjacent_error < 0.005)),
        Metric("calibration time (detection + mono x2 + stereo x3)",
               f"{result.seconds:.1f} s", paper="2 h (corners clicked by hand)"),
    ]

    # 4. per-view errors and the rig
    vizcam.plot_reprojection_errors([result.left.per_view_rms_px, result.right.per_view_rms_px],
                                    ["left", "right"], out_dir / "camera_reprojection.png")
    boards = [board.object_points() @ T[:3, :3].T + T[:3, 3] for T in result.left.board2cam]
    vizcam.plot_rig(true_rig.cam2world, result.rig.cam2world, boards,
                    out_dir / "camera_rig.png", title="recovered rig and board poses")

    return Section(
        title="Camera calibration (automatic)",
        summary=(f"A simulated stereo rig (two 640x480 cameras, barrel distortion, 90 mm "
                 f"baseline) sees a 9x6 chessboard of 25 mm squares in {_VIEWS} random poses. "
                 "The images are ray-traced with 3x3 supersampling, blur and noise. Everything "
                 "is recovered from the pixels: corners by findChessboardCornersSB refined with "
                 "cornerSubPix, each camera by calibrateCamera, and the extrinsics three ways: "
                 "the dart paper's Nelder-Mead on 3D board corners, the Kabsch closed form, and "
                 "stereoCalibrate with the intrinsics fixed."),
        figures=[Figure("camera_corners.png",
                        f"Corners found on left view {k + 1} (the one with the largest "
                        "reprojection error); right: a corner enlarged 16 times, detected "
                        "(red) against the exact truth (green)."),
                 Figure("camera_parameters.png", "Recovered versus true parameters."),
                 Figure("camera_extrinsics.png",
                        "The three extrinsics methods side by side (errors against the truth)."),
                 Figure("camera_reprojection.png", "Per-view RMS reprojection error."),
                 Figure("camera_rig.png", "Recovered cameras and board corners; crosses: "
                                          "true camera centres.")],
        metrics=metrics,
        notes=[f"Renumbered right views (board turned by 180°): "
               f"{', '.join(result.renumbered) or 'none'}.",
               "On the real 13-pair OpenCV set see `sensorimotor bench calibration`."],
    )
