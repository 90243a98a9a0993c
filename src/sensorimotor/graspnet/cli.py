"""``sensorimotor grasp ...``: train, evaluate, export and run the grasp network.

Only :mod:`argparse` is imported here; the handlers import the heavy modules.
"""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register"]


def _config(value: str):
    import json

    from sensorimotor.errors import InputError
    from sensorimotor.graspnet.config import PRESETS, GraspNetConfig

    if value in PRESETS:
        return PRESETS[value]
    path = Path(value)
    if not path.is_file():
        raise InputError(f"--config: {value!r} is neither a preset "
                         f"({', '.join(PRESETS)}) nor a JSON file")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise InputError(f"{path}: not valid JSON ({exc})") from None
    return GraspNetConfig.from_dict(data.get("model", data))


def _sources(args: argparse.Namespace):
    from sensorimotor.graspnet.train import DataSource

    sources = []
    if args.format != "synthetic":
        if not args.data:
            raise ValueError(f"--data is required for --format {args.format}")
        sources.append(DataSource(args.format, str(args.data), exclude=tuple(args.exclude),
                                  include=tuple(args.include), crop_px=args.crop_px))
    n_synth = args.synthetic if args.format != "synthetic" else (args.synthetic or 200)
    if n_synth:
        seed = args.seed if args.data_seed is None else args.data_seed
        sources.append(DataSource("synthetic", count=n_synth, seed=seed))
    return sources


