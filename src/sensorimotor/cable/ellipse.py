"""Stage 6: the cable's direction at a grasp point from an ellipse fit (or a fallback).

- :func:`fit_ellipse_direct`: Fitzgibbon, Pilu and Fisher's direct least-squares ellipse
  fit ("Direct least square fitting of ellipses", PAMI 1999) in the numerically stable
  form of Halir and Flusser ("Numerically stable direct least squares fitting of
  ellipses", WSCG 1998), on centred and scaled points.
- :func:`fit_ellipse` also runs OpenCV's ``fitEllipse`` (Fitzgibbon's algebraic fit),
  ``fitEllipseAMS`` (Taubin's approximate mean square) and ``fitEllipseDirect``; their
  ``RotatedRect`` is turned into axes from the box's corner points, so no angle
  convention of any OpenCV version is relied upon.
- :func:`closest_point_on_ellipse`: Eberly's robust bisection ("Distance from a point to
  an ellipse, an ellipsoid, or a hyperellipsoid", Geometric Tools, 2013), vectorised.
- :func:`tangent_at`: the paper's step (section II-C, the slope of the fitted ellipse at
  the point closest to the grasp location), with a line or smoothing-spline tangent
  where the stretch is nearly straight or the ellipse is ill-conditioned (small arc
  span, extreme axis ratio, large residual).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import cv2
import numpy as np
from numba import njit

__all__ = [
    "ELLIPSE_METHODS",
    "Ellipse",
    "Tangent",
    "TangentOptions",
    "closest_point_on_ellipse",
    "ellipse_from_conic",
    "fit_ellipse",
    "fit_ellipse_direct",
    "fit_line",
    "principal_direction",
    "spline_tangent",
    "tangent_at",
]

#: Ellipse fitters :func:`fit_ellipse` knows.
ELLIPSE_METHODS = ("direct", "opencv", "opencv_ams", "opencv_direct")
#: Tangent methods :func:`tangent_at` may report (and accept as ``mode``).
TANGENT_METHODS = ("ellipse", "line", "spline")


@dataclass(frozen=True)
class Ellipse:
    """An ellipse by its geometry.

    Attributes
    ----------
    center : ndarray of shape (2,)
        ``uv``.
    axes : ndarray of shape (2,)
        Semi-axes ``(a, b)`` with ``a >= b > 0``, pixels.
    angle : float
        Direction of the major axis from +u towards +v, radians in (-pi/2, pi/2].
    """

    center: np.ndarray
    axes: np.ndarray
    angle: float

    def __post_init__(self) -> None:
        if np.shape(self.center) != (2,) or np.shape(self.axes) != (2,):
            raise ValueError("center, axes: must have shape (2,)")
        if not (self.axes[0] >= self.axes[1] > 0):
            raise ValueError(f"axes: need a >= b > 0, got {self.axes}")

    @property
    def rotation(self) -> np.ndarray:
        """The (2, 2) rotation from the ellipse's own frame into the image."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        return np.array([[c, -s], [s, c]])

    def points(self, n: int = 100) -> np.ndarray:
        """``n`` points around the ellipse, shape (n, 2)."""
        th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
        local = np.stack([self.axes[0] * np.cos(th), self.axes[1] * np.sin(th)], axis=1)
        return local @ self.rotation.T + self.center


@dataclass(frozen=True)
class TangentOptions:
    """Options of :func:`tangent_at`."""

    mode: str = "auto"  # "auto" (ellipse with fallbacks) or force "ellipse"/"line"/"spline"
    ellipse_method: str = "direct"  # one of ELLIPSE_METHODS
    straight_tol_px: float = 0.35  # a line's RMS residual below this (pixels): straight
    max_axis_ratio: float = 30.0  # ellipses more eccentric than a/b are ill-conditioned
    max_axis_per_span: float = 15.0  # ... as are those with a > this times the points' span
    max_residual_px: float = 1.5  # RMS distance of the points to an acceptable ellipse
    min_arc_span_deg: float = 10.0  # least angular span of the points on the ellipse

    def __post_init__(self) -> None:
        if self.mode not in ("auto", *TANGENT_METHODS):
            raise ValueError(f"mode: must be 'auto' or one of {TANGENT_METHODS}, "
                             f"got {self.mode!r}")
        if self.ellipse_method not in ELLIPSE_METHODS:
            raise ValueError(f"ellipse_method: must be one of {ELLIPSE_METHODS}, "
                             f"got {self.ellipse_method!r}")
        for name in ("straight_tol_px", "max_axis_ratio", "max_axis_per_span",
                     "max_residual_px", "min_arc_span_deg"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name}: must be non-negative")


@dataclass(frozen=True)
class Tangent:
    """The cable's direction at a point.

    Attributes
    ----------
    point : ndarray of shape (2,)
        Where the tangent was taken (the closest point on the fitted curve), ``uv``.
    direction : ndarray of shape (2,)
        Unit direction (its sense is the caller's business).
    method : str
        ``"ellipse"``, ``"line"`` or ``"spline"``.
    residual_px : float
        RMS distance of the fitted points to the curve used.
    ellipse : Ellipse or None
        The fitted ellipse, where one was fitted (also when it was rejected).
    arc_span_deg : float
        Angular span of the points on the ellipse (NaN without one).
    note : str
        Why a fallback was taken ("" for the ellipse).
    """

    point: np.ndarray
    direction: np.ndarray
    method: str
    residual_px: float
    ellipse: Ellipse | None = None
    arc_span_deg: float = float("nan")
    note: str = ""


