"""Benchmark ``grasp``: the paper's Tables 1 and 2 on this machine, seeded.

For the network of Wang et al. 2023 (instance norm + FPN), the GR-ConvNet-16 baseline
(batch norm, no FPN) and the two ablations (instance norm without FPN, FPN with batch
norm), each trained here on the same data (synthetic scenes + Cornell pcd0100-0139) with
the same budget: rectangle-metric accuracy at IoU 0.25 ... 0.50 on held-out Cornell
images (pcd0140-0149, never trained on) and on held-out synthetic scenes, parameters, and
frames per second at 224x224 for PyTorch and ONNX Runtime with 1 and 2 threads. The
shipped model is measured the same way, plus its int8-quantized ONNX variant.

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


def _speed(predict, x: np.ndarray, reps: int) -> float:
    predict(x)
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        predict(x)
        times.append(time.perf_counter() - t0)
    return 1.0 / statistics.median(times)


def _torch_fps(model, threads: int, reps: int, size: int = 224) -> float:
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    x = torch.zeros(1, model.config.in_channels, size, size)
    model.eval()
    with torch.no_grad():
        fps = _speed(lambda a: model(a), x, reps)
    torch.set_num_threads(before)
    return fps


def _ort_fps(path: Path, threads: int, reps: int) -> float:
    from sensorimotor.graspnet.infer import GraspDetector

    det = GraspDetector(path, threads=threads)
    x = np.zeros((det.config.in_channels, det.size_px, det.size_px), np.float32)
    return _speed(det.predict, x, reps)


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

    def measure(label: str, model, onnx_path: Path, acc: dict, extra: dict) -> None:
        speeds = {f"torch_{t}t": _torch_fps(model, t, reps) for t in (1, 2)}
        speeds.update({f"ort_{t}t": _ort_fps(onnx_path, t, reps) for t in (1, 2)})
        results["models"][label] = {"config": model.config.to_dict(),
                                    "parameters": count_parameters(model),
                                    "accuracy": acc, "fps": speeds, **extra}
        rows.append((label, model.config, count_parameters(model), acc, speeds))

    # the shipped model
    shipped = default_weights()
    if shipped.is_file() and shipped.with_suffix(".safetensors").is_file():
        model = load_model(shipped.with_suffix(".safetensors"))
        det = GraspDetector(shipped, threads=2)
        measure("shipped", model, shipped, _accuracy(det.predict, model.config.inputs,
                                                     cornell, synth), {})
        # int8: static quantization calibrated on training-distribution inputs
        from sensorimotor.graspnet.data import CropOptions, prepare_sample
        from sensorimotor.graspnet.train import synthetic_samples

        calib = [prepare_sample(s, CropOptions(crop_px=320))[0]
                 for s in synthetic_samples(2 if quick else 24, seed=20_000 + seed)]
        root_log = logging.getLogger()
        level = root_log.level
        root_log.setLevel(logging.ERROR)  # the quantizer logs a line per normalization
        try:
            int8 = quantize_int8(shipped, tmp / "shipped_int8.onnx", np.stack(calib))
        finally:
            root_log.setLevel(level)
        det8 = GraspDetector(int8, threads=2)
        acc8 = _accuracy(det8.predict, model.config.inputs, cornell, synth)
        fps8 = {f"ort_{t}t": _ort_fps(int8, t, reps) for t in (1, 2)}
        results["models"]["shipped-int8"] = {"accuracy": acc8, "fps": fps8}
        rows.append(("shipped int8 (ORT)", model.config, count_parameters(model), acc8,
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
        onnx_path = export_model(model, tmp / f"{name}.onnx")
        det = GraspDetector(onnx_path, threads=2)
        measure(name, model, onnx_path, _accuracy(det.predict, config.inputs, cornell, synth),
                {"steps": result.step})

    # a cheaper first and last layer (5x5 instead of 9x9): speed only, not trained here
    from dataclasses import replace

    cheap = GraspNet(replace(PRESETS["paper"], first_kernel=5)).eval()
    cheap_onnx = export_model(cheap, tmp / "cheap.onnx")
    speeds = {f"torch_{t}t": _torch_fps(cheap, t, reps) for t in (1, 2)}
    speeds.update({f"ort_{t}t": _ort_fps(cheap_onnx, t, reps) for t in (1, 2)})
    results["models"]["paper-5x5-speed-only"] = {"config": cheap.config.to_dict(),
                                                 "parameters": count_parameters(cheap),
                                                 "fps": speeds}
    rows.append(("paper, 5x5 first/last conv (speed only, untrained)", cheap.config,
                 count_parameters(cheap), {}, speeds))

    header = ("| model | norm | FPN | params | " +
              " | ".join(f"Cornell IoU {t:.2f}" for t in IOU_THRESHOLDS) +
              " | synthetic IoU 0.25 | PyTorch 1t / 2t (frame/s) | ORT 1t / 2t (frame/s) |")
    lines = [header, "|" + "---|" * (header.count("|") - 1)]
    for label, config, params, acc, fps in rows:
        lines.append(f"| {label} | {config.norm} | {'yes' if config.fpn else 'no'} | "
                     f"{params:,} | " +
                     " | ".join(_fmt(acc, "cornell", f"{t:.2f}") for t in IOU_THRESHOLDS) +
                     f" | {_fmt(acc, 'synthetic', '0.25')} | "
                     f"{fps['torch_1t']:.1f} / {fps['torch_2t']:.1f} | "
                     f"{fps['ort_1t']:.1f} / {fps['ort_2t']:.1f} |")
    lines.append("")
    lines.append(f"Accuracy in %: top grasp within 30° and IoU above the threshold, on "
                 f"{len(cornell)} held-out Cornell images (pcd0140-0149) and {len(synth)} "
                 "held-out synthetic scenes; image-centre 320 px crop. Paper: 94.4 % / 80.9 % "
                 "at IoU 0.25 / 0.50, 40.8 frame/s, 478,900 parameters. " +
                 ("Trained here: " + ", ".join(names) +
                  (" (2 steps each, quick)" if quick else f", {budget:g} min each on this CPU")
                  if names else "No model trained in this run (shipped model only)") + ".")
    results["table"] = "\n".join(lines)
    return results
