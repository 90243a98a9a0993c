"""``sensorimotor bench cable``: the cable grasp pipeline on simulated and real photos.

1. Simulated scenes (seeded; 500 in the full run) under six conditions: normal, low
   light, high light, a light gradient, a hard shadow, clutter. An end succeeds when its
   tip is within 5 px of the truth, its connector (where the truth has one, and only
   then) within 5 px, and the cable direction at the grasp point within 5 degrees.
   ``results/cable.json`` lists every failed end (``failed_ends``: the image's index in
   its condition's draw, ``np.random.default_rng([seed, condition index])``, the truth
   end, why), so that one can be drawn again and looked at.
   The same tables with no cable on them (the same light and distractors) must be
   answered "no cable found".
2. The real photos in ``../shared/data/cables-real``: the truth comes from the masks
   (the skeleton's two ends after pruning spurs, and its direction over the last 40 px).
   Both ends within 15 px; direction error at 20 px from the end (the middle of those
   40 px).
3. Speed on 640x480 images on one core (``cv2.setNumThreads(1)``): median per image and
   per stage, against a floor (one colour conversion and one Otsu threshold of the same
   image) and a simpler baseline (Otsu, skeletonize, then a line fit at each end).
4. The evidence for the ellipse fitter: tangent errors of the four fitters on noisy
   circle arcs of several spans.

The skeleton (ground truth and baseline) uses ``skimage.morphology.skeletonize``.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import cv2
import numpy as np
import scipy.stats

from sensorimotor.cable import (
    ELLIPSE_METHODS,
    CableOptions,
    GraspOptions,
    angle_difference_deg,
    closest_point_on_ellipse,
    estimate_grasps,
    fit_ellipse,
    undirected_angle_deg,
)
from sensorimotor.sim.cables import (
    CableSceneOptions,
    simulate_cable_scene,
    simulate_table_scene,
    true_grasps,
)

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "cables-real"

CONDITIONS = {  # name: (scene options, number of images in the full run)
    "normal": (CableSceneOptions(lighting="normal"), 100),
    "low light": (CableSceneOptions(lighting="low"), 80),
    "high light": (CableSceneOptions(lighting="high"), 80),
    "gradient": (CableSceneOptions(lighting="gradient"), 80),
    "shadow": (CableSceneOptions(lighting="shadow"), 80),
    "clutter": (CableSceneOptions(lighting="normal", distractors=(3, 8)), 80),
}
TARGETS = {"normal": 0.99, "low light": 0.97, "high light": 0.97, "clutter": 0.97}
END_TOL_PX = 5.0
ANGLE_TOL_DEG = 5.0
CONFIDENT = 0.9  # the confidence a robot might ask of an end before grasping it


# ---- skeleton: ground truth of the real photos and the baseline ------------------------

def _neighbours(skel: np.ndarray) -> np.ndarray:
    k = np.ones((3, 3), np.float32)
    k[1, 1] = 0
    return cv2.filter2D(skel.astype(np.float32), -1, k, borderType=cv2.BORDER_CONSTANT)


def _walk(skel: np.ndarray, start: tuple[int, int], limit: int) -> list[tuple[int, int]]:
    """Pixels (row, col) along the skeleton from an end, up to ``limit`` or a junction."""
    h, w = skel.shape
    path = [start]
    seen = {start}
    r, c = start
    for _ in range(limit):
        nxt = [(r + dr, c + dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1)
               if (dr or dc) and 0 <= r + dr < h and 0 <= c + dc < w
               and skel[r + dr, c + dc] and (r + dr, c + dc) not in seen]
        if len(nxt) != 1:
            if not nxt:
                break
            # prefer 4-neighbours (a diagonal and a straight step both touch a corner)
            nxt.sort(key=lambda p: abs(p[0] - r) + abs(p[1] - c))
            if len(nxt) > 2 or abs(nxt[0][0] - r) + abs(nxt[0][1] - c) == \
                    abs(nxt[1][0] - r) + abs(nxt[1][1] - c):
                break  # a junction
        r, c = nxt[0]
        seen.add((r, c))
        path.append((r, c))
    return path


def skeleton_ends(mask: np.ndarray, spur_px: float, direction_px: int = 40):
    """The two skeleton ends of a cable mask and the direction over the last pixels.

    Spurs (branches from an end to a junction shorter than ``spur_px``) are pruned; of
    the remaining ends the two farthest apart are kept.

    Returns
    -------
    ends_uv : ndarray of shape (2, 2) or None
    angles_deg : ndarray of shape (2,)
        Undirected angle of a line fitted to the last ``direction_px`` skeleton pixels.
    """
    from skimage.morphology import skeletonize

    skel = skeletonize(mask > 0)
    for _ in range(3):  # prune spurs
        ends = np.argwhere(skel & (_neighbours(skel) == 1))
        removed = False
        for r, c in ends:
            path = _walk(skel, (int(r), int(c)), int(spur_px) + 1)
            if len(path) <= spur_px and len(path) < skel.sum():
                last = path[-1]
                deg = _neighbours(skel)[last]
                if deg >= 3 or len(path) < 3:
                    for p in path[:-1]:
                        skel[p] = False
                    removed = True
        if not removed:
            break
    ends = np.argwhere(skel & (_neighbours(skel) == 1))
    if len(ends) < 2:
        return None, np.full(2, np.nan)
    d = np.hypot(*(ends[:, None, :] - ends[None, :, :]).transpose(2, 0, 1))
    i, j = np.unravel_index(int(np.argmax(d)), d.shape)
    out_uv, out_deg = [], []
    for r, c in (ends[i], ends[j]):
        path = np.array(_walk(skel, (int(r), int(c)), direction_px), dtype=np.float64)
        uv = path[:, ::-1]
        if len(uv) >= 3:
            centred = uv - uv.mean(axis=0)
            vt = np.linalg.svd(centred, full_matrices=False)[2]
            out_deg.append(undirected_angle_deg(vt[0]))
        else:
            out_deg.append(np.nan)
        out_uv.append([c, r])
    return np.array(out_uv, dtype=np.float64), np.array(out_deg)


def baseline(image: np.ndarray, grasp_distance_px: float = 40.0, spur_px: float = 10.0):
    """Otsu on grey, opening, largest blob, skeletonize, line fit at each end.

    Returns (ends_uv (2, 2) or None, angles_deg (2,)): the angle of a line through the
    skeleton pixels from ``grasp_distance_px - 20`` to ``grasp_distance_px + 20`` px
    from each end.
    """
    grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    _, bw = cv2.threshold(grey, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    if cv2.countNonZero(bw) > bw.size // 2:
        bw = cv2.bitwise_not(bw)
    bw = cv2.morphologyEx(bw, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(bw, connectivity=8)
    if n <= 1:
        return None, np.full(2, np.nan)
    big = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    ends, _ = skeleton_ends(labels == big, spur_px, 1)
    if ends is None:
        return None, np.full(2, np.nan)
    from skimage.morphology import skeletonize

    skel = skeletonize(labels == big)
    angles = []
    lo = max(0, int(grasp_distance_px - 20))
    for u, v in ends:
        path = np.array(_walk(skel, (int(v), int(u)), int(grasp_distance_px + 20)),
                        dtype=np.float64)[:, ::-1]
        part = path[lo:] if len(path) > lo + 3 else path
        if len(part) >= 3:
            vt = np.linalg.svd(part - part.mean(axis=0), full_matrices=False)[2]
            angles.append(undirected_angle_deg(vt[0]))
        else:
            angles.append(np.nan)
    return ends, np.array(angles)


# ---- simulated scenes --------------------------------------------------------------------

def _match(pred: np.ndarray, truth: np.ndarray) -> list[int]:
    """Which truth end each predicted end is (the assignment with the smaller sum)."""
    straight = np.hypot(*(pred - truth).T).sum()
    crossed = np.hypot(*(pred - truth[::-1]).T).sum()
    return [0, 1] if straight <= crossed else [1, 0]


def score_end(end, scene, k: int, truth) -> tuple[bool, str | None, float, float]:
    """Whether ``end`` (a ``CableEnd``) is right against the scene's true end ``k``:
    ``(right, why not: "end", "connector", "angle" or None, tip error px, angle error
    deg)``."""
    end_err = float(np.hypot(*(end.end_uv - scene.ends_uv[k])))
    if np.isfinite(scene.connector_uv[k, 0]):
        conn_ok = end.has_connector and float(np.hypot(
            *(end.connector_uv - scene.connector_uv[k]))) <= END_TOL_PX
    else:
        conn_ok = not end.has_connector
    angle = float(angle_difference_deg(end.cable_angle_deg, truth.angle_deg[k]))
    why = ("end" if end_err > END_TOL_PX else "connector" if not conn_ok
           else "angle" if angle > ANGLE_TOL_DEG else None)
    return why is None, why, end_err, angle


def auroc(score: np.ndarray, right: np.ndarray) -> float | None:
    """The area under the ROC curve of ``score`` for telling right ends from wrong ones:
    the chance that a right end scores above a wrong one (ties count half)."""
    right = np.asarray(right, bool)
    n1, n0 = int(right.sum()), int((~right).sum())
    if not n1 or not n0:
        return None
    ranks = scipy.stats.rankdata(np.concatenate([score[right], score[~right]]))
    return float((ranks[:n1].sum() - n1 * (n1 + 1) / 2) / (n1 * n0))


def _simulated(quick: bool, seed: int) -> dict:
    opts = CableOptions()
    out = {}
    for ci, (name, (scene_opts, count)) in enumerate(CONDITIONS.items()):
        n = 4 if quick else count
        rng = np.random.default_rng([seed, ci])
        ok, ok_noconn, base_ok, base_noconn, errs, base_errs = [], [], [], [], [], []
        confidence, found_ok = [], []  # each found end's confidence, and whether it is right
        methods: dict[str, int] = {}
        misses: dict[str, int] = {}
        failed: list[dict] = []  # every failed end, to find it again (image index, end)
        nocable = 0
        for i in range(n):
            scene = simulate_cable_scene(rng, scene_opts)
            truth = true_grasps(scene, opts.grasp.grasp_distance_px)
            result = estimate_grasps(scene.image, opts)
            if not result:
                nocable += 1
                ok += [False, False]
                ok_noconn += [False, False]
                misses["no cable"] = misses.get("no cable", 0) + 2
                failed.append({"image": i, "why": "no cable", "reason": str(result)})
            else:
                pred = np.array([e.end_uv for e in result.ends])
                for j, k in enumerate(_match(pred, scene.ends_uv)):
                    e = result.ends[j]
                    right, why, end_err, angle = score_end(e, scene, k, truth)
                    ok.append(right)
                    ok_noconn.append(end_err <= END_TOL_PX and angle <= ANGLE_TOL_DEG)
                    confidence.append(e.confidence)
                    found_ok.append(right)
                    if end_err <= END_TOL_PX:
                        errs.append(angle)
                    methods[e.tangent_method] = methods.get(e.tangent_method, 0) + 1
                    if why:
                        misses[why] = misses.get(why, 0) + 1
                        failed.append({"image": i, "end": k, "why": why,
                                       "end_err_px": round(end_err, 2),
                                       "angle_err_deg": round(angle, 2),
                                       "tangent": e.tangent_method,
                                       "confidence": round(e.confidence, 3)})
            b_ends, b_angles = baseline(scene.image, opts.grasp.grasp_distance_px)
            if b_ends is None:
                base_ok += [False, False]
                base_noconn += [False, False]
                continue
            for j, k in enumerate(_match(b_ends, scene.ends_uv)):
                end_err = float(np.hypot(*(b_ends[j] - scene.ends_uv[k])))
                angle = float(angle_difference_deg(b_angles[j], truth.angle_deg[k])) \
                    if np.isfinite(b_angles[j]) else 90.0
                conn_ok = not np.isfinite(scene.connector_uv[k, 0])
                base_ok.append(end_err <= END_TOL_PX and conn_ok and angle <= ANGLE_TOL_DEG)
                base_noconn.append(end_err <= END_TOL_PX and angle <= ANGLE_TOL_DEG)
                if end_err <= END_TOL_PX:
                    base_errs.append(angle)
        total = sum(methods.values())
        conf, found_ok = np.array(confidence), np.array(found_ok, bool)
        sure = conf >= CONFIDENT
        out[name] = {
            "images": n, "ends": 2 * n, "no_cable": nocable,
            "success": float(np.mean(ok)), "success_without_connector": float(np.mean(ok_noconn)),
            "target": TARGETS.get(name),
            "angle_median_deg": float(np.median(errs)) if errs else None,
            "angle_p95_deg": float(np.percentile(errs, 95)) if errs else None,
            "tangent_share": {m: c / total for m, c in sorted(methods.items())} if total else {},
            "misses": misses, "failed_ends": failed,
            # how well the confidence flags the wrong ends: its ROC area, and the ends at
            # or above CONFIDENT (their share of the ends found, and the share right)
            "confidence_auroc": auroc(conf, found_ok),
            "confident_share": float(np.mean(sure)) if conf.size else None,
            "confident_success": float(np.mean(found_ok[sure])) if sure.any() else None,
            "wrong_ends_flagged": (int(np.count_nonzero(~found_ok & ~sure)),
                                   int(np.count_nonzero(~found_ok))),
            "baseline_success": float(np.mean(base_ok)),
            "baseline_success_without_connector": float(np.mean(base_noconn)),
            "baseline_angle_median_deg": float(np.median(base_errs)) if base_errs else None,
        }
    return out


def _bare_tables(quick: bool, seed: int) -> dict:
    """Scenes with no cable (:func:`simulate_table_scene`: the same tables, light and
    distractors): the share answered "no cable found", and what was taken for a cable
    where one was found (the segmentation's reason is in ``NoCable``)."""
    out = {}
    for ci, (name, (scene_opts, count)) in enumerate(CONDITIONS.items()):
        n = 4 if quick else count
        rng = np.random.default_rng([seed, 100 + ci])
        found = sum(bool(estimate_grasps(simulate_table_scene(rng, scene_opts)))
                    for _ in range(n))
        out[name] = {"images": n, "no_cable": (n - found) / n}
    return out


# ---- real photos ----------------------------------------------------------------------

def _real(quick: bool) -> dict | None:
    images = sorted((DATA / "images").glob("*.jpg"))
    if not images:
        return None
    if quick:
        images = images[:3]
    opts = CableOptions(grasp=GraspOptions(grasp_distance_px=20.0))
    both, base_both, errs, base_errs, per_image = [], [], [], [], []
    for path in images:
        image = cv2.imread(str(path))
        mask = cv2.imread(str(DATA / "masks" / f"{path.stem}.png"), cv2.IMREAD_GRAYSCALE)
        width = 2.0 * (mask > 0).sum() / max(1.0, float(cv2.arcLength(
            max(cv2.findContours((mask > 0).astype(np.uint8), cv2.RETR_EXTERNAL,
                                 cv2.CHAIN_APPROX_NONE)[0], key=len), True)))
        gt_ends, gt_deg = skeleton_ends(mask, spur_px=2.0 * width + 4.0)
        if gt_ends is None:
            continue
        result = estimate_grasps(image, opts)
        row = {"image": path.name, "found": bool(result)}
        if result:
            pred = np.array([e.end_uv for e in result.ends])
            order = _match(pred, gt_ends)
            d = [float(np.hypot(*(pred[j] - gt_ends[k]))) for j, k in enumerate(order)]
            a = [float(angle_difference_deg(result.ends[j].cable_angle_deg, gt_deg[k]))
                 for j, k in enumerate(order)]
            both.append(max(d) <= 15.0)
            errs += [x for x, y in zip(a, d, strict=True) if y <= 15.0]
            row.update(end_err_px=[round(x, 1) for x in d], angle_err_deg=[round(x, 1) for x in a])
        else:
            both.append(False)
            row["reason"] = str(result)
        b_ends, b_deg = baseline(image, 20.0, spur_px=2.0 * width + 4.0)
        if b_ends is not None:
            order = _match(b_ends, gt_ends)
            d = [float(np.hypot(*(b_ends[j] - gt_ends[k]))) for j, k in enumerate(order)]
            base_both.append(max(d) <= 15.0)
            base_errs += [float(angle_difference_deg(b_deg[j], gt_deg[k]))
                          for j, k in enumerate(order) if d[j] <= 15.0 and np.isfinite(b_deg[j])]
        else:
            base_both.append(False)
        per_image.append(row)
    return {
        "images": len(both), "both_ends_within_15px": float(np.mean(both)),
        "angle_median_deg": float(np.median(errs)) if errs else None,
        "angle_p95_deg": float(np.percentile(errs, 95)) if errs else None,
        "baseline_both_ends_within_15px": float(np.mean(base_both)),
        "baseline_angle_median_deg": float(np.median(base_errs)) if base_errs else None,
        "targets": {"both_ends_within_15px": 0.90, "angle_median_deg": 5.0},
        "per_image": per_image,
    }


# ---- speed ---------------------------------------------------------------------------

def _speed(quick: bool, seed: int) -> dict:
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        rng = np.random.default_rng([seed, 99])
        scenes = [simulate_cable_scene(rng) for _ in range(5 if quick else 30)]
        repeats = 1 if quick else 5
        floor, ours, base = [], [], []
        stages: dict[str, list[float]] = {}
        # and each image's best of the repeats (the run least disturbed by other work on
        # a shared machine, as timeit advises), for ours and the floor
        best_ours, best_floor = [], []
        for scene in scenes:
            image = scene.image
            best_ours.append(math.inf)
            best_floor.append(math.inf)
            for _ in range(repeats):
                t0 = time.perf_counter()
                grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
                cv2.threshold(grey, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
                t1 = time.perf_counter()
                result = estimate_grasps(image)
                t2 = time.perf_counter()
                baseline(image)
                t3 = time.perf_counter()
                floor.append(t1 - t0)
                ours.append(t2 - t1)
                base.append(t3 - t2)
                best_floor[-1] = min(best_floor[-1], t1 - t0)
                best_ours[-1] = min(best_ours[-1], t2 - t1)
                for k, v in getattr(result, "timings", {}).items():
                    stages.setdefault(k, []).append(v)
    finally:
        cv2.setNumThreads(threads)
    med = float(np.median(ours))
    return {
        "image_size": [640, 480], "images": len(scenes), "repeats": repeats,
        "median_ms": med * 1e3, "p90_ms": float(np.percentile(ours, 90)) * 1e3,
        "stage_median_ms": {k: float(np.median(v)) * 1e3 for k, v in stages.items()},
        "floor_median_ms": float(np.median(floor)) * 1e3,
        "ratio_to_floor": med / float(np.median(floor)),
        "baseline_median_ms": float(np.median(base)) * 1e3,
        "ratio_to_baseline": med / float(np.median(base)),
        "best_of_repeats_median_ms": float(np.median(best_ours)) * 1e3,
        "best_of_repeats_floor_median_ms": float(np.median(best_floor)) * 1e3,
        "target_ms": 3.0, "paper_ms": 37.0,
    }


# ---- ellipse fitters -------------------------------------------------------------------

def _fitters(quick: bool, seed: int) -> dict:
    rng = np.random.default_rng([seed, 7])
    out = {}
    for span_deg in (15, 35, 70):
        span = math.radians(span_deg)
        res = {m: {"tangent_err_deg": [], "rms_px": [], "failed": 0} for m in ELLIPSE_METHODS}
        for _ in range(20 if quick else 200):
            radius = rng.uniform(40, 300)
            th = np.linspace(0.0, span, 30)
            pts = radius * np.stack([np.cos(th), np.sin(th)], axis=1) + rng.normal(0, 0.3,
                                                                                   (30, 2))
            mid = span / 2
            q = radius * np.array([math.cos(mid), math.sin(mid)])
            true = np.array([-math.sin(mid), math.cos(mid)])
            for m in ELLIPSE_METHODS:
                e = fit_ellipse(pts, m)
                if e is None:
                    res[m]["failed"] += 1
                    continue
                _, dist = closest_point_on_ellipse(e, pts)
                c, _ = closest_point_on_ellipse(e, q)
                local = (c - e.center) @ e.rotation
                t = e.rotation @ np.array([-local[1] / e.axes[1] ** 2, local[0] / e.axes[0] ** 2])
                t /= np.linalg.norm(t)
                res[m]["tangent_err_deg"].append(
                    math.degrees(math.acos(min(1.0, abs(float(t @ true))))))
                res[m]["rms_px"].append(float(np.sqrt(np.mean(dist ** 2))))
        out[f"{span_deg} deg arc"] = {
            m: {"tangent_median_deg": float(np.median(r["tangent_err_deg"])),
                "tangent_p95_deg": float(np.percentile(r["tangent_err_deg"], 95)),
                "rms_median_px": float(np.median(r["rms_px"])), "failed": r["failed"]}
            for m, r in res.items()}
    return out


# ---- table -----------------------------------------------------------------------------

def _fmt(x, pct=False, nd=2):
    if x is None:
        return "-"
    return f"{100 * x:.1f} %" if pct else f"{x:.{nd}f}"


def _table(sim: dict, bare: dict, real: dict | None, speed: dict, fitters: dict) -> str:
    lines = ["## Simulated scenes (success: end and connector within 5 px, direction "
             "within 5 deg)", "",
             "| condition | ends | success | target | w/o connector | median angle err | "
             "p95 angle err | ellipse / line / spline | misses (end, connector, angle, none) "
             "| baseline | baseline w/o connector |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, r in sim.items():
        share = r["tangent_share"]
        m = r["misses"]
        lines.append(
            f"| {name} | {r['ends']} | {_fmt(r['success'], True)} | "
            f"{_fmt(r['target'], True) if r['target'] else '-'} | "
            f"{_fmt(r['success_without_connector'], True)} | "
            f"{_fmt(r['angle_median_deg'])} deg | {_fmt(r['angle_p95_deg'])} deg | "
            f"{_fmt(share.get('ellipse', 0), True)} / {_fmt(share.get('line', 0), True)} / "
            f"{_fmt(share.get('spline', 0), True)} | {m.get('end', 0)}, "
            f"{m.get('connector', 0)}, {m.get('angle', 0)}, {m.get('no cable', 0)} | "
            f"{_fmt(r['baseline_success'], True)} | "
            f"{_fmt(r['baseline_success_without_connector'], True)} |")
    lines += ["", f"## Confidence (ends found; confident: confidence >= {CONFIDENT})", "",
              "| condition | ROC area | confident ends | success of confident ends | "
              "wrong ends below it |", "|---|---|---|---|---|"]
    for name, r in sim.items():
        flagged, wrong = r["wrong_ends_flagged"]
        lines.append(f"| {name} | {_fmt(r['confidence_auroc'], nd=3)} | "
                     f"{_fmt(r['confident_share'], True)} | "
                     f"{_fmt(r['confident_success'], True)} | {flagged} of {wrong} |")
    lines += ["", "## The same tables with no cable (answered: no cable found)", "",
              "| " + " | ".join(bare) + " |", "|---" * len(bare) + "|",
              "| " + " | ".join(f"{_fmt(r['no_cable'], True)} of {r['images']}"
                                for r in bare.values()) + " |",
              "", "(clutter: its distractors are real objects, some of them cable-like)"]
    lines += ["", "## Real photos (cables-real, truth from the masks' skeletons)", ""]
    if real is None:
        lines.append("(../shared/data/cables-real is absent: skipped)")
    else:
        lines += ["| images | both ends within 15 px | target | median angle err | "
                  "p95 angle err | baseline both ends | baseline median angle err |",
                  "|---|---|---|---|---|---|---|",
                  f"| {real['images']} | {_fmt(real['both_ends_within_15px'], True)} | 90 % | "
                  f"{_fmt(real['angle_median_deg'])} deg (target 5) | "
                  f"{_fmt(real['angle_p95_deg'])} deg | "
                  f"{_fmt(real['baseline_both_ends_within_15px'], True)} | "
                  f"{_fmt(real['baseline_angle_median_deg'])} deg |"]
    s = speed
    lines += ["", "## Speed, 640x480, one core (cv2.setNumThreads(1))", "",
              "| median | p90 | segment | trace | grasp | floor (cvtColor + Otsu) | "
              "ratio to floor | baseline (skeleton) | ratio to baseline | target | paper |",
              "|---|---|---|---|---|---|---|---|---|---|---|",
              f"| {s['median_ms']:.2f} ms | {s['p90_ms']:.2f} ms | "
              f"{s['stage_median_ms'].get('segment', 0):.2f} ms | "
              f"{s['stage_median_ms'].get('trace', 0):.2f} ms | "
              f"{s['stage_median_ms'].get('grasp', 0):.2f} ms | {s['floor_median_ms']:.3f} ms | "
              f"{s['ratio_to_floor']:.1f} | {s['baseline_median_ms']:.2f} ms | "
              f"{s['ratio_to_baseline']:.2f} | 3 ms | 37 ms |",
              "", f"Each image's best of its {s['repeats']} runs (the least disturbed), median "
              f"over the images: {s['best_of_repeats_median_ms']:.2f} ms, the floor's "
              f"{s['best_of_repeats_floor_median_ms']:.3f} ms."]
    lines += ["", "## Ellipse fitters on noisy circle arcs (30 points, sigma 0.3 px): "
              "tangent error at the middle, median / p95 deg, RMS residual px", "",
              "| arc | " + " | ".join(ELLIPSE_METHODS) + " |",
              "|---|" + "---|" * len(ELLIPSE_METHODS)]
    for arc, r in fitters.items():
        lines.append(f"| {arc} | " + " | ".join(
            f"{r[m]['tangent_median_deg']:.2f} / {r[m]['tangent_p95_deg']:.2f}, "
            f"{r[m]['rms_median_px']:.2f} px" for m in ELLIPSE_METHODS) + " |")
    return "\n".join(lines)


def run(*, quick: bool, seed: int, out_dir: Path) -> dict:
    """Run the benchmark (``quick``: a few images per condition) and return its results."""
    sim = _simulated(quick, seed)
    bare = _bare_tables(quick, seed)
    real = _real(quick)
    speed = _speed(quick, seed)
    fitters = _fitters(quick, seed)
    return {"simulated": sim, "bare_tables": bare, "real": real, "speed": speed,
            "ellipse_fitters": fitters, "table": _table(sim, bare, real, speed, fitters)}
