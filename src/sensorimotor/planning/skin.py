"""A proximity-sensing skin: infrared sensor pairs along both links, the elbow and the tip.

The planner reads the skin only through :class:`ProximitySkin` (one method, ``read``), so
a real skin can stand in for :class:`SimulatedSkin`. Each reading names the body point of
every sensor ``(link, offset)`` (see :mod:`sensorimotor.planning.arm`), the distance it
measured (``inf`` where it sensed nothing within range) and the workspace direction in
which it looks (or, for an ideal skin, the exact direction to the nearest obstacle point).

The sensor model follows Cheung and Lumelsky's skin of infrared pairs (range about five
inches, 0.127 m): a beam cone, the intensity of the return scaled by the surface's
reflectivity (an intensity sensor reads ``d / sqrt(rho)``), additive Gaussian noise, a
quantised output and optionally dead sensors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from sensorimotor.errors import InputError
from sensorimotor.planning.arm import Arm
from sensorimotor.planning.world import World

__all__ = ["ProximitySkin", "SensorLayout", "SimulatedSkin", "SkinOptions", "SkinReading",
           "cone_distances", "sensor_layout"]


@dataclass(frozen=True)
class SkinReading:
    """One reading of every sensor at one instant."""

    link: np.ndarray  # (K,) int: 0 upper arm, 1 forearm
    offset: np.ndarray  # (K,) m along the link from its proximal joint
    distance: np.ndarray  # (K,) m, inf where nothing was sensed within range
    toward: np.ndarray  # (K, 2) unit workspace vectors from the sensor towards the obstacle
    range: float  # m, the sensors' useful range

    def __post_init__(self) -> None:
        k = len(self.link)
        if (self.offset.shape != (k,) or self.distance.shape != (k,)
                or self.toward.shape != (k, 2)):
            raise ValueError("SkinReading: link, offset, distance (K,) and toward (K, 2) "
                             "must agree")


@runtime_checkable
class ProximitySkin(Protocol):
    """What the planner needs from a skin: the readings at the current joint angles."""

    def read(self, theta: np.ndarray) -> SkinReading:
        """Read every sensor with the arm at ``theta`` (2,), rad (from the joint encoders)."""
        ...


@dataclass(frozen=True)
class SkinOptions:
    """How the skin is laid out and how its sensors behave."""

    spacing: float = 0.025  # m between sensor pairs along each link
    range: float = 0.127  # m, useful range of one sensor (five inches)
    cone_half_angle: float = np.deg2rad(60.0)  # rad, half the beam cone (at most pi / 2)
    noise_std: float = 0.002  # m, standard deviation of additive Gaussian noise
    quantization: float = 0.001  # m, output resolution (0 = continuous)
    dead_fraction: float = 0.0  # fraction of sensors that never report (0 to < 1)
    ideal: bool = False  # exact omnidirectional distances: no cone, noise or dead sensors
    elbow_angles: tuple[float, ...] = tuple(np.deg2rad([0.0, 45.0, -45.0, 90.0, -90.0, 135.0,
                                                        -135.0]))  # rad, rel. to link 1
    tip_angles: tuple[float, ...] = tuple(np.deg2rad([0.0, 45.0, -45.0, 90.0, -90.0]))
    # rad, sensor axes at the tip relative to link 2

    def __post_init__(self) -> None:
        for name in ("spacing", "range"):
            v = float(getattr(self, name))
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name}: need a finite value > 0 m, got {v!r}")
        if not 0 < float(self.cone_half_angle) <= np.pi / 2:
            raise ValueError(f"cone_half_angle: need a value in (0, pi/2] rad, got "
                             f"{self.cone_half_angle!r}")
        for name in ("noise_std", "quantization"):
            v = float(getattr(self, name))
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{name}: need a finite value >= 0 m, got {v!r}")
        if not 0 <= float(self.dead_fraction) <= 1:
            raise ValueError(f"dead_fraction: need a value in [0, 1], got {self.dead_fraction!r}")
        if float(self.dead_fraction) >= 1:
            raise ValueError("dead_fraction: a skin with all sensors dead senses nothing")
        object.__setattr__(self, "elbow_angles", tuple(float(a) for a in self.elbow_angles))
        object.__setattr__(self, "tip_angles", tuple(float(a) for a in self.tip_angles))

    @classmethod
    def load(cls, path: str | Path) -> SkinOptions:
        """Options from a YAML file whose keys are this class's field names (angles in rad;
        ``cone_half_angle_deg`` is accepted too)."""
        import yaml

        path = Path(path)
        try:
            data = yaml.safe_load(path.read_text()) or {}
        except yaml.YAMLError as exc:
            raise InputError(f"{path}: not valid YAML ({exc})") from None
        if not isinstance(data, dict):
            raise InputError(f"{path}: need a mapping of skin options")
        data = dict(data)
        if "cone_half_angle_deg" in data:
            data["cone_half_angle"] = np.deg2rad(float(data.pop("cone_half_angle_deg")))
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise InputError(f"{path}: unknown skin option(s) {', '.join(unknown)}")
        try:
            return cls(**data)
        except (TypeError, ValueError) as exc:
            raise InputError(f"{path}: {exc}") from None


@dataclass(frozen=True)
class SensorLayout:
    """Where the sensors sit on the arm and where they look."""

    link: np.ndarray  # (K,) int
    offset: np.ndarray  # (K,) m from the link's proximal joint
    axis_angle: np.ndarray  # (K,) rad, beam axis relative to the direction of the sensor's link


def sensor_layout(arm: Arm, options: SkinOptions) -> SensorLayout:
    """Sensor pairs (one looking to each side) every ``spacing`` along both links, a ring of
    sensors at the elbow and a fan at the tip."""
    link, offset, angle = [], [], []
    for j, length in enumerate(arm.link_lengths):
        n = max(int(np.floor(length / options.spacing + 1e-9)), 1)
        pos = np.linspace(length / (n + 1) if j == 0 else length / n, length, n,
                          endpoint=j == 0)
        if j == 1:
            pos = np.arange(1, n) * (length / n)
        for s in pos:
            for side in (np.pi / 2, -np.pi / 2):
                link.append(j)
                offset.append(float(s))
                angle.append(side)
    for a in options.elbow_angles:
        link.append(0)
        offset.append(arm.l1)
        angle.append(a)
    for a in options.tip_angles:
        link.append(1)
        offset.append(arm.l2)
        angle.append(a)
    return SensorLayout(np.array(link), np.array(offset), np.array(angle))


def cone_distances(points: np.ndarray, axis: np.ndarray, half_angle: float, a: np.ndarray,
                   b: np.ndarray) -> np.ndarray:
    """Distances (K, E) from sensors at ``points`` (K, 2) looking along ``axis`` (K,) rad to
    the parts of edges ``a``-``b`` (E, 2) inside their beam cones (inf where none is).

    The cone ``{x : angle(x - p, axis) <= half_angle}`` (``half_angle <= pi / 2``) is the
    intersection of two half-planes, ``cross(lo, x - p) >= 0`` and ``cross(x - p, hi) >= 0``
    with ``lo, hi`` its bounding rays; each clips the edge's parameter interval
    ``x = a + t (b - a), 0 <= t <= 1``, and the closest point of what is left is the
    clamped foot of the perpendicular.
    """
    d = b - a
    return _cone_distances(points[:, :1], points[:, 1:], axis, half_angle, a[:, 0], a[:, 1],
                           d[:, 0], d[:, 1],
                           -1.0 / np.maximum(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1], 1e-24))


def _cone_distances(px, py, axis, half_angle, ax, ay, dx, dy, neg_inv_len2) -> np.ndarray:
    """:func:`cone_distances` with the sensors' coordinates ``px, py`` (K, 1) and the edges'
    start points ``ax, ay``, directions ``dx, dy`` and ``-1 / |b - a|^2`` (E,) given."""
    apx, apy = ax - px, ay - py  # (K, E)
    lo, hi = axis - half_angle, axis + half_angle
    cl, sl = np.cos(lo)[:, None], np.sin(lo)[:, None]
    ch, sh = np.cos(hi)[:, None], np.sin(hi)[:, None]
    # c0 + t c1 >= 0 per half-plane; a tiny c1 turns "parallel" into a far-away bound
    c1l = cl * dy - sl * dx + 1e-18
    c1h = dx * sh - dy * ch + 1e-18
    rl = (sl * apx - cl * apy) / c1l
    rh = (apy * ch - apx * sh) / c1h
    pl, ph = c1l > 0, c1h > 0
    t_lo = np.maximum(np.maximum(np.where(pl, rl, 0.0), np.where(ph, rh, 0.0)), 0.0)
    t_hi = np.minimum(np.minimum(np.where(pl, 1.0, rl), np.where(ph, 1.0, rh)), 1.0)
    t = (apx * dx + apy * dy) * neg_inv_len2
    t = np.minimum(np.maximum(t, t_lo), t_hi)
    d = np.hypot(apx + t * dx, apy + t * dy)
    return np.where(t_lo <= t_hi, d, np.inf)


class SimulatedSkin:
    """The skin of :class:`SkinOptions` on ``arm`` among ``world``'s obstacles.

    Parameters
    ----------
    arm, world : the arm carrying the skin and the obstacles it senses (the simulator's
        truth; the planner never sees ``world``).
    options : layout and sensor behaviour.
    rng : draws the dead sensors (once) and the noise (every reading).
    """

    def __init__(self, arm: Arm, world: World, options: SkinOptions | None = None,
                 rng: np.random.Generator | None = None) -> None:
        self.arm = arm
        self.world = world
        self.options = options or SkinOptions()
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.layout = sensor_layout(arm, self.options)
        k = len(self.layout.link)
        self.alive = np.ones(k, dtype=bool)
        if not self.options.ideal and self.options.dead_fraction > 0:
            n_dead = round(self.options.dead_fraction * k)
            if n_dead >= k:
                raise ValueError("dead_fraction: a skin with all sensors dead senses nothing")
            self.alive[self.rng.choice(k, size=n_dead, replace=False)] = False
        self._link = self.layout.link[self.alive]
        self._offset = self.layout.offset[self.alive]
        self._axis = self.layout.axis_angle[self.alive]
        self._inv_sqrt_refl = 1.0 / np.sqrt(world.edge_reflectivity)
        # radii from the shoulder and from the elbow of each live sensor (body_points)
        self._on2 = (self._link == 1).astype(float)
        self._r1 = np.where(self._link == 1, arm.l1, self._offset)
        self._r2 = np.where(self._link == 1, self._offset, 0.0)
        # per-world edge arrays, contiguous, computed once (the hot loop only selects)
        self._box_cols = tuple(np.ascontiguousarray(world.edge_box[:, i]) for i in range(4))
        dx = np.ascontiguousarray(world.edge_b[:, 0] - world.edge_a[:, 0])
        dy = np.ascontiguousarray(world.edge_b[:, 1] - world.edge_a[:, 1])
        self._edge_dx, self._edge_dy = dx, dy
        self._edge_ax = np.ascontiguousarray(world.edge_a[:, 0])
        self._edge_ay = np.ascontiguousarray(world.edge_a[:, 1])
        self._edge_inv_len2 = 1.0 / np.maximum(dx * dx + dy * dy, 1e-24)
        self._edge_neg_inv_len2 = -1.0 / np.maximum(dx * dx + dy * dy, 1e-24)
        self.n_reads = 0

    @property
    def n_sensors(self) -> int:
        return int(self.alive.sum())

    def read(self, theta: np.ndarray) -> SkinReading:
        """Read all live sensors at ``theta`` (2,)."""
        self.n_reads += 1
        opt = self.options
        t1, t2 = float(theta[0]), float(theta[1])
        w = self.world
        if w.n_edges == 0:
            return self._nothing()
        c1, s1 = math.cos(t1), math.sin(t1)
        c12, s12 = math.cos(t1 + t2), math.sin(t1 + t2)
        px = self.arm.base[0] + self._r1 * c1 + self._r2 * c12
        py = self.arm.base[1] + self._r1 * s1 + self._r2 * s12
        # only edges whose bounding boxes come within range of the arm's can be sensed
        reach = opt.range
        xmin, ymin, xmax, ymax = self._box_cols
        near = ((xmin <= px.max() + reach) & (xmax >= px.min() - reach)
                & (ymin <= py.max() + reach) & (ymax >= py.min() - reach))
        near_idx = np.flatnonzero(near)
        if len(near_idx) == 0:
            return self._nothing()
        # and only sensors within range of those edges' bounding box can sense them
        bx0, bx1 = xmin[near_idx].min() - reach, xmax[near_idx].max() + reach
        by0, by1 = ymin[near_idx].min() - reach, ymax[near_idx].max() + reach
        idx = np.flatnonzero((px >= bx0) & (px <= bx1) & (py >= by0) & (py <= by1))
        k = len(px)
        dist = np.full(k, np.inf)
        if opt.ideal:
            toward = np.zeros((k, 2))
            # point-to-edge offsets with x and y apart (no (K, E, 2) arrays)
            dx, dy = self._edge_dx[near_idx], self._edge_dy[near_idx]
            apx = px[idx, None] - self._edge_ax[near_idx]
            apy = py[idx, None] - self._edge_ay[near_idx]
            t = (apx * dx + apy * dy) * self._edge_inv_len2[near_idx]
            t = np.minimum(np.maximum(t, 0.0), 1.0)
            ex, ey = t * dx - apx, t * dy - apy  # from the sensor to the closest point
            d = np.hypot(ex, ey)
            j = d.argmin(axis=1)
            rows = np.arange(len(idx))
            dmin = d[rows, j]
            inv = np.maximum(dmin, 1e-12)
            toward[idx, 0] = ex[rows, j] / inv
            toward[idx, 1] = ey[rows, j] / inv
            dist[idx] = np.where(dmin <= reach, dmin, np.inf)
            return SkinReading(self._link, self._offset, dist, toward, reach)
        axis = t1 + self._on2 * t2 + self._axis
        d = _cone_distances(px[idx, None], py[idx, None], axis[idx], opt.cone_half_angle,
                            self._edge_ax[near_idx], self._edge_ay[near_idx],
                            self._edge_dx[near_idx], self._edge_dy[near_idx],
                            self._edge_neg_inv_len2[near_idx])
        measured = (d * self._inv_sqrt_refl[near_idx]).min(axis=1)
        if opt.noise_std > 0:
            measured = measured + self.rng.normal(0.0, opt.noise_std, size=len(idx))
        if opt.quantization > 0:
            measured = np.round(measured / opt.quantization) * opt.quantization
        dist[idx] = np.where(measured <= reach, np.maximum(measured, 0.0), np.inf)
        toward = np.empty((k, 2))
        np.cos(axis, out=toward[:, 0])
        np.sin(axis, out=toward[:, 1])
        return SkinReading(self._link, self._offset, dist, toward, reach)

    def _nothing(self) -> SkinReading:
        """A reading in which no sensor senses anything (fresh arrays)."""
        k = len(self._link)
        return SkinReading(self._link, self._offset, np.full(k, np.inf), np.zeros((k, 2)),
                           self.options.range)


def skin_summary(skin: Any) -> dict[str, Any]:
    """A JSON-ready description of a simulated skin."""
    return {"sensors": len(skin.layout.link), "alive": int(skin.alive.sum()),
            "ideal": bool(skin.options.ideal), "range": skin.options.range}
