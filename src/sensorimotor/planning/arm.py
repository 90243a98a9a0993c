"""A planar two-link revolute arm: forward kinematics of any body point and its Jacobian.

Body points are named by ``(link, offset)``: ``link`` 0 is the upper arm (offset measured
from the shoulder, ``0 <= offset <= l1``), ``link`` 1 the forearm (offset measured from
the elbow, ``0 <= offset <= l2``). The elbow is ``(1, 0)``, the tip ``(1, l2)``.

Configuration space (Cheung and Lumelsky, "Local path planning with proximity sensing for
robot arm manipulators", 1988; Lumelsky, "Effect of kinematics on motion planning for
planar robot arms moving amidst unknown obstacles", IEEE J. Robot. Autom. 3(3), 1987) is
the torus ``T^2`` without joint limits, a cylinder with one limited joint and a square with
two.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Arm", "body_jacobians", "body_points", "cspace_gradients", "link_segments",
           "motion_bound", "wrap_angle"]

TWO_PI = 2.0 * np.pi


def wrap_angle(a: np.ndarray | float) -> np.ndarray:
    """Wrap angles into ``[-pi, pi)``."""
    return (np.asarray(a, dtype=float) + np.pi) % TWO_PI - np.pi


@dataclass(frozen=True)
class Arm:
    """A planar revolute-revolute arm with its shoulder at ``base``.

    Examples
    --------
    >>> arm = Arm((0.432, 0.432), limits=((-2.356, 2.356), None))
    >>> arm.topology
    'cylinder'
    """

    link_lengths: tuple[float, float] = (0.432, 0.432)  # l1, l2 in m (PUMA 560 links 2, 3)
    # per joint (lower, upper) in rad with lower < upper, or None for a full revolute joint
    limits: tuple[tuple[float, float] | None, tuple[float, float] | None] = (None, None)
    base: tuple[float, float] = (0.0, 0.0)  # shoulder position in the world, m

    def __post_init__(self) -> None:
        lengths = tuple(float(v) for v in self.link_lengths)
        if len(lengths) != 2 or not all(np.isfinite(lengths)) or min(lengths) <= 0:
            raise ValueError(f"link_lengths: need two finite lengths > 0 m, got "
                             f"{self.link_lengths!r}")
        object.__setattr__(self, "link_lengths", lengths)
        if len(self.limits) != 2:
            raise ValueError(f"limits: need one entry per joint, got {self.limits!r}")
        lim = []
        for j, entry in enumerate(self.limits):
            if entry is None:
                lim.append(None)
                continue
            lo, hi = (float(v) for v in entry)
            if not (np.isfinite(lo) and np.isfinite(hi)) or not lo < hi:
                raise ValueError(f"limits[{j}]: need finite lower < upper, got {entry!r}")
            if hi - lo >= TWO_PI:
                raise ValueError(f"limits[{j}]: a range of 2 pi or more is no limit; use None")
            lim.append((lo, hi))
        object.__setattr__(self, "limits", tuple(lim))
        base = tuple(float(v) for v in self.base)
        if len(base) != 2 or not all(np.isfinite(base)):
            raise ValueError(f"base: need a finite 2-vector, got {self.base!r}")
        object.__setattr__(self, "base", base)

    @property
    def l1(self) -> float:
        return self.link_lengths[0]

    @property
    def l2(self) -> float:
        return self.link_lengths[1]

    @property
    def periodic(self) -> tuple[bool, bool]:
        """Whether each joint wraps around (no limits)."""
        return (self.limits[0] is None, self.limits[1] is None)

    @property
    def topology(self) -> str:
        """``'torus'``, ``'cylinder'`` or ``'square'``."""
        return {2: "torus", 1: "cylinder", 0: "square"}[sum(self.periodic)]

    def check_configuration(self, theta: np.ndarray, name: str = "theta") -> np.ndarray:
        """Validate one configuration (2,): finite and inside the joint limits."""
        theta = np.asarray(theta, dtype=float)
        if theta.shape != (2,) or not np.all(np.isfinite(theta)):
            raise ValueError(f"{name}: need two finite joint angles in rad, got {theta!r}")
        for j, lim in enumerate(self.limits):
            if lim is not None and not lim[0] <= theta[j] <= lim[1]:
                raise ValueError(f"{name}: joint {j + 1} angle {theta[j]:.4f} rad is outside "
                                 f"its limits [{lim[0]:.4f}, {lim[1]:.4f}]")
        return theta


def link_segments(arm: Arm, thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Shoulder, elbow and tip positions for configurations ``thetas`` of shape (N, 2).

    Returns three arrays of shape (N, 2): link 1 is shoulder-elbow, link 2 elbow-tip.
    """
    thetas = np.atleast_2d(np.asarray(thetas, dtype=float))
    t1 = thetas[:, 0]
    t12 = t1 + thetas[:, 1]
    base = np.broadcast_to(np.asarray(arm.base), thetas.shape)
    elbow = base + arm.l1 * np.stack([np.cos(t1), np.sin(t1)], axis=1)
    tip = elbow + arm.l2 * np.stack([np.cos(t12), np.sin(t12)], axis=1)
    return base, elbow, tip


