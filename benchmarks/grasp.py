"""Benchmark ``grasp``: the paper's Tables 1 and 2 on this machine, seeded.

For the network of Wang et al. 2023 (instance norm + FPN), the GR-ConvNet-16 baseline
(batch norm, no FPN) and the two ablations (instance norm without FPN, FPN with batch
norm), each trained here on the same data (synthetic scenes + Cornell pcd0100-0139) with
the same budget: rectangle-metric accuracy at IoU 0.25 ... 0.50 on held-out Cornell
images (pcd0140-0149, never trained on) and on held-out synthetic scenes, parameters, and
frames per second at 224x224 for PyTorch and ONNX Runtime with 1 and 2 threads, ONNX both
as the plain export and as the default one with the exact export-time rewrites (fused
tail, phase upsampling: :mod:`sensorimotor.graspnet.export`), timed interleaved in one
loop so that their ratio holds on a busy machine. The shipped model is measured the same
way, plus its int8-quantized ONNX variants.

Environment variables: ``SENSORIMOTOR_GRASP_BUDGET_MIN`` (training minutes per model,
default 12), ``SENSORIMOTOR_GRASP_MODELS`` (comma-separated presets to train, default all
four; ``none`` measures only the shipped model).
"""

from __future__ import annotations

import logging
import os
import statistics
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "cornell" / "01"
HELDOUT = "pcd014*"


def _fps(model, onnx: dict[str, Path], reps: int, size: int = 224) -> dict[str, float]:
    """Frames per second, median of ``reps`` calls, of eager PyTorch (``model``; None: not
    timed) and of each ONNX file in ``onnx`` (key: label), with 1 and 2 threads.

    The ONNX variants are interleaved among themselves, then the PyTorch ones: every
    variant runs twice per round, in a rotating order, so all see the same load, and only
    the second call is timed, so that threads still spinning from the previous variant do
    not land on one variant. PyTorch's OpenMP threads spin long enough after a call to
    halve the speed of a 2-thread ORT call that follows, hence the two loops.
    """
    import torch

    from sensorimotor.graspnet.infer import GraspDetector

    calls = {}
    if model is not None:
        x = torch.zeros(1, model.config.in_channels, size, size)
        model.eval()

        def eager(threads: int):
            def call() -> None:
                torch.set_num_threads(threads)
                with torch.no_grad():
                    model(x)
            return call

        calls.update({f"torch_{t}t": eager(t) for t in (1, 2)})
    for label, path in onnx.items():
        for t in (1, 2):
            det = GraspDetector(path, threads=t)
            xo = np.zeros((det.config.in_channels, det.size_px, det.size_px), np.float32)
            calls[f"{label}_{t}t"] = (lambda d, a: lambda: d.predict(a))(det, xo)
    before = torch.get_num_threads()
    times = {k: [] for k in calls}
    for k in calls:  # warm-up
        calls[k]()
    for names in ([k for k in calls if not k.startswith("torch")],
                  [k for k in calls if k.startswith("torch")]):
        for r in range(reps if names else 0):
            for k in names[r % len(names):] + names[: r % len(names)]:
                calls[k]()
                t0 = time.perf_counter()
                calls[k]()
                times[k].append(time.perf_counter() - t0)
    torch.set_num_threads(before)
    return {k: 1.0 / statistics.median(v) for k, v in times.items()}


def _heldout(seed: int, n_synth: int):
    from sensorimotor.graspnet.train import DataSource, load_source, synthetic_samples

    cornell = []
    if DATA.is_dir():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cornell = load_source(DataSource("cornell", str(DATA), include=(HELDOUT,)))
    synth = synthetic_samples(n_synth, seed=10_000 + seed)  # never the training stream
    return cornell, synth


def _accuracy(predict, inputs: str, cornell, synth) -> dict:
    from sensorimotor.graspnet.data import CropOptions
    from sensorimotor.graspnet.evaluate import evaluate

    out = {}
    if cornell:
        out["cornell"] = evaluate(predict, cornell, crop=CropOptions(crop_px=320),
                                  inputs=inputs).to_dict()
    out["synthetic"] = evaluate(predict, synth, crop=CropOptions(crop_px=320),
                                inputs=inputs).to_dict()
    return out


