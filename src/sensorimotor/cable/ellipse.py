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
    if b * b - 4.0 * a * c >= 0.0:
        return None
    # the centre solves 2 Q x = -(D, E) with Q = [[A, B/2], [B/2, C]] (closed form: the
    # discriminant above is -4 det Q < 0, so Q is definite)
    h = b / 2.0
    det = a * c - h * h
    x0, y0 = (-d * c + e * h) / (2.0 * det), (-e * a + d * h) / (2.0 * det)
    if not (math.isfinite(x0) and math.isfinite(y0)):
        return None
    f0 = a * x0 * x0 + b * x0 * y0 + c * y0 * y0 + d * x0 + e * y0 + f
    # Q's eigenvalues and the eigenvector of the one that gives the longer axis
    mean, half_gap = 0.5 * (a + c), math.hypot(0.5 * (a - c), h)
    lams = (mean - half_gap, mean + half_gap)
    if any(lam == 0.0 for lam in lams):
        return None
    sq = [-f0 / lam for lam in lams]
    if not all(math.isfinite(x) and x > 0 for x in sq):
        return None
    i = 0 if sq[0] >= sq[1] else 1
    lam = lams[i]
    # (Q - lam I) v = 0: v = (h, lam - a) or (lam - c, h), the better conditioned
    v1, v2 = (h, lam - a), (lam - c, h)
    major = v1 if math.hypot(*v1) >= math.hypot(*v2) else v2
    angle = 0.0 if major == (0.0, 0.0) else math.atan2(major[1], major[0])
    return Ellipse(center=np.array([x0, y0]),
                   axes=np.array([math.sqrt(sq[i]), math.sqrt(sq[1 - i])]),
                   angle=_half_turn(angle))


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
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 5:
        raise ValueError(f"points: need shape (N>=5, 2), got {p.shape}")
    # (sums over the short axes by hand, bit for bit what mean() and sum(axis=1) give:
    # NumPy's reductions cost more than the arithmetic on these few points)
    mean = p.sum(axis=0) / len(p)
    q = p - mean
    scale = math.sqrt(float((q[:, 0] ** 2 + q[:, 1] ** 2).sum()) / len(p))
    if scale <= 1e-12:
        return None
    x, y = (q / scale).T
    d1 = np.stack([x * x, x * y, y * y], axis=1)
    d2 = np.stack([x, y, np.ones_like(x)], axis=1)
    s1, s2, s3 = d1.T @ d1, d1.T @ d2, d2.T @ d2
    try:
        t = -np.linalg.solve(s3, s2.T)
    except np.linalg.LinAlgError:
        return None
    m = s1 + s2 @ t
    m = np.array([m[2] / 2.0, -m[1], m[0] / 2.0])  # inv(C1) @ m
    try:
        _, vec = np.linalg.eig(m)
    except np.linalg.LinAlgError:
        return None
    vec = np.real(vec)
    cond = 4.0 * vec[0] * vec[2] - vec[1] ** 2
    good = np.flatnonzero(cond > 0)
    if good.size == 0:
        return None
    a1 = vec[:, good[0]]
    ell = ellipse_from_conic(np.concatenate([a1, t @ a1]))
    if ell is None:
        return None
    return Ellipse(center=ell.center * scale + mean, axes=ell.axes * scale, angle=ell.angle)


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


def _closest_point_scalar(ellipse: Ellipse, p: np.ndarray,
                          iterations: int) -> tuple[np.ndarray, float]:
    """:func:`closest_point_on_ellipse` for one point, in plain floats (no array overhead)."""
    c, s = math.cos(ellipse.angle), math.sin(ellipse.angle)
    dx, dy = float(p[0] - ellipse.center[0]), float(p[1] - ellipse.center[1])
    q0, q1 = c * dx + s * dy, -s * dx + c * dy
    e0, e1 = float(ellipse.axes[0]), float(ellipse.axes[1])
    y0, y1 = abs(q0), abs(q1)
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
        x0, x1 = r0 * y0 / (sm + r0), y1 / (sm + 1.0)
    else:
        numer, denom = e0 * y0, e0 * e0 - e1 * e1
        if numer < denom:
            xde = numer / denom
            x0, x1 = e0 * xde, e1 * math.sqrt(max(0.0, 1.0 - xde * xde))
        else:
            x0, x1 = e0, 0.0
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


def _ellipse_tangent(ellipse: Ellipse, point: np.ndarray) -> np.ndarray:
    """Unit tangent of the ellipse at a point on it, shape (2,)."""
    local = (point - ellipse.center) @ ellipse.rotation
    a, b = ellipse.axes
    t = np.array([-local[1] / b ** 2, local[0] / a ** 2])
    t = ellipse.rotation @ t
    return t / np.linalg.norm(t)


