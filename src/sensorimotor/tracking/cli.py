"""``sensorimotor track`` and ``sensorimotor sim throw``."""

from __future__ import annotations

import argparse

_METHODS = ("planes", "triangulate", "pinhole")


def register(commands) -> None:
    p = commands.add("track", "track darts in camera frames and print the predicted hit on the "
                     "board after every frame", _track)
    p.add_argument("--rig", required=True, help="camera rig file (YAML/JSON)")
    p.add_argument("--cam", required=True, nargs="+", action="extend",
                   metavar="DIR_OR_VIDEO", help="one image folder or video per rig camera")
    p.add_argument("--board", required=True, help="board file: point, normal, up (YAML)")
    p.add_argument("--timestamps", help="frame times: one row per frame (default: "
                   "timestamps.csv beside the frames, or the video frame rate)")
    p.add_argument("--bayer", choices=("BGGR", "RGGB", "GBRG", "GRBG"),
                   help="single-channel frames are raw Bayer with this colour order "
                        "(default: read sequence.yaml beside the frames)")
    p.add_argument("--method", choices=_METHODS, default="planes",
                   help="measurement model (default planes)")
    p.add_argument("--full-frame", action="store_true", help="no ROI mode")
    p.add_argument("--orientation", action="store_true",
                   help="remove the tail's wobble using the dart axis seen in the views")
    p.add_argument("--udp", metavar="[HOST:]PORT",
                   help="also send each prediction as a JSON datagram (host 127.0.0.1 "
                        "unless given)")
    c = commands.add("throw", "simulate a dart throw seen by cameras beside the board; write "
                     "frames, rig, board, timestamps and truth", _throw, sim=True)
    c.add_argument("--out", required=True, help="output folder")
    c.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    c.add_argument("--cameras", type=int, default=2, help="number of cameras, 1-4 (default 2)")
    c.add_argument("--fps", type=float, default=200.0, help="frame rate (default 200)")
    c.add_argument("--darts", type=int, default=1, help="darts in flight at once (1 or 2)")
    c.add_argument("--wobble", action="store_true", help="a wobbling dart")
    c.add_argument("--clutter", type=int, default=0,
                   help="dart-coloured objects in each background (default 0)")
    c.add_argument("--force", action="store_true", help="overwrite a non-empty --out")


def _udp_target(spec: str) -> tuple[str, int]:
    host, _, port = spec.rpartition(":")
    try:
        port_n = int(port)
    except ValueError:
        raise ValueError(f"--udp: expected [HOST:]PORT, got {spec!r}") from None
    if not 0 < port_n < 65536:
        raise ValueError(f"--udp: port out of range in {spec!r}")
    return host or "127.0.0.1", port_n


def _track(args: argparse.Namespace) -> int:
    import json
    import socket
    from pathlib import Path

    import yaml

    from sensorimotor.camera import CameraRig
    from sensorimotor.cli import _json_default
    from sensorimotor.errors import InputError
    from sensorimotor.tracking.io import FolderSource, load_board, load_timestamps
    from sensorimotor.tracking.kalman import FilterOptions
    from sensorimotor.tracking.manager import ManagerOptions
    from sensorimotor.tracking.pipeline import TrackerOptions, track_sequence
    from sensorimotor.tracking.segment import SegmentOptions

    try:
        rig = CameraRig.load(args.rig)
    except InputError:
        raise  # already names the file
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InputError(f"{args.rig}: {str(exc).splitlines()[0] if str(exc) else exc}") \
            from exc
    if len(args.cam) != len(rig):
        raise InputError(f"--cam: the rig {args.rig} has {len(rig)} cameras, got "
                         f"{len(args.cam)} --cam paths")
    board, gravity = load_board(args.board)
    times = None if args.timestamps is None else load_timestamps(args.timestamps, len(rig))
    bayer = args.bayer
    if bayer is None:
        for cam in args.cam:
            meta = Path(cam).parent / "sequence.yaml"
            if meta.is_file():
                bayer = (yaml.safe_load(meta.read_text()) or {}).get("bayer_pattern")
                break
    source = FolderSource(args.cam, times)
    fopt = FilterOptions() if gravity is None else FilterOptions(gravity=tuple(gravity))
    options = TrackerOptions(segment=SegmentOptions(bayer_pattern=bayer), filter=fopt,
                             manager=ManagerOptions(method=args.method,
                                                    orientation=args.orientation),
                             roi=not args.full_frame)
    sock = target = None
    if args.udp:
        target = _udp_target(args.udp)
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def show(pred) -> None:
        d = pred.to_dict()
        if sock is not None:
            sock.sendto(json.dumps(d, default=_json_default).encode(), target)
        if args.json:
            print(json.dumps(d, default=_json_default), flush=True)
        else:
            print(pred.describe(), flush=True)

    try:
        track_sequence(source, rig, board, options, callback=show)
    finally:
        if sock is not None:
            sock.close()
    return 0


def _throw(args: argparse.Namespace) -> int:
    from pathlib import Path

    import numpy as np

    from sensorimotor.cli import emit
    from sensorimotor.sim import darts as sd
    from sensorimotor.tracking.io import write_sequence

    if not 1 <= args.cameras <= 4:
        raise ValueError(f"--cameras: expected 1..4, got {args.cameras}")
    if args.darts not in (1, 2):
        raise ValueError(f"--darts: expected 1 or 2, got {args.darts}")
    if not 50 <= args.fps <= 1000:
        raise ValueError(f"--fps: expected 50..1000, got {args.fps}")
    if args.clutter < 0:
        raise ValueError(f"--clutter: expected >= 0, got {args.clutter}")
    out = Path(args.out)
    if out.exists() and any(out.iterdir()) and not args.force:
        raise ValueError(f"{out}: exists and is not empty (use --force to overwrite)")
    rng = np.random.default_rng(args.seed)
    seq = sd.simulate_throws(rng, n_cameras=args.cameras, n_darts=args.darts,
                             wobble=args.wobble, clutter=args.clutter, fps=args.fps)
    write_sequence(seq, out, force=True)
    hits = [d.hit_board.tolist() for d in seq.darts]
    emit(args, {"out": str(out), "frames": len(seq.frames), "hit_board": hits,
                "t_impact": [d.t_impact for d in seq.darts]},
         f"wrote {len(seq.frames)} frames x {args.cameras} cameras to {out}; true hit "
         + ", ".join(f"({h[0] * 100:+.1f}, {h[1] * 100:+.1f}) cm" for h in hits)
         + f"\ntrack it: sensorimotor track --rig {out}/rig.yaml --board {out}/board.yaml "
         + "--cam " + " ".join(f"{out}/cam{c}" for c in range(args.cameras)))
    return 0