def _fmt(acc: dict, key: str, t: str) -> str:
    return f"{100 * acc[key]['accuracy'][t]:.1f}" if key in acc else "n/a"


def run(*, quick: bool, seed: int, out_dir: Path) -> dict:
    import torch

    from sensorimotor.graspnet.checkpoint import load_model
    from sensorimotor.graspnet.config import PRESETS
    from sensorimotor.graspnet.evaluate import IOU_THRESHOLDS
    from sensorimotor.graspnet.export import export_model, quantize_int8
    from sensorimotor.graspnet.infer import GraspDetector, default_weights
    from sensorimotor.graspnet.model import GraspNet, count_parameters
    from sensorimotor.graspnet.train import DataSource, TrainOptions, train

    reps = 1 if quick else 30
    budget = float(os.environ.get("SENSORIMOTOR_GRASP_BUDGET_MIN", "12"))
    names = os.environ.get("SENSORIMOTOR_GRASP_MODELS", ",".join(
        ("grconvnet16",) if quick else PRESETS)).split(",")
    names = [] if names == ["none"] else names
    cornell, synth = _heldout(seed, 2 if quick else 50)
    if quick:
        cornell = cornell[:2]
    rows, results = [], {"models": {}, "budget_min_per_model": 0 if quick else budget}
    tmp = Path(tempfile.mkdtemp(prefix="bench_grasp_"))

    def measure(label: str, model, acc: dict, extra: dict, title: str = "") -> None:
        plain = export_model(model, tmp / f"{label}_plain.onnx", fuse=False,
                             phase_upsampling=False)
        fused = export_model(model, tmp / f"{label}_fused.onnx")
        speeds = _fps(model, {"ort": plain, "ort_fused": fused}, reps)
        results["models"][label] = {"config": model.config.to_dict(),
                                    "parameters": count_parameters(model),
                                    "accuracy": acc, "fps": speeds, **extra}
        rows.append((title or label, model.config, count_parameters(model), acc, speeds))

    # the shipped model
    shipped = default_weights()
    if shipped.is_file() and shipped.with_suffix(".safetensors").is_file():
        model = load_model(shipped.with_suffix(".safetensors"))
        det = GraspDetector(shipped, threads=2)
        measure("shipped", model, _accuracy(det.predict, model.config.inputs, cornell, synth),
                {})
        # int8: static quantization calibrated on training-distribution inputs
        from sensorimotor.graspnet.data import CropOptions, prepare_sample
        from sensorimotor.graspnet.train import synthetic_samples

        calib = [prepare_sample(s, CropOptions(crop_px=320))[0]
                 for s in synthetic_samples(2 if quick else 24, seed=20_000 + seed)]
        root_log = logging.getLogger()
        level = root_log.level
        root_log.setLevel(logging.ERROR)  # the quantizer logs a line per normalization
        try:  # of the plain and of the fused float export
            int8 = {key: quantize_int8(tmp / f"shipped_{name}.onnx",
                                       tmp / f"shipped_{name}_int8.onnx", np.stack(calib))
                    for key, name in (("ort", "plain"), ("ort_fused", "fused"))}
        finally:
            root_log.setLevel(level)
        acc8 = {key: _accuracy(GraspDetector(path, threads=2).predict, model.config.inputs,
                               cornell, synth) for key, path in int8.items()}
        fps8 = _fps(None, int8, reps)
        results["models"]["shipped-int8"] = {"accuracy": acc8["ort_fused"],
                                             "accuracy_plain_export": acc8["ort"],
                                             "fps": fps8}
        rows.append(("shipped int8 (ORT; accuracy of the rewritten one)", model.config,
                     count_parameters(model), acc8["ort_fused"],
                     {"torch_1t": float("nan"), "torch_2t": float("nan"), **fps8}))

    # the comparison: each preset trained with the same data and budget
    for name in names:
        config = PRESETS[name]
        sources = [DataSource("cornell", str(DATA), exclude=(HELDOUT,))] if DATA.is_dir() \
            else []
        sources.append(DataSource("synthetic", count=6 if quick else 200, seed=seed))
        if quick:
            options = TrainOptions(steps=2, batch_size=2, eval_every=2, window_px=64,
                                   threads=1, seed=seed, val_fraction=0.1)
        else:  # steps from a measured step time, so the schedule fits the budget
            probe = GraspNet(config)
            torch.set_num_threads(1)
            opt = torch.optim.Adam(probe.parameters())
            x = torch.zeros(8, 4, 128, 128)
            t0 = time.perf_counter()
            for _ in range(3):
                loss = probe(x).square().mean()
                opt.zero_grad()
                loss.backward()
                opt.step()
            step_s = (time.perf_counter() - t0) / 3 * 1.3  # data, validation, full size
            steps = max(int(budget * 60 / step_s), 20)
            options = TrainOptions(steps=steps, eval_every=max(steps // 4, 1),
                                   window_px=128, full_size_steps=steps // 10, threads=1,
                                   seed=seed, max_minutes=budget)
        result = train(sources, tmp / name, config=config, options=options, progress=False)
        model = load_model(tmp / name / "best.safetensors")
        det = GraspDetector(export_model(model, tmp / f"{name}.onnx"), threads=2)
        measure(name, model, _accuracy(det.predict, config.inputs, cornell, synth),
                {"steps": result.step})

    # a cheaper first and last layer (5x5 instead of 9x9): speed only, not trained here
    from dataclasses import replace

    cheap = GraspNet(replace(PRESETS["paper"], first_kernel=5)).eval()
    measure("paper-5x5-speed-only", cheap, {}, {},
            title="paper, 5x5 first/last conv (speed only, untrained)")

    header = ("| model | norm | FPN | params | " +
              " | ".join(f"Cornell IoU {t:.2f}" for t in IOU_THRESHOLDS) +
              " | synthetic IoU 0.25 | PyTorch 1t / 2t (frame/s) | ORT 1t / 2t (frame/s) |"
              " ORT rewritten 1t / 2t (frame/s) |")
    lines = [header, "|" + "---|" * (header.count("|") - 1)]
    for label, config, params, acc, fps in rows:
        lines.append(f"| {label} | {config.norm} | {'yes' if config.fpn else 'no'} | "
                     f"{params:,} | " +
                     " | ".join(_fmt(acc, "cornell", f"{t:.2f}") for t in IOU_THRESHOLDS) +
                     f" | {_fmt(acc, 'synthetic', '0.25')} | "
                     f"{fps['torch_1t']:.1f} / {fps['torch_2t']:.1f} | "
                     f"{fps['ort_1t']:.1f} / {fps['ort_2t']:.1f} | "
                     f"{fps['ort_fused_1t']:.1f} / {fps['ort_fused_2t']:.1f} |")
    lines.append("")
    lines.append(f"Accuracy in %: top grasp within 30° and IoU above the threshold, on "
                 f"{len(cornell)} held-out Cornell images (pcd0140-0149) and {len(synth)} "
                 "held-out synthetic scenes; image-centre 320 px crop. Paper: 94.4 % / 80.9 % "
                 "at IoU 0.25 / 0.50, 40.8 frame/s, 478,900 parameters. ORT: the plain export "
                 "and the default one, rewritten (fused tail, phase upsampling; equal to "
                 "rounding), timed interleaved; accuracy from the shipped ONNX file, the "
                 "default export of each trained model and the rewritten int8 model. " +
                 ("Trained here: " + ", ".join(names) +
                  (" (2 steps each, quick)" if quick else f", {budget:g} min each on this CPU")
                  if names else "No model trained in this run (shipped model only)") + ".")
    results["table"] = "\n".join(lines)
    return results
