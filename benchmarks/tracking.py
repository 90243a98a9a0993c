"""Benchmark of stereo dart tracking (Linderoth et al., "Vision Based Tracker for
Dart-Catching Robot"): hit-point errors per condition, measurement models, camera counts, speed.

Conditions (each ``n`` simulated throws, seeded): friendly (no wobble), wobbling (with and
without the orientation correction), two darts in flight at once, dart-coloured clutter.
For the filter comparisons the detections are simulated analytically (the tail point's
projection with 0.5 px noise, a 4 mm spread of the reported body point, 1 % random
outliers, the clutter's detections, dropped frames); a representative subset of every
condition goes through rendered Bayer frames, demosaicing and the segmentation (rows
"rendered"). Speed: the image analysis of one 640x480 stereo pair, full frame and ROI, and
one filter step plus prediction, each beside a floor measured in the same run (one colour
conversion, BGR to HSV, of the same two frames), and the whole tracker step per frame.

Environment variable: ``SENSORIMOTOR_TRACKING_SPEED_ONLY=1`` runs the speed part alone (about
two minutes), for timing on a machine that is quiet only for a while.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import cv2
import numpy as np

from sensorimotor.bench import median_seconds
from sensorimotor.camera import CameraRig
from sensorimotor.sim import darts as sd
from sensorimotor.tracking import kalman
from sensorimotor.tracking.impact import predict_impact
from sensorimotor.tracking.manager import ManagerOptions, TrajectoryManager
from sensorimotor.tracking.pipeline import FrameSet, Tracker, TrackerOptions
from sensorimotor.tracking.segment import SegmentOptions, demosaic, detect_darts

MATCH_M = 0.10  # a trajectory belongs to the dart whose tail is within this [m]


def _subset(rig: CameraRig, k: int) -> CameraRig:
    return CameraRig(cameras=rig.cameras[:k], cam2world=rig.cam2world[:k], names=rig.names[:k])


def _truth_positions(seq, t: float) -> np.ndarray:
    out = []
    for d in seq.darts:
        com, _, axis = sd.flight(d.throw, np.array([t]))
        out.append(com[0] + d.throw.geometry.tail_m * axis[0] if t >= d.throw.t0
                   else np.full(3, np.nan))
    return np.array(out)


class _Recorder:
    """Per-dart predictions of matched confirmed trajectories, swaps and outliers."""

    def __init__(self, seq, primary_only: bool) -> None:
        self.seq = seq
        self.primary_only = primary_only
        self.preds: list[list[tuple[float, np.ndarray]]] = [[] for _ in seq.darts]
        self.track_dart: dict[int, int] = {}
        self.swaps = 0
        self.used = self.rejected = 0

    def add(self, t: float, tracks, primary, used: int, rejected: int) -> None:
        self.used += used
        self.rejected += rejected
        truth = _truth_positions(self.seq, t)
        chosen = [primary] if self.primary_only else [tr for tr in tracks if tr.confirmed]
        for tr in chosen:
            if tr is None or not tr.confirmed:
                continue
            d = np.linalg.norm(truth - tr.x[:3], axis=1)
            d = np.where(np.isfinite(d), d, np.inf)
            j = int(np.argmin(d))
            if d[j] > MATCH_M:
                continue
            if tr.updated:
                if tr.id in self.track_dart and self.track_dart[tr.id] != j:
                    self.swaps += 1
                self.track_dart[tr.id] = j
            if tr.impact and t < self.seq.darts[j].t_impact:
                self.preds[j].append((t, tr.impact.hit_board))

    def metrics(self) -> list[dict]:
        out = []
        for j, d in enumerate(self.seq.darts):
            p = self.preds[j]
            rec = {"tracked": False, "last": np.nan, "at100": np.nan, "first2cm_ms": np.nan}
            if p:
                ts = np.array([q[0] for q in p])
                err = np.array([np.linalg.norm(q[1] - d.hit_board) for q in p])
                rec["last"] = float(err[-1])
                before = ts <= d.t_impact - 0.1
                if before.any():
                    rec["at100"] = float(err[before][-1])
                within = np.nonzero(err <= 0.02)[0]
                if within.size:
                    rec["first2cm_ms"] = float((d.t_impact - ts[within[0]]) * 1000)
                rec["tracked"] = bool(before.any() and err[-1] < 0.05)
            out.append(rec)
        return out


def _run_analytic(seq, obs, k_cams: int, method: str, orientation: bool, primary_only: bool):
    rig = _subset(seq.scene.rig, k_cams)
    iv = method == "planes, instrumental"  # rows through the predicted bearing
    m = TrajectoryManager(rig, seq.scene.board, kalman.FilterOptions(),
                          ManagerOptions(method="planes" if iv else method,
                                         orientation=orientation, instrumental_planes=iv))
    rec = _Recorder(seq, primary_only)
    for f, row in enumerate(obs):
        times = seq.times[f, :k_cams]
        if not np.isfinite(times).any():
            continue
        t = float(np.nanmax(times))
        res = m.step(t, row[:k_cams])
        rec.add(t, res.tracks, res.primary, res.used, res.rejected)
    return rec


def _run_rendered(seq, orientation: bool, primary_only: bool):
    rig = _subset(seq.scene.rig, 2)
    opts = TrackerOptions(segment=SegmentOptions(bayer_pattern=seq.options.bayer_pattern),
                          manager=ManagerOptions(orientation=orientation))
    tracker = Tracker(rig, seq.scene.board, opts)
    rec = _Recorder(seq, primary_only)
    for f in range(len(seq.frames)):
        pred = tracker.step(FrameSet(seq.times[f, :2], tuple(seq.frames[f][:2])))
        if not np.isfinite(pred.t):
            continue
        prim = next((tr for tr in pred.tracks if tr.id == pred.track_id), None)
        rec.add(pred.t, pred.tracks, prim, pred.used, pred.outliers)
    return rec


def _summary(name: str, recs: list[_Recorder], two: bool = False) -> dict:
    ms = [m for r in recs for m in r.metrics()]
    last = np.array([m["last"] for m in ms])
    at100 = np.array([m["at100"] for m in ms])
    early = np.array([m["first2cm_ms"] for m in ms])
    tracked = np.array([m["tracked"] for m in ms])
    used = sum(r.used for r in recs)
    rej = sum(r.rejected for r in recs)

    def q(a, p):
        a = a[np.isfinite(a)]
        return float(np.percentile(a, p)) if a.size else float("nan")

    out = {"name": name, "throws": len(recs), "darts": len(ms),
           "last_median_cm": q(last, 50) * 100, "last_p95_cm": q(last, 95) * 100,
           "at100_median_cm": q(at100, 50) * 100, "at100_p95_cm": q(at100, 95) * 100,
           "first_2cm_median_ms_before": q(early, 50),
           "tracked_share": float(tracked.mean()) if tracked.size else float("nan"),
           "outlier_rate": rej / max(used + rej, 1)}
    if two:
        ok = [r.swaps == 0 and all(m["tracked"] for m in r.metrics()) for r in recs]
        out["no_swap_share"] = float(np.mean(ok))
        out["swaps"] = int(sum(r.swaps for r in recs))
    return out


CONDITIONS = {  # name: (n_darts, wobble, clutter)
    "friendly": (1, False, 0),
    "wobbling": (1, True, 0),
    "two darts": (2, False, 0),
    "clutter": (1, False, 5),
}


def _sequences(rng, n: int, n_darts: int, wobble: bool, clutter: int, render: bool):
    for _ in range(n):
        seq = sd.simulate_throws(rng, n_cameras=3 if not render else 2, n_darts=n_darts,
                                 wobble=wobble, clutter=clutter, render=render)
        yield seq


def _speed(rng, reps: int, gate_side: int = 49) -> dict:
    seq = sd.simulate_throws(rng, n_cameras=2, render=True)
    # the frame 150 ms into the flight; rows where every camera dropped its frame are skipped
    # (argmin would pick their NaN)
    seen = np.isfinite(seq.times).any(axis=1)
    t_row = np.array([np.mean(r[np.isfinite(r)]) if ok else np.inf
                      for r, ok in zip(seq.times, seen, strict=True)])
    k = int(np.argmin(np.abs(t_row - seq.darts[0].throw.t0 - 0.15)))
    raws = [seq.frames[k][c] for c in range(2)]
    if any(r is None for r in raws):
        k += 1
        raws = [seq.frames[k][c] for c in range(2)]
    bgrs = [demosaic(r, seq.options.bayer_pattern) for r in raws]
    opt = SegmentOptions()
    opt_raw = SegmentOptions(bayer_pattern=seq.options.bayer_pattern)
    truth = [seq.scene.rig.project(c, seq.darts[0].tail[k:k + 1])[0] for c in range(2)]
    rois = [(int(u - 24), int(v - 24), int(u + 25), int(v + 25)) for u, v in truth]
    g = gate_side // 2  # the tracker's own gate windows (their median side in a throw)
    gates = [(int(u - g), int(v - g), int(u + g + 1), int(v + g + 1)) for u, v in truth]

    rec = SegmentOptions(search="recursive")
    found = [len(detect_darts(b, opt)) for b in bgrs]
    # one filter step (predict, two-camera plane rows update) plus the hit prediction
    geom = kalman.camera_geometry(seq.scene.rig)
    fo = kalman.FilterOptions()
    x0 = np.concatenate([seq.darts[0].com[k], seq.darts[0].throw.v0])
    P0 = np.eye(6) * 1e-4
    xy = np.array([seq.scene.rig.cameras[c].normalize(truth[c][None])[0]
                   for c in range(2)])
    gate = kalman.gate_threshold(4, fo.gate_probability)
    board = seq.scene.board

    def step():
        x, P, _ = kalman.predict(x0, P0, 0.005, fo.g, fo.accel_noise)
        res, H, R = kalman.plane_rows(list(geom), xy, x, fo.pixel_sigma_px,
                                    kalman.body_covariance(x, fo), fo.body_cap_px)
        up = kalman.update(x, P, res, H, R, gate)
        return predict_impact(up.x, up.P, board, fo.g)

    fns = {
        "floor": lambda: [cv2.cvtColor(b, cv2.COLOR_BGR2HSV) for b in bgrs],
        "full": lambda: [detect_darts(b, opt) for b in bgrs],
        "full_rec": lambda: [detect_darts(b, rec) for b in bgrs],
        "full_raw": lambda: [detect_darts(r, opt_raw) for r in raws],
        "roi": lambda: [detect_darts(b, opt, roi=w) for b, w in zip(bgrs, rois, strict=True)],
        "gate": lambda: [detect_darts(b, opt, roi=w) for b, w in zip(bgrs, gates, strict=True)],
        "roi_raw": lambda: [detect_darts(r, opt_raw, roi=w)
                            for r, w in zip(raws, rois, strict=True)],
        "filt": step,
    }
    # each operation in a loop of its own: caches and allocator warm
    floor, full, full_rec, full_raw, roi, gate_t, roi_raw, filt = (
        median_seconds(fn, reps) for fn in fns.values())
    # ... and all of them in rotation, as they alternate in a tracker: each one then finds
    # the caches as the previous one left them
    rot: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(reps):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            rot[name].append(time.perf_counter() - t0)
    rotation = {name: float(np.median(v)) for name, v in rot.items()}
    return {"floor_hsv_pair_ms": floor * 1e3, "full_frame_pair_ms": full * 1e3,
            "full_frame_recursive_pair_ms": full_rec * 1e3, "recursive_ratio": full_rec / floor,
            "full_frame_bayer_pair_ms": full_raw * 1e3, "roi_pair_ms": roi * 1e3,
            "roi_bayer_pair_ms": roi_raw * 1e3, "filter_step_prediction_us": filt * 1e6,
            "gate_pair_ms": gate_t * 1e3, "gate_px": 2 * g + 1, "gate_ratio": gate_t / floor,
            "full_ratio": full / floor, "roi_ratio": roi / floor, "filter_ratio": filt / floor,
            "darts_found_per_frame": found, "roi_px": 49,
            "rotation_ms": {name: v * 1e3 for name, v in rotation.items()}}


def _end_to_end(rng, n_throws: int, reps: int, raw: bool = False) -> dict:
    """Per-frame time of the whole :meth:`Tracker.step` on rendered throws (colour pairs,
    demosaiced beforehand, or with ``raw`` the Bayer frames, demosaiced by the tracker only
    where it looks): gate windows, segmentation, trajectories and hit prediction, in the
    order a tracker runs them. Frames are split by what the step did: only the gate windows
    (ROI mode, tracking), the whole frames while tracking (every ``full_frame_every``-th
    frame), or the whole frames with no trajectory yet."""
    seqs = [sd.simulate_throws(rng, n_cameras=2, render=True) for _ in range(n_throws)]
    frames = [[FrameSet(seq.times[k], tuple(f if f is None or raw else
                                            demosaic(f, seq.options.bayer_pattern)
                                            for f in seq.frames[k]))
               for k in range(len(seq.frames))] for seq in seqs]
    segment = SegmentOptions(bayer_pattern=seqs[0].options.bayer_pattern if raw else None)
    kinds: dict[str, dict[str, list[float]]] = {
        k: {"total": [], "segment": [], "manager": []} for k in ("roi", "full", "searching")}
    side: list[float] = []
    for _ in range(reps):
        for seq, fs in zip(seqs, frames, strict=True):
            tracker = Tracker(seq.scene.rig, seq.scene.board, TrackerOptions(segment=segment))
            for f in fs:
                tracking = bool(tracker.manager.tracks)
                pred = tracker.step(f)
                tm = pred.timing
                if tm is None:
                    continue
                kind = "searching" if not tracking else ("full" if tm.full_frame else "roi")
                for key, v in (("total", tm.total_s), ("segment", tm.segment_s),
                               ("manager", tm.manager_s)):
                    kinds[kind][key].append(v)
                if kind == "roi":
                    side += [float(np.sqrt(d.mask.size)) for d in pred.detections
                             if d is not None and d.mask.size]
    out = {kind: {key: float(np.median(v)) * 1e3 if v else float("nan")
                  for key, v in d.items()} | {"frames": len(d["total"])}
           for kind, d in kinds.items()}
    out["roi_window_side_px_median"] = float(np.median(side)) if side else float("nan")
    out["throws"] = n_throws
    out["repeats"] = reps
    return out


def run(*, quick: bool, seed: int, out_dir: Path) -> dict:
    rng = np.random.default_rng(seed)
    n = 6 if quick else 200
    n_render = 1 if quick else 40
    rows = []
    details = {}
    speed_only = os.environ.get("SENSORIMOTOR_TRACKING_SPEED_ONLY", "") == "1"
    for name, (nd, wob, clut) in ({} if speed_only else CONDITIONS).items():
        seqs = list(_sequences(rng, n, nd, wob, clut, render=False))
        obs = [sd.analytic_observations(rng, s, outlier_probability=0.01, point_sigma_m=0.004)
               for s in seqs]
        variants = [("planes", 2, False)]
        if name == "friendly":
            variants = [(m, 2, False) for m in ("triangulate", "planes", "pinhole")] + \
                [(m, k, False) for m in ("planes", "pinhole") for k in (1, 3)] + \
                [("planes, instrumental", 1, False)]
        if name == "wobbling":
            variants = [("planes", 2, False), ("planes", 2, True), ("pinhole", 2, True)]
        for method, k, orient in variants:
            recs = [_run_analytic(s, o, k, method, orient, primary_only=nd == 1)
                    for s, o in zip(seqs, obs, strict=True)]
            label = f"{name}: {method}, {k} cam" + (", orientation" if orient else "")
            rows.append(_summary(label, recs, two=nd == 2))
        rseqs = list(_sequences(rng, n_render, nd, wob, clut, render=True))
        for orient in ((False, True) if wob else (False,)):
            recs = [_run_rendered(s, orient, primary_only=nd == 1) for s in rseqs]
            label = f"{name}: rendered, planes, 2 cam, ROI" + (", orientation" if orient else "")
            rows.append(_summary(label, recs, two=nd == 2))
        details[name] = {"analytic_throws": n, "rendered_throws": n_render}
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)  # a shared 2-core machine: OpenCV's thread pool only adds waits
    try:
        e2e = _end_to_end(rng, 1 if quick else 4, 1 if quick else 3)
        e2e_raw = _end_to_end(rng, 1 if quick else 4, 1 if quick else 3, raw=True)
        side = e2e["roi_window_side_px_median"]
        speed = _speed(rng, 20 if quick else 300, int(side) if np.isfinite(side) else 49)
        speed["end_to_end_ms"], speed["end_to_end_bayer_ms"] = e2e, e2e_raw
    finally:
        cv2.setNumThreads(threads)
    speed["opencv_threads"] = 1
    table = _table(rows, speed)
    return {"rows": rows, "speed": speed, "conditions": details, "table": table}


def _fmt(v, nd=1):
    return "-" if v is None or (isinstance(v, float) and not np.isfinite(v)) else f"{v:.{nd}f}"


def _table(rows: list[dict], speed: dict) -> str:
    head = ("| run | throws | last median cm | last p95 cm | 100 ms before: median cm | "
            "p95 cm | first within 2 cm, ms before impact (median) | tracked | "
            "no swaps | outlier rate |")
    lines = [head, "|" + "---|" * 10] if rows else ["(accuracy not run: speed only)"]
    for r in rows:
        lines.append(
            f"| {r['name']} | {r['throws']} | {_fmt(r['last_median_cm'], 2)} | "
            f"{_fmt(r['last_p95_cm'], 2)} | {_fmt(r['at100_median_cm'], 2)} | "
            f"{_fmt(r['at100_p95_cm'], 2)} | {_fmt(r['first_2cm_median_ms_before'], 0)} | "
            f"{r['tracked_share'] * 100:.1f} % | "
            + (f"{r['no_swap_share'] * 100:.1f} %" if "no_swap_share" in r else "-")
            + f" | {r['outlier_rate'] * 100:.2f} % |")
    s = speed
    r = s.get("rotation_ms", {})

    def rot(name, unit=1.0, fmt=".3f", suffix=" ms"):
        return f"{r[name] * unit:{fmt}}{suffix}" if name in r else "-"

    lines += ["", "| speed (median, this machine) | time | ratio to the floor | "
              "in rotation with the others |", "|---|---|---|---|",
              f"| floor: BGR to HSV of the 640x480 pair | {s['floor_hsv_pair_ms']:.3f} ms | 1 | "
              f"{rot('floor')} |",
              f"| image analysis, full frame, colour pair | {s['full_frame_pair_ms']:.3f} ms | "
              f"{s['full_ratio']:.2f} | {rot('full')} |",
              f"| ... with the paper's recursive search instead of the box-filter scan | "
              f"{s['full_frame_recursive_pair_ms']:.3f} ms | {s['recursive_ratio']:.2f} | "
              f"{rot('full_rec')} |",
              f"| image analysis, full frame, raw Bayer pair (with demosaicing) | "
              f"{s['full_frame_bayer_pair_ms']:.3f} ms | - | {rot('full_raw')} |",
              f"| image analysis, ROI {s['roi_px']}x{s['roi_px']}, colour pair | "
              f"{s['roi_pair_ms']:.3f} ms | {s['roi_ratio']:.2f} | {rot('roi')} |",
              f"| image analysis, ROI {s['gate_px']}x{s['gate_px']} (the tracker's median gate "
              f"window), colour pair | {s['gate_pair_ms']:.3f} ms | {s['gate_ratio']:.2f} | "
              f"{rot('gate')} |",
              f"| image analysis, ROI, raw Bayer pair | {s['roi_bayer_pair_ms']:.3f} ms | - | "
              f"{rot('roi_raw')} |",
              f"| filter step (2 cameras) + hit prediction | "
              f"{s['filter_step_prediction_us']:.1f} us | {s['filter_ratio']:.3f} | "
              f"{rot('filt', 1e3, '.1f', ' us')} |"]
    for key, what in (("end_to_end_ms", "colour pair"), ("end_to_end_bayer_ms", "raw Bayer pair")):
        e = s.get(key)
        if not e:
            continue
        lines += ["", f"| whole Tracker.step per {what} (median over {e['throws']} rendered "
                  f"throws x {e['repeats']}) | frames | total | segmentation (with gate "
                  "windows) | trajectories and hit |", "|---|---|---|---|---|"]
        for kind, label in (("roi", "tracking, gate windows only (median side "
                                    f"{_fmt(e['roi_window_side_px_median'], 0)} px)"),
                            ("full", "tracking, full-frame search"),
                            ("searching", "no trajectory yet, full frame")):
            d = e[kind]
            lines.append(f"| {label} | {d['frames']} | {_fmt(d['total'], 3)} ms | "
                         f"{_fmt(d['segment'], 3)} ms | {_fmt(d['manager'], 3)} ms |")
    return "\n".join(lines)
