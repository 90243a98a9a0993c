"""Benchmark of the sensor-based planner on random stratified worlds (issue 6).

For every world the certified oracle (Lipschitz c-space grid) gives the reachable /
unreachable verdict where it can certify one, the shortest path (Dijkstra, 16
neighbours) and Bug2's bound ``D + 1/2 sum n_i p_i`` for the direct M-line; the planner
then runs with an ideal skin, a realistic noisy skin and a noisy skin with 5 % dead
sensors, and every executed path is checked for collisions exactly (between steps too).

``sensorimotor bench planning [--quick]``
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from sensorimotor.planning.oracle import (
    bug2_bound,
    check_path,
    clearance_grid,
    oracle_verdict,
    shortest_path,
)
from sensorimotor.planning.planner import Bug2Planner, PlannerOptions
from sensorimotor.planning.skin import SimulatedSkin, SkinOptions
from sensorimotor.sim.worlds import STRATA, random_world

SKINS = {
    "ideal": SkinOptions(ideal=True),
    "noisy": SkinOptions(),
    "dead5": SkinOptions(dead_fraction=0.05),
}


def _run_one(gen, skin_options, rng, options):
    skin = SimulatedSkin(gen.arm, gen.world, skin_options, rng)
    planner = Bug2Planner(gen.arm, skin, gen.start, gen.goal, options)
    times = []
    clock = time.perf_counter
    while True:
        t0 = clock()
        status = planner.step()
        times.append(clock() - t0)
        if status != "running":
            break
    return planner.result(), np.array(times[:-1] if len(times) > 1 else times)


def _baseline_us(reps: int = 3000) -> float:
    """Median time of one small NumPy operation (hypot on 78 x 10 arrays), microseconds:
    the machine's speed now, to compare step times measured under different loads."""
    x, y = np.random.default_rng(0).random((2, 78, 10))
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        np.hypot(x, y)
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e6)


def _pct(values, q):
    values = [v for v in values if np.isfinite(v)]
    return float(np.percentile(values, q)) if values else float("nan")


