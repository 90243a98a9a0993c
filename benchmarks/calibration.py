"""Benchmark: automatic stereo calibration on the real 13-pair set, and on simulated rigs.

Real set (``../shared/data/stereo-chessboard``, 9x6, square = 1 unit): the whole stereo
calibration from the 26 image files (reading, detection, both cameras, the three
extrinsics methods, the triangulation check) is timed over repeats (median), with every
accuracy figure of the issue. A detector ablation shows what the cornerSubPix refinement of
the SB corners buys. Simulated rigs (:mod:`sensorimotor.sim.chessboard`): recovered
intrinsics and baseline against the exact truth over several seeds.

``--quick``: 4 real pairs once, one small simulated rig.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "stereo-chessboard"


def _real(quick: bool) -> dict:
    from sensorimotor.camera.calibration import (
        BoardSpec,
        DetectionOptions,
        calibrate_mono,
        calibrate_stereo,
    )

    if not DATA.is_dir():
        return {"skipped": f"real data not available: {DATA.resolve()} is absent"}
    board = BoardSpec(9, 6, 1.0)
    left = sorted(DATA.glob("left*.jpg"))
    right = sorted(DATA.glob("right*.jpg"))
    if quick:
        left, right = left[:4], right[:4]
    repeats = 1 if quick else 5
    times, cpu, result = [], [], None
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        result = calibrate_stereo(left, right, board)
        times.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    assert result is not None
    out = {
        "n_images": len(left) + len(right),
        "n_detected": result.left.detections.n_found + result.right.detections.n_found,
        "seconds_median": statistics.median(times), "seconds_all": times,
        # CPU time of this process: less sensitive than wall time to the other jobs
        # sharing the machine's cores.
        "cpu_seconds_median": statistics.median(cpu),
        "mono_rms_px": {"left": result.left.rms_px, "right": result.right.rms_px},
        "stereo_rms_px": result.rms_px,
        "adjacent_distance_squares": result.adjacent_distance,
        "adjacent_error_percent": 100 * result.adjacent_error,
        "nm_vs_kabsch_squares": result.nm_vs_kabsch,
        "baseline_squares": result.baseline,
        "renumbered": list(result.renumbered),
        "estimates": [e.to_dict() for e in result.estimates],
        "left_camera": result.left.to_dict(), "right_camera": result.right.to_dict(),
    }
    if not quick:
        ablation = {}
        for name, opts in (("SB + cornerSubPix (default)", DetectionOptions()),
                           ("SB accuracy only", DetectionOptions(refine_subpix=False)),
                           ("classic + cornerSubPix", DetectionOptions(sb_flags=()))):
            ablation[name] = {side: calibrate_mono(paths, board, detection=opts).rms_px
                              for side, paths in (("left", left), ("right", right))}
        out["detector_ablation_mono_rms_px"] = ablation
    return out


def _sim(quick: bool, seed: int) -> dict:
    from sensorimotor.camera.calibration import BoardSpec, calibrate_stereo
    from sensorimotor.sim.chessboard import (
        ChessboardRenderOptions,
        default_stereo_rig,
        render_stereo_views,
    )

    board = BoardSpec(9, 6, 0.025)
    rig = default_stereo_rig(baseline=0.09)
    seeds = [seed] if quick else [seed + k for k in range(5)]
    n_views = 5 if quick else 12
    options = ChessboardRenderOptions(supersample=1 if quick else 3)
    runs = []
    for s in seeds:
        views = render_stereo_views(rig, board, n_views, np.random.default_rng(s), options)
        res = calibrate_stereo([v.image for v in views.left], [v.image for v in views.right],
                               board)
        focal = max(abs(g.fx / t.fx - 1) for t, g in zip(rig.cameras, res.rig.cameras,
                                                          strict=True))
        focal = max(focal, max(abs(g.fy / t.fy - 1) for t, g in zip(rig.cameras,
                                                                   res.rig.cameras,
                                                                   strict=True)))
        pp = max(max(abs(g.cx - t.cx), abs(g.cy - t.cy))
                 for t, g in zip(rig.cameras, res.rig.cameras, strict=True))
        base = {e.method: abs(e.baseline / rig.baseline() - 1) for e in res.estimates}
        runs.append({"seed": s, "focal_error_percent": 100 * focal, "principal_point_px": pp,
                     "baseline_error_percent": {k: 100 * v for k, v in base.items()},
                     "stereo_rms_px": res.rms_px})
    return {"n_views": n_views, "supersample": options.supersample, "runs": runs,
            "worst_focal_error_percent": max(r["focal_error_percent"] for r in runs),
            "worst_principal_point_px": max(r["principal_point_px"] for r in runs),
            "worst_baseline_error_percent": max(max(r["baseline_error_percent"].values())
                                                for r in runs)}


def run(*, quick: bool, seed: int, out_dir: Path) -> dict:
    real = _real(quick)
    sim = _sim(quick, seed)
    lines = ["| figure | measured | target |", "|---|---|---|"]
    if "skipped" in real:
        lines.append(f"| real set | {real['skipped']} | |")
    else:
        lines += [
            f"| views detected (real) | {real['n_detected']} / {real['n_images']} | all |",
            f"| mono RMS left / right | {real['mono_rms_px']['left']:.3f} / "
            f"{real['mono_rms_px']['right']:.3f} px | ≤ 0.30 px |",
            f"| stereo RMS (stereoCalibrate, intrinsics fixed) | {real['stereo_rms_px']:.3f} px "
            f"| ≤ 0.45 px |",
            f"| adjacent triangulated corners | {real['adjacent_distance_squares']:.5f} squares "
            f"({real['adjacent_error_percent']:.3f} %) | within 0.5 % |",
            f"| Nelder-Mead vs closed form | {real['nm_vs_kabsch_squares']:.1e} squares "
            f"| < 1e-3 squares |",
            f"| baseline | {real['baseline_squares']:.4f} squares | OpenCV ref. ≈ 3.34 |",
            f"| whole stereo calibration, {real['n_images']} images (median of "
            f"{len(real['seconds_all'])}) | {real['seconds_median']:.2f} s wall, "
            f"{real['cpu_seconds_median']:.2f} s CPU | < 20 s (paper: 2 h by hand) |",
        ]
        for e in real["estimates"]:
            lines.append(f"| extrinsics {e['method']} | baseline {e['baseline']:.4f}, rotation "
                         f"{e['rotation_deg']:.4f}°, RMS 3D {e['rms_3d']:.5f} sq, RMS "
                         f"{e['rms_px']:.3f} px, {1000 * e['seconds']:.1f} ms | |")
        for name, v in real.get("detector_ablation_mono_rms_px", {}).items():
            lines.append(f"| mono RMS with {name} | {v['left']:.3f} / {v['right']:.3f} px | |")
    lines += [
        f"| sim ({len(sim['runs'])} rigs × {sim['n_views']} views): worst focal error | "
        f"{sim['worst_focal_error_percent']:.3f} % | within 0.5 % |",
        f"| sim: worst principal point error | {sim['worst_principal_point_px']:.2f} px "
        f"| within 2 px |",
        f"| sim: worst baseline error (any method) | {sim['worst_baseline_error_percent']:.3f} % "
        f"| within 0.5 % |",
    ]
    return {"real": real, "sim": sim, "table": "\n".join(lines)}
