"""``sensorimotor cable IMAGE...`` and ``sensorimotor sim cable``.

Only :mod:`argparse` is imported here; the work is imported inside the handlers so that
``sensorimotor --help`` stays instant.
"""

from __future__ import annotations

import argparse
import contextlib
import math
from pathlib import Path

__all__ = ["register"]

# the first image's wait after which the command says it is compiling its kernels (a warm
# run takes milliseconds an image, and loads the cached kernels in a few seconds)
COMPILE_NOTICE_AFTER_S = 8.0
COMPILE_NOTICE = ("sensorimotor cable: compiling its kernels for this machine; this happens "
                  "once (about 2 minutes on a 2-core test machine), later runs load them "
                  "from the cache")


def register(commands) -> None:
    """Add ``cable`` and ``sim cable`` to the command line."""
    p = commands.add("cable", "find a cable in photos and a grasp at each of its ends "
                     "(one JSON object per image with --json)", _cable)
    p.add_argument("images", nargs="+", metavar="IMAGE", help="image files (any OpenCV "
                   "format; colour, grey or with alpha)")
    p.add_argument("--overlay", metavar="DIR", help="write DIR/<image>_cable.png pictures "
                   "of the trace, ellipses and grasps")
    p.add_argument("--camera", metavar="CAM.yaml", help="camera model (CameraModel.save "
                   "or an OpenCV FileStorage file): adds the world grasp pose")
    p.add_argument("--table-z", type=float, metavar="Z", help="height of the table plane "
                   "in the world frame, metres (with --camera; without --cam2world the "
                   "world is the camera frame and Z the table's depth)")
    p.add_argument("--cam2world", metavar="T.txt", help="4x4 camera-to-world transform, "
                   "16 numbers in a text file (default identity)")
    p.add_argument("--grasp-distance", type=float, default=None, metavar="PX",
                   help="grasp point distance behind the connector or end, pixels "
                   "(default 40)")
    p.add_argument("--force", action="store_true", help="overwrite existing overlays")

    s = commands.add("cable", "write simulated cable photos (PNG) with their exact truth "
                     "(JSON)", _sim_cable, sim=True)
    s.add_argument("--out", required=True, metavar="DIR", help="output folder")
    s.add_argument("--count", type=int, default=10, help="number of scenes (default 10)")
    s.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    s.add_argument("--lighting", default="random", help="normal, low, high, gradient, "
                   "shadow or random (default)")
    s.add_argument("--distractors", type=int, default=0, help="most distractor objects")
    s.add_argument("--force", action="store_true", help="overwrite existing files")


def _cable(args: argparse.Namespace) -> int:
    from dataclasses import replace

    import numpy as np

    from sensorimotor.cable.pipeline import CableOptions, estimate_grasps
    from sensorimotor.camera import CameraModel, read_image
    from sensorimotor.cli import emit, notice_if_slow
    from sensorimotor.errors import InputError

    if (args.camera is None) != (args.table_z is None):
        raise InputError("--camera and --table-z: give both or neither")
    if args.cam2world is not None and args.camera is None:
        raise InputError("--cam2world: needs --camera")
    camera = CameraModel.load(args.camera) if args.camera else None
    cam2world = None
    if args.cam2world:
        try:
            cam2world = np.loadtxt(args.cam2world, dtype=np.float64).reshape(4, 4)
        except (OSError, ValueError) as exc:
            raise InputError(f"{args.cam2world}: not a 4x4 transform ({exc})") from exc
    options = CableOptions()
    if args.grasp_distance is not None:
        if not args.grasp_distance >= 0:
            raise InputError("--grasp-distance: must be non-negative")
        options = replace(options, grasp=replace(options.grasp,
                                                 grasp_distance_px=args.grasp_distance))
    overlay_dir = Path(args.overlay) if args.overlay else None
    if overlay_dir is not None:
        targets = [overlay_dir / f"{Path(p).stem}_cable.png" for p in args.images]
        existing = [str(t) for t in targets if t.exists()]
        if existing and not args.force:
            raise InputError(f"{existing[0]}: exists (use --force to overwrite)")
    for i, path in enumerate(args.images):
        image = read_image(path, mode="unchanged")
        # (the first call compiles the Numba kernels where their cache is empty)
        with notice_if_slow(COMPILE_NOTICE, COMPILE_NOTICE_AFTER_S) if i == 0 \
                else contextlib.nullcontext():
            result = estimate_grasps(image, options, camera=camera, table_z=args.table_z,
                                     cam2world=cam2world)
        record = {"image": str(path)}
        record.update(result.to_dict(centerline=True) if result else
                      {"found": False, "reason": str(result), "stage": result.stage})
        if overlay_dir is not None:
            from sensorimotor.viz.cable import save_cable_overlay

            record["overlay"] = str(save_cable_overlay(
                overlay_dir / f"{Path(path).stem}_cable.png", image, result))
        emit(args, record, _human(path, result, record.get("overlay")))
    return 0


def _human(path, result, overlay) -> str:
    if not result:
        return f"{path}: {result}"
    lines = [f"{path}: cable {result.width_px:.1f} px wide, {result.trace.centerline.shape[0]} "
             f"trace points, segmentation {result.segmentation.method}"
             + (f", {result.n_cables} cable-like blobs (most prominent used)"
                if result.several_cables else "")]
    for label, e in zip("AB", result.ends, strict=True):
        conn = (f"connector ({e.connector_uv[0]:.1f}, {e.connector_uv[1]:.1f})"
                if e.has_connector else "no connector")
        lines.append(f"  end {label}: ({e.end_uv[0]:.1f}, {e.end_uv[1]:.1f})"
                     f"{' cut by the border' if e.truncated else ''}, {conn}; grasp "
                     f"({e.grasp_uv[0]:.1f}, {e.grasp_uv[1]:.1f}) cable "
                     f"{e.cable_angle_deg:+.1f} deg, close {e.closing_angle_deg:+.1f} deg "
                     f"[{e.tangent_method}, confidence {e.confidence:.2f}]")
        if e.world is not None:
            p = e.world.position
            lines.append(f"    world ({p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}) m, yaw "
                         f"{math.degrees(e.world.yaw):+.1f} deg")
    lines.append(f"  {result.timings.get('total', 0.0) * 1e3:.1f} ms")
    if overlay:
        lines.append(f"  overlay: {overlay}")
    return "\n".join(lines)


def _sim_cable(args: argparse.Namespace) -> int:
    from sensorimotor.cli import emit
    from sensorimotor.errors import InputError
    from sensorimotor.sim.cables import write_cable_scenes

    if args.count < 1:
        raise InputError("--count: must be at least 1")
    if args.distractors < 0:
        raise InputError("--distractors: must be non-negative")
    written = write_cable_scenes(Path(args.out), args.count, seed=args.seed,
                                 lighting=args.lighting, distractors=args.distractors,
                                 force=args.force)
    emit(args, {"written": [str(p) for p in written]},
         f"wrote {len(written)} scenes into {args.out}")
    return 0

