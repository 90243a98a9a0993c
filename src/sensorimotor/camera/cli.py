"""``sensorimotor calibrate mono|stereo`` and ``sensorimotor sim chessboard``.

Only argparse and the standard library at module level; the work is imported inside the
handlers so that ``--help`` stays instant.
"""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register"]


def _board(args: argparse.Namespace):
    from sensorimotor.camera.calibration import BoardSpec

    try:
        return BoardSpec.parse(args.board, args.square)
    except ValueError as exc:
        raise ValueError(f"--board/--square: {exc}") from exc


def _check_output(path: str, force: bool) -> Path:
    from sensorimotor.errors import InputError

    out = Path(path)
    if out.suffix.lower() not in (".yaml", ".yml", ".json"):
        raise InputError(f"{out}: -o must end in .yaml, .yml or .json")
    if out.exists() and not force:
        raise InputError(f"{out}: already exists (pass --force to overwrite it)")
    return out


def _mono(args: argparse.Namespace) -> int:
    from sensorimotor.camera.calibration import CalibrationOptions, calibrate_mono
    from sensorimotor.cli import emit

    board = _board(args)
    out = _check_output(args.output, args.force)
    result = calibrate_mono(args.images, board, CalibrationOptions(n_dist=args.dist))
    result.camera.save(out)
    cam = result.camera
    lines = [result.detections.summary(),
             f"RMS reprojection error {result.rms_px:.3f} px over {len(result.used)} views",
             f"fx {cam.fx:.2f}  fy {cam.fy:.2f}  cx {cam.cx:.2f}  cy {cam.cy:.2f} px",
             "dist " + " ".join(f"{d:+.5f}" for d in cam.dist),
             "per-view RMS (px): " + ", ".join(
                 f"{n} {e:.3f}" for n, e in zip(result.view_names, result.per_view_rms_px,
                                                strict=True)),
             f"wrote {out}"]
    emit(args, {**result.to_dict(), "output": str(out)}, "\n".join(lines))
    return 0


def _stereo(args: argparse.Namespace) -> int:
    from sensorimotor.camera.calibration import CalibrationOptions, calibrate_stereo
    from sensorimotor.cli import emit

    board = _board(args)
    out = _check_output(args.output, args.force)
    result = calibrate_stereo(args.left, args.right, board,
                              CalibrationOptions(n_dist=args.dist), method=args.method)
    result.rig.save(out)
    unit = "squares" if board.square == 1.0 else "units"
    lines = ["left: " + result.left.detections.summary(),
             "right: " + result.right.detections.summary(),
             f"mono RMS: left {result.left.rms_px:.3f} px, right {result.right.rms_px:.3f} px",
             f"stereo RMS (stereoCalibrate, intrinsics fixed): {result.rms_px:.3f} px over "
             f"{len(result.pairs)} pairs",
             "", "extrinsics, three ways:",
             f"  {'method':<18}{'baseline':>12}{'rotation':>11}{'RMS 3D':>12}{'RMS px':>9}",
             *(f"  {e.method:<18}{e.baseline:>12.5f}{e.rotation_deg:>10.4f}°{e.rms_3d:>12.6f}"
               f"{e.rms_px:>9.3f}" for e in result.estimates),
             f"Nelder-Mead vs closed form: {result.nm_vs_kabsch:.2e} {unit} (largest corner "
             f"distance)",
             f"adjacent triangulated corners: {result.adjacent_distance:.5f} {unit} "
             f"(square {board.square:g}, error {100 * result.adjacent_error:.3f} %)",
             f"rig from {result.method}: baseline {result.baseline:.5f} {unit}"]
    if result.renumbered:
        lines.append("renumbered (board seen turned by 180°): " + ", ".join(result.renumbered))
    if result.skipped:
        lines.extend(result.skipped)
    lines.append(f"wrote {out}")
    emit(args, {**result.to_dict(), "output": str(out)}, "\n".join(lines))
    return 0