def ellipse_from_conic(coef: np.ndarray) -> Ellipse | None:
    """The ellipse ``A u^2 + B uv + C v^2 + D u + E v + F = 0``, or None if not one.

    Parameters
    ----------
    coef : ndarray of shape (6,)
        ``(A, B, C, D, E, F)``.
    """
    a, b, c, d, e, f = (float(x) for x in coef)
    ok, x0, y0, major, minor, angle = _conic_geometry(a, b, c, d, e, f)
    if not ok:
        return None
    return Ellipse(center=np.array([x0, y0]), axes=np.array([major, minor]), angle=angle)


def _half_turn(angle: float) -> float:
    """Wrap an axis angle into (-pi/2, pi/2]."""
    a = math.fmod(angle, math.pi)
    if a <= -math.pi / 2:
        a += math.pi
    elif a > math.pi / 2:
        a -= math.pi
    return a


def fit_ellipse_direct(points: np.ndarray) -> Ellipse | None:
    """Direct least-squares ellipse fit (Fitzgibbon et al. 1999; Halir and Flusser 1998).

    Minimises the algebraic distance subject to ``4AC - B^2 = 1``, which always yields
    an ellipse; the points are centred and scaled first for conditioning.

    Parameters
    ----------
    points : ndarray of shape (N, 2), N >= 5

    Returns
    -------
    Ellipse or None
        None where the scatter matrix is singular (e.g. collinear points).
    """
    p = np.ascontiguousarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 5:
        raise ValueError(f"points: need shape (N>=5, 2), got {p.shape}")
    ok, cx, cy, a, b, angle = _direct_fit(p)
    if not ok:
        return None
    return Ellipse(center=np.array([cx, cy]), axes=np.array([a, b]), angle=angle)


@njit(cache=True, nogil=True, error_model="numpy")
def _direct_fit(p: np.ndarray) -> tuple[bool, float, float, float, float, float]:
    """:func:`fit_ellipse_direct` on C-contiguous float64 points (N >= 5, 2): (found,
    centre u, centre v, a, b, angle).

    Halir and Flusser's reduced problem: with the scatter matrices ``S1 = D1' D1``,
    ``S2 = D1' D2``, ``S3 = D2' D2`` of the quadratic ``D1 = (x^2, xy, y^2)`` and linear
    ``D2 = (x, y, 1)`` terms, ``T = -S3^-1 S2'`` and ``M = C1^-1 (S1 + S2 T)``; the
    quadratic part ``a1`` is the eigenvector of ``M`` with ``4 a c - b^2 > 0`` and the
    linear part ``T a1``. All 3x3 and in closed form: ``S3``'s inverse by its adjugate,
    ``M``'s eigenvalues as the roots of its characteristic cubic (Cardano's
    trigonometric form, each polished by Newton's method) and each eigenvector as the
    longest cross product of two rows of ``M - lambda I``.

    Compiled: NumPy's ``solve`` and ``eig`` on 3x3 matrices cost some 50 us each in
    their wrappers, and the scatter matrices a dozen array calls; here one pass over
    the points gathers the 15 moments and the rest is a few hundred flops.
    """
    fail = (False, 0.0, 0.0, 0.0, 0.0, 0.0)
    n = p.shape[0]
    mu = 0.0
    mv = 0.0
    for i in range(n):
        mu += p[i, 0]
        mv += p[i, 1]
    mu /= n
    mv /= n
    r2 = 0.0
    for i in range(n):
        du, dv = p[i, 0] - mu, p[i, 1] - mv
        r2 += du * du + dv * dv
    scale = math.sqrt(r2 / n)
    if not (scale > 1e-12 and math.isfinite(scale)):
        return fail
    # the moments sum x^i y^j of the centred, scaled points, i + j <= 4
    x4 = x3y = x2y2 = xy3 = y4 = x3 = x2y = xy2 = y3 = x2 = xy = y2 = sx = sy = 0.0
    for i in range(n):
        x = (p[i, 0] - mu) / scale
        y = (p[i, 1] - mv) / scale
        xx, xy_, yy = x * x, x * y, y * y
        x4 += xx * xx
        x3y += xx * xy_
        x2y2 += xx * yy
        xy3 += xy_ * yy
        y4 += yy * yy
        x3 += xx * x
        x2y += xx * y
        xy2 += x * yy
        y3 += yy * y
        x2 += xx
        xy += xy_
        y2 += yy
        sx += x
        sy += y
    s0 = float(n)
    # S3 = [[x2, xy, sx], [xy, y2, sy], [sx, sy, n]]: its adjugate (symmetric) and
    # determinant; singular (collinear points) when x2 y2 - xy^2 vanishes against n^2
    i00, i01, i02 = y2 * s0 - sy * sy, sx * sy - xy * s0, xy * sy - y2 * sx
    i11, i12 = x2 * s0 - sx * sx, xy * sx - x2 * sy
    i22 = x2 * y2 - xy * xy
    det = x2 * i00 + xy * i01 + sx * i02
    if not (abs(det) > 1e-12 * s0 * s0 * s0):
        return fail
    # T = -S3^-1 S2' with S2 = [[x3, x2y, x2], [x2y, xy2, xy], [xy2, y3, y2]] (row r of
    # S2 is column r of S2'): T[k, r] = -(adj[k] . S2[r]) / det
    t00, t10, t20 = _minus_solve(i00, i01, i02, i11, i12, i22, det, x3, x2y, x2)
    t01, t11, t21 = _minus_solve(i00, i01, i02, i11, i12, i22, det, x2y, xy2, xy)
    t02, t12, t22 = _minus_solve(i00, i01, i02, i11, i12, i22, det, xy2, y3, y2)
    # the reduced scatter S1 + S2 T (each entry added up from S1's in order),
    # S1 = [[x4, x3y, x2y2], [x3y, x2y2, xy3], [x2y2, xy3, y4]]
    r00 = x4 + x3 * t00 + x2y * t10 + x2 * t20
    r01 = x3y + x3 * t01 + x2y * t11 + x2 * t21
    r02 = x2y2 + x3 * t02 + x2y * t12 + x2 * t22
    r10 = x3y + x2y * t00 + xy2 * t10 + xy * t20
    r11 = x2y2 + x2y * t01 + xy2 * t11 + xy * t21
    r12 = xy3 + x2y * t02 + xy2 * t12 + xy * t22
    r20 = x2y2 + xy2 * t00 + y3 * t10 + y2 * t20
    r21 = xy3 + xy2 * t01 + y3 * t11 + y2 * t21
    r22 = y4 + xy2 * t02 + y3 * t12 + y2 * t22
    # M = C1^-1 (S1 + S2 T), C1 = [[0, 0, 2], [0, -1, 0], [2, 0, 0]]
    m00, m01, m02 = r20 / 2.0, r21 / 2.0, r22 / 2.0
    m10, m11, m12 = -r10, -r11, -r12
    m20, m21, m22 = r00 / 2.0, r01 / 2.0, r02 / 2.0
    # lambda^3 + k2 lambda^2 + k1 lambda + k0 = 0
    k2 = -(m00 + m11 + m22)
    k1 = m00 * m11 - m01 * m10 + m00 * m22 - m02 * m20 + m11 * m22 - m12 * m21
    k0 = -(m00 * (m11 * m22 - m12 * m21) - m01 * (m10 * m22 - m12 * m20)
           + m02 * (m10 * m21 - m11 * m20))
    if not (math.isfinite(k2) and math.isfinite(k1) and math.isfinite(k0)):
        return fail
    best, a0, a1, a2 = 0.0, 0.0, 0.0, 0.0
    for lam in _cubic_roots(k2, k1, k0):
        v0, v1, v2 = _null_vector(m00, m01, m02, m10, m11, m12, m20, m21, m22, lam)
        cond = 4.0 * v0 * v2 - v1 * v1
        if cond > best:
            best, a0, a1, a2 = cond, v0, v1, v2
    if not best > 0.0:
        return fail
    ok, cx, cy, ea, eb, angle = _conic_geometry(
        a0, a1, a2, t00 * a0 + t01 * a1 + t02 * a2, t10 * a0 + t11 * a1 + t12 * a2,
        t20 * a0 + t21 * a1 + t22 * a2)
    if not ok:
        return fail
    return True, cx * scale + mu, cy * scale + mv, ea * scale, eb * scale, angle


