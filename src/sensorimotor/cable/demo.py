"""The cable section of ``sensorimotor demo``: simulated scenes under each lighting."""

from __future__ import annotations

import time
from pathlib import Path

import cv2
import numpy as np

from sensorimotor.cable.grasp import angle_difference_deg
from sensorimotor.cable.pipeline import CableOptions, estimate_grasps
from sensorimotor.sim.cables import CableSceneOptions, simulate_cable_scene, true_grasps
from sensorimotor.viz import Figure, Metric, Section

__all__ = ["section"]

_CONDITIONS = {
    "normal": CableSceneOptions(lighting="normal"),
    "low light": CableSceneOptions(lighting="low"),
    "high light": CableSceneOptions(lighting="high"),
    "gradient": CableSceneOptions(lighting="gradient"),
    "shadow": CableSceneOptions(lighting="shadow"),
    "clutter": CableSceneOptions(lighting="normal", distractors=(3, 8)),
}


def _score(scene, result, distance: float) -> tuple[list[bool], list[float], list[float]]:
    """Per true end: success (5 px, connector, 5 deg), the angle error (where the tip is
    right) and the end's confidence (none where no cable was found)."""
    truth = true_grasps(scene, distance)
    if not result:
        return [False, False], [], []
    pred = np.array([e.end_uv for e in result.ends])
    straight = np.hypot(*(pred - scene.ends_uv).T).sum()
    crossed = np.hypot(*(pred - scene.ends_uv[::-1]).T).sum()
    order = [0, 1] if straight <= crossed else [1, 0]
    ok, errs, conf = [], [], []
    for j, k in enumerate(order):
        e = result.ends[j]
        near = np.hypot(*(e.end_uv - scene.ends_uv[k])) <= 5.0
        if np.isfinite(scene.connector_uv[k, 0]):
            conn = e.has_connector and np.hypot(*(e.connector_uv - scene.connector_uv[k])) <= 5
        else:
            conn = not e.has_connector
        err = float(angle_difference_deg(e.cable_angle_deg, truth.angle_deg[k]))
        ok.append(bool(near and conn and err <= 5.0))
        conf.append(e.confidence)
        if near:
            errs.append(err)
    return ok, errs, conf


def section(out_dir: Path, rng: np.random.Generator) -> Section:
    """Run the cable pipeline on simulated scenes; write ``cable_*.png`` into ``out_dir``."""
    from sensorimotor.viz.cable import draw_cable_overlay

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    opts = CableOptions()
    distance = opts.grasp.grasp_distance_px
    figures, tiles = [], []
    per_condition: dict[str, tuple[list[bool], list[float]]] = {}
    times = []
    sure: list[bool] = []  # of every end found: confidence >= 0.9, and right
    for name, scene_opts in _CONDITIONS.items():
        oks: list[bool] = []
        errs: list[float] = []
        for i in range(6):
            scene = simulate_cable_scene(rng, scene_opts)
            t0 = time.perf_counter()
            result = estimate_grasps(scene.image, opts)
            times.append(time.perf_counter() - t0)
            ok, err, conf = _score(scene, result, distance)
            sure += [right for right, c in zip(ok, conf, strict=False) if c >= 0.9]
            oks += ok
            errs += err
            if i == 0:
                picture = draw_cable_overlay(scene.image, result, scene,
                                             true_grasps(scene, distance))
                label = f"{name}: {'found' if result else 'no cable'}"
                cv2.putText(picture, label, (8, 470), cv2.FONT_HERSHEY_SIMPLEX, 0.6,
                            (0, 0, 0), 3, cv2.LINE_AA)
                cv2.putText(picture, label, (8, 470), cv2.FONT_HERSHEY_SIMPLEX, 0.6,
                            (255, 255, 255), 1, cv2.LINE_AA)
                file = f"cable_{name.replace(' ', '_')}.png"
                cv2.imwrite(str(out_dir / file), picture)
                tiles.append(cv2.resize(picture, (320, 240), interpolation=cv2.INTER_AREA))
                detail = ""
                if result:
                    detail = "; ".join(
                        f"end {lab}: {e.cable_angle_deg:+.1f} deg by {e.tangent_method}, "
                        f"confidence {e.confidence:.2f}"
                        for lab, e in zip("AB", result.ends, strict=True))
                figures.append(Figure(file, f"{name}: sliding windows (cyan), centerline "
                                      f"(yellow), ellipse (magenta), grasp and closing "
                                      f"direction (red/orange), truth (white). {detail}"))
        per_condition[name] = (oks, errs)
    grid = np.vstack([np.hstack(tiles[i:i + 3]) for i in range(0, len(tiles), 3)])
    cv2.imwrite(str(out_dir / "cable_overview.png"), grid)
    figures.insert(0, Figure("cable_overview.png", "One scene per condition: normal, low "
                             "light, high light, gradient / shadow, clutter."))
    metrics = []
    targets = {"normal": 0.99, "low light": 0.97, "high light": 0.97, "clutter": 0.97}
    for name, (oks, errs) in per_condition.items():
        share = float(np.mean(oks))
        target = targets.get(name)
        metrics.append(Metric(
            f"ends right ({name}, {len(oks)} ends): tip and connector within 5 px, "
            f"direction within 5 deg",
            f"{100 * share:.0f} % (median angle error "
            f"{np.median(errs) if errs else float('nan'):.1f} deg)",
            "50/50 robot grasps" if name == "normal" else "",
            f">= {100 * target:.0f} %" if target else "",
            None if target is None else share >= target))
    found = sum(len(oks) for oks, _ in per_condition.values())
    metrics.append(Metric(
        "ends at confidence 0.9 or more (a robot may look again at the others)",
        f"{len(sure)} of {found}, {100 * np.mean(sure) if sure else float('nan'):.0f} % "
        f"of them right", "", "", None))
    med = float(np.median(times)) * 1e3
    metrics.append(Metric("median time per 640x480 image (this machine, shared cores)",
                          f"{med:.1f} ms", "37 ms", "<= 3 ms", med <= 3.0))
    return Section(
        title="Cable grasping from one RGB image",
        summary=("Simulated cables (random smooth curves, some crossing themselves or "
                 "leaving the picture, plugs at some ends) under six conditions, six scenes "
                 "each. Each image goes through segmentation (top-hat background model, "
                 "Otsu with hysteresis), an automatic start point, the bidirectional "
                 "sliding-window trace, connector detection, and the direct least-squares "
                 "ellipse (or a line / smoothing-spline fallback) at a grasp point 40 px "
                 "behind each connector."),
        figures=figures, metrics=metrics,
        notes=["Angles are in the image frame: 0 along +u, positive towards +v, undirected "
               "in (-90, 90] degrees.",
               "Full figures (500 scenes, the real photos, speed against a floor and a "
               "skeleton baseline): `sensorimotor bench cable`."])