def body_points(arm: Arm, theta: np.ndarray, link: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """World positions (K, 2) of body points ``(link (K,), offset (K,))`` at ``theta`` (2,)."""
    c1, s1 = np.cos(theta[0]), np.sin(theta[0])
    c12, s12 = np.cos(theta[0] + theta[1]), np.sin(theta[0] + theta[1])
    on2 = link == 1
    r1 = np.where(on2, arm.l1, offset)
    r2 = np.where(on2, offset, 0.0)
    return np.stack([arm.base[0] + r1 * c1 + r2 * c12, arm.base[1] + r1 * s1 + r2 * s12], axis=1)


def body_jacobians(arm: Arm, theta: np.ndarray, link: np.ndarray,
                   offset: np.ndarray) -> np.ndarray:
    """Jacobians d p / d theta (K, 2, 2) of body points at ``theta`` (2,).

    Link 1 point at ``s``: ``[[-s sin t1, 0], [s cos t1, 0]]``; link 2 point at ``l`` from
    the elbow: ``[[-l1 sin t1 - l sin t12, -l sin t12], [l1 cos t1 + l cos t12, l cos t12]]``.
    """
    c1, s1 = np.cos(theta[0]), np.sin(theta[0])
    c12, s12 = np.cos(theta[0] + theta[1]), np.sin(theta[0] + theta[1])
    on2 = link == 1
    r1 = np.where(on2, arm.l1, offset)
    r2 = np.where(on2, offset, 0.0)
    jac = np.empty((len(link), 2, 2))
    jac[:, 0, 0] = -r1 * s1 - r2 * s12
    jac[:, 1, 0] = r1 * c1 + r2 * c12
    jac[:, 0, 1] = -r2 * s12
    jac[:, 1, 1] = r2 * c12
    return jac


def cspace_gradients(arm: Arm, theta: np.ndarray, link: np.ndarray, offset: np.ndarray,
                     normal: np.ndarray) -> np.ndarray:
    """Configuration-space normals ``J^T n`` (K, 2) for workspace normals ``normal`` (K, 2).

    ``normal`` points from the obstacle towards the body point, so ``J^T n`` is the gradient
    of the point's distance to the obstacle with respect to the joint angles.
    """
    t1, t2 = float(theta[0]), float(theta[1])
    c1, s1 = math.cos(t1), math.sin(t1)  # scalar math: this runs once per planning step
    c12, s12 = math.cos(t1 + t2), math.sin(t1 + t2)
    on2 = link == 1
    r1 = np.where(on2, arm.l1, offset)
    r2 = np.where(on2, offset, 0.0)
    # n . d p/d t1 and n . d p/d t2, with d p/d t = r * (-sin, cos)
    nx, ny = normal[:, 0], normal[:, 1]
    a1 = ny * c1 - nx * s1
    a12 = ny * c12 - nx * s12
    out = np.empty((len(r1), 2))
    np.multiply(r2, a12, out=out[:, 1])
    np.add(r1 * a1, out[:, 1], out=out[:, 0])
    return out


def motion_bound(arm: Arm, dtheta: np.ndarray) -> np.ndarray:
    """Upper bound (...,) on how far any body point moves for joint increments (..., 2).

    A point at radius ``r <= l1 + l2`` from the shoulder moves at most ``r |d t1|`` from the
    shoulder rotation, and at most ``l2 |d t2|`` from the elbow rotation; this is the arm's
    Lipschitz constant used for step sizes and for certifying the oracle grid.
    """
    d = np.asarray(dtheta, dtype=float)
    if d.shape == (2,):  # one step: scalar math (the planner calls this every step)
        return (arm.l1 + arm.l2) * abs(float(d[0])) + arm.l2 * abs(float(d[1]))
    d = np.abs(d)
    return (arm.l1 + arm.l2) * d[..., 0] + arm.l2 * d[..., 1]