@njit(cache=True, nogil=True, error_model="numpy")
def _minus_solve(i00: float, i01: float, i02: float, i11: float, i12: float, i22: float,
                 det: float, b0: float, b1: float, b2: float) -> tuple[float, float, float]:
    """``-A^-1 b`` for a symmetric 3x3 ``A`` by its adjugate (upper triangle ``i``) and
    determinant."""
    return (-(i00 * b0 + i01 * b1 + i02 * b2) / det, -(i01 * b0 + i11 * b1 + i12 * b2) / det,
            -(i02 * b0 + i12 * b1 + i22 * b2) / det)


@njit(cache=True, nogil=True, error_model="numpy")
def _cubic_roots(k2: float, k1: float, k0: float) -> tuple[float, float, float]:
    """The real roots of ``x^3 + k2 x^2 + k1 x + k0`` (a 3x3 eigenproblem whose roots are
    all real: Cardano's trigonometric form; one real root is repeated three times where
    the discriminant says only one is real), each polished by two Newton steps.
    """
    shift = k2 / 3.0
    pp = k1 - k2 * shift  # depressed: y^3 + pp y + qq, x = y - shift
    qq = (2.0 * k2 * k2 * k2) / 27.0 - k2 * k1 / 3.0 + k0
    if pp < 0.0:
        r = 2.0 * math.sqrt(-pp / 3.0)
        arg = min(1.0, max(-1.0, 3.0 * qq / (pp * r)))
        phi = math.acos(arg) / 3.0
        y0 = r * math.cos(phi)
        y1 = r * math.cos(phi - 2.0 * math.pi / 3.0)
        y2 = r * math.cos(phi - 4.0 * math.pi / 3.0)
    elif pp == 0.0:
        y0 = y1 = y2 = -math.copysign(abs(qq) ** (1.0 / 3.0), qq)
    else:  # (hyperbolic form)
        r = 2.0 * math.sqrt(pp / 3.0)
        y0 = y1 = y2 = -r * math.sinh(math.asinh(3.0 * qq / (pp * r)) / 3.0)
    return (_newton_cubic(y0 - shift, k2, k1, k0), _newton_cubic(y1 - shift, k2, k1, k0),
            _newton_cubic(y2 - shift, k2, k1, k0))


@njit(cache=True, nogil=True, error_model="numpy")
def _newton_cubic(x: float, k2: float, k1: float, k0: float) -> float:
    """Up to two Newton steps on ``x^3 + k2 x^2 + k1 x + k0`` from ``x``, each kept only
    where it lowers the residual."""
    for _ in range(2):
        f = ((x + k2) * x + k1) * x + k0
        df = (3.0 * x + 2.0 * k2) * x + k1
        step = f / df
        if df == 0.0 or not math.isfinite(step):
            break
        x_new = x - step
        if abs(((x_new + k2) * x_new + k1) * x_new + k0) >= abs(f):
            break
        x = x_new
    return x


