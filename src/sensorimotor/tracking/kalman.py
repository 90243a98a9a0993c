"""Kalman filtering of a ballistic dart: pure predict / update functions on NumPy arrays.

State ``x = (x, y, z, vx, vy, vz)`` in the world frame [m, m/s]; gravity enters as a known
control input, as in Linderoth et al., "Vision Based Tracker for Dart-Catching Robot"
(Sec. 4, the discretised particle ``x_{k+1} = F x_k + G g``). Time steps vary with the frame
timestamps. Optional quadratic air drag ``a = g - k |v| v`` turns the prediction into an
extended Kalman filter step.

Three measurement models (Sec. 4.2 and this toolkit's third):

* :func:`point_rows` - a triangulated 3D point (the midpoint of the shortest segment between
  the two viewlines) with the covariance of a least-squares ray intersection.
* :func:`plane_rows` - no explicit triangulation: a camera's normalised measurement
  ``(x_n, y_n)`` gives two planes through its focal point, ``(r1 - x_n r3) . (p - c) = 0``
  and ``(r2 - y_n r3) . (p - c) = 0``; their rows stack for any number of cameras and one
  camera alone still counts.
* :func:`pinhole_rows` - the extended Kalman update on undistorted pixels through the
  pinhole projection.

:func:`update` gates every update on the normalised innovation squared (NIS) against a
chi-square threshold (:func:`gate_threshold`), the paper's confidence ellipsoid.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.linalg.lapack import dposv as _posv

__all__ = [
    "STANDARD_GRAVITY",
    "CameraGeometry",
    "FilterOptions",
    "Update",
    "body_covariance",
    "camera_geometry",
    "control_matrix",
    "gate_threshold",
    "initial_state",
    "pinhole_rows",
    "plane_rows",
    "point_rows",
    "predict",
    "process_noise",
    "transition_matrix",
    "triangulate_rays",
    "update",
]

Array = NDArray[np.float64]
STANDARD_GRAVITY = 9.80665  # [m/s^2]


@dataclass(frozen=True)
class FilterOptions:
    """Options of the dart filter."""

    gravity: tuple[float, float, float] = (0.0, -STANDARD_GRAVITY, 0.0)  # world g [m/s^2]
    accel_noise: float = 0.5  # spectral density q of white-noise acceleration [m^2/s^3]
    drag_per_m: float = 0.0  # quadratic drag constant k, a = -k |v| v [1/m]; 0: no drag
    pixel_sigma_px: float = 0.8  # standard deviation of a measured dart position [px]
    point_sigma_m: float = 0.02  # spread of the reported body point across the flight [m]
    along_sigma_m: float = 0.04  # ... and along the flight (it wanders along the dart) [m]
    body_cap_px: float = 30.0  # that spread counts at most this much in an image [px]
    gate_probability: float = 0.9999  # chi-square confidence of the NIS gate; 1: no gate
    max_gap_m: float = 0.03  # triangulation: longest accepted segment between viewlines [m]
    init_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)  # prior mean velocity [m/s]
    init_velocity_sigma: float = 8.0  # prior standard deviation of each velocity [m/s]
    init_position_sigma_m: float = 0.0  # extra prior position sigma; 0: from the measurement

    def __post_init__(self) -> None:
        g = np.asarray(self.gravity, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ValueError(f"gravity: expected 3 finite values, got {self.gravity}")
        if not (self.accel_noise >= 0 and np.isfinite(self.accel_noise)):
            raise ValueError(f"accel_noise: expected >= 0, got {self.accel_noise}")
        if not self.drag_per_m >= 0:
            raise ValueError(f"drag_per_m: expected >= 0, got {self.drag_per_m}")
        if not self.pixel_sigma_px > 0:
            raise ValueError(f"pixel_sigma_px: expected > 0, got {self.pixel_sigma_px}")
        if not 0 < self.gate_probability <= 1:
            raise ValueError(f"gate_probability: expected in (0, 1], got {self.gate_probability}")
        if not (self.point_sigma_m >= 0 and self.along_sigma_m >= 0):
            raise ValueError("point_sigma_m, along_sigma_m: expected >= 0")
        if not self.max_gap_m > 0:
            raise ValueError(f"max_gap_m: expected > 0, got {self.max_gap_m}")
        if not self.init_velocity_sigma > 0:
            raise ValueError(f"init_velocity_sigma: expected > 0, got {self.init_velocity_sigma}")

    @property
    def g(self) -> NDArray[np.float64]:
        return np.asarray(self.gravity, dtype=np.float64)


@dataclass(frozen=True)
class Update:
    """The result of one measurement update."""

    x: NDArray[np.float64]  # (6,) posterior mean (the prior where rejected)
    P: NDArray[np.float64]  # (6, 6) posterior covariance (the prior where rejected)
    nis: float  # normalised innovation squared
    accepted: bool  # whether the NIS lay inside the gate
    dof: int  # measurement dimension


@lru_cache(maxsize=256)
def gate_threshold(dof: int, probability: float) -> float:
    """The chi-square quantile with ``dof`` degrees of freedom (inf for probability 1)."""
    if probability >= 1:
        return float("inf")
    from scipy.special import gammaincinv

    return float(2.0 * gammaincinv(dof / 2.0, probability))




_I6 = np.eye(6)
_U = np.eye(6, k=3)  # ones at (0, 3), (1, 4), (2, 5)
_QA = np.diag([1.0, 1, 1, 0, 0, 0])
_QB = _U + _U.T
_QC = np.diag([0.0, 0, 0, 1, 1, 1])
_Q_BASIS = np.stack([_QA.ravel(), _QB.ravel(), _QC.ravel()])  # (3, 36)


def transition_matrix(dt: float) -> NDArray[np.float64]:
    """F (6, 6) of the constant-velocity particle over ``dt`` seconds."""
    return _I6 + dt * _U


def control_matrix(dt: float) -> NDArray[np.float64]:
    """G (6, 3): the effect of a constant acceleration (gravity) over ``dt``."""
    return np.vstack([0.5 * dt * dt * np.eye(3), dt * np.eye(3)])


def process_noise(dt: float, q: float) -> NDArray[np.float64]:
    """Q (6, 6) of continuous white-noise acceleration with spectral density ``q``."""
    return (q * dt ** 3 / 3.0) * _QA + (q * dt ** 2 / 2.0) * _QB + (q * dt) * _QC


def predict(x: NDArray[np.float64], P: NDArray[np.float64], dt: float,
            gravity: NDArray[np.float64], q: float, drag_per_m: float = 0.0,
            ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Propagate the state ``dt`` seconds ahead with gravity as the control input.

    Without drag: ``x' = F x + G g``, ``P' = F P F^T + Q`` (exact for a ballistic particle).
    With drag ``k``: the midpoint rule for the mean and its Jacobian for the covariance
    (extended Kalman filter).

    Parameters
    ----------
    x : ndarray of shape (6,)
    P : ndarray of shape (6, 6)
    dt : float
        Seconds, >= 0.
    gravity : ndarray of shape (3,)
    q : float
        Spectral density of the acceleration noise [m^2/s^3].
    drag_per_m : float

    Returns
    -------
    x, P, F : the predicted mean (6,), covariance (6, 6) and the transition Jacobian (6, 6).
    """
    if drag_per_m == 0.0:
        # ndarray.dot rather than @ in this per-frame code: half the call overhead on
        # arrays this small (0.45 against 0.98 us for a 6x6 product)
        F = _I6 + dt * _U
        xn = F.dot(x)
        xn[:3] += (0.5 * dt * dt) * gravity
        xn[3:] += dt * gravity
        Pn = F.dot(P).dot(F.T)
        if q > 0:  # Q as one product with its three basis matrices (fewer NumPy calls)
            Pn += np.array((q * dt ** 3 / 3.0, q * dt ** 2 / 2.0, q * dt)).dot(
                _Q_BASIS).reshape(6, 6)
        return xn, Pn, F
    p, v = x[:3], x[3:]
    k = drag_per_m

    def acc(vel):
        return gravity - k * np.linalg.norm(vel) * vel

    vm = v + 0.5 * dt * acc(v)
    xn = np.concatenate([p + dt * vm, v + dt * acc(vm)])
    speed = float(np.linalg.norm(vm))
    A = -k * (speed * np.eye(3) + (np.outer(vm, vm) / speed if speed > 0 else 0.0))
    F = np.eye(6)
    F[:3, 3:] = dt * np.eye(3) + 0.5 * dt * dt * A
    F[3:, 3:] = np.eye(3) + dt * A + 0.5 * dt * dt * (A @ A)
    Pn = F @ P @ F.T
    if q > 0:
        Pn += process_noise(dt, q)
    return xn, Pn, F


