"""Bug2 in configuration space, as a ``step()`` automaton, with Lumelsky's torus rules.

The arm, a point in (t1, t2), moves along an M-line from S towards T until the skin senses
an obstacle closer than the nominal distance (a hit point), then follows the boundary of
the obstacle's image in the prescribed local direction, keeping the nominal distance, until
it meets the M-line closer to T than the hit point with T's direction free (a leave point)
(Lumelsky and Stepanov, "Path-planning strategies for a point mobile automaton moving
amidst unknown obstacles of arbitrary shape", Algorithmica 2, 1987; Cheung and Lumelsky
1988). Joint limits are walls, sensed through the encoders.

On the torus (Lumelsky, IEEE J. Robot. Autom. 3(3), 1987) an obstacle image can wrap
around without enclosing T, so there are four M-lines: the straight segments from S to the
four nearest images of T in the plane that covers the torus (the direct one and its
complements around t1, t2 or both). The M-line counts as met wherever the path crosses
any of its lifts (it is one curve on the torus). Boundary following counts the change of
t1 and t2 on the way: a loop back to the hit point with winding (0, 0) encloses S or T
(the verdict is "unreachable"); a loop with non-zero winding is a band around the torus:
the arm follows it once more the other way round, and if that finds no leave point
either, the band cuts this M-line (and every M-line whose target differs from its by
whole turns along the band) and the arm switches to the next one. When every M-line is
cut, T is unreachable.

Safety: no step moves any body point farther than the sensed clearance minus
``safety_distance`` (the arm's Lipschitz bound,
:func:`~sensorimotor.planning.arm.motion_bound`); where that allows no step, the arm only
creeps along directions that back away from or slide along every contact closer than the
nominal distance.

The planner reads the obstacles only through the skin (:class:`ProximitySkin`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sensorimotor.planning.arm import TWO_PI, Arm, cspace_gradients, motion_bound, wrap_angle
from sensorimotor.planning.contacts import follow_direction
from sensorimotor.planning.skin import ProximitySkin

__all__ = ["Bug2Planner", "Event", "PlanResult", "PlannerOptions", "fuse_readings", "mline_targets",
           "plan"]


@dataclass(frozen=True)
class PlannerOptions:
    """Settings of the sensor-based planner."""

    nominal_distance: float = 0.04  # m, distance kept from obstacles while following them
    band: float = 0.03  # m, contacts up to nominal + band take part in choosing a tangent
    safety_distance: float = 0.02  # m, no body point may be driven closer than this
    step: float = 0.02  # rad, length of one step in (t1, t2)
    gain: float = 0.8  # rad of tangent turn per unit relative distance error
    side: int = 1  # local direction: +1 obstacle on the left in (t1, t2), -1 on the right
    free_tolerance: float = 0.02  # cosine: a tangent approaching another contact faster is not free
    limit_scale: float = 0.864  # m/rad, converts the angle to a joint limit into a distance
    max_steps: int = 40000  # the step cap; a run that reaches it ends without a verdict
    graze_tolerance: float = 0.4  # cosine: free motion grazing a near contact slower goes on
    min_scale: float = 0.25  # fraction of a step taken when only first-order safety holds
    leave_margin: float = 0.004  # rad, a leave point must be this much closer to T than the hit

    def __post_init__(self) -> None:
        for name in ("nominal_distance", "safety_distance", "step", "limit_scale"):
            v = float(getattr(self, name))
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name}: need a finite value > 0, got {v!r}")
        if not self.safety_distance < self.nominal_distance:
            raise ValueError("safety_distance: must be smaller than nominal_distance")
        if self.side not in (1, -1):
            raise ValueError(f"side: need +1 or -1, got {self.side!r}")
        if self.max_steps < 1:
            raise ValueError(f"max_steps: need at least 1, got {self.max_steps!r}")


@dataclass(frozen=True)
class Event:
    """Something that happened on the way: ``hit``, ``leave``, ``reverse``, ``switch``."""

    kind: str
    index: int  # index into the path
    theta: np.ndarray  # (2,) configuration (in the covering plane), rad
    mline: int  # the M-line in use


@dataclass(frozen=True)
class PlanResult:
    """The outcome of one run. Falsy unless the target was reached."""

    status: str  # "reached", "unreachable" or "step_cap" (no verdict)
    reason: str  # why the run ended
    path: np.ndarray  # (N, 2) configurations in the covering plane (continuous), rad
    events: tuple[Event, ...]
    mlines: np.ndarray  # (M, 2) M-line targets in the covering plane, rad
    steps: int
    min_sensed: float  # smallest distance the skin reported, m

    def __bool__(self) -> bool:
        return self.status == "reached"

    @property
    def wrapped_path(self) -> np.ndarray:
        """The path (N, 2) with periodic angles wrapped into [-pi, pi)."""
        return wrap_angle(self.path)

    @property
    def length(self) -> float:
        """Path length in (t1, t2), rad."""
        return float(np.linalg.norm(np.diff(self.path, axis=0), axis=1).sum())

    def to_dict(self) -> dict:
        return {"status": self.status, "reason": self.reason, "steps": self.steps,
                "length_rad": self.length, "min_sensed_m": self.min_sensed,
                "hits": sum(e.kind == "hit" for e in self.events),
                "mline_switches": sum(e.kind == "switch" for e in self.events),
                "events": [{"kind": e.kind, "index": e.index, "theta": e.theta.tolist(),
                            "mline": e.mline} for e in self.events],
                "final": self.path[-1].tolist()}


def mline_targets(arm: Arm, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Images of ``goal`` (M, 2) in the covering plane that the M-lines from ``start`` aim
    at, shortest first: the direct one and, for each joint without limits, its complement
    around that joint (four on the torus, two on the cylinder, one on the square)."""
    d = np.asarray(goal, dtype=float) - np.asarray(start, dtype=float)
    options = []
    for j in range(2):
        if arm.periodic[j]:
            dj = float(wrap_angle(d[j]))
            options.append([dj, dj - TWO_PI if dj >= 0 else dj + TWO_PI])
        else:
            options.append([float(d[j])])
    deltas = np.array([(a, b) for a in options[0] for b in options[1]])
    order = np.argsort(np.linalg.norm(deltas, axis=1), kind="stable")
    return np.asarray(start, dtype=float) + deltas[order]