@njit(cache=True, nogil=True, error_model="numpy")
def _null_vector(m00: float, m01: float, m02: float, m10: float, m11: float, m12: float,
                 m20: float, m21: float, m22: float, lam: float
                 ) -> tuple[float, float, float]:
    """A unit vector ``v`` with ``(M - lam I) v = 0`` for the 3x3 ``M``: the longest
    cross product of two of its rows (zeros where all vanish)."""
    a00, a11, a22 = m00 - lam, m11 - lam, m22 - lam
    best0 = best1 = best2 = size = 0.0
    for k in range(3):
        if k == 0:  # rows 0 and 1
            u0, u1, u2, w0, w1, w2 = a00, m01, m02, m10, a11, m12
        elif k == 1:  # rows 0 and 2
            u0, u1, u2, w0, w1, w2 = a00, m01, m02, m20, m21, a22
        else:  # rows 1 and 2
            u0, u1, u2, w0, w1, w2 = m10, a11, m12, m20, m21, a22
        c0, c1, c2 = u1 * w2 - u2 * w1, u2 * w0 - u0 * w2, u0 * w1 - u1 * w0
        nrm = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        if nrm > size:
            size, best0, best1, best2 = nrm, c0 / nrm, c1 / nrm, c2 / nrm
    return best0, best1, best2


@njit(cache=True, nogil=True, error_model="numpy")
def _conic_geometry(a: float, b: float, c: float, d: float, e: float, f: float
                    ) -> tuple[bool, float, float, float, float, float]:
    """:func:`ellipse_from_conic` as plain floats: (found, centre u, centre v, major and
    minor semi-axis, angle in (-pi/2, pi/2]). The centre solves ``2 Q x = -(D, E)`` with
    ``Q = [[A, B/2], [B/2, C]]`` (closed form: the discriminant ``-4 det Q < 0`` makes
    ``Q`` definite); the axes come from ``Q``'s eigenvalues, the angle from the
    eigenvector of the one that gives the longer axis, ``(h, lam - a)`` or
    ``(lam - c, h)``, the better conditioned. (Compiled: the direct fit calls it.)"""
    fail = (False, 0.0, 0.0, 0.0, 0.0, 0.0)
    if b * b - 4.0 * a * c >= 0.0:
        return fail
    h = b / 2.0
    det = a * c - h * h
    x0, y0 = (-d * c + e * h) / (2.0 * det), (-e * a + d * h) / (2.0 * det)
    if not (math.isfinite(x0) and math.isfinite(y0)):
        return fail
    f0 = a * x0 * x0 + b * x0 * y0 + c * y0 * y0 + d * x0 + e * y0 + f
    mean, half_gap = 0.5 * (a + c), math.hypot(0.5 * (a - c), h)
    lam0, lam1 = mean - half_gap, mean + half_gap
    if lam0 == 0.0 or lam1 == 0.0:
        return fail
    sq0, sq1 = -f0 / lam0, -f0 / lam1
    if not (math.isfinite(sq0) and sq0 > 0 and math.isfinite(sq1) and sq1 > 0):
        return fail
    lam = lam0 if sq0 >= sq1 else lam1
    big, small = (sq0, sq1) if sq0 >= sq1 else (sq1, sq0)
    v1u, v1v, v2u, v2v = h, lam - a, lam - c, h
    if math.hypot(v1u, v1v) >= math.hypot(v2u, v2v):
        mu, mv = v1u, v1v
    else:
        mu, mv = v2u, v2v
    angle = 0.0 if (mu == 0.0 and mv == 0.0) else math.atan2(mv, mu)
    # _half_turn (atan2 lies in [-pi, pi]: fmod by pi changes only the ends, to +-0)
    if abs(angle) == math.pi:
        angle = math.copysign(0.0, angle)
    if angle <= -math.pi / 2:
        angle += math.pi
    elif angle > math.pi / 2:
        angle -= math.pi
    return True, x0, y0, math.sqrt(big), math.sqrt(small), angle


def _from_rotated_rect(rect) -> Ellipse | None:
    corners = cv2.boxPoints(rect).astype(np.float64)
    e1 = corners[1] - corners[0]
    e2 = corners[2] - corners[1]
    l1, l2 = float(np.hypot(*e1)), float(np.hypot(*e2))
    if not (np.isfinite(l1) and np.isfinite(l2)) or min(l1, l2) <= 0:
        return None
    major = e1 if l1 >= l2 else e2
    return Ellipse(center=np.asarray(rect[0], dtype=np.float64),
                   axes=np.array([max(l1, l2), min(l1, l2)]) / 2.0,
                   angle=_half_turn(math.atan2(major[1], major[0])))


def fit_ellipse(points: np.ndarray, method: str = "direct") -> Ellipse | None:
    """Fit an ellipse with one of :data:`ELLIPSE_METHODS`.

    Parameters
    ----------
    points : ndarray of shape (N, 2), N >= 5
    method : str
        ``"direct"`` (:func:`fit_ellipse_direct`), ``"opencv"`` (``cv2.fitEllipse``),
        ``"opencv_ams"`` (``cv2.fitEllipseAMS``), ``"opencv_direct"``
        (``cv2.fitEllipseDirect``).

    Returns
    -------
    Ellipse or None
    """
    if method == "direct":
        return fit_ellipse_direct(points)
    funcs = {"opencv": cv2.fitEllipse, "opencv_ams": cv2.fitEllipseAMS,
             "opencv_direct": cv2.fitEllipseDirect}
    if method not in funcs:
        raise ValueError(f"method: must be one of {ELLIPSE_METHODS}, got {method!r}")
    p = np.asarray(points, dtype=np.float32)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 5:
        raise ValueError(f"points: need shape (N>=5, 2), got {p.shape}")
    try:
        rect = funcs[method](p.reshape(-1, 1, 2))
    except cv2.error:
        return None
    return _from_rotated_rect(rect)