def run(*, quick: bool, seed: int, out_dir: Path) -> dict:
    from tqdm import tqdm

    per_stratum = 1 if quick else 84
    options = PlannerOptions()
    d0 = options.nominal_distance
    levels = (d0 - 0.5 * d0, d0 + 0.5 * d0)
    records = []
    step_times = {name: [] for name in SKINS}
    baseline = [_baseline_us()]
    jobs = [(s, i) for i in range(per_stratum) for s in STRATA]
    partial = Path(out_dir) / "planning_partial.jsonl"
    partial.unlink(missing_ok=True)
    for stratum, i in tqdm(jobs, desc="planning worlds", disable=None):
        wseed = int(seed * 100003 + STRATA.index(stratum) * 1009 + i)
        gen = random_world(stratum, np.random.default_rng(wseed), seed=wseed)
        grid = clearance_grid(gen.world, gen.arm, levels=levels,
                              limit_scale=options.limit_scale)
        verdict = oracle_verdict(grid, gen.start, gen.goal, levels=levels)
        best, _ = shortest_path(grid, gen.start, gen.goal, level=d0)
        base_rec = {"stratum": stratum, "seed": wseed, "oracle": verdict.verdict,
                    "shortest": best, **gen.info}
        for name, skin_options in SKINS.items():
            result, times = _run_one(gen, skin_options, np.random.default_rng(wseed + 7),
                                     options)
            step_times[name].append(times)
            check = check_path(gen.world, gen.arm, result.path)
            switched = any(e.kind == "switch" for e in result.events)
            bound = bug2_bound(grid, gen.start, result.mlines[0], level=d0)["bound"] \
                if not switched else np.nan
            planner_verdict = {"reached": "reachable", "unreachable": "unreachable"}.get(
                result.status, "none")
            records.append({**base_rec, "skin": name, "status": result.status,
                            "agree": (planner_verdict == verdict.verdict)
                            if verdict.certified else None,
                            "collision": check.collision, "min_clearance": check.min_clearance,
                            "min_bound": check.min_bound, "uncertain_steps": check.uncertain,
                            "length": result.length, "steps": result.steps,
                            "bound": bound, "reason": result.reason,
                            "seconds": float(times.sum())})
            with partial.open("a") as fh:  # progress that survives an interrupted run
                fh.write(json.dumps(records[-1], default=float) + "\n")
    rows = []
    header = ("| stratum | skin | runs | certified | agree | collisions | min clearance m | "
              "no verdict | path/shortest med | p95 | Bug2 bound/shortest med | "
              "within bound | steps/s |")
    sep = "|" + "---|" * 13
    summary: dict = {}
    for stratum in (*STRATA, "all"):
        for name in SKINS:
            sel = [r for r in records if r["skin"] == name
                   and (stratum == "all" or r["stratum"] == stratum)]
            if not sel:
                continue
            cert = [r for r in sel if r["agree"] is not None]
            agree = sum(bool(r["agree"]) for r in cert)
            coll = sum(r["collision"] for r in sel)
            minc = min(r["min_bound"] for r in sel)
            nov = sum(r["status"] == "step_cap" for r in sel)
            reached = [r for r in sel if r["status"] == "reached" and np.isfinite(r["shortest"])]
            ratio = [r["length"] / r["shortest"] for r in reached]
            bratio = [r["bound"] / r["shortest"] for r in reached if np.isfinite(r["bound"])]
            within = [r["length"] <= r["bound"] * (1 + 1e-9) for r in reached
                      if np.isfinite(r["bound"])]
            sps = sum(r["steps"] for r in sel) / max(sum(r["seconds"] for r in sel), 1e-9)
            key = f"{stratum}/{name}"
            summary[key] = {"runs": len(sel), "certified": len(cert), "agree": agree,
                            "collisions": coll, "min_clearance_m": minc, "no_verdict": nov,
                            "path_ratio_median": _pct(ratio, 50),
                            "path_ratio_p95": _pct(ratio, 95),
                            "bound_ratio_median": _pct(bratio, 50),
                            "within_bound": f"{sum(within)}/{len(within)}",
                            "steps_per_s": sps}
            rows.append(f"| {stratum} | {name} | {len(sel)} | {len(cert)} | {agree}/{len(cert)} "
                        f"| {coll} | {minc:.4f} | {nov} | {_pct(ratio, 50):.2f} | "
                        f"{_pct(ratio, 95):.2f} | {_pct(bratio, 50):.2f} | "
                        f"{sum(within)}/{len(within)} | {sps:.0f} |")
    baseline.append(_baseline_us())
    base_us = float(np.median(baseline))
    speed = {}
    for name, chunks in step_times.items():
        allt = np.concatenate(chunks) if chunks else np.zeros(1)
        speed[name] = {"median_ms": float(np.median(allt) * 1e3),
                       "p95_ms": float(np.percentile(allt, 95) * 1e3), "steps": len(allt),
                       "median_in_baseline_ops": float(np.median(allt) * 1e6 / base_us)}
    speed_rows = ["", "| skin | steps timed | step median ms | step p95 ms | step / baseline op "
                  "| target |", "|---|---|---|---|---|---|"]
    for name, sp in speed.items():
        speed_rows.append(f"| {name} | {sp['steps']} | {sp['median_ms']:.3f} | "
                          f"{sp['p95_ms']:.3f} | {sp['median_in_baseline_ops']:.0f} | <= 0.2 ms |")
    speed_rows.append(f"\nbaseline op (np.hypot on 78 x 10): {base_us:.2f} us median "
                      f"(before/after: {baseline[0]:.2f} / {baseline[1]:.2f} us)")
    disagreements = [r for r in records if r["agree"] is False]
    table = "\n".join([header, sep, *rows, *speed_rows])
    return {"table": table, "summary": summary, "speed": speed, "baseline_us": baseline,
            "disagreements": disagreements[:50], "records": records,
            "settings": {"per_stratum": per_stratum, "nominal_distance": d0,
                         "certification_levels": levels}}