def _train(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from sensorimotor.graspnet.train import TrainOptions, options_with, train

    options = options_with(TrainOptions(), steps=args.steps, batch_size=args.batch_size,
                           lr=args.lr, seed=args.seed, split_seed=args.data_seed,
                           val_fraction=args.val_fraction,
                           synthetic_fraction=args.synthetic_fraction,
                           eval_every=args.eval_every, max_minutes=args.minutes,
                           threads=args.threads, window_px=args.window,
                           full_size_steps=args.full_size_steps)
    result = train(_sources(args), Path(args.out), config=_config(args.config),
                   options=options, resume=args.resume, init_weights=args.init,
                   log=tqdm.write)
    summary = {"run_dir": str(result.run_dir), "step": result.step,
               "finished": result.finished, "train_loss": result.train_loss,
               "validation": result.validation}
    acc = ", ".join(f"{k} acc@0.25 {v['accuracy']['0.25']:.2f}"
                    for k, v in result.validation.items())
    from sensorimotor.cli import emit

    emit(args, summary, f"{'finished' if result.finished else 'stopped (resumable)'} at "
                        f"step {result.step}: train loss {result.train_loss:.4f}; {acc}; "
                        f"weights in {result.run_dir}")
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    from sensorimotor.cli import emit
    from sensorimotor.graspnet.infer import evaluate_weights

    result = evaluate_weights(Path(args.data), args.format, weights=args.weights,
                              include=tuple(args.include), exclude=tuple(args.exclude),
                              crop_px=args.crop_px, threads=args.threads)
    table = "  ".join(f"IoU>{k}: {100 * v:.1f}%" for k, v in result.to_dict()["accuracy"].items())
    emit(args, result.to_dict(), f"{result.n_images} images  {table}")
    return 0


def _export(args: argparse.Namespace) -> int:
    from sensorimotor.cli import emit
    from sensorimotor.graspnet.export import export_onnx

    out = Path(args.out)
    if out.exists() and not args.force:
        raise ValueError(f"--out: {out} exists (use --force to overwrite)")
    path = export_onnx(Path(args.weights), out, size_px=args.size)
    emit(args, {"onnx": str(path)}, f"wrote {path}")
    return 0


def _detect(args: argparse.Namespace) -> int:
    from sensorimotor.cli import emit
    from sensorimotor.graspnet.infer import default_weights, detect_file

    if args.int8 and args.weights:
        raise ValueError("--int8 and --weights: give one (--int8 is the shipped int8 model)")
    weights = Path(args.weights) if args.weights else (default_weights(int8=True)
                                                       if args.int8 else None)
    result = detect_file(Path(args.image), depth=Path(args.depth) if args.depth else None,
                         weights=weights,
                         n_grasps=args.n, crop_px=args.crop_px, threads=args.threads)
    data = result.to_dict()
    if args.overlay:
        from sensorimotor.graspnet.data import read_rgb
        from sensorimotor.viz.graspnet import write_detection_overlay

        out = write_detection_overlay(Path(args.overlay), Path(args.image).stem,
                                      read_rgb(Path(args.image)), result, force=args.force)
        data["overlay"] = str(out)
    if result.grasps:
        lines = [f"{i + 1}. uv=({g.center_uv[0]:.1f}, {g.center_uv[1]:.1f}) px  "
                 f"angle={g.angle * 57.29577951:.1f} deg  width={g.width_px:.1f} px  "
                 f"quality={g.quality:.2f}" for i, g in enumerate(result.grasps)]
        human = "\n".join(lines)
    else:
        human = f"no grasp found: {result.reason}"
    if args.overlay:
        human += f"\noverlay: {data['overlay']}"
    emit(args, data, human)
    return 0


def register(commands) -> None:
    """Add ``sensorimotor grasp train|evaluate|export|detect``."""
    grasp = commands.add("grasp", "the grasp detection network: train, evaluate, export, "
                         "detect", lambda args: (grasp.print_help(), 2)[1], json_flag=False)
    sub = grasp.add_subparsers(dest="grasp_command", metavar="ACTION")

    def data_args(p: argparse.ArgumentParser) -> None:
        p.add_argument("--data", help="data folder (Cornell: <root>/*/pcd*cpos.txt)")
        p.add_argument("--format", choices=("cornell", "jacquard", "synthetic"),
                       default="cornell", help="data set format (default cornell)")
        p.add_argument("--exclude", action="append", default=[], metavar="GLOB",
                       help="image names never loaded, e.g. 'pcd014*' (repeatable)")
        p.add_argument("--include", action="append", default=[], metavar="GLOB",
                       help="load only these image names (repeatable)")
        p.add_argument("--crop-px", type=float, default=None,
                       help="side of the image-centre crop, source px (default: 320 "
                            "Cornell, 1024 Jacquard)")
        p.add_argument("--threads", type=int, default=2, help="CPU threads (default 2)")
        p.add_argument("--json", action="store_true", help="print machine-readable JSON")

    t = sub.add_parser("train", help="train the network", description="Train the grasp "
                       "network on a data set (plus synthetic scenes).")
    data_args(t)
    t.add_argument("--out", required=True, help="run folder (weights, config, log)")
    t.add_argument("--config", default="paper",
                   help="preset (paper, grconvnet16, instance-nofpn, batch-fpn) or JSON file")
    t.add_argument("--synthetic", type=int, default=0,
                   help="also train on this many synthetic scenes")
    t.add_argument("--synthetic-fraction", type=float, default=None,
                   help="share of each batch from the synthetic scenes (default 0.5)")
    t.add_argument("--steps", type=int, default=None, help="optimizer steps (default 2000)")
    t.add_argument("--batch-size", type=int, default=None, help="images per step (default 8)")
    t.add_argument("--lr", type=float, default=None, help="peak learning rate (default 1e-3)")
    t.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    t.add_argument("--data-seed", type=int, default=None,
                   help="seeds the synthetic scenes and the validation split apart from --seed "
                        "(default: --seed); keep it fixed across fine-tuning runs so that they "
                        "validate on the same images")
    t.add_argument("--val-fraction", type=float, default=None,
                   help="share of images held out for validation (default 0.1)")
    t.add_argument("--eval-every", type=int, default=None,
                   help="steps between validations/checkpoints (default 200)")
    t.add_argument("--minutes", type=float, default=None,
                   help="stop (resumably) after this many minutes")
    t.add_argument("--window", type=int, default=None,
                   help="train on windows of this side (px) cut around labelled grasps: "
                        "about (224/side)^2 times cheaper per step")
    t.add_argument("--full-size-steps", type=int, default=None,
                   help="the last N steps train on the whole 224 px input")
    t.add_argument("--resume", action="store_true", help="continue the run in --out")
    t.add_argument("--init", type=Path, default=None,
                   help="start from these weights (fine-tuning) instead of random ones")
    t.set_defaults(func=_train)

    e = sub.add_parser("evaluate", help="rectangle-metric accuracy on a data set",
                       description="Accuracy of the top grasp at IoU 0.25 ... 0.50.")
    data_args(e)
    e.add_argument("--weights", default=None,
                   help="ONNX or safetensors weights (default: the shipped model)")
    e.set_defaults(func=_evaluate)

    x = sub.add_parser("export", help="export weights to ONNX",
                       description="Export safetensors weights to an ONNX model.")
    x.add_argument("weights", help="safetensors weights file")
    x.add_argument("--out", required=True, help="ONNX file to write")
    x.add_argument("--size", type=int, default=224, help="input side, px (default 224)")
    x.add_argument("--force", action="store_true", help="overwrite --out")
    x.add_argument("--json", action="store_true", help="print machine-readable JSON")
    x.set_defaults(func=_export)

    d = sub.add_parser("detect", help="detect grasps in an RGB(-D) image",
                       description="Detect parallel-jaw grasps with ONNX Runtime.")
    d.add_argument("image", help="RGB image (PNG/JPEG)")
    d.add_argument("--depth", default=None, help="depth image (TIFF in m, 16-bit PNG in mm)")
    d.add_argument("--weights", default=None,
                   help="ONNX model (default: the shipped one); safetensors needs torch")
    d.add_argument("--int8", action="store_true",
                   help="use the shipped int8 model (about 1.5-2.6x faster on a CPU)")
    d.add_argument("-n", type=int, default=3, help="number of grasps (default 3)")
    d.add_argument("--crop-px", type=float, default=None,
                   help="side of the image-centre crop, px (default: min(320, image side))")
    d.add_argument("--overlay", default=None, metavar="DIR",
                   help="write an overlay picture into DIR")
    d.add_argument("--force", action="store_true", help="overwrite an existing overlay")
    d.add_argument("--threads", type=int, default=2, help="CPU threads (default 2)")
    d.add_argument("--json", action="store_true", help="print machine-readable JSON")
    d.set_defaults(func=_detect)
