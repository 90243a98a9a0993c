"""Demo section: the skin-based planner on built-in simulated worlds."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from sensorimotor.planning.arm import Arm
from sensorimotor.planning.oracle import (
    check_path,
    clearance_grid,
    oracle_verdict,
    shortest_path,
)
from sensorimotor.planning.planner import Bug2Planner
from sensorimotor.planning.simulate import simulate
from sensorimotor.planning.skin import SimulatedSkin, SkinOptions
from sensorimotor.planning.world import Obstacle, World


def _radial_box(angle, r0, r1, half):
    u = np.array([np.cos(angle), np.sin(angle)])
    v = np.array([-u[1], u[0]])
    return Obstacle(np.array([r0 * u - half * v, r1 * u - half * v, r1 * u + half * v,
                              r0 * u + half * v]))


def section(out_dir: Path, rng: np.random.Generator):
    from sensorimotor.sim.worlds import STRATA, random_world
    from sensorimotor.viz import Figure, Metric, Section
    from sensorimotor.viz.planning import animate_plan, draw_plan

    out_dir = Path(out_dir)
    arm = Arm()
    figures = []
    # 1. one obstacle beyond link 1's reach: hit, follow, leave
    world = World((Obstacle(np.array([[0.5, 0.1], [0.7, 0.1], [0.7, 0.3], [0.5, 0.3]])),))
    run = simulate(world, arm, np.array([-0.5, 0.3]), np.array([1.2, 0.3]),
                   skin_options=SkinOptions(), rng=rng)
    draw_plan(run, out_dir / "planning_around.png")
    animate_plan(run, out_dir / "planning_around.gif", frames=40, size=300)
    figures.append(Figure("planning_around.png", "Going around one obstacle with the noisy "
                          f"skin: {run.result.status}, {run.result.steps} steps, minimum "
                          f"clearance {run.check.min_clearance * 100:.1f} cm."))
    figures.append(Figure("planning_around.gif", "The arm sliding along the obstacle "
                          "(red while following its boundary)."))
    # 2. a band around the torus: must switch M-line, not give up
    band = World((_radial_box(0.0, 0.2, 0.3, 0.05),))
    run2 = simulate(band, arm, np.array([-0.5, 0.3]), np.array([0.5, 0.3]),
                    skin_options=SkinOptions(), rng=rng)
    draw_plan(run2, out_dir / "planning_band.png")
    figures.append(Figure("planning_band.png", "An obstacle inside link 1's reach is a band "
                          "around the torus: the arm circles it once each way (winding "
                          f"+-1 in t2), switches to the complementary M-line and "
                          f"{'reaches' if run2.result else 'does not reach'} the goal."))
    # 3. the goal trapped between two bands
    trap = World((_radial_box(0.0, 0.2, 0.3, 0.05), _radial_box(2.0, 0.15, 0.3, 0.05)))
    run3 = simulate(trap, arm, np.array([-2.0, 0.3]), np.array([1.0, -0.5]),
                    skin_options=SkinOptions(), rng=rng)
    draw_plan(run3, out_dir / "planning_trapped.png")
    figures.append(Figure("planning_trapped.png", f"A trapped goal: {run3.result.status} "
                          f"({run3.result.reason})."))
    # 4. one random world per stratum against the certified oracle
    agree = certified = collisions = 0
    min_clear = np.inf
    ratios, step_ms = [], []
    d0 = 0.04
    levels = (0.02, 0.06)
    for i, stratum in enumerate(STRATA):
        gen = random_world(stratum, np.random.default_rng(9000 + i), seed=9000 + i)
        grid = clearance_grid(gen.world, gen.arm, levels=levels)
        verdict = oracle_verdict(grid, gen.start, gen.goal, levels=levels)
        skin = SimulatedSkin(gen.arm, gen.world, SkinOptions(), np.random.default_rng(i))
        planner = Bug2Planner(gen.arm, skin, gen.start, gen.goal)
        while True:
            t0 = time.perf_counter()
            status = planner.step()
            step_ms.append((time.perf_counter() - t0) * 1e3)
            if status != "running":
                break
        result = planner.result()
        check = check_path(gen.world, gen.arm, result.path)
        collisions += int(check.collision)
        min_clear = min(min_clear, check.min_bound)
        if verdict.certified:
            certified += 1
            agree += int((result.status == "reached") == (verdict.verdict == "reachable"))
        if result:
            best, _ = shortest_path(grid, gen.start, gen.goal, level=d0)
            if np.isfinite(best):
                ratios.append(result.length / best)
    metrics = [
        Metric("verdict agrees with the certified oracle", f"{agree}/{certified}",
               "", "100 %", agree == certified),
        Metric("collisions (exact check, between steps too)",
               str(collisions + int(run.check.collision) + int(run2.check.collision)
                   + int(run3.check.collision)), "0 in all experiments", "0",
               collisions == 0),
        Metric("smallest certified clearance", f"{min_clear * 100:.1f} cm", "", "> 0",
               bool(min_clear > 0)),
        Metric("path / oracle's shortest path (median)",
               f"{np.median(ratios):.2f}" if ratios else "n/a", "", ""),
        Metric("time per planning step: skin reading, tangent, motion (median)",
               f"{np.median(step_ms):.2f} ms", "little computation per step", "<= 0.2 ms",
               bool(np.median(step_ms) <= 0.2)),
    ]
    notes = [
        "Bug2 in configuration space with Lumelsky's four M-lines on the torus; the planner "
        "reads only the skin (78 simulated infrared sensors, 0.127 m range, 60 degree "
        "half-cone, 2 mm noise, 1 mm quantisation) and keeps a nominal distance of 4 cm.",
        "The oracle certifies grid cells by the arm's Lipschitz bound; 'uncertified' "
        "instances (passages near twice the nominal distance) are left out of the agreement.",
        "Step times depend on the machine's load (2 shared cores here): see the benchmark's "
        "baseline-op ratio. Full figures: sensorimotor bench planning (results/planning.md).",
    ]
    return Section(
        "Sensor-based arm planning (Cheung and Lumelsky)",
        "A planar two-link arm covered with a simulated proximity skin plans its way among "
        "unknown polygonal obstacles: local tangents J^T n at the sensed contacts, distance "
        "keeping, Bug2 in configuration space and the torus rules for obstacle bands; every "
        "executed path is checked exactly for collisions.",
        figures=figures, metrics=metrics, notes=notes)