def update(x: NDArray[np.float64], P: NDArray[np.float64], residual: NDArray[np.float64],
           H: NDArray[np.float64], R: NDArray[np.float64], gate: float = float("inf")
           ) -> Update:
    """The Kalman update with innovation ``residual = z - h(x)`` (m,), rows ``H`` (m, 6) and
    noise ``R`` (m, m), accepted only when the NIS ``y^T S^-1 y`` is at most ``gate``."""
    m = residual.shape[0]
    PHt = P.dot(H.T)
    S = H.dot(PHt)
    S += R
    # LAPACK's Cholesky solve called directly gives S^-1 in 1.9 us where np.linalg.inv
    # takes 4 (its wrapping dominates at this size); inv remains for a non-SPD S
    _, Si, info = _posv(S, _identity(m))
    if info != 0:
        try:
            Si = np.linalg.inv(S)
        except np.linalg.LinAlgError:
            return Update(x, P, float("inf"), False, m)
    Siy = Si.dot(residual)
    nis = float(residual.dot(Siy))
    if not nis <= gate:  # NaN fails too
        return Update(x, P, nis, False, m)
    xn = x + PHt.dot(Siy)
    Pn = P - PHt.dot(Si).dot(PHt.T)
    Pn += Pn.T  # symmetrise (NumPy buffers the overlapping transpose)
    Pn *= 0.5
    return Update(xn, Pn, nis, True, m)