def closest_point_on_ellipse(ellipse: Ellipse, points: np.ndarray,
                             iterations: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """The closest point on an ellipse to each query point (Eberly's bisection).

    In the ellipse's frame, with semi-axes ``e0 >= e1`` and the query folded into the
    first quadrant, the closest point is ``x_i = e_i^2 y_i / (t + e_i^2)`` where ``t``
    is the unique root of ``F(t) = sum (e_i y_i / (t + e_i^2))^2 - 1`` on an interval
    where ``F`` is monotone; bisection finds it robustly (Eberly 2013, section 2.9).
    Queries on the major axis inside the evolute take the closed form of section 2.3.

    Parameters
    ----------
    ellipse : Ellipse
    points : ndarray of shape (K, 2) or (2,)
    iterations : int
        Bisection steps (60 narrow the root's bracket by 2^-60).

    Returns
    -------
    closest : ndarray of shape (K, 2) (or (2,))
    distance : ndarray of shape (K,) (or scalar)
    """
    p = np.asarray(points, dtype=np.float64)
    single = p.ndim == 1
    if single:
        return _closest_point_scalar(ellipse, p, iterations)
    p = p.reshape(-1, 2)
    rot = ellipse.rotation
    q = (p - ellipse.center) @ rot  # into the ellipse frame
    e0, e1 = float(ellipse.axes[0]), float(ellipse.axes[1])
    sign = np.where(q < 0, -1.0, 1.0)
    y0, y1 = np.abs(q[:, 0]), np.abs(q[:, 1])
    z0, z1 = y0 / e0, y1 / e1
    g = z0 * z0 + z1 * z1 - 1.0
    r0 = (e0 / e1) ** 2
    n0 = r0 * z0
    s0 = z1 - 1.0
    s1 = np.where(g < 0, 0.0, np.hypot(n0, z1) - 1.0)
    s = 0.5 * (s0 + s1)
    with np.errstate(divide="ignore", invalid="ignore"):  # y1 == 0 is replaced below
        for _ in range(iterations):
            s = 0.5 * (s0 + s1)
            gs = (n0 / (s + r0)) ** 2 + (z1 / (s + 1.0)) ** 2 - 1.0
            pos = gs > 0
            s0 = np.where(pos, s, s0)
            s1 = np.where(pos, s1, s)
        x0 = r0 * y0 / (s + r0)
        x1 = y1 / (s + 1.0)
    # on the major axis (y1 == 0): inside the evolute the closest point is off-axis
    on_axis = y1 <= 1e-12 * e1
    numer = e0 * y0
    denom = e0 * e0 - e1 * e1
    inner = on_axis & (numer < denom)
    xde = np.where(inner, numer / denom if denom > 0 else 0.0, 1.0)
    x0 = np.where(on_axis, np.where(inner, e0 * xde, e0), x0)
    x1 = np.where(on_axis, np.where(inner, e1 * np.sqrt(np.clip(1 - xde * xde, 0, 1)), 0.0),
                  x1)
    local = np.stack([x0, x1], axis=1) * sign
    closest = local @ rot.T + ellipse.center
    dist = np.hypot(*(closest - p).T)
    if single:
        return closest[0], dist[0]
    return closest, dist


@njit(cache=True, nogil=True, error_model="numpy")
def _eberly(y0: float, y1: float, e0: float, e1: float, iterations: int
            ) -> tuple[float, float]:
    """The closest point ``(x0, x1)`` on the ellipse with semi-axes ``e0 >= e1`` to
    ``(y0, y1)`` in the first quadrant of its frame: Eberly's bisection, or the closed
    form on the major axis (:func:`closest_point_on_ellipse`). Compiled: sixty steps in
    Python floats took longer than the rest of a tangent."""
    if y1 > 1e-12 * e1:
        z0, z1 = y0 / e0, y1 / e1
        g = z0 * z0 + z1 * z1 - 1.0
        r0 = (e0 / e1) ** 2
        n0 = r0 * z0
        s0, s1 = z1 - 1.0, (0.0 if g < 0 else math.hypot(n0, z1) - 1.0)
        sm = 0.5 * (s0 + s1)
        for _ in range(iterations):
            sm = 0.5 * (s0 + s1)
            gs = (n0 / (sm + r0)) ** 2 + (z1 / (sm + 1.0)) ** 2 - 1.0
            if gs > 0:
                s0 = sm
            else:
                s1 = sm
        return r0 * y0 / (sm + r0), y1 / (sm + 1.0)
    numer, denom = e0 * y0, e0 * e0 - e1 * e1
    if numer < denom:
        xde = numer / denom
        return e0 * xde, e1 * math.sqrt(max(0.0, 1.0 - xde * xde))
    return e0, 0.0


def _closest_point_scalar(ellipse: Ellipse, p: np.ndarray,
                          iterations: int) -> tuple[np.ndarray, float]:
    """:func:`closest_point_on_ellipse` for one point, in plain floats (no array overhead)."""
    c, s = math.cos(ellipse.angle), math.sin(ellipse.angle)
    dx, dy = float(p[0] - ellipse.center[0]), float(p[1] - ellipse.center[1])
    q0, q1 = c * dx + s * dy, -s * dx + c * dy
    e0, e1 = float(ellipse.axes[0]), float(ellipse.axes[1])
    x0, x1 = _eberly(abs(q0), abs(q1), e0, e1, iterations)
    x0 = math.copysign(x0, q0) if q0 != 0 else x0
    x1 = -x1 if q1 < 0 else x1
    u = ellipse.center[0] + c * x0 - s * x1
    v = ellipse.center[1] + s * x0 + c * x1
    return np.array([u, v]), math.hypot(u - p[0], v - p[1])


def _rms(values: np.ndarray) -> float:
    """``sqrt(mean(values ** 2))`` of a 1-D array (bit for bit, without np.mean's wrapper)."""
    return math.sqrt(float((values ** 2).sum()) / len(values))


def _unwrapped_span(theta: np.ndarray) -> float:
    """``abs(u[-1] - u[0])`` for ``u = np.unwrap(theta)``, bit for bit.

    Where no step reaches pi, ``np.unwrap`` adds only zeros (``u[-1] = theta[-1] + 0.0``),
    so the span is read off the angles directly; otherwise ``np.unwrap`` itself runs.
    """
    t = theta.tolist()  # (a few dozen angles: Python floats beat four NumPy calls)
    if not any(abs(b - a) >= math.pi for a, b in itertools.pairwise(t)):
        return abs(t[-1] - t[0])
    unwrapped = np.unwrap(theta)
    return abs(float(unwrapped[-1]) - float(unwrapped[0]))


def fit_line(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Total least-squares line: (centroid (2,), unit direction (2,), residuals (N,))."""
    c, q, d = _fit_line(np.ascontiguousarray(points, dtype=np.float64))
    return c, d, q @ np.array([-d[1], d[0]])


def principal_direction(centred: np.ndarray) -> np.ndarray:
    """The unit direction of largest spread of centred points (N, 2), shape (2,).

    The major eigenvector of the 2x2 scatter matrix in closed form, at angle
    ``atan2(2 Sxy, Sxx - Syy) / 2`` (the first right singular vector, up to sign).
    """
    return _principal_direction(np.ascontiguousarray(centred, dtype=np.float64))


# Compiled: the pipeline fits a dozen short lines an image, where NumPy's calls cost
# several times the arithmetic. The scatter's sums run in the order in which NumPy's
# ``x @ y`` on a column of an (N, 2) array ran them (OpenBLAS's strided ``ddot``: two
# running sums over groups of four, then the rest into the first), which keeps every
# output as it was when the pipeline's thresholds were set (any order is as accurate),
# and now on every machine, whatever BLAS its NumPy has.
@njit(cache=True, nogil=True)
def _column_dot(q: np.ndarray, a: int, b: int) -> float:
    n = q.shape[0]
    t1 = t2 = 0.0
    i = 0
    while i < (n & -4):
        t1 += q[i, a] * q[i, b] + q[i + 2, a] * q[i + 2, b]
        t2 += q[i + 1, a] * q[i + 1, b] + q[i + 3, a] * q[i + 3, b]
        i += 4
    while i < n:
        t1 += q[i, a] * q[i, b]
        i += 1
    return t1 + t2


@njit(cache=True, nogil=True)
def _principal_direction(q: np.ndarray) -> np.ndarray:
    sxx, syy, sxy = _column_dot(q, 0, 0), _column_dot(q, 1, 1), _column_dot(q, 0, 1)
    th = 0.5 * math.atan2(2.0 * sxy, sxx - syy)
    return np.array([math.cos(th), math.sin(th)])


@njit(cache=True, nogil=True)
def _fit_line(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The centroid, the centred points and the principal direction of :func:`fit_line`
    (the centroid a running sum, as NumPy's ``sum(axis=0)`` over rows)."""
    cx = cy = 0.0
    for i in range(p.shape[0]):
        cx += p[i, 0]
        cy += p[i, 1]
    cx, cy = cx / p.shape[0], cy / p.shape[0]
    q = np.empty(p.shape)
    for i in range(p.shape[0]):  # (loops: array expressions compile for seconds)
        q[i, 0] = p[i, 0] - cx
        q[i, 1] = p[i, 1] - cy
    return np.array([cx, cy]), q, _principal_direction(q)


def spline_tangent(points: np.ndarray, s: np.ndarray, s0: float,
                   noise_px: float = 1.0, degree: int = 2
                   ) -> tuple[np.ndarray, np.ndarray, float]:
    """Smoothing-spline tangent: smoothing splines ``u(s)``, ``v(s)`` of ``degree``.

    FITPACK's smoothing spline (Dierckx 1975, ``scipy.interpolate.splrep``) with the
    smoothing condition ``sum residual^2 <= N noise_px^2`` per coordinate.

    Quadratic by default: over the grasp window's 10-30 samples FITPACK's spline is one
    polynomial piece, and a cubic one bends to follow the samples' 1-2 px wiggles
    where a crossing or a plug's blur moved them (on the bench's ends that the ellipse
    refused, seeds 0-7: median error 0.75 deg cubic, 0.51 quadratic; 12 ends past 5 deg
    against 6).

    Parameters
    ----------
    points : ndarray of shape (N, 2), N >= 5
    s : ndarray of shape (N,)
        Strictly increasing arc lengths of the points.
    s0 : float
        Where to take the tangent.
    noise_px : float
        The expected scatter of the points about the cable's centre line, pixels.
    degree : int
        The splines' degree, 1 to 5 (FITPACK's range).

    Returns
    -------
    point : ndarray of shape (2,)
    direction : ndarray of shape (2,)
        Unit, in the sense of increasing ``s``.
    residual : float
        RMS distance of the points to the splines.
    """
    from scipy.interpolate import splev, splrep

    if not 1 <= degree <= 5:
        raise ValueError(f"degree: must be 1 to 5, got {degree}")
    smooth = len(s) * noise_px ** 2
    tck_u = splrep(s, points[:, 0], k=degree, s=smooth)
    tck_v = splrep(s, points[:, 1], k=degree, s=smooth)
    d = np.array([splev(s0, tck_u, der=1), splev(s0, tck_v, der=1)], dtype=np.float64)
    point = np.array([splev(s0, tck_u), splev(s0, tck_v)], dtype=np.float64)
    res = np.hypot(splev(s, tck_u) - points[:, 0], splev(s, tck_v) - points[:, 1])
    norm = float(np.linalg.norm(d))
    if not np.isfinite(norm) or norm < 1e-12:
        raise ValueError("spline: degenerate tangent")
    return point, d / norm, float(np.sqrt(np.mean(res ** 2)))


def tangent_at(points: np.ndarray, s: np.ndarray, s0: float, query: np.ndarray,
               options: TangentOptions | None = None, *, min_radius_px: float = 0.0
               ) -> Tangent:
    """Stage 6: the cable's direction near ``query`` from the centerline ``points``.

    ``"auto"``: a straight stretch (total least-squares line RMS residual below
    ``straight_tol_px``) gives the line; otherwise an ellipse is fitted and the tangent
    taken at the point on it closest to ``query`` (Eberly); an ellipse that is not
    found, too eccentric, far larger than the points' span, covers too small an arc,
    fits badly or bends at the closest point tighter than ``min_radius_px`` (a cable
    cannot bend tighter than half its width: an ellipse squashed into a needle, whose
    tip lies at the query, is fitted to a path that does not bend there) is replaced by
    a smoothing-spline tangent.

    Parameters
    ----------
    points : ndarray of shape (N, 2), N >= 5
        Centerline points around the grasp location, ordered along the cable.
    s : ndarray of shape (N,)
        Their arc lengths (strictly increasing).
    s0 : float
        The grasp location's arc length.
    query : ndarray of shape (2,)
        The grasp location, ``uv``.
    options : TangentOptions, optional
    min_radius_px : float, optional
        The tightest bend the cable can take (its radius of curvature, pixels).

    Returns
    -------
    Tangent
        ``direction`` points along increasing ``s``.
    """
    opts = options or TangentOptions()
    p = np.ascontiguousarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 5:
        raise ValueError(f"points: need shape (N>=5, 2), got {p.shape}")
    query = np.asarray(query, dtype=np.float64).reshape(2)
    direct = opts.ellipse_method == "direct" and opts.mode in ("auto", "ellipse")
    # (in auto mode a line that fits within the tolerance is taken: no ellipse is fitted)
    (lu, lv, du, dv, res_line, fu, fv, found, cu, cv, ea, eb, angle, rms, span, extent, au,
     av, tu, tv, radius) = _line_and_ellipse(
        p, np.ascontiguousarray(s, dtype=np.float64), float(s0), float(query[0]),
        float(query[1]), direct, float(opts.straight_tol_px) if opts.mode == "auto" else -1.0)
    line = Tangent(point=np.array([lu, lv]), direction=np.array([du, dv]), method="line",
                   residual_px=res_line)

    def spline(note: str, ell: Ellipse | None = None, span: float = float("nan")) -> Tangent:
        try:
            pt, d, res = spline_tangent(p, s, s0)
        except (ValueError, np.linalg.LinAlgError):
            return Tangent(line.point, line.direction, "line", line.residual_px, ell, span,
                           note + "; spline failed")
        return Tangent(pt, d, "spline", res, ell, span, note)

    if opts.mode == "line":
        return line
    if opts.mode == "spline":
        return spline("forced")
    if opts.mode == "auto" and line.residual_px < opts.straight_tol_px:
        return Tangent(line.point, line.direction, "line", line.residual_px,
                       note="straight")
    if direct:  # (the compiled fit, without its wrapper)
        ell = Ellipse(center=np.array([cu, cv]), axes=np.array([ea, eb]), angle=angle) \
            if found else None
    else:
        ell = fit_ellipse(p, opts.ellipse_method)
    if ell is None:
        return spline("no ellipse") if opts.mode == "auto" else \
            Tangent(line.point, line.direction, "line", line.residual_px, None,
                    note="no ellipse")
    if not direct:
        # residual by Sampson's first-order distance |F| / |grad F| and the arc span by
        # the points' eccentric anomaly: both closed-form (Eberly's bisection is for the
        # query)
        rms, span, extent, au, av, tu, tv, radius = _ellipse_stats(
            p, float(ell.center[0]), float(ell.center[1]), float(ell.axes[0]),
            float(ell.axes[1]), float(ell.angle), float(query[0]), float(query[1]))
    if opts.mode == "auto":
        problems = []
        if ell.axes[0] > opts.max_axis_ratio * ell.axes[1]:
            problems.append("axis ratio")
        if ell.axes[0] > opts.max_axis_per_span * extent:
            problems.append("axes far beyond the points")
        if span < opts.min_arc_span_deg:
            problems.append("small arc span")
        if rms > opts.max_residual_px:
            problems.append("residual")
        if radius < min_radius_px:
            problems.append("bends tighter than the cable can")
        if problems:
            return spline("ill-conditioned ellipse: " + ", ".join(problems), ell, span)
    t = np.array([tu, tv])
    if tu * fu + tv * fv < 0:  # along the local sense of s
        t = -t
    return Tangent(point=np.array([au, av]), direction=t, method="ellipse", residual_px=rms,
                   ellipse=ell, arc_span_deg=span)


@njit(cache=True, nogil=True, error_model="numpy")
def _line_and_ellipse(p: np.ndarray, s: np.ndarray, s0: float, qu: float, qv: float,
                      direct: bool, straight_below: float = -1.0):
    """The fits :func:`tangent_at` chooses from, for points (N, 2) with arc lengths ``s``
    and the query ``(qu, qv)`` at ``s0``: the line's point nearest the query, its unit
    direction along the local sense of ``s`` and its RMS residual; that local sense
    ``(fu, fv)``, from the point before ``s0`` to the one after; and with ``direct`` the
    direct ellipse fit (:func:`_direct_fit`: found, centre, semi-axes, angle) with its
    :func:`_ellipse_stats`, NaN where none was fitted (nor where the line's residual is
    below ``straight_below``: the line is taken). Compiled: in NumPy a dozen calls on a
    few dozen points, twice an image per end."""
    n = len(p)
    i = min(max(np.searchsorted(s, s0), 1), n - 1)
    fu = p[min(i + 1, n - 1), 0] - p[max(i - 2, 0), 0]
    fv = p[min(i + 1, n - 1), 1] - p[max(i - 2, 0), 1]
    c, q, d = _fit_line(p)
    acc = 0.0
    for k in range(n):
        r = q[k, 0] * -d[1] + q[k, 1] * d[0]
        acc += r * r
    du, dv = d[0], d[1]
    if du * fu + dv * fv < 0:
        du, dv = -du, -dv
    t = (qu - c[0]) * du + (qv - c[1]) * dv
    line = (c[0] + t * du, c[1] + t * dv, du, dv, math.sqrt(acc / n), fu, fv)
    nan = math.nan
    if not direct or line[4] < straight_below:
        return (*line, False, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan,
                nan)
    found, cu, cv, ea, eb, angle = _direct_fit(p)
    if not found:
        return (*line, False, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan,
                nan)
    return (*line, True, cu, cv, ea, eb, angle,
            *_ellipse_stats(p, cu, cv, ea, eb, angle, qu, qv))


@njit(cache=True, nogil=True, error_model="numpy")
def _ellipse_stats(p: np.ndarray, cu: float, cv: float, a: float, b: float, angle: float,
                   qu: float, qv: float) -> tuple[float, float, float, float, float, float,
                                                  float, float]:
    """What :func:`tangent_at` reads off a fitted ellipse (centre ``(cu, cv)``, semi-axes
    ``a >= b``, ``angle``) for its points (N, 2) and the query ``(qu, qv)``: (Sampson RMS
    residual, the points' arc span in degrees (their eccentric anomaly, unwrapped), the
    points' bounding-box diagonal, the closest point to the query (Eberly's bisection,
    60 steps, :func:`_eberly`), the unit tangent there and the ellipse's radius of
    curvature there).

    Compiled: in NumPy a dozen calls on a few dozen points, and the bisection's sixty
    steps in Python floats.
    """
    c, s = math.cos(angle), math.sin(angle)
    a2, b2 = a * a, b * b
    n = p.shape[0]
    acc = 0.0
    span_corr = 0.0
    first = last = 0.0
    lo_u, lo_v, hi_u, hi_v = p[0, 0], p[0, 1], p[0, 0], p[0, 1]
    for i in range(n):
        du, dv = p[i, 0] - cu, p[i, 1] - cv
        l0, l1 = du * c + dv * s, -du * s + dv * c
        f = l0 * l0 / a2 + l1 * l1 / b2 - 1.0
        grad = 2.0 * math.hypot(l0 / a2, l1 / b2)
        r = f / max(grad, 1e-12)
        acc += r * r
        theta = math.atan2(l1 / b, l0 / a)
        if i == 0:
            first = theta
        else:  # np.unwrap's correction of each step of pi or more
            dd = theta - last
            if abs(dd) >= math.pi:
                ddmod = (dd + math.pi) % (2.0 * math.pi) - math.pi
                if ddmod == -math.pi and dd > 0:
                    ddmod = math.pi
                span_corr += ddmod - dd
        last = theta
        lo_u, hi_u = min(lo_u, p[i, 0]), max(hi_u, p[i, 0])
        lo_v, hi_v = min(lo_v, p[i, 1]), max(hi_v, p[i, 1])
    rms = math.sqrt(acc / n)
    span = math.degrees(abs(last + span_corr - first))
    extent = math.sqrt((hi_u - lo_u) ** 2 + (hi_v - lo_v) ** 2)
    # Eberly's bisection for the query, in the ellipse's frame
    du, dv = qu - cu, qv - cv
    q0, q1 = c * du + s * dv, -s * du + c * dv
    x0, x1 = _eberly(abs(q0), abs(q1), a, b, 60)
    x0 = math.copysign(x0, q0) if q0 != 0 else x0
    x1 = -x1 if q1 < 0 else x1
    at_u = cu + c * x0 - s * x1
    at_v = cv + s * x0 + c * x1
    # the tangent there: the normal (x0 / a^2, x1 / b^2) turned a quarter, into the image
    t0, t1 = -x1 / b2, x0 / a2
    tu, tv = c * t0 - s * t1, s * t0 + c * t1
    norm = math.sqrt(tu * tu + tv * tv)
    # ... and the radius of curvature there: (a^2 sin^2 t + b^2 cos^2 t)^1.5 / (a b) at the
    # eccentric anomaly t, with (x0, x1) = (a cos t, b sin t)
    radius = ((a * x1 / b) ** 2 + (b * x0 / a) ** 2) ** 1.5 / (a * b)
    return rms, span, extent, at_u, at_v, tu / norm, tv / norm, radius
