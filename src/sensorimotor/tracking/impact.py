"""Where and when the dart hits the board: the filter run forward to the board plane.

Linderoth et al. (Sec. 4.3) run the Kalman filter forward without measurements until the
dart reaches the board; the point and its covariance form the hit estimate. Without drag
the ballistic path is a parabola, so the crossing time solves a quadratic in closed form,
and the hit covariance follows from the Jacobian of the hit point with respect to the
current state (first order). With drag the state is propagated in short steps first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sensorimotor.tracking.kalman import predict

__all__ = ["Board", "Impact", "NoImpact", "predict_impact"]


def _unit(a, name: str) -> NDArray[np.float64]:
    v = np.asarray(a, dtype=np.float64).ravel()
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name}: expected 3 finite values, got {a!r}")
    n = float(np.linalg.norm(v))
    if n == 0:
        raise ValueError(f"{name}: must not be zero")
    return v / n


@dataclass(frozen=True)
class Board:
    """The dart board as a plane in the world frame.

    Attributes
    ----------
    point : ndarray of shape (3,)
        The board centre [m].
    normal : ndarray of shape (3,)
        Unit normal pointing towards the thrower.
    up : ndarray of shape (3,)
        The board's "up" direction (made perpendicular to ``normal``); board coordinates
        are x = ``up x normal`` (right, seen from the thrower) and y = up.
    radius_m : float
        The board radius; hits farther from the centre miss the board.
    """

    point: NDArray[np.float64]
    normal: NDArray[np.float64]
    up: NDArray[np.float64]
    radius_m: float = 0.225

    def __post_init__(self) -> None:
        p = np.asarray(self.point, dtype=np.float64).ravel()
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"point: expected 3 finite values, got {self.point!r}")
        n = _unit(self.normal, "normal")
        u = _unit(self.up, "up")
        u = u - (u @ n) * n
        if np.linalg.norm(u) < 1e-6:
            raise ValueError("up: must not be parallel to the normal")
        u /= np.linalg.norm(u)
        if not (np.isfinite(self.radius_m) and self.radius_m > 0):
            raise ValueError(f"radius_m: expected > 0, got {self.radius_m}")
        axes = np.stack([np.cross(u, n), u])
        for a in (p, n, u, axes):
            a.setflags(write=False)
        object.__setattr__(self, "point", p)
        object.__setattr__(self, "normal", n)
        object.__setattr__(self, "up", u)
        object.__setattr__(self, "_axes", axes)
        object.__setattr__(self, "_n", tuple(n.tolist()))
        object.__setattr__(self, "_o", tuple(p.tolist()))
        object.__setattr__(self, "_e", (tuple(axes[0].tolist()), tuple(axes[1].tolist())))

    @property
    def axes(self) -> NDArray[np.float64]:
        """(2, 3): the board's x (right) and y (up) axes in the world frame."""
        return self._axes  # type: ignore[attr-defined]

    def to_board(self, points_world: NDArray[np.float64]) -> NDArray[np.float64]:
        """Board coordinates (N, 2) of world points (N, 3) (projected onto the plane)."""
        return (np.asarray(points_world, dtype=np.float64).reshape(-1, 3) - self.point) \
            @ self.axes.T

    def to_world(self, xy_board: NDArray[np.float64]) -> NDArray[np.float64]:
        """World points (N, 3) of board coordinates (N, 2)."""
        return self.point + np.asarray(xy_board, dtype=np.float64).reshape(-1, 2) @ self.axes

    def signed_distance(self, points_world: NDArray[np.float64]) -> NDArray[np.float64]:
        """Distance (N,) in front of the board (positive on the thrower's side)."""
        return (np.asarray(points_world, dtype=np.float64).reshape(-1, 3) - self.point) \
            @ self.normal

    def to_dict(self) -> dict:
        return {"point": self.point.tolist(), "normal": self.normal.tolist(),
                "up": self.up.tolist(), "radius_m": float(self.radius_m)}


@dataclass(frozen=True)
class Impact:
    """A predicted hit."""

    hit_board: NDArray[np.float64]  # (2,) hit point in board coordinates [m]
    cov_board: NDArray[np.float64]  # (2, 2) its covariance [m^2]
    hit_world: NDArray[np.float64]  # (3,) hit point in the world frame [m]
    time_to_impact: float  # seconds from the state's time to the hit
    time_sigma: float  # standard deviation of the time to impact [s]
    on_board: bool  # whether the hit lies within the board radius

    def __bool__(self) -> bool:
        return True

    def to_dict(self) -> dict:
        return {"hit_board": self.hit_board.tolist(), "cov_board": self.cov_board.tolist(),
                "hit_world": self.hit_world.tolist(),
                "time_to_impact": self.time_to_impact, "time_sigma": self.time_sigma,
                "on_board": self.on_board}


@dataclass(frozen=True)
class NoImpact:
    """No hit predicted, and why (the dart flies away, is already past the board, ...)."""

    reason: str

    def __bool__(self) -> bool:
        return False

    def to_dict(self) -> dict:
        return {"reason": self.reason}