def _sim_chessboard(args: argparse.Namespace) -> int:
    import json

    import numpy as np

    from sensorimotor.camera.calibration import BoardSpec
    from sensorimotor.cli import emit
    from sensorimotor.sim.chessboard import (
        ChessboardRenderOptions,
        default_stereo_rig,
        write_stereo_views,
    )

    board = BoardSpec.parse(args.board, args.square)
    out = Path(args.out)
    if out.exists() and any(out.iterdir()) and not args.force:
        raise ValueError(f"{out}: folder exists and is not empty (pass --force)")
    rig = default_stereo_rig(baseline=args.baseline)
    truth = write_stereo_views(out, rig, board, args.views, np.random.default_rng(args.seed),
                               ChessboardRenderOptions(supersample=args.supersample))
    emit(args, truth, f"wrote {2 * args.views} images, {out / 'rig_true.yaml'} and "
         f"{out / 'truth.json'} into {out}\n{json.dumps(truth['rig'], indent=None)}")
    return 0


def _add_board(p: argparse.ArgumentParser) -> None:
    p.add_argument("--board", default="9x6",
                   help="inner corners COLSxROWS (where four squares meet), default 9x6")
    p.add_argument("--square", type=float, default=1.0,
                   help="side of one square, in the unit the results should have (default 1)")


def register(commands) -> None:
    """Add ``calibrate mono``, ``calibrate stereo`` and ``sim chessboard``."""
    top = commands.add("calibrate", "calibrate cameras from chessboard images, automatically",
                       _missing_mode, json_flag=False)
    modes = top.add_subparsers(dest="calibrate_mode", metavar="MODE")
    mono = modes.add_parser("mono", help="calibrate one camera",
                            description="Detect the chessboard in every image, calibrate "
                                        "one camera (cv2.calibrateCamera) and write it.")
    _add_board(mono)
    mono.add_argument("images", nargs="+", help="chessboard images of one camera")
    stereo = modes.add_parser("stereo", help="calibrate a stereo pair",
                              description="Calibrate both cameras, then the extrinsics three "
                                          "ways (Nelder-Mead on 3D corners as in the dart "
                                          "paper, Kabsch closed form, cv2.stereoCalibrate), "
                                          "and write the rig.")
    _add_board(stereo)
    stereo.add_argument("--left", nargs="+", required=True, help="left images, in pair order")
    stereo.add_argument("--right", nargs="+", required=True, help="right images, same order")
    stereo.add_argument("--method", default="stereo-calibrate",
                        choices=("stereo-calibrate", "nelder-mead", "kabsch"),
                        help="which extrinsics the rig file gets (default stereo-calibrate)")
    for p, func in ((mono, _mono), (stereo, _stereo)):
        p.add_argument("-o", "--output", required=True,
                       help="camera / rig file to write (.yaml, .yml or .json)")
        p.add_argument("--force", action="store_true", help="overwrite an existing output")
        p.add_argument("--dist", type=int, default=5, choices=(4, 5, 8),
                       help="distortion coefficients to fit (default 5)")
        p.add_argument("--json", action="store_true", help="print machine-readable JSON on stdout")
        p.set_defaults(func=func)

    sim = commands.add("chessboard", "render a simulated stereo rig's chessboard views with "
                       "their truth", _sim_chessboard, sim=True)
    _add_board(sim)
    sim.add_argument("--views", type=int, default=12, help="stereo pairs (default 12)")
    sim.add_argument("--baseline", type=float, default=3.6,
                     help="baseline of the simulated rig, in the unit of --square (default 3.6)")
    sim.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    sim.add_argument("--supersample", type=int, default=3,
                     help="anti-aliasing samples per pixel side (default 3)")
    sim.add_argument("--out", required=True, help="folder for the images and truth")
    sim.add_argument("--force", action="store_true", help="write into a non-empty folder")


def _missing_mode(args: argparse.Namespace) -> int:
    raise ValueError("calibrate: choose a mode: `sensorimotor calibrate mono ...` or "
                     "`sensorimotor calibrate stereo ...` (see --help)")