@lru_cache(maxsize=16)
def _identity(m: int) -> NDArray[np.float64]:
    eye = np.eye(m)
    eye.setflags(write=False)
    return eye


@dataclass(frozen=True, eq=False)
class CameraGeometry:
    """One camera's pose and intrinsics as plain arrays (for the per-frame maths).

    Compared and hashed by identity (its arrays are not hashable), so that the stacked rows
    of a set of cameras are computed once (:func:`_stack`).
    """

    R: NDArray[np.float64]  # (3, 3) world-to-camera rotation
    t: NDArray[np.float64]  # (3,) world-to-camera translation
    center: NDArray[np.float64]  # (3,) optical centre in the world
    f: NDArray[np.float64]  # (2,) fx, fy [px]
    c: NDArray[np.float64]  # (2,) cx, cy [px]


@dataclass(frozen=True)
class _Stacked:
    r12: NDArray[np.float64]  # (2C, 3) rows r1, r2 of each camera
    r3: NDArray[np.float64]  # (2C, 3) row r3, repeated
    r12c: NDArray[np.float64]  # (2C,) r1 . c, r2 . c of each camera centre c
    r3c: NDArray[np.float64]  # (2C,) r3 . c, repeated
    centers: NDArray[np.float64]  # (2C, 3) centres, repeated
    f: NDArray[np.float64]  # (2C,) fx, fy
    c: NDArray[np.float64]  # (2C,) cx, cy
    blocks: NDArray[np.float64]  # (2C, 2C) ones on each camera's 2x2 diagonal block


@lru_cache(maxsize=64)
def _stacked(cams: tuple[CameraGeometry, ...]) -> _Stacked:
    r12 = np.concatenate([c.R[:2] for c in cams])
    r3 = np.repeat(np.array([c.R[2] for c in cams]), 2, axis=0)
    centers = np.repeat(np.array([c.center for c in cams]), 2, axis=0)
    return _Stacked(r12=r12, r3=r3, r12c=(r12 * centers).sum(axis=1),
                    r3c=(r3 * centers).sum(axis=1), centers=centers,
                    f=np.concatenate([c.f for c in cams]),
                    c=np.concatenate([c.c for c in cams]),
                    blocks=np.kron(np.eye(len(cams)), np.ones((2, 2))))


def _stack(cams) -> _Stacked:
    return _stacked(tuple(cams))


def camera_geometry(rig) -> tuple[CameraGeometry, ...]:
    """The :class:`CameraGeometry` of every camera of a :class:`~sensorimotor.camera.CameraRig`."""
    out = []
    for i, cam in enumerate(rig.cameras):
        T = np.linalg.inv(rig.cam2world[i])
        out.append(CameraGeometry(R=T[:3, :3].copy(), t=T[:3, 3].copy(),
                                  center=rig.cam2world[i][:3, 3].copy(),
                                  f=np.array([cam.fx, cam.fy]), c=np.array([cam.cx, cam.cy])))
    return tuple(out)