def _first_crossing(c: float, b: float, a: float) -> float:
    """Smallest tau > 0 with c + b tau + a tau^2 = 0 (NaN when none)."""
    if abs(a) < 1e-12:
        return -c / b if b < 0 else float("nan")
    disc = b * b - 4 * a * c
    if disc < 0:
        return float("nan")
    sq = math.sqrt(disc)
    # numerically stable roots
    qv = -0.5 * (b + math.copysign(sq, b))
    roots = [r for r in ((qv / a) if a != 0 else math.nan, (c / qv) if qv != 0 else math.nan)
             if math.isfinite(r) and r > 0]
    return min(roots) if roots else float("nan")


def predict_impact(x: NDArray[np.float64], P: NDArray[np.float64], board: Board,
                   gravity: NDArray[np.float64], *, drag_per_m: float = 0.0,
                   horizon_s: float = 2.0, drag_step_s: float = 0.005) -> Impact | NoImpact:
    """Run the dart state forward to the board plane.

    Parameters
    ----------
    x : ndarray of shape (6,)
        Position and velocity in the world frame.
    P : ndarray of shape (6, 6)
    board : Board
    gravity : ndarray of shape (3,)
    drag_per_m : float
        Quadratic drag constant; > 0 propagates in steps of ``drag_step_s`` first.
    horizon_s : float
        Hits later than this are not predicted.

    Returns
    -------
    Impact or NoImpact
        ``NoImpact`` carries the reason: a non-finite state, the dart already behind the
        board, moving away or never reaching it within the horizon.
    """
    x = np.asarray(x, dtype=np.float64)
    if x.shape != (6,) or not np.isfinite(x.sum() + P.sum()):
        return NoImpact("state is not finite")
    n = board.normal
    t0 = 0.0
    if drag_per_m > 0:  # step until the last step before the crossing
        while True:
            dist = float((x[:3] - board.point) @ n)
            if dist <= 0:
                return NoImpact("dart is behind the board plane")
            closing = -float(x[3:] @ n)
            if closing <= 0 and float(gravity @ n) >= 0:
                return NoImpact("dart is moving away from the board")
            if t0 > horizon_s:
                return NoImpact(f"no impact within {horizon_s:g} s")
            if closing > 0 and dist < closing * drag_step_s:
                break
            x, P, _ = predict(x, P, drag_step_s, gravity, 0.0, drag_per_m)
            t0 += drag_step_s
    # scalar arithmetic on the 3-vectors (this runs every frame for every trajectory)
    px, py, pz, vx, vy, vz = x.tolist()
    nx, ny, nz = board._n  # type: ignore[attr-defined]
    ox, oy, oz = board._o  # type: ignore[attr-defined]
    gx, gy, gz = (float(gravity[0]), float(gravity[1]), float(gravity[2]))
    c = (px - ox) * nx + (py - oy) * ny + (pz - oz) * nz
    if c <= 0:
        return NoImpact("dart is behind the board plane")
    b = vx * nx + vy * ny + vz * nz
    a = 0.5 * (gx * nx + gy * ny + gz * nz)
    tau = _first_crossing(c, b, a)
    if not np.isfinite(tau):
        return NoImpact("dart is moving away from the board")
    if t0 + tau > horizon_s:
        return NoImpact(f"no impact within {horizon_s:g} s")
    h = 0.5 * tau * tau
    hit = (px + vx * tau + gx * h, py + vy * tau + gy * h, pz + vz * tau + gz * h)
    vel = (vx + gx * tau, vy + gy * tau, vz + gz * tau)
    rate = vel[0] * nx + vel[1] * ny + vel[2] * nz
    if rate >= 0:
        return NoImpact("dart grazes the board plane")
    # d hit / d x: dtau = -n.(dp + tau dv) / (n . vel); dhit = dp + tau dv + vel dtau,
    # so d hit = M (dp + tau dv) with M = I - w n^T, w = vel / (n . vel)
    (e1x, e1y, e1z), (e2x, e2y, e2z) = board._e  # type: ignore[attr-defined]
    k1 = (e1x * vel[0] + e1y * vel[1] + e1z * vel[2]) / rate
    k2 = (e2x * vel[0] + e2y * vel[1] + e2z * vel[2]) / rate
    m1 = (e1x - k1 * nx, e1y - k1 * ny, e1z - k1 * nz)
    m2 = (e2x - k2 * nx, e2y - k2 * ny, e2z - k2 * nz)
    # rows: the two board coordinates of the hit and the crossing time (times the rate)
    J = np.array([[*m1, tau * m1[0], tau * m1[1], tau * m1[2]],
                  [*m2, tau * m2[0], tau * m2[1], tau * m2[2]],
                  [nx, ny, nz, tau * nx, tau * ny, tau * nz]])
    (c11, c12, _), (c21, c22, _), (_, _, t_var) = J.dot(P).dot(J.T).tolist()
    c12 = 0.5 * (c12 + c21)
    dx, dy, dz = hit[0] - ox, hit[1] - oy, hit[2] - oz
    hb = (e1x * dx + e1y * dy + e1z * dz, e2x * dx + e2y * dy + e2z * dz)
    return Impact(hit_board=np.array(hb), cov_board=np.array([[c11, c12], [c12, c22]]),
                  hit_world=np.array(hit), time_to_impact=t0 + tau,
                  time_sigma=math.sqrt(max(t_var, 0.0)) / abs(rate),
                  on_board=bool(hb[0] * hb[0] + hb[1] * hb[1] <= board.radius_m ** 2))
