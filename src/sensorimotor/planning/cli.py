"""``sensorimotor plan`` and ``sensorimotor sim world`` (only argparse at module level)."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(commands) -> None:
    """Add ``plan`` and ``sim world`` to the command line."""
    p = commands.add("plan", "plan a 2-link arm's motion with a proximity skin (Bug2 in "
                     "configuration space) in a world of polygons", _plan)
    p.add_argument("world", help="world JSON file (obstacles, optionally the arm)")
    p.add_argument("--start", help="start angles 't1,t2' in rad (or 't1,t2deg'; write "
                   "--start=-1,2 for a negative first angle); default: the world file's")
    p.add_argument("--goal", help="goal angles 't1,t2' in rad (or 't1,t2deg'); default: the "
                   "world file's 'goal'")
    p.add_argument("--limits", metavar="LIMITS",
                   help="joint limits per joint, 'lo,hi' in rad or 'none', comma-separated: "
                   "--limits=-2.36,2.36,none (overrides the world file's)")
    p.add_argument("--links", help="link lengths 'l1,l2' in m (overrides the world file's)")
    p.add_argument("--skin", help="skin options YAML (SkinOptions field names)")
    p.add_argument("--ideal", action="store_true", help="an ideal exact-distance skin")
    p.add_argument("--seed", type=int, default=0, help="seed of the skin's noise (default 0)")
    p.add_argument("--plot", help="write a picture: workspace and configuration space (PNG)")
    p.add_argument("--gif", help="write an animation of the arm (GIF)")
    p.add_argument("--force", action="store_true", help="overwrite existing output files")

    w = commands.add("world", "write a random world for the arm planner", _world, sim=True)
    w.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    w.add_argument("--stratum", default="multi",
                   help="outer, inner, trapped, narrow, limits or multi (default multi)")
    w.add_argument("--out", required=True, help="output JSON file")
    w.add_argument("--force", action="store_true", help="overwrite an existing file")


def _check_out(path: str | None, force: bool, name: str) -> Path | None:
    if path is None:
        return None
    out = Path(path)
    if out.exists() and not force:
        raise ValueError(f"{name}: {out} exists (use --force to overwrite)")
    return out


def _plan(args: argparse.Namespace) -> int:
    import json

    import numpy as np

    from sensorimotor.cli import emit
    from sensorimotor.errors import InputError
    from sensorimotor.planning.arm import Arm
    from sensorimotor.planning.simulate import parse_angles, parse_limits, simulate
    from sensorimotor.planning.skin import SkinOptions
    from sensorimotor.planning.world import World

    plot = _check_out(args.plot, args.force, "--plot")
    gif = _check_out(args.gif, args.force, "--gif")
    world = World.load(args.world)
    raw = json.loads(Path(args.world).read_text())
    arm = world.arm or Arm()
    lengths, limits = arm.link_lengths, arm.limits
    if args.links:
        lengths = tuple(parse_angles(args.links, "--links"))
    if args.limits:
        limits = parse_limits(args.limits)
    arm = Arm(lengths, limits, arm.base)

    def angles(value, key, flag):
        if value is not None:
            return parse_angles(value, flag)
        if key in raw:
            try:
                return parse_angles(",".join(str(v) for v in raw[key]), f"{args.world} {key}")
            except TypeError:
                raise InputError(f"{args.world}: '{key}' must be two angles") from None
        raise ValueError(f"{flag}: required (the world file has no '{key}')")

    start = angles(args.start, "start", "--start")
    goal = angles(args.goal, "goal", "--goal")
    skin = SkinOptions.load(args.skin) if args.skin else SkinOptions()
    if args.ideal:
        from dataclasses import replace
        skin = replace(skin, ideal=True)
    run = simulate(world, arm, start, goal, skin_options=skin,
                   rng=np.random.default_rng(args.seed))
    out = run.to_dict()
    out.pop("events")
    if plot is not None or gif is not None:
        from sensorimotor.viz.planning import animate_plan, draw_plan

        if plot is not None:
            draw_plan(run, plot)
            out["plot"] = str(plot)
        if gif is not None:
            animate_plan(run, gif)
            out["gif"] = str(gif)
    r = run.result
    human = (f"{r.status}: {r.reason}\n"
             f"  {r.steps} steps, path {r.length:.3f} rad in {arm.topology} c-space, "
             f"{out['hits']} hit point(s), {out['mline_switches']} M-line switch(es)\n"
             f"  collision: {'YES' if run.check.collision else 'no'}, min clearance "
             f"{run.check.min_clearance:.4f} m (certified >= {run.check.min_bound:.4f} m "
             "between steps)")
    if plot is not None:
        human += f"\n  wrote {plot}"
    if gif is not None:
        human += f"\n  wrote {gif}"
    emit(args, out, human)
    return 0


def _world(args: argparse.Namespace) -> int:
    import json

    import numpy as np

    from sensorimotor.cli import emit
    from sensorimotor.sim.worlds import random_world

    out = _check_out(args.out, args.force, "--out")
    gen = random_world(args.stratum, np.random.default_rng(args.seed), seed=args.seed)
    data = gen.to_dict()
    out.write_text(json.dumps(data, indent=1) + "\n")
    emit(args, {"out": str(out), "stratum": gen.stratum, "obstacles": len(gen.world.obstacles),
                "start": gen.start.tolist(), "goal": gen.goal.tolist()},
         f"wrote {out}: {gen.stratum} world with {len(gen.world.obstacles)} obstacles, start "
         f"{np.round(gen.start, 3).tolist()} goal {np.round(gen.goal, 3).tolist()} rad")
    return 0