def fuse_readings(link: np.ndarray, offset: np.ndarray, toward: np.ndarray, distance: np.ndarray,
                  tolerance: float = 0.015,
                  group: np.ndarray | None = None,
                  n_groups: int | None = None) -> tuple[np.ndarray, ...]:
    """Merge the readings of sensors at one body point that see one surface.

    Sensors whose cones overlap (the elbow ring, the tip fan) all see a wall whose normal
    lies in their cones at about the same distance, each along its own axis. At every body
    point the closest reading leads; readings within ``tolerance`` m of it from sensors
    looking the same way (axes less than about 70 degrees apart) are merged into it and
    its direction becomes their mean axis, an estimate of the surface normal. Readings from
    sensors looking elsewhere (the other side of the link) stay contacts of their own.

    ``group`` (K,) may give each reading's body-point id (computed from ``link, offset``
    otherwise), and ``n_groups`` a number larger than every id.
    Returns ``link, offset, toward, distance`` of the contacts, (C,) and (C, 2).
    """
    if group is None:
        group = np.unique(link * 1e3 + np.round(offset, 9), return_inverse=True)[1]
    if n_groups is None:
        n_groups = int(group.max()) + 1
    order = np.lexsort((distance, group))
    gs = group[order]
    first = np.empty(len(order), dtype=bool)
    first[0] = True
    np.not_equal(gs[1:], gs[:-1], out=first[1:])
    lead_of_group = np.zeros(n_groups, dtype=int)
    lead_of_group[gs[first]] = order[first]
    lead = lead_of_group[group]
    cos = toward[:, 0] * toward[lead, 0] + toward[:, 1] * toward[lead, 1]
    merged = (cos > 0.3) & (distance <= distance[lead] + tolerance)
    if np.count_nonzero(merged) == np.count_nonzero(first):  # nothing to merge
        return link, offset, toward, distance
    summed = np.zeros((n_groups, 2))
    np.add.at(summed, group[merged], toward[merged])
    keep = ~merged | (np.arange(len(lead)) == lead)
    out_toward = toward.copy()
    leaders = order[first]
    v = summed[gs[first]]
    out_toward[leaders] = v / np.sqrt((v * v).sum(axis=1))[:, None]
    return link[keep], offset[keep], out_toward[keep], distance[keep]