def fit_line(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Total least-squares line: (centroid (2,), unit direction (2,), residuals (N,))."""
    p = np.asarray(points, dtype=np.float64)
    c = p.sum(axis=0) / len(p)  # (p.mean(axis=0) bit for bit, without its overhead)
    q = p - c
    d = principal_direction(q)
    return c, d, q @ np.array([-d[1], d[0]])


def principal_direction(centred: np.ndarray) -> np.ndarray:
    """The unit direction of largest spread of centred points (N, 2), shape (2,).

    The major eigenvector of the 2x2 scatter matrix in closed form, at angle
    ``atan2(2 Sxy, Sxx - Syy) / 2`` (the first right singular vector, up to sign).
    """
    x, y = centred[:, 0], centred[:, 1]
    sxx, syy, sxy = float(x @ x), float(y @ y), float(x @ y)
    th = 0.5 * math.atan2(2.0 * sxy, sxx - syy)
    return np.array([math.cos(th), math.sin(th)])


def spline_tangent(points: np.ndarray, s: np.ndarray, s0: float,
                   noise_px: float = 1.0) -> tuple[np.ndarray, np.ndarray, float]:
    """Smoothing-spline tangent: cubic smoothing splines ``u(s)``, ``v(s)``.

    FITPACK's smoothing spline (Dierckx 1975, ``scipy.interpolate.splrep``) with the
    smoothing condition ``sum residual^2 <= N noise_px^2`` per coordinate.

    Parameters
    ----------
    points : ndarray of shape (N, 2), N >= 5
    s : ndarray of shape (N,)
        Strictly increasing arc lengths of the points.
    s0 : float
        Where to take the tangent.
    noise_px : float
        The expected scatter of the points about the cable's centre line, pixels.

    Returns
    -------
    point : ndarray of shape (2,)
    direction : ndarray of shape (2,)
        Unit, in the sense of increasing ``s``.
    residual : float
        RMS distance of the points to the splines.
    """
    from scipy.interpolate import splev, splrep

    smooth = len(s) * noise_px ** 2
    tck_u = splrep(s, points[:, 0], k=3, s=smooth)
    tck_v = splrep(s, points[:, 1], k=3, s=smooth)
    d = np.array([splev(s0, tck_u, der=1), splev(s0, tck_v, der=1)], dtype=np.float64)
    point = np.array([splev(s0, tck_u), splev(s0, tck_v)], dtype=np.float64)
    res = np.hypot(splev(s, tck_u) - points[:, 0], splev(s, tck_v) - points[:, 1])
    norm = float(np.linalg.norm(d))
    if not np.isfinite(norm) or norm < 1e-12:
        raise ValueError("spline: degenerate tangent")
    return point, d / norm, float(np.sqrt(np.mean(res ** 2)))


def tangent_at(points: np.ndarray, s: np.ndarray, s0: float, query: np.ndarray,
               options: TangentOptions | None = None) -> Tangent:
    """Stage 6: the cable's direction near ``query`` from the centerline ``points``.

    ``"auto"``: a straight stretch (total least-squares line RMS residual below
    ``straight_tol_px``) gives the line; otherwise an ellipse is fitted and the tangent
    taken at the point on it closest to ``query`` (Eberly); an ellipse that is not
    found, too eccentric, far larger than the points' span, covers too small an arc or
    fits badly is replaced by a smoothing-spline tangent.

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

    Returns
    -------
    Tangent
        ``direction`` points along increasing ``s``.
    """
    opts = options or TangentOptions()
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 5:
        raise ValueError(f"points: need shape (N>=5, 2), got {p.shape}")
    query = np.asarray(query, dtype=np.float64).reshape(2)
    i = min(max(int(np.searchsorted(s, s0)), 1), len(p) - 1)
    forward = p[min(i + 1, len(p) - 1)] - p[max(i - 2, 0)]  # the local sense of s
    c, d_line, res_line = fit_line(p)
    if np.dot(d_line, forward) < 0:
        d_line = -d_line
    line = Tangent(point=c + np.dot(query - c, d_line) * d_line, direction=d_line,
                   method="line", residual_px=_rms(res_line))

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
    ell = fit_ellipse(p, opts.ellipse_method)
    if ell is None:
        return spline("no ellipse") if opts.mode == "auto" else \
            Tangent(line.point, line.direction, "line", line.residual_px, None,
                    note="no ellipse")
    # residual by Sampson's first-order distance |F| / |grad F| and the arc span by the
    # points' eccentric anomaly: both closed-form (Eberly's bisection is for the query)
    local = (p - ell.center) @ ell.rotation
    a2, b2 = ell.axes[0] ** 2, ell.axes[1] ** 2
    f = local[:, 0] ** 2 / a2 + local[:, 1] ** 2 / b2 - 1.0
    grad = 2.0 * np.hypot(local[:, 0] / a2, local[:, 1] / b2)
    rms = _rms(f / np.maximum(grad, 1e-12))
    theta = np.arctan2(local[:, 1] / ell.axes[1], local[:, 0] / ell.axes[0])
    span = float(np.degrees(_unwrapped_span(theta)))
    extent = float(np.linalg.norm(p.max(axis=0) - p.min(axis=0)))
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
        if problems:
            return spline("ill-conditioned ellipse: " + ", ".join(problems), ell, span)
    at, _ = closest_point_on_ellipse(ell, query)
    t = _ellipse_tangent(ell, at)
    if np.dot(t, forward) < 0:
        t = -t
    return Tangent(point=at, direction=t, method="ellipse", residual_px=rms, ellipse=ell,
                   arc_span_deg=span)
