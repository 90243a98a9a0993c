"""Random worlds for the two-link arm's sensor-based planner, by stratum.

Every stratum draws polygonal obstacles (star-shaped, so always simple) and a start and
goal with at least ``min_clearance`` of clearance:

- ``outer``: obstacles beyond link 1's reach (only link 2 can touch them);
- ``inner``: obstacles within link 1's reach, whose images are bands around the torus;
- ``trapped``: two inner obstacles confine the goal's shoulder angle away from the start's
  (the goal is unreachable);
- ``narrow``: two boxes beyond link 1's reach with a gap for link 2 between ``0.3`` and
  ``2.2`` times twice the nominal distance;
- ``limits``: joint limits of +-135 degrees (the PUMA's 270 degree joints), mixed obstacles;
- ``multi``: three to six obstacles inside and outside link 1's reach.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sensorimotor.planning.arm import TWO_PI, Arm, wrap_angle
from sensorimotor.planning.world import Obstacle, World, arm_clearance

__all__ = ["STRATA", "GeneratedWorld", "WorldOptions", "random_world"]

STRATA = ("outer", "inner", "trapped", "narrow", "limits", "multi")


@dataclass(frozen=True)
class WorldOptions:
    """How random worlds are drawn."""

    link_lengths: tuple[float, float] = (0.432, 0.432)  # m
    nominal_distance: float = 0.04  # m, the planner's nominal distance (sets the gaps)
    min_clearance: float = 0.08  # m, clearance required at start and goal
    size: tuple[float, float] = (0.03, 0.09)  # m, range of obstacle radii
    keep_out: float = 0.12  # m, no obstacle this close to the shoulder
    limit: float = np.deg2rad(135.0)  # rad, joint limit of the ``limits`` stratum
    limit_scale: float = 0.864  # m/rad, as in PlannerOptions
    max_tries: int = 2000  # start/goal draws before the world is redrawn


@dataclass(frozen=True)
class GeneratedWorld:
    """A drawn world with its arm, start and goal."""

    world: World
    arm: Arm
    start: np.ndarray  # (2,) rad
    goal: np.ndarray  # (2,) rad
    stratum: str
    seed: int
    info: dict = field(default_factory=dict)  # stratum details (e.g. the gap factor)

    def to_dict(self) -> dict:
        out = self.world.to_dict()
        out.update({"start": self.start.tolist(), "goal": self.goal.tolist(),
                    "stratum": self.stratum, "seed": self.seed, "info": self.info})
        return out


def _star(center: np.ndarray, radius: float, rng: np.random.Generator) -> np.ndarray:
    k = int(rng.integers(3, 9))
    angles = np.sort(rng.uniform(0, TWO_PI, k))
    gaps = np.diff(np.concatenate([angles, angles[:1] + TWO_PI]))
    if gaps.max() > np.pi * 0.9:  # keep the centre inside: spread the angles
        angles = np.linspace(0, TWO_PI, k, endpoint=False) + rng.uniform(0, TWO_PI)
        angles += rng.uniform(-0.3, 0.3, k) * TWO_PI / k
    radii = radius * rng.uniform(0.55, 1.0, k)
    return center + np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)


def _obstacle(rng: np.random.Generator, r_min: float, r_max: float, opt: WorldOptions,
              angle: float | None = None) -> Obstacle:
    size = rng.uniform(*opt.size)
    r_lo, r_hi = r_min + size, max(r_max - size, r_min + size)
    r = rng.uniform(r_lo, r_hi)
    phi = rng.uniform(-np.pi, np.pi) if angle is None else angle
    center = r * np.array([np.cos(phi), np.sin(phi)])
    return Obstacle(_star(center, size, rng), float(rng.uniform(0.5, 1.0)))


def _box(u_range: tuple[float, float], v_range: tuple[float, float], phi: float,
         refl: float) -> Obstacle:
    u = np.array([np.cos(phi), np.sin(phi)])
    v = np.array([-u[1], u[0]])
    corners = [(u_range[0], v_range[0]), (u_range[1], v_range[0]), (u_range[1], v_range[1]),
               (u_range[0], v_range[1])]
    return Obstacle(np.array([a * u + b * v for a, b in corners]), refl)


def _in_arc(x: float, lo: float, hi: float) -> bool:
    return (x - lo) % TWO_PI <= (hi - lo) % TWO_PI


def random_world(stratum: str, rng: np.random.Generator, seed: int = 0,
                 options: WorldOptions | None = None) -> GeneratedWorld:
    """Draw one world of ``stratum`` (one of :data:`STRATA`)."""
    if stratum not in STRATA:
        raise ValueError(f"stratum: need one of {', '.join(STRATA)}, got {stratum!r}")
    opt = options or WorldOptions()
    l1, l2 = opt.link_lengths
    inner = (opt.keep_out, l1 - 0.05)
    outer = (l1 + 0.06, l1 + l2)
    for _ in range(100):
        limits: tuple = (None, None)
        info: dict = {}
        arc = None  # (lo, hi): the goal's shoulder angle must lie in it, the start's not
        if stratum == "outer":
            obs = [_obstacle(rng, *outer, opt) for _ in range(int(rng.integers(1, 4)))]
        elif stratum == "inner":
            obs = [_obstacle(rng, *inner, opt) for _ in range(int(rng.integers(1, 3)))]
            obs += [_obstacle(rng, *outer, opt) for _ in range(int(rng.integers(0, 2)))]
        elif stratum == "trapped":
            a = rng.uniform(-np.pi, np.pi)
            b = a + rng.uniform(1.2, 3.0)
            obs = [_obstacle(rng, *inner, opt, angle=a), _obstacle(rng, *inner, opt, angle=b)]
            obs += [_obstacle(rng, *outer, opt) for _ in range(int(rng.integers(0, 3)))]
            arc = (a + 0.6, b - 0.6)
        elif stratum == "narrow":
            # two boxes beyond link 1's reach, side by side with a gap for link 2; link 1
            # is a segment from the shoulder and can pass between no two obstacles
            factor = float(rng.uniform(0.3, 2.2))
            gap = factor * 2 * opt.nominal_distance
            a = rng.uniform(-np.pi, np.pi)
            r0 = rng.uniform(l1 + 0.06, l1 + 0.2)
            r1 = rng.uniform(r0 + 0.08, l1 + l2 + 0.05)
            t = rng.uniform(0.05, 0.12)
            refl = float(rng.uniform(0.5, 1.0))
            obs = [_box((r0, r1), (gap / 2, gap / 2 + t), a, refl),
                   _box((r0, r1), (-gap / 2 - t, -gap / 2), a, refl)]
            obs += [_obstacle(rng, *outer, opt) for _ in range(int(rng.integers(0, 2)))]
            info = {"gap_m": gap, "gap_factor": factor}
        elif stratum == "limits":
            limits = ((-opt.limit, opt.limit), (-opt.limit, opt.limit))
            obs = [_obstacle(rng, *outer, opt) for _ in range(int(rng.integers(1, 4)))]
            obs += [_obstacle(rng, *inner, opt) for _ in range(int(rng.integers(0, 2)))]
        else:  # multi
            n = int(rng.integers(3, 7))
            obs = [_obstacle(rng, *(inner if rng.random() < 0.3 else outer), opt)
                   for _ in range(n)]
        arm = Arm(opt.link_lengths, limits)
        try:
            world = World(tuple(obs), arm)
        except ValueError:
            continue
        pair = _start_goal(world, arm, rng, opt, arc)
        if pair is not None:
            return GeneratedWorld(world, arm, pair[0], pair[1], stratum, seed, info)
    raise RuntimeError(f"could not draw a {stratum} world with a free start and goal")


def _start_goal(world: World, arm: Arm, rng: np.random.Generator, opt: WorldOptions,
                arc: tuple[float, float] | None) -> tuple[np.ndarray, np.ndarray] | None:
    lo = np.array([-np.pi if lim is None else lim[0] for lim in arm.limits])
    hi = np.array([np.pi if lim is None else lim[1] for lim in arm.limits])
    margin = 2 * opt.nominal_distance / opt.limit_scale
    lo_in = np.where(np.array(arm.periodic), lo, lo + margin)
    hi_in = np.where(np.array(arm.periodic), hi, hi - margin)
    cand = rng.uniform(lo_in, hi_in, size=(opt.max_tries, 2))
    c = arm_clearance(world, arm, cand)
    good = cand[c >= opt.min_clearance]
    if arc is None:
        if len(good) < 2:
            return None
        for i in range(1, len(good)):
            d = np.where(arm.periodic, wrap_angle(good[i] - good[0]), good[i] - good[0])
            if np.linalg.norm(d) > 1.0:
                return good[0], good[i]
        return None
    inside = np.array([_in_arc(t, arc[0], arc[1]) for t in good[:, 0]], dtype=bool)
    goals, starts = good[inside], good[~inside]
    # the start well outside the arc
    far = [s for s in starts if not _in_arc(s[0], arc[0] - 0.8, arc[1] + 0.8)]
    if len(goals) == 0 or not far:
        return None
    return far[0], goals[0]
