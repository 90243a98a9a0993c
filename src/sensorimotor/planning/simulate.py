"""One simulated planning run: the world, the skin, the planner and the exact path check.

This is the harness the command line, the demo and the benchmark share. The simulator
knows the obstacles (to build the skin and to check the executed path); the planner it
drives sees only the skin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sensorimotor.planning.arm import Arm
from sensorimotor.planning.oracle import PathCheck, check_path
from sensorimotor.planning.planner import Bug2Planner, PlannerOptions, PlanResult
from sensorimotor.planning.skin import SimulatedSkin, SkinOptions
from sensorimotor.planning.world import World, arm_clearance

__all__ = ["SimulatedRun", "parse_angles", "parse_limits", "simulate"]


@dataclass(frozen=True)
class SimulatedRun:
    """A planner run in simulation with its exact collision check."""

    result: PlanResult
    check: PathCheck
    world: World
    arm: Arm
    start: np.ndarray  # (2,) rad
    goal: np.ndarray  # (2,) rad
    skin: SimulatedSkin
    goal_clearance: float  # m, exact clearance of the goal configuration

    def to_dict(self) -> dict:
        out = self.result.to_dict()
        out.update({"collision": self.check.collision,
                    "min_clearance_m": self.check.min_clearance,
                    "min_clearance_bound_m": self.check.min_bound,
                    "start": self.start.tolist(), "goal": self.goal.tolist(),
                    "topology": self.arm.topology, "sensors": int(self.skin.n_sensors),
                    "goal_clearance_m": self.goal_clearance})
        return out


def parse_angles(text: str, name: str) -> np.ndarray:
    """``"t1,t2"`` in rad (or with a ``deg`` suffix) as a (2,) array; ValueError naming
    ``name`` otherwise."""
    raw = str(text).strip()
    scale = 1.0
    if raw.lower().endswith("deg"):
        raw, scale = raw[:-3], np.pi / 180.0
    parts = [p for p in raw.replace(" ", "").split(",") if p]
    try:
        values = np.array([float(p) for p in parts]) * scale
    except ValueError:
        raise ValueError(f"{name}: need two angles 't1,t2' in rad, got {text!r}") from None
    if values.shape != (2,) or not np.all(np.isfinite(values)):
        raise ValueError(f"{name}: need two finite angles 't1,t2' in rad, got {text!r}")
    return values


def parse_limits(text: str, name: str = "--limits") -> tuple:
    """``"lo,hi,none"`` style joint limits (rad, one ``lo,hi`` pair or ``none`` per joint)."""
    tokens = [t.strip().lower() for t in str(text).split(",") if t.strip()]
    out: list = []
    try:
        while tokens and len(out) < 2:
            if tokens[0] == "none":
                out.append(None)
                tokens = tokens[1:]
            else:
                lo, hi = float(tokens[0]), float(tokens[1])
                out.append((lo, hi))
                tokens = tokens[2:]
    except (ValueError, IndexError):
        raise ValueError(f"{name}: need 'lo,hi' or 'none' for each joint, got {text!r}") from None
    if len(out) != 2 or tokens:
        raise ValueError(f"{name}: need 'lo,hi' or 'none' for each of the two joints, got "
                         f"{text!r}")
    for j, lim in enumerate(out):
        if lim is not None and not (np.all(np.isfinite(lim)) and lim[0] < lim[1]):
            raise ValueError(f"{name}: joint {j + 1} limits need finite lo < hi, got {lim}")
    return tuple(out)


def simulate(world: World, arm: Arm, start: np.ndarray, goal: np.ndarray, *,
             skin_options: SkinOptions | None = None,
             planner_options: PlannerOptions | None = None,
             rng: np.random.Generator | None = None) -> SimulatedRun:
    """Check ``start`` and ``goal`` (2,) rad, run the planner with a simulated skin and check
    the executed path exactly. Raises ValueError naming ``start``/``goal`` where one is out
    of the limits or in collision; an unreachable goal is a verdict in the result."""
    start = arm.check_configuration(np.asarray(start, dtype=float), "start")
    goal = arm.check_configuration(np.asarray(goal, dtype=float), "goal")
    clear = arm_clearance(world, arm, np.stack([start, goal]))
    for name, c, theta in (("start", clear[0], start), ("goal", clear[1], goal)):
        if c <= 0:
            raise ValueError(f"{name}: the arm at ({theta[0]:.4f}, {theta[1]:.4f}) rad "
                             "collides with an obstacle")
    rng = rng if rng is not None else np.random.default_rng(0)
    skin = SimulatedSkin(arm, world, skin_options or SkinOptions(), rng)
    planner = Bug2Planner(arm, skin, start, goal, planner_options or PlannerOptions())
    result = planner.run()
    return SimulatedRun(result, check_path(world, arm, result.path), world, arm, start, goal,
                        skin, float(clear[1]))