@dataclass
class _Follow:
    hit: np.ndarray  # hit point, covering plane
    hit_dist: float  # its distance to the M-line's target
    side: int
    reversed: bool = False
    left: bool = False  # has the arm left the neighbourhood of the hit point yet
    normal: np.ndarray | None = None  # c-space normal of the contact followed last
    travelled: float = 0.0


@dataclass
class Bug2Planner:
    """Sensor-based Bug2 for the two-link arm. Call :meth:`step` until it returns a verdict,
    or :meth:`run`.

    Parameters
    ----------
    arm : the arm (its kinematics and joint limits; the planner knows its own body)
    skin : anything with ``read(theta) -> SkinReading``
    start, goal : (2,) joint angles, rad
    """

    arm: Arm
    skin: ProximitySkin
    start: np.ndarray
    goal: np.ndarray
    options: PlannerOptions = field(default_factory=PlannerOptions)

    def __post_init__(self) -> None:
        self.start = self.arm.check_configuration(self.start, "start")
        self.goal = self.arm.check_configuration(self.goal, "goal")
        self.targets = mline_targets(self.arm, self.start, self.goal)
        self.theta = self.start.copy()
        self.path = [self.theta.copy()]
        self.events: list[Event] = []
        self.mline = 0
        self.anchor = self.start.copy()
        self.blocked: set[int] = set()
        self.follow: _Follow | None = None
        self.status = "running"
        self.reason = ""
        self.steps = 0
        self.min_sensed = np.inf
        self.shift = np.zeros(2)  # multiple of 2 pi added to the M-line targets
        self._periodic = np.array(self.arm.periodic)
        self._all_periodic = bool(self._periodic.all())
        self._limited = tuple(j for j in range(2) if self.arm.limits[j] is not None)
        self._groups: tuple[np.ndarray, np.ndarray, int] | None = None
        self._lifts: tuple | None = None  # the M-line lifts and their sides, last step
        # whole turns (rad) to try around the nearest lift of the M-line
        steps = [(-TWO_PI, 0.0, TWO_PI) if p else (0.0,) for p in self.arm.periodic]
        turns = sorted(((x, y) for x in steps[0] for y in steps[1]),
                       key=lambda v: abs(v[0]) + abs(v[1]))
        self._turns = np.array(turns)

    # --- helpers ------------------------------------------------------------------------
    def _torus_diff(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        d = a - b
        w = (d + np.pi) % TWO_PI - np.pi  # wrap_angle
        return w if self._all_periodic else np.where(self._periodic, w, d)

    def _contacts(self) -> tuple[np.ndarray, np.ndarray, float]:
        """Normals (A, 2) and distances (A,) of sensed contacts plus joint-limit walls, and
        the clearance the skin reports (m)."""
        reading = self.skin.read(self.theta)
        seen = np.isfinite(reading.distance)
        clearance = reading.range
        opt = self.options
        if seen.any():
            d = reading.distance[seen]
            clearance = float(min(d.min(), reading.range))
            self.min_sensed = min(self.min_sensed, clearance)
            if self._groups is None or self._groups[0] is not reading.link:
                ids = np.unique(reading.link * 1e3 + np.round(reading.offset, 9),
                                return_inverse=True)[1]
                self._groups = (reading.link, ids, int(ids.max()) + 1)
            link, offset, toward, d = fuse_readings(reading.link[seen], reading.offset[seen],
                                                    reading.toward[seen], d,
                                                    group=self._groups[1][seen],
                                                    n_groups=self._groups[2])
            g = cspace_gradients(self.arm, self.theta, link, offset, -toward)
            near = d <= opt.nominal_distance + opt.band
            g, d = g[near], d[near]
            ok = (g * g).sum(axis=1) > 1e-18
            if not ok.all():
                g, d = g[ok], d[ok]
        else:
            g, d = np.zeros((0, 2)), np.zeros(0)
        walls_g, walls_d = [], []
        for j in self._limited:
            lim = self.arm.limits[j]
            e = np.zeros(2)
            e[j] = opt.limit_scale
            for dist, sign in ((self.theta[j] - lim[0], 1.0), (lim[1] - self.theta[j], -1.0)):
                dist_m = dist * opt.limit_scale
                if dist_m <= opt.nominal_distance + opt.band:
                    walls_g.append(sign * e)
                    walls_d.append(dist_m)
        if walls_g:
            g = np.concatenate([g, np.array(walls_g)])
            d = np.concatenate([d, np.array(walls_d)])
        return g, d, clearance

    def _safe_scale(self, dtheta: np.ndarray, clearance: float) -> float:
        """Largest fraction of ``dtheta`` that keeps every body point ``safety_distance``
        away from what the skin reported (the arm's Lipschitz bound)."""
        reach = motion_bound(self.arm, dtheta)
        room = clearance - self.options.safety_distance
        if reach <= room:
            return 1.0
        return max(room, 0.0) / reach

    def _creep_scale(self, dtheta: np.ndarray, clearance: float) -> float:
        """A step too close to certify: at most ``min_scale`` of it, and no body point moving
        more than half the sensed clearance (first-order safe directions only)."""
        reach = motion_bound(self.arm, dtheta)
        return min(self.options.min_scale, 0.5 * max(clearance, 0.0) / max(reach, 1e-12))

    def _move(self, dtheta: np.ndarray) -> None:
        new = self.theta + dtheta
        for j in self._limited:
            lim = self.arm.limits[j]
            new[j] = min(max(new[j], lim[0]), lim[1])
        self.theta = new
        self.path.append(new.copy())

    def _event(self, kind: str) -> None:
        self.events.append(Event(kind, len(self.path) - 1, self.theta.copy(), self.mline))

    def _finish(self, status: str, reason: str) -> str:
        self.status = status
        self.reason = reason
        return status

    # --- the automaton ------------------------------------------------------------------
    def step(self) -> str:
        """One step: read the skin, choose a motion, move. Returns the status
        (``'running'`` until a verdict)."""
        if self.status != "running":
            return self.status
        if self.steps >= self.options.max_steps:
            return self._finish("step_cap", f"no verdict after {self.steps} steps")
        self.steps += 1
        opt = self.options
        g, d, clearance = self._contacts()
        target = self.targets[self.mline] + self.shift
        to_goal = self._torus_diff(self.goal, self.theta)
        gap = math.sqrt(to_goal.dot(to_goal))
        if gap <= opt.step and (gap < 1e-6 or self._safe_scale(to_goal, clearance) >= 1.0):
            self._move(to_goal)
            return self._finish("reached", "reached the goal")
        to_target = target - self.theta
        dist_target = math.sqrt(to_target.dot(to_target))
        direction = to_target / max(dist_target, 1e-12)
        gn = g / np.sqrt((g * g).sum(axis=1))[:, None] if len(g) else g
        if self.follow is None:
            rate = gn @ direction if len(g) else np.zeros(0)
            # a contact within the nominal distance blocks the M-line unless merely grazed;
            # closer than halfway to the safety distance, any approach blocks
            inner = 0.5 * (opt.nominal_distance + opt.safety_distance)
            blocking = (((d <= opt.nominal_distance) & (rate < -opt.graze_tolerance))
                        | ((d <= inner) & (rate < 0)))
            if not np.any(blocking):
                dtheta = direction * min(opt.step, dist_target)
                scale = self._safe_scale(dtheta, clearance)
                if scale < opt.min_scale and not np.any((d < opt.nominal_distance) & (rate < 0)):
                    scale = self._creep_scale(dtheta, clearance)  # nothing close lies ahead
                self._move(dtheta * scale)
                return self.status
            self.follow = _Follow(self.theta.copy(), dist_target, opt.side)
            self._event("hit")
        return self._follow_step(g, gn, d, clearance, target, direction)

    def _follow_step(self, g, gn, d, clearance, target, direction) -> str:
        opt = self.options
        f = self.follow
        assert f is not None
        if len(g) == 0:  # lost the obstacle (a convex corner): turn towards it
            last = self.path[-1] - self.path[-2] if len(self.path) > 1 else direction
            heading = last / max(math.sqrt(last.dot(last)), 1e-12)
            c, s = math.cos(f.side * 0.5), math.sin(f.side * 0.5)
            v = np.array([c * heading[0] - s * heading[1], s * heading[0] + c * heading[1]])
        else:
            choice = follow_direction(g, d, f.side, opt.nominal_distance, opt.gain,
                                      opt.free_tolerance, previous=f.normal, unit_normals=gn)
            v = choice.direction
            f.normal = choice.normal
        dtheta = v * opt.step
        old = self.theta.copy()
        scale = self._safe_scale(dtheta, clearance)
        if scale < opt.min_scale and len(g) and np.all(
                (gn @ v)[d < opt.nominal_distance] >= -1e-9):
            # too close to certify any step, but v backs away from (or slides along) every
            # close contact: creep, rather than stop for good
            scale = self._creep_scale(dtheta, clearance)
        self._move(dtheta * scale)
        moved = self.theta - old
        f.travelled += math.sqrt(moved.dot(moved))
        # leave point: the M-line crossed closer to the target than the hit point. Where
        # T's way is in fact blocked the next step hits again right there, a hit point
        # closer to T (as Bug2 would after leaving towards T).
        # On the torus the M-line is met wherever the path crosses any of its lifts: test
        # the copies of the segment shifted by whole turns around the one nearest the arm.
        a0 = self.anchor + self.shift
        a00, a01 = float(a0[0]), float(a0[1])
        m0, m1 = float(target[0]) - a00, float(target[1]) - a01
        th0, th1 = float(self.theta[0]), float(self.theta[1])
        b0 = (TWO_PI * round((th0 - 0.5 * (a00 + float(target[0]))) / TWO_PI)
              if self._periodic[0] else 0.0)
        b1 = (TWO_PI * round((th1 - 0.5 * (a01 + float(target[1]))) / TWO_PI)
              if self._periodic[1] else 0.0)
        key = (a00, a01, m0, m1, b0, b1)
        old0, old1 = float(old[0]), float(old[1])
        cache = self._lifts
        if cache is not None and cache[0] == key:
            a, ax, ay = cache[1], cache[2], cache[3]
            # the previous step's side of every lift is this step's starting side
            s_old = cache[5] if cache[4] == (old0, old1) else m0 * (old1 - ay) - m1 * (old0 - ax)
        else:
            a = a0 + np.array([b0, b1]) + self._turns  # (L, 2) the lifts' anchors, nearest first
            ax, ay = a[:, 0].copy(), a[:, 1].copy()
            s_old = m0 * (old1 - ay) - m1 * (old0 - ax)
        s_new = m0 * (th1 - ay) - m1 * (th0 - ax)
        self._lifts = (key, a, ax, ay, (th0, th1), s_new)
        crossed = (s_old * s_new <= 0) & (s_old != s_new)
        if crossed.any():
            m = np.array([m0, m1])
            base = np.array([b0, b1])
            with np.errstate(divide="ignore", invalid="ignore"):
                frac = s_old / (s_old - s_new)
            q = old + (self.theta - old) * frac[:, None]
            u = ((q - a) @ m) / float(m @ m)
            t_k = target + base + self._turns
            dist = np.sqrt(((t_k - q) ** 2).sum(axis=1))
            ok = crossed & (u >= 0) & (u <= 1) & (dist < f.hit_dist - opt.leave_margin)
            if ok.any():
                self.shift = self.shift + base + self._turns[int(np.argmax(ok))]
                self.follow = None
                self._event("leave")
                return self.status
        # back at the hit point: near it, or crossing the M-line (through the hit point's
        # nearest lift) next to it
        to_hit = self._torus_diff(self.theta, f.hit)
        gap = math.sqrt(to_hit.dot(to_hit))
        radius = 2.0 * opt.step
        if not f.left and gap > 3 * radius:
            f.left = True
        back = f.left and gap < radius
        if ((self._periodic[0] and abs(th0 - float(f.hit[0])) > 2.5 * TWO_PI)
                or (self._periodic[1] and abs(th1 - float(f.hit[1])) > 2.5 * TWO_PI)):
            back = True  # a loop winds at most a turn plus its detours: missed the hit point
        if f.left and not back and gap < 4 * radius:
            lift = f.hit + np.where(self._periodic,
                                    TWO_PI * np.round((self.theta - f.hit) / TWO_PI), 0.0)
            s_old = m0 * (old[1] - lift[1]) - m1 * (old[0] - lift[0])
            s_new = m0 * (self.theta[1] - lift[1]) - m1 * (self.theta[0] - lift[0])
            if s_old * s_new <= 0 and s_old != s_new:
                q = old + (self.theta - old) * (s_old / (s_old - s_new))
                back = float(np.linalg.norm(q - lift)) < 4 * radius  # rare: keep it plain
        if back:
            winding = np.where(self._periodic, np.round((self.theta - f.hit) / TWO_PI), 0.0)
            if not np.any(winding):
                return self._finish(
                    "unreachable",
                    f"the obstacle met at hit point ({f.hit[0]:.3f}, {f.hit[1]:.3f}) rad closes "
                    "around it with winding (0, 0) and no leave point: the goal (or the start) "
                    "is enclosed")
            # the same torus point, one lift further on: aim at the same lifts from here
            self.shift = self.shift + TWO_PI * winding
            f.hit = f.hit + TWO_PI * winding
            if not f.reversed:
                f.reversed = True
                f.side = -f.side
                f.left = False
                self._event("reverse")
                return self.status
            self.blocked.add(self.mline)
            # the band is invariant under a shift by 2 pi * winding: an M-line whose target
            # differs from this one's by such shifts lies beyond the same band
            for j in range(len(self.targets)):
                k = (self.targets[j] - self.targets[self.mline]) / TWO_PI
                if abs(k[0] * winding[1] - k[1] * winding[0]) < 1e-6:
                    self.blocked.add(j)
            free_lines = [i for i in range(len(self.targets)) if i not in self.blocked]
            if not free_lines:
                w = winding.astype(int).tolist()
                return self._finish(
                    "unreachable",
                    f"all {len(self.targets)} M-lines are cut by obstacle images that wrap "
                    f"around the configuration space (last winding {w})")
            self.mline = free_lines[0]
            self.anchor = self.theta - self.shift
            self.follow = None
            self._event("switch")
        return self.status

    def run(self) -> PlanResult:
        """Step until a verdict (or the step cap) and return the result."""
        while self.step() == "running":
            pass
        return self.result()

    def result(self) -> PlanResult:
        return PlanResult(self.status, self.reason, np.array(self.path), tuple(self.events),
                          self.targets.copy(), self.steps, float(self.min_sensed))


def plan(arm: Arm, skin: ProximitySkin, start: np.ndarray, goal: np.ndarray,
         options: PlannerOptions | None = None) -> PlanResult:
    """Run :class:`Bug2Planner` from ``start`` to ``goal`` (2,) rad and return its result."""
    return Bug2Planner(arm, skin, np.asarray(start, dtype=float), np.asarray(goal, dtype=float),
                       options or PlannerOptions()).run()