def point_rows(point: NDArray[np.float64], cov: NDArray[np.float64], x: NDArray[np.float64]
               ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Residual (3,), rows H (3, 6) and noise R (3, 3) of a measured 3D point."""
    H = np.zeros((3, 6))
    H[0, 0] = H[1, 1] = H[2, 2] = 1.0
    return point - x[:3], H, cov


def body_covariance(x: NDArray[np.float64], options: FilterOptions) -> NDArray[np.float64]:
    """Covariance (3, 3) of the body point the segmentation reports about the tracked one.

    The 5x5 box with the most dart pixels wanders along the dart (flights, barrel) as the
    view changes, far more than across it: ``along_sigma_m`` along the flight direction
    (the velocity of ``x``), ``point_sigma_m`` across it; isotropic ``point_sigma_m`` while
    the velocity is unknown.
    """
    sp, sa = options.point_sigma_m, options.along_sigma_m
    v = x[3:]
    speed2 = float(v @ v)
    if speed2 > 1.0 and sa > sp:
        cov = v[:, None] * ((sa * sa - sp * sp) / speed2 * v)
    else:
        cov = np.zeros((3, 3))
    cov.flat[::4] += sp * sp
    return cov


def plane_rows(cams: list[CameraGeometry], xy: NDArray[np.float64], x: NDArray[np.float64],
               sigma_px: float, body_cov: NDArray[np.float64] | None = None,
               cap_px: float | None = None, *, instrumental: bool = False
               ) -> tuple[Array, Array, Array]:
    """Two plane rows per camera from undistorted normalised measurements ``xy`` (C, 2).

    Camera ``i`` with world-to-camera rotation rows ``r1, r2, r3`` and centre ``c`` measures
    ``n . p = n . c`` for ``n = r1 - x_n r3`` and ``n = r2 - y_n r3``. The plane distance
    error is the depth times the angular error, so the noise uses the depth predicted
    from the prior, ``(z sigma_px / f)^2``, plus the spread ``body_cov`` (3, 3) of the body
    point the segmentation reports (:func:`body_covariance`) seen through each camera's rows,
    limited to ``cap_px`` pixels in the image (near a camera a few centimetres would
    otherwise open the gates to anything in view).

    Rows built from the measured bearing make this the pseudo-linear estimator of
    bearings-only tracking, which is biased because the rows and the noise are correlated
    (Aidala and Nardone, IEEE TAES 1982). With two or more cameras triangulation dominates
    and the bias does not show; one camera alone must infer the depth over many frames
    and its estimate drifts (bench tracking: 11 % of throws tracked). ``instrumental=True``
    builds the rows from the predicted bearing instead (the instrumental-variable fix, the
    same residual): then the update equals the pinhole EKF's, scaled by the depth.

    Returns
    -------
    residual (2C,), H (2C, 6), R (2C, 2C)
    """
    C = len(cams)
    st = _stack(cams)
    m = np.asarray(xy, dtype=np.float64).reshape(2 * C)
    p = x[:3]
    # the bearing numerators r1 . (p - c), r2 . (p - c) and the depth r3 . (p - c), from the
    # cached products with the centres; the residual is n . (c - p) = z (x_n - X / Z)
    num = st.r12.dot(p) - st.r12c
    depth = st.r3.dot(p) - st.r3c
    res = m * depth - num
    z = np.maximum(depth, 1e-3)
    N = st.r12 - (num / z if instrumental else m)[:, None] * st.r3  # (2C, 3): rows n
    H = np.zeros((2 * C, 6))
    H[:, :3] = N
    zf = z / st.f
    if body_cov is None:
        return res, H, np.diag((sigma_px * zf) ** 2)
    # rows are in metres at depth z: the cap is cap_px z / f
    R = _body_noise(N, body_cov, st.blocks, None if cap_px is None else cap_px * zf)
    R.flat[::2 * C + 1] += (sigma_px * zf) ** 2
    return res, H, R


def _body_noise(rows: NDArray[np.float64], body_cov: NDArray[np.float64],
                blocks: NDArray[np.float64], cap: float | NDArray[np.float64] | None
                ) -> NDArray[np.float64]:
    """The body-point spread ``body_cov`` (3, 3) seen through measurement ``rows`` (2C, 3),
    each camera's block only (``blocks``), every row's variance scaled down to at most
    ``cap**2`` (scalar or per row; the correlations kept)."""
    R = rows.dot(body_cov).dot(rows.T) * blocks
    if cap is not None:
        s = np.sqrt(np.minimum(1.0, cap ** 2 / np.maximum(R.diagonal(), 1e-30)))
        R *= s
        R *= s[:, None]
    return R


def pinhole_rows(cams: list[CameraGeometry], uv: NDArray[np.float64], x: NDArray[np.float64],
                 sigma_px: float, body_cov: NDArray[np.float64] | None = None,
                 cap_px: float | None = None) -> tuple[Array, Array, Array]:
    """Extended-Kalman rows on undistorted pixels ``uv`` (C, 2) through the pinhole model.

    ``h(p) = f * (X / Z, Y / Z) + c`` with ``(X, Y, Z) = R p + t``; its Jacobian is
    ``f / Z [[1, 0, -X/Z], [0, 1, -Y/Z]] R``. The pixel noise is ``sigma_px^2`` plus
    ``J body_cov J^T`` per camera (``body_cov``, ``cap_px`` as in :func:`plane_rows`).

    Returns
    -------
    residual (2C,), H (2C, 6), R (2C, 2C)
    """
    C = len(cams)
    st = _stack(cams)
    p = x[:3]
    # all cameras at once from the cached stacked rows: (X, Y) and Z of p in each camera
    num = st.r12.dot(p) - st.r12c
    z = np.maximum(st.r3.dot(p) - st.r3c, 1e-3)
    xn = num / z  # x/z, y/z of each camera, interleaved
    res = np.asarray(uv, dtype=np.float64).reshape(2 * C) - (st.f * xn + st.c)
    fz = st.f / z
    H = np.zeros((2 * C, 6))
    H[:, :3] = fz[:, None] * (st.r12 - xn[:, None] * st.r3)  # f / Z [1, 0, -X/Z] R
    if body_cov is None:
        R = np.zeros((2 * C, 2 * C))
    else:
        R = _body_noise(H[:, :3], body_cov, st.blocks, cap_px)
    R.flat[::2 * C + 1] += sigma_px ** 2
    return res, H, R


def triangulate_rays(cams: list[CameraGeometry], xy: NDArray[np.float64], sigma_px: float,
                     body_cov: NDArray[np.float64] | None = None
                     ) -> tuple[Array, Array, float]:
    """The point nearest to the viewlines of normalised measurements ``xy`` (C, 2), C >= 2.

    For two cameras this is the midpoint of the shortest segment between the viewlines
    (Linderoth et al., Sec. 4.1). The covariance is that of the least-squares ray
    intersection, ``(sum_i (I - d_i d_i^T) / s_i^2)^-1`` with ``s_i = range_i sigma_px / f_i``,
    plus ``body_cov`` (3, 3), the spread of the reported body point.

    Returns
    -------
    point : ndarray of shape (3,)
    cov : ndarray of shape (3, 3)
    gap : float
        For two cameras the length of the shortest segment, else twice the RMS distance
        of the point to the viewlines [m].
    """
    A = np.zeros((3, 3))
    b = np.zeros(3)
    dirs = []
    for cam, m in zip(cams, xy, strict=True):
        d = cam.R.T @ np.array([m[0], m[1], 1.0])
        d /= np.linalg.norm(d)
        M = np.eye(3) - np.outer(d, d)
        A += M
        b += M @ cam.center
        dirs.append(d)
    try:
        point = np.linalg.solve(A, b)
    except np.linalg.LinAlgError:
        return np.full(3, np.nan), np.full((3, 3), np.nan), float("inf")
    info = np.zeros((3, 3))
    dist2 = 0.0
    for cam, d in zip(cams, dirs, strict=True):
        w = point - cam.center
        rng = float(np.linalg.norm(w))
        s = rng * sigma_px / float(np.mean(cam.f))
        M = np.eye(3) - np.outer(d, d)
        info += M / (s * s)
        dist2 += float(w @ M @ w)
    cov = np.linalg.inv(info)
    if body_cov is not None:
        cov = cov + body_cov
    gap = 2.0 * np.sqrt(max(dist2, 0.0) / len(cams))  # two cameras: exactly the segment length
    return point, cov, gap


def initial_state(point: NDArray[np.float64], point_cov: NDArray[np.float64],
                  options: FilterOptions) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A new track's mean (6,) and covariance (6, 6) from a first 3D point and its covariance."""
    x = np.concatenate([np.asarray(point, dtype=float), np.asarray(options.init_velocity,
                                                                   dtype=float)])
    P = np.zeros((6, 6))
    P[:3, :3] = point_cov + np.eye(3) * options.init_position_sigma_m ** 2
    P[3:, 3:] = np.eye(3) * options.init_velocity_sigma ** 2
    return x, P
