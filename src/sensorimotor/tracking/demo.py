"""Demo section: simulated throws tracked from rendered Bayer frames and analytic detections."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sensorimotor.viz import Figure, Metric, Section


def _series(preds, seq, dart: int, label: str) -> dict:
    d = seq.darts[dart]
    t, hit, cov = [], [], []
    for p in preds:
        for tr in p.tracks:
            if not (tr.confirmed and tr.impact) or p.t >= d.t_impact:
                continue
            dist = [np.linalg.norm(tr.x[:3] - _tail(o, p.t)) if p.t >= o.throw.t0 else np.inf
                    for o in seq.darts]
            if int(np.argmin(dist)) != dart or dist[dart] > 0.1:
                continue
            t.append(p.t)
            hit.append(tr.impact.hit_board)
            cov.append(tr.impact.cov_board)
    return {"t": np.array(t), "hit": np.array(hit).reshape(-1, 2),
            "cov": np.array(cov).reshape(-1, 2, 2), "truth": d.hit_board,
            "t_impact": d.t_impact, "label": label}


def _tail(d, t):
    from sensorimotor.sim import darts as sd

    com, _, axis = sd.flight(d.throw, np.array([t]))
    return com[0] + d.throw.geometry.tail_m * axis[0]


def _track_frames(seq, orientation=False):
    from sensorimotor.tracking.manager import ManagerOptions
    from sensorimotor.tracking.pipeline import FrameSet, Tracker, TrackerOptions
    from sensorimotor.tracking.segment import SegmentOptions

    tracker = Tracker(seq.scene.rig, seq.scene.board, TrackerOptions(
        segment=SegmentOptions(bayer_pattern=seq.options.bayer_pattern),
        manager=ManagerOptions(orientation=orientation)))
    preds = [tracker.step(FrameSet(seq.times[k], tuple(seq.frames[k])))
             for k in range(len(seq.frames))]
    return preds


def _track_analytic(seq, obs, orientation):
    from types import SimpleNamespace

    from sensorimotor.tracking.manager import ManagerOptions, TrajectoryManager

    m = TrajectoryManager(seq.scene.rig, seq.scene.board,
                          options=ManagerOptions(orientation=orientation))
    preds = []
    for k, row in enumerate(obs):
        if not np.isfinite(seq.times[k]).any():
            continue
        t = float(np.nanmax(seq.times[k]))
        res = m.step(t, row)
        preds.append(SimpleNamespace(t=t, tracks=res.tracks))
    return preds


def _last_error(series) -> float:
    if not series["t"].size:
        return float("nan")
    return float(np.linalg.norm(series["hit"][-1] - series["truth"]))


def _overlay(path, seq, preds, frame: int, title: str) -> Path:
    from sensorimotor.tracking.segment import demosaic
    from sensorimotor.viz.tracking import draw_overlay, save_overlays

    rig = seq.scene.rig
    paths: dict[int, list[np.ndarray]] = {}
    for p in preds:
        for tr in p.tracks:
            if tr.confirmed:
                paths.setdefault(tr.id, []).append(tr.x[:3])
    panels = []
    for c in range(len(rig)):
        raw = seq.frames[frame][c]
        if raw is None:
            continue
        img = demosaic(raw, seq.options.bayer_pattern)
        det = preds[frame].detections[c]
        truth = np.array([rig.project(c, _tail(d, seq.times[frame, c])[None])[0]
                          for d in seq.darts])
        tracks = [rig.project(c, np.array(pts)) for pts in paths.values() if len(pts) > 1]
        panels.append(draw_overlay(img, np.zeros((0, 2)) if det is None else det.uv, tracks,
                                   truth, label=f"{rig.names[c]}: {title}"))
    return save_overlays(path, panels)


def section(out_dir: Path, rng: np.random.Generator) -> Section:
    from sensorimotor.bench import median_seconds
    from sensorimotor.sim import darts as sd
    from sensorimotor.tracking import kalman
    from sensorimotor.tracking.impact import predict_impact
    from sensorimotor.tracking.segment import SegmentOptions, demosaic, detect_darts
    from sensorimotor.viz.tracking import plot_hit_convergence

    out_dir = Path(out_dir)
    figures, metrics, notes = [], [], []
    # 1. one friendly throw from rendered Bayer frames
    seq = sd.simulate_throws(rng, n_cameras=2, clutter=3)
    preds = _track_frames(seq)
    s1 = _series(preds, seq, 0, "friendly throw")
    p = plot_hit_convergence(out_dir / "tracking_convergence.png", [s1],
                             title="one throw, two 200 frame/s cameras, rendered Bayer frames")
    figures.append(Figure(p.name, "Hit predictions during one simulated throw (rendered raw "
                          "Bayer frames, demosaiced and segmented; ROI mode), with their 1-sigma "
                          "ellipses, converging on the true hit (x)."))
    mid = int(np.argmin(np.abs(np.nanmax(seq.times, axis=1) - seq.darts[0].t_impact + 0.12)))
    p = _overlay(out_dir / "tracking_overlay.png", seq, preds, mid, "120 ms before impact")
    figures.append(Figure(p.name, "Per-camera overlays 120 ms before impact: detections "
                          "(green circles; the orange discs and bars are dart-coloured "
                          "clutter), the confirmed trajectory (cyan) and the true tail (red)."))
    # 2. two darts in flight at once, rendered
    seq2 = sd.simulate_throws(rng, n_cameras=2, n_darts=2)
    preds2 = _track_frames(seq2)
    s2 = [_series(preds2, seq2, j, f"dart {j + 1}") for j in range(2)]
    p = plot_hit_convergence(out_dir / "tracking_two_darts.png", s2,
                             title="two darts in flight at once (rendered frames)")
    figures.append(Figure(p.name, "Two darts thrown 50-150 ms apart, tracked at once: one "
                          "trajectory each, both converging on their true hits."))
    mid2, best = 0, -1.0  # a frame where camera 0 sees both darts well apart
    for k in range(len(seq2.frames)):
        t = seq2.times[k, 0]
        if not np.isfinite(t) or t < max(d.throw.t0 for d in seq2.darts) + 0.03:
            continue
        uv = np.array([seq2.scene.rig.project(0, _tail(d, t)[None])[0] for d in seq2.darts])
        ok = np.all(np.isfinite(uv)) and seq2.scene.rig.cameras[0].in_image(uv, 20).all()
        gap = float(np.linalg.norm(uv[0] - uv[1])) if ok else -1.0
        if gap > best and any(tr.confirmed for tr in preds2[k].tracks):
            mid2, best = k, gap
    p = _overlay(out_dir / "tracking_two_darts_overlay.png", seq2, preds2, mid2,
                 "two darts")
    figures.append(Figure(p.name, "Overlays with two darts in view and their two trajectories."))
    # 3. many analytic throws: friendly, wobbling with and without orientation
    errs = {"friendly": [], "wobble": [], "wobble+orientation": []}
    wob_series = []
    n = 40
    for i in range(n):
        for kind in ("friendly", "wobble"):
            sq = sd.simulate_throws(rng, n_cameras=2, wobble=kind == "wobble", render=False)
            obs = sd.analytic_observations(rng, sq, outlier_probability=0.01,
                                           point_sigma_m=0.004)
            for orient in ((False, True) if kind == "wobble" else (False,)):
                pr = _track_analytic(sq, obs, orient)
                label = kind + ("+orientation" if orient else "")
                ser = _series(pr, sq, 0, "orientation correction" if orient else
                              "tail point as measured")
                errs[label].append(_last_error(ser))
                if kind == "wobble" and i == 0:
                    wob_series.append(ser)
    p = plot_hit_convergence(out_dir / "tracking_wobble.png", wob_series,
                             title="a wobbling throw (analytic detections): tail point as "
                                   "measured vs. corrected with the dart axis")
    figures.append(Figure(p.name, "A wobbling dart: the tail swings around the centre of mass; "
                          "predictions from the tail as measured and with the wobble removed "
                          "using the dart axis seen in both views."))

    def q(a, pc):
        a = np.asarray(a)
        a = a[np.isfinite(a)]
        return float(np.percentile(a, pc)) * 100 if a.size else float("nan")

    f50, f95 = q(errs["friendly"], 50), q(errs["friendly"], 95)
    w95, wo95 = q(errs["wobble"], 95), q(errs["wobble+orientation"], 95)
    metrics += [
        Metric("rendered throw: last hit error", f"{_last_error(s1) * 100:.2f} cm", "1-2 cm",
               "<= 2 cm", bool(_last_error(s1) <= 0.02)),
        Metric(f"friendly throws ({n}, analytic): median last error", f"{f50:.2f} cm",
               "1-2 cm", "<= 1 cm", bool(f50 <= 1.0)),
        Metric(f"friendly throws ({n}, analytic): 95th percentile", f"{f95:.2f} cm",
               "1-2 cm", "<= 2 cm", bool(f95 <= 2.0)),
        Metric(f"wobbling throws ({n}): 95th percentile without orientation", f"{w95:.2f} cm",
               "up to 5 cm", ""),
        Metric(f"wobbling throws ({n}): 95th percentile with orientation", f"{wo95:.2f} cm",
               "up to 5 cm", "<= 3 cm", bool(wo95 <= 3.0)),
    ]
    # 4. speed on this machine
    k = mid
    raws = [seq.frames[k][c] for c in range(2) if seq.frames[k][c] is not None]
    bgrs = [demosaic(r, seq.options.bayer_pattern) for r in raws]
    opt = SegmentOptions()

    import cv2

    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)  # timing on a shared machine: no thread-pool waits
    floor = median_seconds(lambda: [cv2.cvtColor(b, cv2.COLOR_BGR2HSV) for b in bgrs],
                           100) * 1e3
    full = median_seconds(lambda: [detect_darts(b, opt) for b in bgrs], 100) * 1e3
    # ROI windows around the dart's true tail (a clutter object may be the biggest blob)
    uv = [seq.scene.rig.project(c, seq.darts[0].tail[k:k + 1])[0]
          for c in range(2) if seq.frames[k][c] is not None]
    roi = median_seconds(
        lambda: [detect_darts(b, opt, roi=(u[0] - 24, u[1] - 24, u[0] + 25, u[1] + 25))
                 for b, u in zip(bgrs, uv, strict=True)], 200) * 1e3
    fo = kalman.FilterOptions()
    geom = kalman.camera_geometry(seq.scene.rig)
    x0 = np.concatenate([seq.darts[0].com[k], seq.darts[0].throw.v0])
    xy = np.array([[0.01, 0.02], [0.02, 0.01]])

    def step():
        x, P, _ = kalman.predict(x0, np.eye(6) * 1e-4, 0.005, fo.g, fo.accel_noise)
        r, H, R = kalman.plane_rows(list(geom), xy, x, fo.pixel_sigma_px,
                                    kalman.body_covariance(x, fo), fo.body_cap_px)
        up = kalman.update(x, P, r, H, R)
        predict_impact(up.x, up.P, seq.scene.board, fo.g)

    filt = median_seconds(step, 200) * 1e6
    cv2.setNumThreads(threads)
    metrics += [
        Metric(f"floor: BGR to HSV of the same {len(bgrs)} frames", f"{floor:.2f} ms", "", ""),
        Metric(f"image analysis, full frame, {len(bgrs)} 640x480 frames (3 clutter objects)",
               f"{full:.2f} ms ({full / floor:.1f} x floor)", "", "<= 2 ms", bool(full <= 2.0)),
        Metric("image analysis, ROI 49x49 per camera", f"{roi:.3f} ms", "", "<= 0.2 ms",
               bool(roi <= 0.2)),
        Metric("filter step + hit prediction", f"{filt:.0f} us", "a fraction of a ms",
               "<= 50 us", bool(filt <= 50)),
    ]
    # the whole tracker step per frame of the rendered throw above (raw Bayer, 3 clutter
    # objects), as the tracker ran it: ROI frames while tracking
    steps_roi = [p.timing.total_s for p in preds if p.timing is not None and p.tracks
                 and not p.timing.full_frame]
    if steps_roi:
        metrics.append(Metric(f"whole tracker step per frame pair, ROI mode ({len(steps_roi)} "
                              "frames of the rendered throw with 3 clutter objects)",
                              f"{np.median(steps_roi) * 1e3:.2f} ms", "", ""))
    notes += ["Friendly and wobbling figures use analytic detections (projected tail point, "
              "0.5 px noise, 4 mm body-point spread, 1 % outliers); the first two pictures "
              "run the whole chain on rendered Bayer frames. With the body-point noise model "
              "(the filter expects the reported point to wander 2 cm across and 4 cm along "
              "the dart) the wobble hardly hurts, and the orientation correction does not "
              "improve on it (its axis noise costs as much as the wobble). Timings on a "
              "shared 2-core "
              "machine are noisy; `sensorimotor bench tracking` gives medians beside a floor."]
    summary = ("Simulated throws from 2-3 m seen by two 200 frame/s cameras beside the board "
               "(realistic intrinsics and distortion, raw Bayer frames with noise, motion "
               "blur, dart-coloured clutter, timestamp jitter and dropped frames): HSV "
               "segmentation with the integral-image search, one ballistic Kalman filter per "
               "trajectory (plane-row measurements, NIS gating), and the hit point predicted "
               "on the board plane with its covariance after every frame.")
    return Section("Stereo dart tracking", summary, figures, metrics, notes)
