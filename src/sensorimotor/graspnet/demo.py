"""Demo section: the shipped grasp network on simulated table scenes (and real Cornell
images when ``../shared/data`` is present), with its four output maps and best grasps."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from sensorimotor.viz.report import Figure, Metric, Section

__all__ = ["section"]

_PAPER_ACC = {0.25: "94.4 %", 0.50: "80.9 %"}


def _shipped_meta() -> dict:
    from sensorimotor.graspnet.infer import default_weights

    meta = default_weights().with_suffix(".json")
    return json.loads(meta.read_text()) if meta.is_file() else {}


def section(out_dir: Path, rng: np.random.Generator) -> Section:
    """Run the shipped ONNX model on simulated scenes; write ``graspnet_*.png``."""
    from sensorimotor.graspnet.data import CropOptions, GraspSample, prepare_sample
    from sensorimotor.graspnet.evaluate import image_success
    from sensorimotor.graspnet.infer import GraspDetector, default_weights
    from sensorimotor.graspnet.targets import decode_grasps
    from sensorimotor.sim.grasp_scenes import render_grasp_scene
    from sensorimotor.viz.graspnet import maps_figure

    out_dir = Path(out_dir)
    if not default_weights().is_file():
        return Section("Grasp detection network", "The shipped weights are missing: "
                       f"{default_weights()} (train and export them first).")
    det = GraspDetector(threads=2)
    crop = CropOptions(crop_px=det.crop_px, size_px=det.size_px)
    figures, successes, times = [], [], []
    n_scenes = 25
    for i in range(n_scenes):
        scene = render_grasp_scene(rng, name=f"demo{i}")
        x, cropped = prepare_sample(GraspSample(scene.rgb, scene.depth, scene.rects), crop,
                                    inputs=det.config.inputs)
        t0 = time.perf_counter()
        maps = det.predict(x)
        times.append(time.perf_counter() - t0)
        pred = decode_grasps(maps, 3, det.decode)
        successes.append(image_success(pred, cropped.rects))
        if i < 3:
            path = out_dir / f"graspnet_maps_sim{i}.png"
            maps_figure(cropped.rgb, maps, pred, path, truth=cropped.rects,
                        title=f"simulated scene {i}: best 3 (green: truth)")
            figures.append(Figure(path.name, f"Simulated scene {i}: the network's view with "
                                  "its three best grasps (red jaws, blue opening; thin green "
                                  "= geometric ground truth) and the four output maps."))
    ok = np.array(successes)
    real = _real_examples(det, out_dir, figures)
    meta = _shipped_meta()
    held = meta.get("heldout_cornell", {}).get("accuracy", {})
    fps = 1.0 / float(np.median(times))
    metrics = [
        Metric("simulated scenes: top grasp correct at IoU 0.25", f"{100 * ok[:, 0].mean():.1f} %"
               f" ({n_scenes} new scenes)", "", "≥ 95 %", bool(ok[:, 0].mean() >= 0.95)),
        Metric("simulated scenes: top grasp correct at IoU 0.50", f"{100 * ok[:, 5].mean():.1f} %",
               "", "", None),
    ]
    for t in ("0.25", "0.50"):
        if t in held:
            target = "≥ 90 %" if t == "0.25" else ""
            metrics.append(Metric(f"Cornell held-out images ({meta['heldout_cornell']['n_images']}"
                                  f", never trained on) at IoU {t}", f"{100 * held[t]:.1f} %",
                                  _PAPER_ACC[float(t)], target,
                                  bool(held[t] >= 0.9) if t == "0.25" else None))
    metrics += [
        Metric("speed, ONNX Runtime, 2 threads, 224x224 (network only)", f"{fps:.1f} frame/s",
               "40.8 frame/s", "40.8 frame/s", bool(fps >= 40.8)),
        Metric("parameters", f"{meta.get('parameters', 0):,}", "478,900", "within 1 %",
               abs(meta.get("parameters", 0) - 478_900) / 478_900 < 0.01),
    ]
    notes = [f"Weights: {default_weights().name}, trained with: "
             f"{meta.get('command', 'unknown')}",
             "Crop: the image-centre square (320 px for Cornell), resized to 224 px; never "
             "placed from the labels.",
             "Speed is timed on this shared machine while other jobs run: see "
             "`sensorimotor bench grasp` for PyTorch vs ONNX Runtime at 1 and 2 threads."]
    if real:
        notes.append(f"Real Cornell images shown: {', '.join(real)} (held out from training).")
    return Section("Grasp detection network (residual U-Net, instance norm, FPN)",
                   "The shipped network (ONNX Runtime, no PyTorch) detects parallel-jaw "
                   f"grasps in {n_scenes} freshly simulated RGB-D table scenes, scored with "
                   "the rectangle metric against grasps computed from the objects' geometry.",
                   figures=figures, metrics=metrics, notes=notes)


def _real_examples(det, out_dir: Path, figures: list) -> list[str]:
    from sensorimotor.graspnet.data import CropOptions, load_cornell, prepare_sample
    from sensorimotor.graspnet.targets import decode_grasps
    from sensorimotor.viz.graspnet import maps_figure

    root = Path(__file__).resolve().parents[3] / ".." / "shared" / "data" / "cornell" / "01"
    shown = []
    for name in ("pcd0141", "pcd0146"):
        label = root / f"{name}cpos.txt"
        if not label.is_file():
            continue
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sample = load_cornell(label)
        x, cropped = prepare_sample(sample, CropOptions(crop_px=det.crop_px,
                                                        size_px=det.size_px))
        maps = det.predict(x)
        pred = decode_grasps(maps, 3, det.decode)
        path = out_dir / f"graspnet_maps_{name}.png"
        maps_figure(cropped.rgb, maps, pred, path, truth=cropped.rects,
                    title=f"Cornell {name} (held out)")
        figures.append(Figure(path.name, f"Real Cornell image {name}, never used in "
                              "training: best 3 grasps (green: human labels) and the maps."))
        shown.append(name)
    return shown
