"""Stages 4, 5 and 7: the ends and their connectors, the grasp points, angles, world pose.

Each end of the trace is examined over its last stretch with dense cross-sections: a
connector is the run of samples from the tip that are wider than the cable or of another
colour (the paper's plugs); its centre is half way along it, on the run's centre line.
The grasp point lies ``grasp_distance_px`` along the centerline behind the connector's
centre (or behind the tip where no connector is seen), and the cable's direction there
comes from :func:`~sensorimotor.cable.ellipse.tangent_at` on re-centred samples around it.

Angles are computed from the direction vector in the image frame: 0 along +u, positive
towards +v (clockwise on screen), undirected in (-90, 90] degrees.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import cv2
import numpy as np
from numba import njit

from sensorimotor.cable.ellipse import (
    Tangent,
    TangentOptions,
    _fit_line,
    _half_turn,
    _principal_direction,
    tangent_at,
)
from sensorimotor.cable.trace import (
    _arc_length,
    _interp_at,
    _kth_smallest,
    _mask_bytes,
    _median_columns,
    _median_value,
    _nearest_runs,
    _resample,
    arc_length,
    cross_sections,
    median,
    resample_polyline,
)

__all__ = [
    "ConnectorEstimate",
    "GraspOptions",
    "GraspPose",
    "angle_difference_deg",
    "find_connector",
    "grasp_tangent",
    "recentre_near_end",
    "undirected_angle_deg",
    "world_pose",
]


@dataclass(frozen=True)
class GraspOptions:
    """Options of the end, connector and grasp-point stages."""

    grasp_distance_px: float = 40.0  # centerline distance from the connector centre (or
    # the end) back to the grasp point, pixels
    fit_radius_px: float = 30.0  # centerline within this arc length of the grasp point
    # is fitted where it is straight, pixels
    curved_fit_radius_px: float = 20.0  # ... and where it bends (a longer stretch spans
    # the straight part behind a plug and the bend after it: no one ellipse), pixels
    sample_spacing_px: float = 2.0  # spacing of the re-centred samples, pixels
    recentre_passes: int = 1  # passes that move the centerline from the tip to past the
    # grasp window onto the cable's middle before the grasp point is measured along it (a
    # trace's coarse chords cut the corner of a hooked end: its arc length came out short
    # and its normals slanted); 0: none
    connector_search_px: float = 80.0  # a connector is looked for this far from each end
    connector_width_factor: float = 1.35  # wider than this many cable widths: connector
    connector_color_distance: float = 45.0  # colour change (largest channel, 0..255)
    # from the cable's median colour that marks a connector
    min_connector_px: float = 4.0  # shortest connector, pixels (and never shorter than
    # the cable is wide)
    max_connector_px: float = 60.0  # longest connector, pixels
    single_width_factor: float = 1.15  # samples around the grasp point whose run is wider
    # than this many of the cable's widths there (+ 1 px) hold a strand beside it and are
    # left out of the tangent fit, where enough stay either side; 0: kept
    min_plug_contrast: float = 0.12  # a plug beyond the mask must differ from the table
    # by at least this share of the cable's own contrast (0..1; simulated plugs show 0.16
    # and more, a wooden table's grain beyond a bare tip 0.04 to 0.10)

    def __post_init__(self) -> None:
        for name in ("grasp_distance_px", "fit_radius_px", "curved_fit_radius_px",
                     "sample_spacing_px",
                     "connector_search_px", "connector_width_factor",
                     "connector_color_distance", "min_connector_px", "max_connector_px",
                     "min_plug_contrast", "single_width_factor"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name}: must be a finite non-negative number, got {value!r}")
        if not isinstance(self.recentre_passes, int) or self.recentre_passes < 0:
            raise ValueError(f"recentre_passes: must be a non-negative int, "
                             f"got {self.recentre_passes!r}")
        if self.fit_radius_px < 2 * self.sample_spacing_px or self.sample_spacing_px <= 0:
            raise ValueError("fit_radius_px: must be at least twice sample_spacing_px (> 0)")


@dataclass(frozen=True)
class ConnectorEstimate:
    """What the end's last stretch shows.

    Attributes
    ----------
    end_uv : ndarray of shape (2,)
        The tip (re-centred across the cable), ``uv``.
    connector_uv : ndarray of shape (2,)
        The connector's centre (NaN where none is seen).
    length_px : float
        The connector's length along the cable (0 without one).
    cue : str
        ``"width"``, ``"colour"``, ``"width+colour"`` or ``""``.
    """

    end_uv: np.ndarray
    connector_uv: np.ndarray
    length_px: float
    cue: str

    @property
    def found(self) -> bool:
        return self.length_px > 0


@dataclass(frozen=True)
class GraspPose:
    """A top-down grasp on the table plane, world frame.

    Attributes
    ----------
    position : ndarray of shape (3,)
        The grasp point on the plane ``z = table_z``, metres.
    yaw : float
        The gripper's closing axis about world z, radians in (-pi/2, pi/2] from +x.
    cable_yaw : float
        The cable's direction about world z, radians in (-pi/2, pi/2] from +x.
    """

    position: np.ndarray
    yaw: float
    cable_yaw: float

    def __post_init__(self) -> None:
        if np.shape(self.position) != (3,):
            raise ValueError("position: must have shape (3,)")

    def to_dict(self) -> dict[str, Any]:
        return {"position": [float(x) for x in self.position], "yaw": float(self.yaw),
                "cable_yaw": float(self.cable_yaw)}


def undirected_angle_deg(direction: np.ndarray) -> float:
    """The image-frame angle of a direction, undirected, in (-90, 90] degrees.

    0 is along +u, positive angles turn towards +v.
    """
    a = math.degrees(math.atan2(float(direction[1]), float(direction[0])))
    while a <= -90.0:
        a += 180.0
    while a > 90.0:
        a -= 180.0
    return a


def angle_difference_deg(a_deg: float | np.ndarray, b_deg: float | np.ndarray) -> np.ndarray:
    """The difference of two undirected angles, in [0, 90] degrees."""
    d = np.mod(np.asarray(a_deg, dtype=np.float64) - b_deg, 180.0)
    return np.minimum(d, 180.0 - d)


def _march_mask(mask: np.ndarray, origin: np.ndarray, direction: np.ndarray,
                limit: float) -> float:
    """How far the mask stays on from ``origin`` along ``direction`` (0.5 px steps)."""
    return _march(_mask_bytes(mask), float(origin[0]), float(origin[1]), float(direction[0]),
                  float(direction[1]), np.arange(0.0, limit + 0.5, 0.5))


@njit(cache=True)
def _march(mask: np.ndarray, x: float, y: float, dx: float, dy: float,
           t: np.ndarray) -> float:
    """:func:`_march_mask` on a uint8 mask, at the steps ``t`` (non-empty).

    Compiled: the march stops at the first off-pixel, a few dozen steps in; NumPy read
    all of them and then searched (a dozen calls on short arrays).
    """
    h, w = mask.shape
    for i in range(len(t)):
        u = math.floor(x + t[i] * dx + 0.5)  # (the nearest pixel, as ``floor(. + 0.5)``)
        v = math.floor(y + t[i] * dy + 0.5)
        if not (0 <= u < w and 0 <= v < h and mask[v, u] != 0):
            return t[i - 1] + 0.25 if i > 0 else 0.0
    return t[-1]


@njit(cache=True, nogil=True)
def _det3(a: float, b: float, c: float, d: float, e: float, f: float, g: float, h: float,
          i: float) -> float:
    """The determinant of the rows (a, b, c), (d, e, f), (g, h, i)."""
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)


@njit(cache=True, nogil=True)
def _fit_parabola(t: np.ndarray, n: np.ndarray) -> tuple[float, float, float]:
    """Least-squares ``n = q2 t^2 + q1 t + q0`` (``np.polyfit(t, n, 2)`` by its normal
    equations on ``t`` scaled to [-1, 1], solved by Cramer's rule); through fewer than
    three distinct ``t``, the least-squares line (``q2 = 0``)."""
    scale = np.abs(t).max() or 1.0
    s0 = float(t.size)
    s1 = s2 = s3 = s4 = b0 = b1 = b2 = 0.0
    for k in range(t.size):
        x = t[k] / scale
        x2 = x * x
        s1 += x
        s2 += x2
        s3 += x2 * x
        s4 += x2 * x2
        b0 += n[k]
        b1 += x * n[k]
        b2 += x2 * n[k]
    # the matrix ((s4, s3, s2), (s3, s2, s1), (s2, s1, s0)); each unknown's determinant
    # with the right-hand side (b2, b1, b0) in its column
    det = _det3(s4, s3, s2, s3, s2, s1, s2, s1, s0)
    if abs(det) < 1e-12 * max(1.0, s4) ** 3:
        # fewer than three distinct t: no parabola is fixed, the least-squares line is
        # (NumPy's polyfit gave LAPACK's least-norm parabola, whose solver costs Numba
        # seconds to compile)
        den = s0 * s2 - s1 * s1
        if den <= 1e-12 * max(1.0, s2) * s0:  # one t: a constant
            return 0.0, 0.0, b0 / s0
        return 0.0, (s0 * b1 - s1 * b0) / den / scale, (s2 * b0 - s1 * b1) / den
    q2 = _det3(b2, s3, s2, b1, s2, s1, b0, s1, s0) / det
    q1 = _det3(s4, b2, s2, s3, b1, s1, s2, b0, s0) / det
    q0 = _det3(s4, s3, b2, s3, s2, b1, s2, s1, b0) / det
    return q2 / scale ** 2, q1 / scale, q0


def _share(flags: np.ndarray) -> float:
    """The share of true flags in a non-empty bool array (``flags.mean()`` bit for bit,
    without np.mean's wrapper: a count over the size, both exact in float64)."""
    return np.count_nonzero(flags) / flags.size


def _largest_gap(a: np.ndarray, b: np.ndarray) -> float:
    """``np.max(np.abs(a - b))`` of two colours (3 channels) in Python floats: the same
    float64 arithmetic, without NumPy's per-call cost on three values."""
    return max(abs(x - y) for x, y in zip(a.tolist(), b.tolist(), strict=True))


def _channel_max(values: np.ndarray) -> np.ndarray:
    """The largest of three channels, (N, 3) -> (N,): two maxima of columns (``np.max``
    over a 3-long last axis runs a strided reduction per row, several times slower)."""
    return np.maximum(np.maximum(values[:, 0], values[:, 1]), values[:, 2])


def _bilinear_colour(image: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Bilinear BGR samples of an 8-bit image at ``uv`` points (N, 2), shape (N, 3):
    ``cv2.remap(image, u, v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)`` of the
    points as float32, in float64 (:func:`_remap_colour`)."""
    pts = np.ascontiguousarray(pts, dtype=np.float64)
    out, done = _remap_colour(np.ascontiguousarray(image), pts)
    return out if done else _remap_colour_opencv(image, pts)


def _remap_colour_opencv(image: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """:func:`_bilinear_colour` by OpenCV (points NaN or beyond 1e7 px)."""
    mx = np.ascontiguousarray(pts[:, 0], dtype=np.float32).reshape(1, -1)
    my = np.ascontiguousarray(pts[:, 1], dtype=np.float32).reshape(1, -1)
    return cv2.remap(image, mx, my, cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_REPLICATE)[0].astype(np.float64)


@njit(cache=True, nogil=True)
def _remap_colour(image: np.ndarray, pts: np.ndarray) -> tuple[np.ndarray, bool]:
    """:func:`_bilinear_colour` of a C-ordered 8-bit BGR image, bit for bit as OpenCV 5's
    remap, and True; False (and nothing sampled) where a point is NaN or beyond 1e7 px.

    OpenCV 5 interpolates in float32 with fused multiply-adds: along both rows
    ``p0 = fma(fx, b - a, a)``, then ``fma(fy, p1 - p0, p0)``, rounded half to even,
    ``fx`` and ``fy`` the fractions of the float32 coordinates, the four neighbours
    clamped into the picture (its replicated border). Each such product and sum is
    exact in float64 (a product of two floats has at most 48 bits, and the terms lie
    within 2^8 and 2^-40), so one rounding to float32 gives the fused operation's.
    (Checked against cv2.remap on 7.2 million samples inside and 30 000 about the
    border, none different.) Compiled: cv2.remap's set-up took some 20 us a call for
    the few dozen points here; for thousands of points OpenCV's SIMD loop is faster.
    """
    h, w = image.shape[:2]
    n = len(pts)
    out = np.empty((n, 3))
    for i in range(n):
        fx, fy = np.float32(pts[i, 0]), np.float32(pts[i, 1])
        if not (abs(fx) < 1e7 and abs(fy) < 1e7):
            return out, False
        x0, y0 = math.floor(fx), math.floor(fy)
        wx, wy = float(fx - np.float32(x0)), float(fy - np.float32(y0))
        xa, xb = min(max(x0, 0), w - 1), min(max(x0 + 1, 0), w - 1)
        ya, yb = min(max(y0, 0), h - 1), min(max(y0 + 1, 0), h - 1)
        for c in range(3):
            a, b = np.float32(image[ya, xa, c]), np.float32(image[ya, xb, c])
            d, e = np.float32(image[yb, xa, c]), np.float32(image[yb, xb, c])
            p0 = np.float32(wx * float(b - a) + float(a))
            p1 = np.float32(wx * float(e - d) + float(d))
            p = np.float32(wy * float(np.float32(p1 - p0)) + float(p0))
            out[i, c] = np.rint(p)
    return out, True


@njit(cache=True)
def _bilinear(image: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Bilinear samples of a 2-D image at ``uv`` points (N, 2); 0 where a neighbour is
    outside.

    Compiled: the four neighbours of a hundred-odd points took a dozen NumPy calls
    (masks, flat indices, four gathers, the weighted sum); the same products in the
    same order here, point by point.
    """
    h, w = image.shape
    out = np.zeros(len(pts))
    for i in range(len(pts)):
        u, v = pts[i, 0], pts[i, 1]
        u0, v0 = math.floor(u), math.floor(v)
        if u0 >= 0 and v0 >= 0 and u0 + 1 < w and v0 + 1 < h:
            fu, fv = u - u0, v - v0
            gu, gv = 1 - fu, 1 - fv
            out[i] = (gu * gv * float(image[v0, u0]) + fu * gv * float(image[v0, u0 + 1])
                      + gu * fv * float(image[v0 + 1, u0])
                      + fu * fv * float(image[v0 + 1, u0 + 1]))
    return out


def _edge_along(score: np.ndarray, origin: np.ndarray, direction: np.ndarray,
                reach: float) -> float:
    """Refine where the cable ends along a ray: its last half-contrast crossing.

    The plateau is the median score on the ray before ``reach - 2``; the tip is where
    the score, sampled every 0.25 px up to ``reach + 2``, last falls below half of it
    (linear interpolation), or ``reach`` where it never rises above.
    """
    return _edge_along_kernel(np.ascontiguousarray(score), float(origin[0]), float(origin[1]),
                              float(direction[0]), float(direction[1]), float(reach))


@njit(cache=True, nogil=True)
def _edge_along_kernel(score: np.ndarray, ox: float, oy: float, dx: float, dy: float,
                       reach: float) -> float:
    """:func:`_edge_along` (compiled: it ran a dozen NumPy calls, 30 us, an end)."""
    t = np.arange(0.0, reach + 2.0, 0.25)
    pts = np.empty((len(t), 2))
    for i in range(len(t)):
        pts[i, 0] = ox + t[i] * dx
        pts[i, 1] = oy + t[i] * dy
    vals = _bilinear(score, pts)
    # (``t[i]`` is ``i / 4`` exactly: the samples with ``t <= x`` are the first
    # ``floor(4 x) + 1``)
    inner = vals[:math.floor(4.0 * max(reach - 2.0, 0.5)) + 1]
    if inner.size == 0:
        return reach
    half = 0.5 * _median_value(inner)
    i = len(vals) - 1
    while i >= 0 and not vals[i] >= half:
        i -= 1
    if half <= 0 or i < 0 or i + 1 >= len(t):
        return reach
    v0, v1 = vals[i], vals[i + 1]
    f = (v0 - half) / (v0 - v1) if v0 != v1 else 0.0
    return t[i] + f * (t[i + 1] - t[i])


@functools.lru_cache(maxsize=16)
def _plane_design(n_a: int, n_l: int, far: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The border pixels :func:`_table_residual` fits: (flat indices ``i L + j``,
    design (K, 3)) (flat: one ``take`` reads them, cheaper than indexing by rows and
    columns); ``far``: the last three columns too."""
    border = np.zeros((n_a, n_l), dtype=bool)
    border[:3] = border[-3:] = True
    if far:
        border[:, -3:] = True
    ii, jj = np.nonzero(border)
    design = np.stack([np.ones(ii.size), ii / n_a, jj / n_l], axis=1)
    flat = ii * n_l + jj
    for arr in (flat, design):
        arr.setflags(write=False)
    return flat, design


@functools.lru_cache(maxsize=16)
def _plane_ramps(n_a: int, n_l: int) -> tuple[np.ndarray, np.ndarray]:
    """The plane's row and column coordinates, float32 ``i / A`` (A,) and ``j / L`` (L,)."""
    ramps = (np.arange(n_a, dtype=np.float32) / n_a, np.arange(n_l, dtype=np.float32) / n_l)
    for arr in ramps:
        arr.setflags(write=False)
    return ramps


def _table_residual(patch: np.ndarray, row: int, cable: np.ndarray | None = None,
                    far: bool = True) -> tuple[np.ndarray, np.ndarray, float]:
    """How far a patch's colours lie from the table's, a plane per channel fitted to
    the patch's border.

    Least squares over the patch's outer three rows on both sides and (``far``) its
    last three columns, once more without the samples more than three median deviations
    off (another strand of cable, a plug crossing the border). A plane, not one colour:
    the light, shadows and the table's own clouding vary over a patch several plug
    lengths across, by more than a faint plug stands out.

    Parameters
    ----------
    patch : ndarray of uint8 or float32, shape (A, L, 3)
    row : int
        The row whose first pixel's table colour is returned.
    cable : ndarray of bool, shape (A, L), optional
        Pixels on (or next to) the cable's mask: other stretches of the cable crossing the
        border are left out of the fit where at least a quarter of the border is left
        (a loop beside a plug may cover more than half of it, beyond what the median
        deviations reject).
    far : bool
        Fit the last three columns too (not where the patch may end on the plug).

    Returns
    -------
    dist : ndarray of float32, shape (A, L)
        The largest per-channel absolute difference from the plane.
    table : ndarray of shape (3,)
        The plane's colour at ``(row, 0)``.
    noise : float
        The median of ``dist`` over the border: how well the plane fits the table.
    """
    n_a, n_l = patch.shape[:2]
    flat, design = _plane_design(n_a, n_l, far)
    has_cable = cable is not None
    on_cable = np.ascontiguousarray(cable, dtype=np.bool_) if has_cable else \
        np.zeros((1, 1), np.bool_)
    return _residual_to_plane(np.ascontiguousarray(patch), row, on_cable, has_cable, flat,
                              design, *_plane_ramps(n_a, n_l))


@njit(cache=True, nogil=True)
def _residual_to_plane(patch: np.ndarray, row: int, cable: np.ndarray, has_cable: bool,
                       flat: np.ndarray, design: np.ndarray, ramp_a: np.ndarray,
                       ramp_l: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """:func:`_table_residual` of a patch (A, L, 3), C-ordered, 8-bit or float;
    ``cable`` (A, L) where ``has_cable``. The border pixels off the cable in the order of
    ``flat``, the planes (:func:`_plane_fit`), the distance (:func:`_plane_distance`) and
    the median of it over the pixels fitted: as the NumPy code around those kernels gave
    them.

    Compiled: the gathers and the calls between the kernels cost 50 us a patch.
    """
    n_a, n_l = patch.shape[:2]
    k = len(flat)
    keep = np.ones(k, np.bool_)
    n_table = k
    if has_cable:
        for i in range(k):
            keep[i] = not cable[flat[i] // n_l, flat[i] % n_l]
        n_table = 0
        for i in range(k):
            n_table += keep[i]
        if not (0.25 * k <= n_table < k):
            keep[:] = True
            n_table = k
    used = np.empty(n_table, np.int64)
    rows = np.empty((n_table, 3))
    values = np.empty((n_table, 3), patch.dtype)
    m = 0
    for i in range(k):
        if keep[i]:
            used[m] = flat[i]
            a, b = flat[i] // n_l, flat[i] % n_l
            for c in range(3):
                rows[m, c] = design[i, c]
                values[m, c] = patch[a, b, c]
            m += 1
    coef = _plane_fit(values, rows)
    dist = _plane_distance(patch, coef.astype(np.float32), ramp_a, ramp_l)
    table = np.empty(3)
    for c in range(3):
        table[c] = coef[0, c] + (row / n_a) * coef[1, c]
    border = np.empty(n_table, np.float32)
    for i in range(n_table):
        border[i] = dist[used[i] // n_l, used[i] % n_l]
    return dist, table, _median_value(border)


@njit(cache=True, nogil=True)
def _solve3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x = b`` for a 3x3 ``a`` and (3, m) ``b``: Gaussian elimination with partial
    pivoting (LAPACK's ``gesv`` in three rows); NaN where ``a`` is singular."""
    a, b = a.copy(), b.copy()
    for col in range(3):
        piv = col
        for r in range(col + 1, 3):
            if abs(a[r, col]) > abs(a[piv, col]):
                piv = r
        if a[piv, col] == 0.0:
            return np.full(b.shape, np.nan)
        if piv != col:
            for k in range(3):
                a[col, k], a[piv, k] = a[piv, k], a[col, k]
            for k in range(b.shape[1]):
                b[col, k], b[piv, k] = b[piv, k], b[col, k]
        for r in range(col + 1, 3):
            f = a[r, col] / a[col, col]
            for k in range(col, 3):
                a[r, k] -= f * a[col, k]
            for k in range(b.shape[1]):
                b[r, k] -= f * b[col, k]
    x = np.empty(b.shape)
    for k in range(b.shape[1]):
        for r in range(2, -1, -1):
            t = b[r, k]
            for j in range(r + 1, 3):
                t -= a[r, j] * x[j, k]
            x[r, k] = t / a[r, r]
    return x


@njit(cache=True, nogil=True)
def _plane_fit(values: np.ndarray, design: np.ndarray) -> np.ndarray:
    """The planes of :func:`_table_residual`, (3, 3) a column per channel: least squares
    by the normal equations over the (K, 3) ``design`` rows and (K, 3) ``values``, once
    more without the samples whose largest channel residual exceeds 3 (median + 0.5).

    Compiled: NumPy's dozen calls over a few hundred rows cost five times the work.
    """
    n = values.shape[0]
    coef = np.zeros((3, 3))
    res = np.empty(n)
    keep = np.ones(n, dtype=np.bool_)
    g = np.empty((3, 3))
    r = np.empty((3, 3))
    for rnd in range(2):
        # the sums in scalars (in the arrays, every += went through memory: three times
        # the time); g is symmetric, each product the same either way round
        g00 = g01 = g02 = g11 = g12 = g22 = 0.0
        r00 = r01 = r02 = r10 = r11 = r12 = r20 = r21 = r22 = 0.0
        for i in range(n):
            if not keep[i]:
                continue
            a0, a1, a2 = design[i, 0], design[i, 1], design[i, 2]
            v0, v1, v2 = float(values[i, 0]), float(values[i, 1]), float(values[i, 2])
            g00 += a0 * a0
            g01 += a0 * a1
            g02 += a0 * a2
            g11 += a1 * a1
            g12 += a1 * a2
            g22 += a2 * a2
            r00 += a0 * v0
            r01 += a0 * v1
            r02 += a0 * v2
            r10 += a1 * v0
            r11 += a1 * v1
            r12 += a1 * v2
            r20 += a2 * v0
            r21 += a2 * v1
            r22 += a2 * v2
        g[0, 0], g[0, 1], g[0, 2] = g00, g01, g02
        g[1, 0], g[1, 1], g[1, 2] = g01, g11, g12
        g[2, 0], g[2, 1], g[2, 2] = g02, g12, g22
        r[0, 0], r[0, 1], r[0, 2] = r00, r01, r02
        r[1, 0], r[1, 1], r[1, 2] = r10, r11, r12
        r[2, 0], r[2, 1], r[2, 2] = r20, r21, r22
        coef = _solve3(g, r)
        if rnd == 1:
            break
        for i in range(n):
            most = 0.0
            for k in range(3):
                fit = design[i, 0] * coef[0, k] + design[i, 1] * coef[1, k] \
                    + design[i, 2] * coef[2, k]
                most = max(most, abs(values[i, k] - fit))
            res[i] = most
        level = 3.0 * (_median_value(res) + 0.5)
        for i in range(n):
            keep[i] = res[i] <= level
    return coef


@njit(cache=True)
def _plane_distance(patch: np.ndarray, c: np.ndarray, ramp_a: np.ndarray,
                    ramp_l: np.ndarray) -> np.ndarray:
    """The largest per-channel ``|patch - plane|`` of :func:`_table_residual`, float32
    as ``((patch - c0) - (i/A) c1) - (j/L) c2`` per channel (``c``: (3, 3) float32, a
    column per channel; the ramps ``i/A`` and ``j/L``).

    Compiled: one pass over the patch, where NumPy took a dozen over it (every step
    rounded to float32 as NumPy's in-place float32 arithmetic was).
    """
    n_a, n_l = patch.shape[:2]
    dist = np.empty((n_a, n_l), dtype=np.float32)
    for i in range(n_a):
        for j in range(n_l):
            most = np.float32(0.0)
            for k in range(3):
                diff = np.float32(patch[i, j, k]) - c[0, k]
                diff = diff - ramp_a[i] * c[1, k]
                diff = abs(diff - ramp_l[j] * c[2, k])
                if k == 0 or diff > most:
                    most = diff
            dist[i, j] = most
    return dist


def _face_after(profile: np.ndarray, plateau: float, last: int, width: float,
                first: int | None = None) -> int | None:
    """The sample of a plug's far face in a contrast ``profile`` along its axis: the
    last sample at 3/4 of the ``plateau`` or more, searched back from ``last`` (not
    before ``first``) and on while the contrast stays up, where the first sample below
    1/4 follows within ``max(4, 0.75 width)``; ``None`` where none does (or the profile
    ends first: a shade of the table running on along the axis)."""
    k = last
    if first is not None:
        while k > first and profile[k] < 0.75 * plateau:
            k -= 1
    while k + 1 < len(profile) and profile[k + 1] >= 0.75 * plateau:
        k += 1
    f = k + 1
    while f < len(profile) and profile[f] >= 0.25 * plateau:
        f += 1
    if f - k > max(4.0, 0.75 * width) or f >= len(profile):
        return None
    return k


@njit(cache=True, nogil=True)
def _sharp_step(profile: np.ndarray, start: int, stop: int, shortest: float,
                width: float) -> int:
    """The first sharp fall in ``profile[start:stop]``, at least ``shortest`` samples in:
    the index just past a sample at 3/4 or more of the median before it, where within
    ``max(3, 0.5 width)`` samples (an object's edge, blurred by a pixel or two) the
    profile falls below 0.4 of that median and then stays there for a cable's width
    (all samples but one); -1 where there is none.

    Compiled: a median of the growing run for every sample took 0.3 ms a call in NumPy.
    """
    reach = max(3, math.ceil(0.5 * width))
    hold = max(3, math.ceil(width))
    for k in range(start + math.ceil(shortest) - 1, stop - 1):
        level = _median_value(profile[start:k + 1])
        if profile[k] < 0.75 * level:
            continue
        for f in range(k + 1, min(k + 1 + reach, len(profile))):
            if profile[f] < 0.4 * level:
                break
        else:
            continue
        if f + hold <= len(profile):
            # (the largest but one: a single sample of noise, JPEG's on a cable washed
            # out by strong light, does not lift the level behind the fall)
            most = second = -math.inf
            for m in range(f, f + hold):  # (a loop: a slice's max compiles for long)
                if profile[m] > most:
                    most, second = profile[m], most
                elif profile[m] > second:
                    second = profile[m]
            if second < 0.4 * level:
                return k + 1
    return -1


@njit(cache=True)
def _patch_grid(x: float, y: float, ax: float, ay: float, length: int, half: int, w: int,
                h: int, below: int = -1) -> tuple[np.ndarray, np.ndarray, bool]:
    """The sample grid of :func:`_plug_beyond`'s patch, (below + half + 1, length + 1)
    float32 maps for ``cv2.remap``: ``(x, y) + j (ax, ay) + i (-ay, ax)`` for ``j`` along
    and ``i`` in ``-below..half`` across (in float64, in that order, then rounded;
    ``below`` -1: ``half``), and whether all of it lies in a ``w`` by ``h`` picture.

    Compiled: one pass over the grid, where NumPy took a dozen.
    """
    if below < 0:
        below = half
    mx = np.empty((below + half + 1, length + 1), dtype=np.float32)
    my = np.empty((below + half + 1, length + 1), dtype=np.float32)
    inside = True
    for i in range(below + half + 1):
        a = float(i - below)
        for j in range(length + 1):
            mx[i, j] = x + j * ax + a * -ay
            my[i, j] = y + j * ay + a * ax
            if mx[i, j] < 0 or mx[i, j] > w - 1 or my[i, j] < 0 or my[i, j] > h - 1:
                inside = False
    return mx, my, inside


@njit(cache=True, nogil=True)
def _cable_near(mask: np.ndarray, mx: np.ndarray, my: np.ndarray) -> np.ndarray:
    """The 0/1 bytes ``mask`` at the nearest pixels of the grid ``mx, my`` (inside the
    picture), dilated by a 5x5 square, as bool: ``cv2.dilate(cv2.remap(mask, mx, my,
    cv2.INTER_NEAREST), np.ones((5, 5), np.uint8)).astype(bool)`` bit for bit (OpenCV 5
    takes the rounded coordinate, half to even; the dilation's default border leaves
    the pixels outside the patch out).

    Compiled: the two OpenCV calls took some 30 us a patch, most of it their set-up;
    this takes 12 us. (Its bilinear remap of the colours stays OpenCV's: one compiled
    here, converting every sample to float, took longer.)
    """
    n_a, n_l = mx.shape
    near = np.zeros((n_a, n_l + 4), np.uint8)  # (two columns of 0 each side: the border)
    for i in range(n_a):
        for j in range(n_l):
            near[i, j + 2] = mask[int(np.rint(my[i, j])), int(np.rint(mx[i, j]))]
    along = np.zeros((n_a + 4, n_l), np.uint8)  # the dilation along the rows (two rows
    # of 0 above and below), then across them: loops of whole rows, which vectorise
    for i in range(n_a):
        src, dst = near[i], along[i + 2]
        for j in range(n_l):
            dst[j] = src[j] | src[j + 1] | src[j + 2] | src[j + 3] | src[j + 4]
    cable = np.empty((n_a, n_l), np.bool_)
    for i in range(n_a):
        a0, a1, a2, a3, a4 = along[i], along[i + 1], along[i + 2], along[i + 3], along[i + 4]
        row = cable[i]
        for j in range(n_l):
            row[j] = (a0[j] | a1[j] | a2[j] | a3[j] | a4[j]) != 0
    return cable


@njit(cache=True, nogil=True)
def _room(tx: float, ty: float, ax: float, ay: float, w: int, h: int, want: int, side: int,
          sgn: int) -> float:
    """How far along the axis (up to ``want``) the row of :func:`_plug_beyond`'s patch
    ``side`` px off it on the normal's ``sgn`` side stays in a ``w`` by ``h`` picture;
    -1 where its first pixel is outside."""
    x0, y0 = tx + sgn * side * -ay, ty + sgn * side * ax
    if not (0 <= x0 <= w - 1 and 0 <= y0 <= h - 1):
        return -1.0
    most = float(want)
    for c, d, hi in ((x0, ax, w - 1), (y0, ay, h - 1)):
        if d > 1e-9:
            most = min(most, (hi - c) / d)
        elif d < -1e-9:
            most = min(most, -c / d)
    return most


@njit(cache=True, nogil=True)
def _one_sided(tx: float, ty: float, ax: float, ay: float, w: int, h: int, want: int,
               wide: int, least: int) -> tuple[int, int, int]:
    """The look-ahead of :func:`_plug_beyond` beside a border: ``(half, below, length)``
    with one side ``wide`` rows across and the other narrowed (not under ``least``) to
    reach the furthest along the axis, up to ``want`` samples; length 0 where no such
    patch holds the tip's row."""
    best_half, best_below, best_length = wide, wide, 0
    for sgn in (-1, 1):  # the side that narrows: -1 the rows below the axis
        far = _room(tx, ty, ax, ay, w, h, want, wide, -sgn)
        if far < 0:
            continue
        for side in range(wide, least - 1, -1):
            near = _room(tx, ty, ax, ay, w, h, want, side, sgn)
            if near < 0:
                continue
            length = int(max(0.0, min(far, near) - 1.0)) if min(far, near) < want else want
            if length > best_length:
                if sgn < 0:
                    best_half, best_below, best_length = wide, side, length
                else:
                    best_half, best_below, best_length = side, wide, length
            if length >= want:
                break
    return best_half, best_below, best_length


@njit(cache=True, nogil=True)
def _look_ahead(tx: float, ty: float, ax: float, ay: float, w: int, h: int, want: int,
                width: float, least: float) -> tuple[int, int, int]:
    """The patch of :func:`_plug_beyond` past the tip ``(tx, ty)`` along the unit axis
    ``(ax, ay)``: ``(half, below, length)``, its rows on the normal's positive and
    negative sides and its samples along the axis; length -1 where none is ``least``
    long.

    The look-ahead, ``want`` samples, is shortened to stay inside the picture; where
    that cuts it short, a narrower one (the table 2 widths beside the axis, not 3) may
    reach further: a plug lying slanted towards the border ran out of its look-ahead
    before its far face, one along the border within 3 widths of it had none. Where
    neither is ``least`` long (a plug lying along the border, within two widths of it),
    the side towards the border is narrowed to what fits (at least a width and 2 px: a
    plug's half width and some table), the other side as wide as before.
    """
    half, length = -1, -1
    for half_try in (math.ceil(3.0 * width) + 2, math.ceil(2.0 * width) + 2):
        length_try = want
        fits = True
        for sgn in (-1, 1):
            x = tx + length_try * ax + sgn * half_try * -ay
            y = ty + length_try * ay + sgn * half_try * ax
            fits = fits and 0 <= x <= w - 1 and 0 <= y <= h - 1
        if not fits:  # cut to where both edge rows leave the picture
            room, found = 0.0, False
            for sgn in (-1, 1):
                x0, y0 = tx + sgn * half_try * -ay, ty + sgn * half_try * ax
                for c, d, hi in ((x0, ax, w - 1), (y0, ay, h - 1)):
                    r = 0.0
                    if d > 1e-9:
                        r = (hi - c) / d
                    elif d < -1e-9:
                        r = -c / d
                    else:
                        continue
                    room = r if not found else min(room, r)
                    found = True
            if found:
                length_try = int(max(0.0, room - 1.0))
        for sgn in (-1, 1):
            x, y = tx + sgn * half_try * -ay, ty + sgn * half_try * ax
            if not (0 <= x <= w - 1 and 0 <= y <= h - 1):
                length_try = 0  # the tip itself lies too close to the border
        if length_try > length:
            half, length = half_try, length_try
        if length >= want:
            break
    below = half  # the rows on the normal's negative side
    if length < least:
        half, below, length = _one_sided(tx, ty, ax, ay, w, h, want,
                                         math.ceil(2.0 * width) + 2, math.ceil(width) + 2)
        if length < least:
            return half, below, -1
    return half, below, length


def _plug_beyond(image: np.ndarray, tip: np.ndarray, axis: np.ndarray, width: float,
                 opts: GraspOptions, cable_color: np.ndarray | None = None,
                 mask: np.ndarray | None = None, beat: int = 0) -> ConnectorEstimate | None:
    """A plug that the cable's mask missed (e.g. dark where the cable is light), just
    beyond the tip along the end's axis: a stretch, starting at the tip, of pixels that
    differ from the table around them and span at least the cable's width across.
    The table around it is fitted off the cable's ``mask`` (dilated by 2 px) where given.
    ``beat``: look once more, one side narrowed (:func:`_one_sided`), where that reaches
    further than ``beat`` samples (a plug ran on to the end of a look-ahead that long).
    """
    want = math.ceil(min(opts.max_connector_px, 5.0 * width + 10.0))
    h, w = image.shape[:2]
    tx, ty, ax, ay = float(tip[0]), float(tip[1]), float(axis[0]), float(axis[1])
    if beat:
        half, below, length = _one_sided(tx, ty, ax, ay, w, h, want,
                                         math.ceil(2.0 * width) + 2, math.ceil(width) + 2)
        if length <= beat:
            return None
    else:
        half, below, length = _look_ahead(tx, ty, ax, ay, w, h, want, float(width),
                                          max(opts.min_connector_px, width) + 2)
        if length < 0:
            return None
    nrm = np.array([-axis[1], axis[0]])
    mx, my, inside_all = _patch_grid(tx, ty, ax, ay, length, half, w, h, below)
    if not inside_all:
        return None  # the tip itself is too close to the border
    patch = cv2.remap(image, mx, my, cv2.INTER_LINEAR)  # (uint8: the residual converts)
    cable = None
    if mask is not None:
        cable = _cable_near(mask.view(np.uint8) if mask.dtype == np.bool_ else
                            (mask != 0).view(np.uint8), mx, my)
    centre = below  # the row on the end's axis
    # (a look-ahead cut short by the picture's border may end on the plug: its last
    # columns are then no table)
    dist, table, noise = _table_residual(patch, centre, cable, length >= want)
    noise += 1.0
    level = 0.25 * opts.connector_color_distance
    contrast = 0.0
    if cable_color is not None:  # in dim light every contrast shrinks alike
        # (the float32 colour widened as NumPy widens it)
        contrast = _largest_gap(np.asarray(cable_color, dtype=np.float32), table)
        level = min(level, 0.4 * contrast)
    # a plug's lighter ridge may come close to the table's colour: close gaps across
    # the axis up to about half a cable width, so the runs span the whole plug
    gap = max(3, math.ceil(0.6 * width) | 1)
    # the plug: the longest run of plug-like columns that starts within the blurred seam
    # between cable and plug (where their colours mix into the table's), seam included
    seam = max(3, math.ceil(0.75 * width))
    shortest = max(opts.min_connector_px, width)
    low = max(level, 3.0 * noise)
    # where the table's clouding beside a plug departs from the plane by more than that
    # threshold, the plug's runs reach the patch's sides: once more at half the contrast
    # on the axis just past the tip (where a plug would be), where that is higher, and
    # then only off the cable's mask (another strand of it crossing the axis past a bare
    # tip, cut across the patch at the low threshold, leaves a plug-like run at a high one)
    near = dist[centre, :math.ceil(shortest)]
    high = 0.5 * float(median(near)) if near.size and cable is not None else 0.0
    # ran_out: a plug-like run on to the look-ahead's end
    found, ran_out, best, n_runs, lo_all, hi_all = _plug_run(
        dist, centre, cable if cable is not None else np.zeros((1, 1), np.bool_),
        low, high, gap, 0.6 * width, seam, shortest)
    if not found:
        # none: where a run reached the end of a look-ahead cut short by the picture's
        # border, a plug may lie beyond it, towards the border (with the plane's fit to
        # the sides only, on bench seeds 0-15 one end mended, none broken)
        if ran_out and not beat and length < want:
            return _plug_beyond(image, tip, axis, width, opts, cable_color, mask, length)
        return None
    runs = list(zip(lo_all[best - n_runs:best].tolist(), hi_all[best - n_runs:best].tolist(),
                    strict=True))
    # the plug's far face where its contrast on the axis falls to half its plateau (the
    # low threshold above widens a blurred plug by a pixel or two)
    # (read across a band half a cable wide each side of the axis, its upper quartile:
    # a plug's highlight along its axis may match the table's colour, its flanks not)
    band = max(1, round(0.5 * width))
    rows = np.sort(dist[centre - band:centre + band + 1], axis=0)
    profile = rows[(3 * (rows.shape[0] - 1)) // 4]
    plateau = float(median(profile[best - len(runs):best]))
    # a plug is an object: its far face is an edge, blurred by a pixel or two, where the
    # table's soft shading (which a plane does not model) fades out over many pixels
    if _face_after(profile, plateau, best - 1, width, best - len(runs)) is None:
        # none where the plug-like run ends: a streak of the table's texture, bright under
        # strong light, may run on along the axis past the plug; the plug's far face is
        # then a sharp step at most where the run ends, down to the streak's fainter level
        cut = _sharp_step(profile, best - len(runs), best, max(opts.min_connector_px, width),
                          width)
        if cut < 0:
            return None
        runs = runs[:cut - (best - len(runs))]
        best = cut
        span = float(best)
        plateau = float(median(profile[best - len(runs):best]))
    # a plug stands out from the table like a cable does; the grain of a wooden table
    # beyond a bare tip passes the low threshold above but stays faint beside the cable
    if plateau < opts.min_plug_contrast * contrast:
        return None
    j = best - 1
    while j + 1 < len(profile) and profile[j + 1] >= 0.5 * plateau:
        j += 1
    while j > best - len(runs) and profile[j] < 0.5 * plateau:
        j -= 1
    if j + 1 < len(profile) and profile[j] > profile[j + 1]:
        span = j + float((profile[j] - 0.5 * plateau) / (profile[j] - profile[j + 1]))
    # the plug's sides where its contrast falls to half that plateau: the low threshold
    # also takes in the table's clouding beside a plug on a noisy table, and a run a
    # plug's width wider on one side shifts its middle (columns with no such run, a
    # ridge on the axis as light as the table, keep theirs)
    lo_h, hi_h = _closed_runs(dist, 0.5 * plateau, gap, centre, 0.6 * width)
    first_col = best - len(runs)
    runs = [(int(lo_h[first_col + i]), int(hi_h[first_col + i])) if lo_h[first_col + i] >= 0
            else run for i, run in enumerate(runs)]
    mids = np.array([0.5 * (lo + hi) - centre for lo, hi in runs])
    lateral = float(median(mids))
    # the plug's own midline (the cable's axis, taken from a bare end just in front, may
    # be a few degrees off, and that tilts the far face sideways by a few pixels):
    # a line through the mid-points of the runs, which a slanted cut still finds
    cols_at = np.arange(best - len(runs), best, dtype=np.float64)
    far = lateral
    if len(runs) >= 6:  # its middle: near the faces a tilted cut runs off the end
        cut = len(runs) // 5
        x = cols_at[cut:len(runs) - cut]
        y = mids[cut:len(runs) - cut]
        x = x - x.sum() / x.size  # least-squares slope (sums: np.mean bit for bit)
        slope = float(x @ (y - y.sum() / y.size)) / float(x @ x)
        mid_at = 0.5 * (cols_at[0] + cols_at[-1])
        far = lateral + float(slope) * (span - mid_at)
    end = tip + span * axis + far * nrm
    centre_uv = tip + 0.5 * span * axis + lateral * nrm
    return ConnectorEstimate(end, centre_uv, span, "colour")


@njit(cache=True, nogil=True)
def _plug_run(dist: np.ndarray, centre: int, cable: np.ndarray, low: float, high: float,
              gap: int, least: float, seam: int, shortest: float
              ) -> tuple[bool, bool, int, int, np.ndarray, np.ndarray]:
    """The plug of :func:`_plug_beyond` in its residual ``dist``: at the ``low``
    threshold, then at the ``high`` one where that is higher (``cable``, the patch's
    dilated mask, is then read: a run along it is no plug). ``(found, ran_out, best,
    n_runs, lo_all, hi_all)``: whether a run of plug-like columns (:func:`_closed_runs`)
    at least ``shortest`` long starting within the ``seam`` ends before the patch's end
    (:func:`_plug_columns`), whether one ran on to that end at either threshold, and the
    last threshold's columns.

    Compiled: the thresholds, closings and runs took some 40 us a patch in NumPy and
    OpenCV calls.
    """
    ran_out = False
    lo_all, hi_all = _closed_runs(dist, low, gap, centre, least)
    best, n_runs = 0, 0
    for again in range(2):
        if again:
            if high <= low:
                break
            lo_all, hi_all = _closed_runs(dist, high, gap, centre, least)
        # per column, the run through the axis: (lo, hi), or -1 where it is not plug-like
        # (off the axis, narrower than 0.6 widths, or reaching the patch's side: the table)
        best, n_runs = _plug_columns(lo_all, seam)
        span = float(best) if n_runs else 0.0
        ran_out = ran_out or (span >= shortest and best == len(lo_all))
        if span >= shortest and best < len(lo_all):
            if again:  # (not along the mask: the share of the run's columns on it)
                on = 0
                for j in range(best - n_runs, best):
                    on += cable[centre, j]
                if on / n_runs > 0.25:
                    continue
            return True, ran_out, best, n_runs, lo_all, hi_all  # (a far face)
    return False, ran_out, best, n_runs, lo_all, hi_all


@njit(cache=True, nogil=True)
def _closed_runs(dist: np.ndarray, threshold: float, gap: int, centre: int, least: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_axis_runs` of ``cv2.morphologyEx((dist > threshold).view(np.uint8),
    cv2.MORPH_CLOSE, np.ones((gap, 1), np.uint8))`` for an odd ``gap``, bit for bit.

    The threshold is compared in float32, as NumPy 2 compares a float32 array with a
    Python float. The closing runs along each column (a dilation, then an erosion,
    over the ``gap`` rows centred on each; OpenCV's default border leaves the rows
    outside the patch out of both).
    """
    n_a, n_l = dist.shape
    t = np.float32(threshold)
    r = gap // 2
    on = np.empty((n_a, n_l), np.uint8)
    for i in range(n_a):
        for j in range(n_l):
            on[i, j] = dist[i, j] > t
    grown = np.empty((n_a, n_l), np.uint8)
    for i in range(n_a):
        for j in range(n_l):
            grown[i, j] = 0
        for k in range(max(0, i - r), min(n_a, i + r + 1)):
            for j in range(n_l):
                grown[i, j] |= on[k, j]
    for i in range(n_a):
        for j in range(n_l):
            on[i, j] = 1
        for k in range(max(0, i - r), min(n_a, i + r + 1)):
            for j in range(n_l):
                on[i, j] &= grown[k, j]
    return _axis_runs(on, centre, least)


@njit(cache=True, nogil=True, error_model="numpy")
def _plug_columns(lo_all: np.ndarray, seam: int) -> tuple[int, int]:
    """The longest run of plug-like columns (``lo_all >= 0``, :func:`_axis_runs`) that
    starts at column ``seam`` or before: (the column past its end, its length); the
    first of equally long ones, (0, 0) for none.

    Compiled: a list of the columns' runs and a loop over them in Python took some
    thirty microseconds a plug.
    """
    n = len(lo_all)
    best, length = 0, 0
    for j0 in range(min(seam + 1, n)):
        if lo_all[j0] < 0 or (j0 > 0 and lo_all[j0 - 1] >= 0):
            continue
        j1 = j0
        while j1 < n and lo_all[j1] >= 0:
            j1 += 1
        if j1 - j0 > length:
            best, length = j1, j1 - j0
    return best, length


@njit(cache=True)
def _axis_runs(on: np.ndarray, centre: int, least: float) -> tuple[np.ndarray, np.ndarray]:
    """Per column of a 0/1 image ``on`` (across, along), the run of on-pixels through row
    ``centre``: its first and last rows, or -1 and -1 where the column is off there, the
    run is shorter than ``least`` or it reaches the first or last row.

    Compiled: the runs are a cable's width or two across, found by stepping out from
    the axis; NumPy took two cumulative scans of the whole patch and as many masks.
    """
    n_across, n_along = on.shape
    lo_all = np.full(n_along, -1)
    hi_all = np.full(n_along, -1)
    for j in range(n_along):
        if on[centre, j] == 0:
            continue
        lo = centre
        while lo > 0 and on[lo - 1, j] != 0:
            lo -= 1
        hi = centre
        while hi < n_across - 1 and on[hi + 1, j] != 0:
            hi += 1
        if hi - lo + 1 >= least and lo > 0 and hi < n_across - 1:
            lo_all[j], hi_all[j] = lo, hi
    return lo_all, hi_all


def find_connector(mask: np.ndarray, image: np.ndarray, from_end: np.ndarray,
                   cable_width_px: float, cable_color: np.ndarray,
                   options: GraspOptions | None = None,
                   score: np.ndarray | None = None,
                   table_color: np.ndarray | None = None, *,
                   bare: bool = False, beyond: bool = True) -> ConnectorEstimate:
    """Stage 4: the tip of one end and its connector, where one is seen.

    The last stretch of the centerline is resampled every pixel and re-centred across
    the cable (:func:`cross_sections`); samples wider than ``connector_width_factor``
    cable widths or further than ``connector_color_distance`` from the cable's colour
    make the connector, which must start at the tip. A line through the re-centred
    samples of the connector (or of the last two widths of a bare end) is the end's
    axis; the tip is where the mask ends along it, and the connector's centre lies half
    way between the tip and the connector's inner edge.

    Parameters
    ----------
    mask : ndarray of bool, shape (H, W)
    image : ndarray of uint8, shape (H, W, 3)
    from_end : ndarray of shape (N, 2)
        The centerline starting at this end's tip.
    cable_width_px : float
        The cable's width away from the ends.
    cable_color : ndarray of shape (3,)
        The cable's median BGR colour.
    options : GraspOptions, optional
    score : ndarray of uint8, shape (H, W), optional
        The contrast image the mask came from: the tip is then put at its half-contrast
        crossing (sub-pixel, free of the mask's blur halo) instead of the mask's edge.
    table_color : ndarray of shape (3,), optional
        The table's median BGR colour: in dim light every colour difference shrinks
        with the cable's contrast, and so does the colour step that marks a connector
        (at most half the cable's largest channel difference from the table).
    bare : bool
        Take the end for one without a connector: only its tip.
    beyond : bool
        Look past the mask's tip for a plug the mask missed (off where something else
        lies there: another strand that the end butts against).

    Returns
    -------
    ConnectorEstimate
    """
    opts = options or GraspOptions()
    cum = arc_length(from_end)  # (read by the searched stretch and the closing)
    sampled = _end_samples(from_end, float(cum[-1]), opts)  # the same for every mask
    plain = _find_connector(mask, image, from_end, cable_width_px, cable_color, opts, score,
                            table_color, bare, sampled, beyond)
    closed = _closed_near(mask, from_end, cum, cable_width_px, opts)
    if closed is mask or bare:
        return plain
    # a plug split in two prongs reads as one where the gaps are closed; but closing also
    # joins a strand lying close beside the cable, which then reads wide all along (no
    # connector): a connector seen only in the plain mask is kept
    joined = _find_connector(closed, image, from_end, cable_width_px, cable_color, opts,
                             score, table_color, False, sampled, beyond)
    if joined.found and plain.found:
        # a plug whose rest the plain mask missed was found beyond its end, at a tip
        # further out than the closed mask's: there the closing joined the plug's inner
        # part to the cable beside it, and the look beyond never ran
        # (outwards: from two widths in to the tip; the tangent at the tip follows the
        # trace's last, shortest step)
        pts = sampled[0]
        outward = pts[0] - pts[min(len(pts) - 1, max(1, round(2.0 * cable_width_px)))]
        norm = math.hypot(float(outward[0]), float(outward[1]))
        if norm > 0 and float(np.dot(plain.end_uv - joined.end_uv, outward)) > \
                0.5 * cable_width_px * norm:
            return plain
        # a strand lying beside the plug's inner part, joined to it by the closing: the
        # tip stays, and the run reads on along the strand past the plain mask's plug by
        # over a width (where the closing moved the tip out, it joined a plug's prongs)
        if joined.length_px > plain.length_px + cable_width_px and math.hypot(
                *(plain.end_uv - joined.end_uv)) <= 0.5 * cable_width_px:
            return plain
    return joined if joined.found or not plain.found else plain


@njit(cache=True, nogil=True)
def _bounds(points: np.ndarray) -> tuple[float, float, float, float]:
    """The box of (N, 2) points, N > 0: (u_min, v_min, u_max, v_max) (compiled: four
    reductions over an axis of a small array cost 20 us)."""
    u_lo = u_hi = points[0, 0]
    v_lo = v_hi = points[0, 1]
    for i in range(1, len(points)):
        u_lo, u_hi = min(u_lo, points[i, 0]), max(u_hi, points[i, 0])
        v_lo, v_hi = min(v_lo, points[i, 1]), max(v_hi, points[i, 1])
    return u_lo, v_lo, u_hi, v_hi


def _closed_near(mask: np.ndarray, from_end: np.ndarray, cum: np.ndarray,
                 cable_width_px: float, opts: GraspOptions) -> np.ndarray:
    """The mask around an end's searched stretch with gaps up to ~0.4 cable widths
    across the end's direction closed (a morphological closing with a line).

    A plug's highlight along its axis, as light as the table, splits its mask into two
    prongs open at the far face (no hole, which the segmentation fills), and each
    prong's run read as the plug put its tip and centre half a plug width aside.
    Elsewhere the mask is returned as it is (the same array where nothing changed).
    ``cum``: the arc length along ``from_end``.
    """
    # (``cum`` never falls: the points with ``cum <= x`` are the first
    # ``searchsorted(cum, x, "right")``, a slice)
    near = from_end[:int(cum.searchsorted(opts.connector_search_px + cable_width_px, "right"))]
    if len(near) < 2:
        return mask
    k = max(3, round(0.4 * cable_width_px) | 1)
    pad = math.ceil(3.0 * cable_width_px) + k + 2
    h, w = mask.shape
    u_lo, v_lo, u_hi, v_hi = _bounds(np.ascontiguousarray(near, dtype=np.float64))
    u0, u1 = max(0, math.floor(u_lo) - pad), min(w, math.ceil(u_hi) + pad + 1)
    v0, v1 = max(0, math.floor(v_lo) - pad), min(h, math.ceil(v_hi) + pad + 1)
    if u1 <= u0 or v1 <= v0:
        return mask
    # across the end's direction only: a stripe along the axis closes, the plug's ragged
    # outline and its corners with the cable stay as they are
    ref = from_end[min(int(cum.searchsorted(2.0 * cable_width_px)), len(cum) - 1)]
    # (in Python floats: the same arithmetic as on the 2-vectors, without NumPy's calls)
    du, dv = float(from_end[0, 0]) - float(ref[0]), float(from_end[0, 1]) - float(ref[1])
    if not (du or dv):
        return mask
    norm = math.hypot(du, dv)
    du, dv = du / norm, dv / norm
    kernel = np.zeros((k, k), np.uint8)
    r = 0.5 * (k - 1)
    cv2.line(kernel, (round(r - r * dv), round(r + r * du)), (round(r + r * dv), round(r - r * du)),
             1)
    crop = mask[v0:v1, u0:u1]  # (a bool mask read as 0/1 bytes in place: no copy)
    crop = crop.view(np.uint8) if crop.dtype == np.bool_ else crop.astype(np.uint8)
    closed = cv2.morphologyEx(crop, cv2.MORPH_CLOSE, kernel)
    added = int(np.count_nonzero(closed)) - int(np.count_nonzero(crop))
    if added < cable_width_px:  # only the outline's pixel steps: nothing split the mask
        return mask
    out = mask.astype(bool, copy=True)
    out[v0:v1, u0:u1] |= closed.astype(bool)
    return out


@njit(cache=True, nogil=True)
def _plug_end(image: np.ndarray, end: np.ndarray, axis: np.ndarray, width: np.ndarray,
              colour: np.ndarray, ok: np.ndarray, first: int, last: int,
              cable_width_px: float, step: float) -> np.ndarray:
    """The plug's end, moved to its far face (:func:`_plug_face`) against the table
    beside it (light and shade vary over the picture): the median colour 2, 4 and 6 px
    back from ``end`` along the ``axis``, half the plug's width and 3 px out on both
    sides (the plug's width the median of its samples' ``width`` where ``ok``, else
    the cable's), from the connector's samples ``[first, last)``.

    Compiled (as the NumPy code was, bit for bit): some twenty NumPy calls and two
    cv2.remap calls on a few dozen points took about 60 us an end.
    """
    n_ok = 0
    for i in range(first, last):
        n_ok += ok[i]
    plug_w = cable_width_px
    plug_colours = np.empty((n_ok, 3))
    if n_ok:
        widths = np.empty(n_ok)
        m = 0
        for i in range(first, last):
            if ok[i]:
                widths[m] = width[i]
                for c in range(3):
                    plug_colours[m, c] = colour[i, c]
                m += 1
        plug_w = _median_value(widths)
    nu, nv = -axis[1], axis[0]
    side = np.empty((len(_SIDE_STEPS), 2))
    for i in range(len(_SIDE_STEPS)):
        a, b = _SIDE_STEPS[i, 0], _SIDE_STEPS[i, 1] * (0.5 * plug_w + 3.0)
        side[i, 0] = end[0] + a * axis[0] + b * nu
        side[i, 1] = end[1] + a * axis[1] + b * nv
    cols, done = _remap_colour(image, side)
    if not done:  # (NaN: nothing moves)
        return end
    return _plug_face(image, end, axis, plug_colours, _median_columns(cols), cable_width_px,
                      step)


@njit(cache=True, nogil=True)
def _plug_face(image: np.ndarray, end: np.ndarray, axis: np.ndarray,
               plug_colours: np.ndarray, table: np.ndarray, width: float,
               min_contrast: float) -> np.ndarray:
    """The plug's far face along its axis: where the colour, sampled every 0.5 px from
    ``end`` outwards, first lies nearer the table's colour than the plug's, or half way
    from the plug's to the colour one width out where that differs from the plug's by
    half of ``min_contrast`` or more (the mask may end short of the face: a plug's
    lighter ridge or a part as light as the table drops out of it). Moves ``end``
    outwards by at most one cable width, or not at all (nor where the plug's colour is
    within ``min_contrast`` of the table's).

    ``image`` C-ordered 8-bit BGR, ``plug_colours`` (N, 3) and ``table`` (3,) float64.
    Compiled (the NumPy code's arithmetic, bit for bit; its samples
    :func:`_remap_colour`'s).
    """
    if len(plug_colours) < 3:
        return end
    plug = _median_columns(plug_colours)
    gap = 0.0
    for c in range(3):
        gap = max(gap, abs(plug[c] - table[c]))
    if gap < min_contrast:  # too faint to tell apart
        return end
    n = math.ceil((max(4.0, width) + 0.5) / 0.5)  # (np.arange's count)
    t = np.empty(n)
    pts = np.empty((n, 2))
    for i in range(n):
        t[i] = i * 0.5
        pts[i, 0] = end[0] + t[i] * axis[0]
        pts[i, 1] = end[1] + t[i] * axis[1]
    cols, done = _remap_colour(image, pts)
    if not done:
        return end
    # off the plug: nearer the table's colour than the plug's, or, where the colour at
    # the reach is clearly not the plug's but off the blend of plug and table (the table
    # beyond a shadow's gradient, a shade the side samples missed), half way from the
    # plug's colour to that one (on the blend the two are one)
    d_plug, off = np.empty(n), np.empty(n)
    for i in range(n):
        d_plug[i] = max(max(abs(cols[i, 0] - plug[0]), abs(cols[i, 1] - plug[1])),
                        abs(cols[i, 2] - plug[2]))
        off[i] = max(max(abs(cols[i, 0] - table[0]), abs(cols[i, 1] - table[1])),
                     abs(cols[i, 2] - table[2]))
    beyond = 0.0
    for c in range(3):
        beyond = max(beyond, abs(cols[n - 1, c] - plug[c]))
    if beyond >= 0.5 * min_contrast:
        for i in range(n):
            off[i] = min(off[i], 0.5 * beyond)
    k = 0  # the first sample off it
    while k < n and not d_plug[k] >= off[k]:
        k += 1
    if k >= n or k <= 1:  # (none off it: beyond the reach)
        return end
    # between the last plug-like sample and the first one off, where the two are equal
    g0, g1 = off[k - 1] - d_plug[k - 1], off[k] - d_plug[k]
    f = g0 / (g0 - g1) if g0 != g1 else 0.0
    at = t[k - 1] + f * (t[k] - t[k - 1])
    out = np.empty(2)
    out[0] = end[0] + at * axis[0]
    out[1] = end[1] + at * axis[1]
    return out


def colour_step(opts: GraspOptions, cable_color: np.ndarray,
                table_color: np.ndarray | None) -> float:
    """The colour change (largest channel) that marks a connector: the option's, and in
    dim light at most half the cable's largest channel difference from the table's
    colour (down to 12 levels), as every colour difference shrinks with the contrast."""
    if table_color is None:
        return opts.connector_color_distance
    contrast = _largest_gap(np.asarray(cable_color, dtype=np.float64),
                            np.asarray(table_color, dtype=np.float64))
    return min(opts.connector_color_distance, max(0.5 * contrast, 12.0))


def _tip_run(flag: np.ndarray, s: np.ndarray, window: int, shortest: float,
             longest: float, face: np.ndarray | None = None) -> tuple[int, int, bool]:
    """The run of flagged samples (majority of three) that starts within ``window``
    samples of the tip: ``(first, last + 1, too_long)``; ``(0, 0, too_long)`` where none
    is between ``shortest`` and ``longest`` pixels long (``too_long``: one ran past
    ``longest`` or to the end of the stretch).

    A blip (on the tip's last sliver) shorter than ``shortest`` that ends inside the
    window is skipped: the next run within the window may be the plug.

    ``face``: the samples' widths. A plug's face slanted to its axis cuts the sections
    next to the tip short, narrower than the cable even, and they widen steadily up to
    the plug's width: the run's length is then counted from where that widening began
    (by at least half a pixel a sample, towards the run), the face being part of the
    plug (a bare tip's sections stop widening at the cable's width).
    """
    return _first_run(flag, s, window, shortest, longest,
                      _NO_FACE if face is None else np.ascontiguousarray(face, np.float64))


_NO_FACE = np.zeros(0)
FACE_RISE_PX = 0.5  # a slanted face's sections widen by at least this much a sample


@njit(cache=True)
def _first_run(flag: np.ndarray, s: np.ndarray, window: int, shortest: float,
               longest: float, face: np.ndarray) -> tuple[int, int, bool]:
    """:func:`_tip_run` (flags non-empty).

    Compiled: a run is a few samples long and found within a few of the tip; NumPy
    smoothed and searched the whole stretch (eight calls on short arrays, twice an end).
    """
    n = len(flag)
    smooth = np.empty(n, dtype=np.bool_)
    for i in range(n):  # the majority of three, the end values repeated
        left, right = flag[max(i - 1, 0)], flag[min(i + 1, n - 1)]
        smooth[i] = int(left) + int(flag[i]) + int(right) >= 2
    stop = min(window, n)
    start = 0
    while True:
        first = start
        while first < stop and not smooth[first]:
            first += 1
        if first >= stop:
            return 0, 0, False
        last = first
        while last < n and smooth[last]:
            last += 1
        span = s[last - 1] - s[first] + 1.0
        if span < shortest and last < window:
            start = last
            continue
        if span > longest or last >= n:
            return 0, 0, True
        if span < shortest and len(face):
            # (widths: from where a slanted face's sections start widening)
            lead = first
            while lead > 0 and face[lead] - face[lead - 1] >= FACE_RISE_PX:
                lead -= 1
            span = s[last - 1] - s[lead] + 1.0
        if span < shortest:
            return 0, 0, False
        return first, last, False


@njit(cache=True, nogil=True)
def _tip_runs(flag: np.ndarray, wide: np.ndarray, ok: np.ndarray, coloured: np.ndarray,
              s: np.ndarray, width: np.ndarray, window: int, shortest: float,
              longest: float, gap: int, short: float
              ) -> tuple[int, int, bool, int, int, float]:
    """The runs at the tip that :func:`_connector_run` starts from: ``(first, last,
    reaches, w_first, w_last, least)``.

    The run of either cue (``flag``, :func:`_tip_run`), and whether one ran too long;
    where none, of a wide plug whose face is slanted to its axis (the sections next to
    the tip, cut short, widen steadily up to the plug's width, and its run counts from
    there), where mostly wide. The run of the width cue with gaps of up to ``gap``
    samples of the plug's colour bridged (a plug's lighter ridge or a hole in its mask
    splits its run across: a few narrow samples between wide ones, still of the plug's
    colour, are the plug), ``w_first, w_last``. Where neither, a short plug on a thick
    cable (14 px long on a cable whose mask is 13 px wide) is shorter than a width:
    where it is both wider and of another colour, ``short`` will do (a blurred end face
    is neither, a crossing not of another colour); ``least`` is the length the run
    kept must have.

    Compiled: four runs and three masks from Python took some 40 us an end.
    """
    first, last, reaches = _first_run(flag, s, window, shortest, longest, _NO_FACE)
    if last == first and not reaches:
        f_first, f_last, _ = _first_run(flag, s, window, shortest, longest, width)
        if f_last > f_first:
            n_wide = 0
            for i in range(f_first, f_last):
                n_wide += wide[i]
            if n_wide / (f_last - f_first) > 0.5:
                first, last = f_first, f_last
    n = len(flag)
    plain = np.empty(n, np.bool_)
    for i in range(n):
        plain[i] = wide[i] and ok[i]
    bridged = _bridge_gaps(plain, coloured, gap)
    w_first, w_last, _ = _first_run(bridged, s, window, shortest, longest, _NO_FACE)
    least = shortest
    if last == first and w_last == w_first:
        for i in range(n):
            plain[i] = wide[i] and coloured[i] and ok[i]
        b_first, b_last, _ = _first_run(plain, s, window, short, longest, _NO_FACE)
        if b_last > b_first:
            first, last, least = b_first, b_last, short
    return first, last, reaches, w_first, w_last, least


@njit(cache=True)
def _bridge_gaps(flags: np.ndarray, through: np.ndarray, longest: int) -> np.ndarray:
    """``flags`` (a copy) with each gap of at most ``longest`` unflagged samples between
    two flagged ones set where every sample of the gap is ``through``.

    Compiled: one pass from flag to flag, where NumPy took eight calls on short arrays.
    """
    out = flags.copy()
    last = -1  # the last flagged sample so far
    for i in range(len(flags)):
        if not flags[i]:
            continue
        if last >= 0 and 1 < i - last <= longest + 1 and through[last + 1:i].all():
            out[last + 1:i] = True
        last = i
    return out


def _end_samples(from_end: np.ndarray, total: float, opts: GraspOptions
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The searched stretch of an end (``total`` long) resampled every pixel: (points,
    s, tangents)."""
    search = min(opts.connector_search_px, 0.45 * total)
    return resample_polyline(from_end, 1.0, (0.0, max(search, 2.0)))


@njit(cache=True)
def _centres_colours(pts: np.ndarray, tan: np.ndarray, off: np.ndarray, width: np.ndarray,
                     image: np.ndarray, w: int, h: int) -> tuple[np.ndarray, np.ndarray]:
    """The re-centred samples ``pts + off (-t_v, t_u)`` (``off`` 0 where NaN: no run),
    (N, 2), and the colour at each as float64, (N, 3): the mean of the pixels nearest
    it and 1 px either side across the cable (``floor(. + 0.5)``, clamped into the ``w``
    by ``h`` picture), where its run is at least 3 px wide; else the pixel nearest it.

    Three pixels across, not one: a re-centred sample jumps by a pixel across the cable
    from one sample to the next (the runs' ends are whole pixels), and on a tube's shading
    one pixel's colour then flickers by more than a plug's step (a shaded cable read as
    "coloured" every other sample, a washed-out plug as not); on bench seeds 0-15, 20
    ends mended, 7 broken (328 failed ends -> 315).

    Compiled: NumPy took some fifteen calls on these few dozen samples.
    """
    n = len(pts)
    centres = np.empty((n, 2))
    colour = np.empty((n, 3))
    for i in range(n):
        o = off[i] if np.isfinite(off[i]) else 0.0
        centres[i, 0] = pts[i, 0] + o * -tan[i, 1]
        centres[i, 1] = pts[i, 1] + o * tan[i, 0]
        across = 1.0 if width[i] >= 3.0 else 0.0  # (NaN, no run: the centre alone)
        for k in range(3):
            colour[i, k] = 0.0
        for a in (-across, 0.0, across):
            u = min(max(math.floor(centres[i, 0] - a * tan[i, 1] + 0.5), 0), w - 1)
            v = min(max(math.floor(centres[i, 1] + a * tan[i, 0] + 0.5), 0), h - 1)
            for k in range(3):
                colour[i, k] += image[v, u, k]
        for k in range(3):
            colour[i, k] /= 3.0
    return centres, colour


def _seam(profile: np.ndarray, plateau: float, first: int, last: int) -> tuple[int, int]:
    """Where a run ``profile[first:last]`` of contrast ``plateau`` falls off: the last
    sample at 3/4 of the plateau or more, searched back from ``last - 1`` (not before
    ``first``), and the first sample after it below 1/4 (``len(profile)`` where none)."""
    k = last - 1
    while k > first and profile[k] < 0.75 * plateau:
        k -= 1
    f = k + 1
    while f < len(profile) and profile[f] >= 0.25 * plateau:
        f += 1
    return k, f


def _hue_seam(colour: np.ndarray, local: np.ndarray, first: int, last: int, step: float,
              width: float) -> int | None:
    """Where a connector's colour run ``colour[first:last]`` ends in a seam of hue: the
    sample past its far face, or ``None`` where there is none.

    Each sample is relit to the cable's brightness (its colour over its channels' sum,
    times the sum of the cable's colour ``local``): a shade or a shadow's rim scales all
    three channels alike and drops out. The run is a plug's where it differs so from the
    cable's colour by more than ``step`` (its median), steadily (its lower decile up to
    the seam at 0.6 of the median or more), falls from 3/4 of that to 1/4
    within ``max(4, 0.75 width)`` samples, and the cable behind it, over two widths,
    is mostly within ``step`` of the cable's colour; the seam is the first sample under
    half the plateau.
    """
    total = float(local.sum())
    if total <= 0.0:
        return None
    sums = colour.sum(axis=1)
    relit = colour * (total / np.maximum(sums, 1.0))[:, None]
    diff = _channel_max(np.abs(relit - local))
    plateau = float(median(diff[first:last]))
    if plateau <= step:
        return None
    k, f = _seam(diff, plateau, first, last)
    run = np.sort(diff[first:k + 1])  # a plug's hue is steady along it, noise's is not
    if float(run[run.size // 10]) < 0.6 * plateau:
        return None
    behind = diff[f:f + round(2.0 * width)]
    if f - k > max(4.0, 0.75 * width) or behind.size < 3 or _share(behind > step) > 0.5:
        return None
    seam = k + 1
    while seam < f and diff[seam] >= 0.5 * plateau:
        seam += 1
    return seam


@njit(cache=True, nogil=True)
def _connector_cues(colour: np.ndarray, width: np.ndarray, s: np.ndarray, ok: np.ndarray,
                    wide_above: float, cable_color: np.ndarray, step: float) -> tuple:
    """:func:`_find_connector`'s per-sample cues along an end's searched stretch:
    ``(wide, local, dcol, coloured, flag)``.

    ``wide``: runs wider than ``wide_above``. ``local``: the cable's colour here, the
    median of the inner half of the stretch (light varies over the picture) on the mask,
    its runs as wide as the cable only where there are five (on a short end stretch the
    inner half may hold the other end's plug or a crossing, whose colour then hid this
    plug's); the whole cable's ``cable_color`` where fewer than five are left.
    ``dcol``: each sample's largest channel difference from it; ``coloured``: over
    ``step``, none where more than 0.8 of the samples on the mask are (no reference
    colour here: the inner half lies on a plug or a crossing; width alone then);
    ``flag``: wide or coloured, on the mask.

    Compiled: two dozen NumPy calls on some sixty samples, 25 us a call.
    """
    n = len(s)
    wide = np.empty(n, dtype=np.bool_)
    inner = np.empty(n, dtype=np.bool_)
    n_inner = n_plain = 0
    for i in range(n):
        wide[i] = width[i] > wide_above
        inner[i] = s[i] > 0.5 * s[-1] and ok[i]
        n_inner += inner[i]
        n_plain += inner[i] and not wide[i]
    if n_plain >= 5:
        for i in range(n):
            inner[i] = inner[i] and not wide[i]
        n_inner = n_plain
    if n_inner >= 5:
        rows = np.empty((n_inner, 3))
        m = 0
        for i in range(n):
            if inner[i]:
                for k in range(3):  # (scalar loops: array assignments compile for long)
                    rows[m, k] = colour[i, k]
                m += 1
        local = _median_columns(rows)
    else:
        local = np.empty(3)
        for k in range(3):
            local[k] = cable_color[k]
    dcol = np.empty(n)
    coloured = np.empty(n, dtype=np.bool_)
    n_ok = n_coloured = 0
    for i in range(n):
        most = abs(colour[i, 0] - local[0])
        most = max(most, abs(colour[i, 1] - local[1]))
        dcol[i] = max(most, abs(colour[i, 2] - local[2]))
        coloured[i] = dcol[i] > step
        n_ok += ok[i]
        n_coloured += coloured[i] and ok[i]
    if n_ok and n_coloured / n_ok > 0.8:
        for i in range(n):
            coloured[i] = False
    flag = np.empty(n, dtype=np.bool_)
    for i in range(n):
        flag[i] = (wide[i] or coloured[i]) and ok[i]
    return wide, local, dcol, coloured, flag


@njit(cache=True, nogil=True)
def _stretch_cues(mask: np.ndarray, image: np.ndarray, pts: np.ndarray, s: np.ndarray,
                  tan: np.ndarray, half: int, wide_above: float, cable_color: np.ndarray,
                  step: float) -> tuple:
    """The samples and cues that :func:`_find_connector` starts from: ``(off, width, ok,
    centres, colour, lead, wide, local, dcol, coloured, flag)``, the sections across
    the mask (:func:`cross_sections`, ``ok`` where a run was seen), the re-centred
    samples and their colours (:func:`_centres_colours`), the first sample on the mask
    ``lead`` (samples beyond the mask at the very tip carry nothing), and the cues from
    there on (:func:`_connector_cues`); ``lead`` -1 and no cues where the stretch holds
    fewer than 4 samples or 3 on the mask.

    Compiled: the five calls and the slicing between them took some 30 us an end.
    """
    h, w = mask.shape
    off, width = _nearest_runs(mask, pts, tan, half)
    n = len(off)
    ok = np.empty(n, np.bool_)
    n_ok = 0
    lead = -1
    for i in range(n):
        ok[i] = math.isfinite(off[i])
        n_ok += ok[i]
        if ok[i] and lead < 0:
            lead = i
    centres, colour = _centres_colours(pts, tan, off, width, image, w, h)
    none = np.zeros(0, np.bool_)
    if n < 4 or n_ok < 3:
        return off, width, ok, centres, colour, -1, none, np.zeros(3), np.zeros(0), none, none
    wide, local, dcol, coloured, flag = _connector_cues(
        colour[lead:], width[lead:], s[lead:], ok[lead:], wide_above, cable_color, step)
    return off, width, ok, centres, colour, lead, wide, local, dcol, coloured, flag


# the points beside a plug's end where the table is read: (along the axis, across in
# half plug widths plus 3 px), six of them
_SIDE_STEPS = np.array([(a, b) for a in (-6.0, -4.0, -2.0) for b in (-1.0, 1.0)])


SHADE_RATIO = 1.2  # a table this much darker (or lighter) beside a colour run: a shade
SHADE_MATCH = 1.1  # ... and the cable darker by the same factor, to within this one


def _shade_edge(image: np.ndarray, pts: np.ndarray, tan: np.ndarray, colour: np.ndarray,
                width: np.ndarray, first: int, last: int, cable_width_px: float) -> bool:
    """Whether the colour run ``colour[first:last]`` at an end (its samples ``pts``, the
    trace's directions ``tan`` and the mask's runs across ``width`` there) is a shade's
    edge across the cable, not a plug.

    A shadow darkens the table and the cable by the same factor (light falls on both
    alike); a plug leaves the table beside it as it is. The brightness (the sum of the
    channels, a median) of the table each side of the trace, 1.25 cable widths and 3 px
    off it (clear of a plug the mask missed), or 3 px past the mask's run where that is
    wider, at three samples along the run and at three on the cable behind it (past the
    seam, within two widths), and that of the cable at the same places: a shade where the
    table's ratio (run over behind) is at least ``SHADE_RATIO`` or at most its inverse,
    and the cable's lies within ``SHADE_MATCH`` of it. (Over bench seeds 0-3 of the
    shadow and 0-1 of the other conditions, the 4 shadow edges so read lay within 1.08
    of it; of the 164 colour runs at plugs, the two with the table's ratio past 1.15
    lay 1.37 and 2.1 off.)
    """
    n = len(pts)
    start = last + 2
    stop = min(n, last + 2 + round(2.0 * cable_width_px))
    if stop - start < 3 or last - first < 3:
        return False
    where = [np.linspace(first, last - 1, 3).astype(np.int64),
             np.linspace(start, stop - 1, 3).astype(np.int64)]
    table, cable = [], []
    for idx in where:
        nrm = np.column_stack([-tan[idx, 1], tan[idx, 0]])
        off = (np.maximum(0.5 * np.nan_to_num(width[idx]), 1.25 * cable_width_px)
               + 3.0)[:, None]
        sides = np.vstack([pts[idx] + off * nrm, pts[idx] - off * nrm])
        table.append(float(median(_bilinear_colour(image, sides).sum(axis=1))))
        cable.append(float(median(colour[idx].sum(axis=1))))
    if min(table + cable) <= 0.0:
        return False
    r_table, r_cable = table[0] / table[1], cable[0] / cable[1]
    return (r_table >= SHADE_RATIO or r_table <= 1.0 / SHADE_RATIO) \
        and abs(math.log(r_cable / r_table)) <= math.log(SHADE_MATCH)


# the shortest plug, in cable widths, where it is both wider than the cable and of
# another colour (else one width); on bench seeds 0-15, 2 ends mended, none broken
SHORT_PLUG_WIDTHS = 0.75


class _Stretch(NamedTuple):
    """An end's searched stretch sampled every pixel from the tip (:func:`_end_samples`)
    and read across the mask (:func:`cross_sections`): the samples ``pts``, their arc
    length ``s`` and tangents ``tan``; each section's offset ``off`` and ``width`` (NaN
    where no run), ``ok`` where finite; the re-centred samples ``centres`` and the
    colour there, ``colour`` (:func:`_centres_colours`)."""

    pts: np.ndarray
    s: np.ndarray
    tan: np.ndarray
    off: np.ndarray
    width: np.ndarray
    ok: np.ndarray
    centres: np.ndarray
    colour: np.ndarray


class _Cues(NamedTuple):
    """:func:`_connector_cues` of a :class:`_Stretch`: per sample, ``wide``, the
    cable's ``local`` colour, the colour difference ``dcol`` from it, ``coloured`` and
    ``flag`` (wide or coloured, on the mask)."""

    wide: np.ndarray
    local: np.ndarray
    dcol: np.ndarray
    coloured: np.ndarray
    flag: np.ndarray


def _find_connector(mask: np.ndarray, image: np.ndarray, from_end: np.ndarray,
                    cable_width_px: float, cable_color: np.ndarray, opts: GraspOptions,
                    score: np.ndarray | None, table_color: np.ndarray | None,
                    bare: bool, sampled: tuple[np.ndarray, np.ndarray, np.ndarray],
                    beyond: bool = True) -> ConnectorEstimate:
    """:func:`find_connector`; ``bare``: take the end for one without a connector;
    ``sampled``: :func:`_end_samples` of ``from_end``; ``beyond``: look past the tip for
    a plug the mask missed.

    In four steps: the stretch's samples and cues; the run of connector samples at the
    tip (:func:`_connector_run`); the end's axis and the point where the tip is looked
    for (:func:`_end_axis`); the tip along it, a plug past it the mask missed
    (:func:`_plug_beyond`) and the plug's faces.
    """
    pts, s, tan = sampled
    half = math.ceil(2.5 * cable_width_px) + 2
    step = colour_step(opts, cable_color, table_color)
    off, width, ok, centres, colour, lead, *cues = _stretch_cues(
        _mask_bytes(mask), np.ascontiguousarray(image), pts, s, tan, half,
        opts.connector_width_factor * cable_width_px,
        np.asarray(cable_color, dtype=np.float64), step)
    nothing = np.array([np.nan, np.nan])  # (np.full's wrapper costs several times more)
    if lead < 0:
        return ConnectorEstimate(pts[0], nothing, 0.0, "")
    st = _Stretch(pts, s, tan, off, width, ok, centres, colour) if not lead else _Stretch(
        pts[lead:], s[lead:], tan[lead:], off[lead:], width[lead:], ok[lead:], centres[lead:],
        colour[lead:])
    cues = _Cues(*cues)
    first, last, least = (0, 0, 0.0) if bare else _connector_run(
        st, cues, image, cable_width_px, opts, step)
    found = last > first
    c, axis, base, centres = _end_axis(st, cues, first, last, mask, image, half,
                                       cable_width_px, opts, step)
    limit = st.s[-1] + 2.0 * cable_width_px
    reach = _march_mask(mask, base, axis, limit)
    prongs = _past_slit(mask, score, base, axis, reach, limit, cable_width_px) if found \
        else None
    if prongs is not None:
        reach = prongs
    elif score is not None:
        reach = _edge_along(score, base, axis, reach)
    end = base + reach * axis
    # a plug the mask missed beats a colour drift inside the mask; but no plug sits
    # beyond one the mask holds, wider than the cable (the table's texture would pass)
    in_mask = found and _share(cues.wide[first:last]) > 0.5
    plug = None if in_mask or not beyond else _plug_beyond(image, end, axis, cable_width_px,
                                                           opts, cable_color, mask)
    colour, coloured, ok = st.colour, cues.coloured, st.ok
    if plug is not None and found:
        # the mask may hold the plug's inner part only (a plug whose colour stands out
        # from the table in few channels comes out ragged): a plug beyond of the same
        # colour as the run inside is the rest of it
        t_out = np.arange(1.0, max(2.0, plug.length_px - 1.0), 1.0)
        outside = _bilinear_colour(image, end + t_out[:, None] * axis)
        inside = colour[first:last][coloured[first:last]] if coloured[first:last].any() \
            else colour[first:last]
        same = float(np.max(np.abs(median(outside, axis=0) - median(inside, axis=0))))
        if same > step:
            return plug
        end = plug.end_uv
    elif plug is not None:
        return plug
    if not found:
        return ConnectorEstimate(end, nothing, 0.0, "")
    if table_color is not None:
        end = _plug_end(np.ascontiguousarray(image), end, axis, st.width, colour, ok, first,
                        last, cable_width_px, step)
    inner = c + np.dot(centres[min(last, len(centres) - 1)] - c, axis) * axis
    length = float(np.dot(end - inner, axis))
    if length < least:  # too short: a bare end
        return _find_connector(mask, image, from_end, cable_width_px, cable_color, opts,
                               score, table_color, True, sampled, beyond)
    cues_seen = [name for name, f in (("width", cues.wide), ("colour", coloured))
                 if _share(f[first:last]) > 0.5]
    return ConnectorEstimate(end, 0.5 * (end + inner), length, "+".join(cues_seen) or "width")


SLIT_WIDTHS = 0.35  # a slit along a plug's axis: off-mask up to this far (cable widths)
# either side of the axis, with the mask on beyond on both sides (the two prongs)
SLIT_REACH_WIDTHS = 1.5  # the prongs past the slit's end reach at most this far further


def _past_slit(mask: np.ndarray, score: np.ndarray | None, base: np.ndarray,
               axis: np.ndarray, reach: float, limit: float, cable_width_px: float
               ) -> float | None:
    """Where a plug split along its axis ends, past the slit: the reach along ``axis``
    from ``base`` (as :func:`_march_mask`'s), or None where the march did not stop in a
    slit.

    A plug's lighter middle stripe, as light as the table, cuts a slit into its mask
    from the far face along the axis; the march along the axis stops where the slit
    begins, half a plug short of the face, and the plug reads too short (a bare end).
    Where the mask is on within ``SLIT_WIDTHS`` cable widths on both sides of the axis
    just past that stop, each prong is marched along the axis (a quarter width beyond the
    slit's side), its end refined on ``score``; the face lies half way between the two
    (square to the axis, it crosses it there).
    """
    nrm = np.array([-axis[1], axis[0]])
    beyond = base + (reach + 1.0) * axis
    sides = _slit_sides(_mask_bytes(mask), float(beyond[0]), float(beyond[1]),
                        float(nrm[0]), float(nrm[1]), max(2.0, SLIT_WIDTHS * cable_width_px))
    if sides is None:
        return None
    ends = []
    for sign, d in zip((1.0, -1.0), sides, strict=True):
        origin = base + sign * (d + 0.25 * cable_width_px) * nrm
        t = _march_mask(mask, origin, axis, limit)
        if score is not None:
            t = _edge_along(score, origin, axis, t)
        ends.append(t)
    out = 0.5 * (ends[0] + ends[1])
    if min(ends) <= reach + 1.0 or out > reach + SLIT_REACH_WIDTHS * cable_width_px:
        return None
    return out


@njit(cache=True)
def _slit_sides(mask: np.ndarray, x: float, y: float, nx: float, ny: float,
                most: float) -> tuple[float, float] | None:
    """The distances along ``(nx, ny)`` and against it from (x, y), off the uint8
    ``mask``, to the first pixel on (0.5 px steps, up to ``most``); None where (x, y) is
    on or either side holds none that near."""
    h, w = mask.shape
    u, v = math.floor(x + 0.5), math.floor(y + 0.5)
    if not (0 <= u < w and 0 <= v < h) or mask[v, u] != 0:
        return None
    found = np.full(2, -1.0)
    for k in range(2):
        sign = 1.0 if k == 0 else -1.0
        t = 0.5
        while t <= most:
            u = math.floor(x + sign * t * nx + 0.5)
            v = math.floor(y + sign * t * ny + 0.5)
            if 0 <= u < w and 0 <= v < h and mask[v, u] != 0:
                found[k] = t
                break
            t += 0.5
        if found[k] < 0:
            return None
    return found[0], found[1]


def _connector_run(st: _Stretch, cues: _Cues, image: np.ndarray, cable_width_px: float,
                   opts: GraspOptions, step: float) -> tuple[int, int, float]:
    """The samples of the connector at an end's tip, ``[first, last)`` of ``st`` (empty
    where there is none), and the shortest it may be, pixels (checked again once its
    faces are found): the run of the width or colour cue from the tip (``cues.flag``),
    counted from where a slanted face's sections start widening where it is mostly wide,
    or of the width cue across a plug's split mask, or of a plug shorter than a width;
    a run of colour alone only where it ends in a seam and is not a shade's edge; and
    where neither cue held, a plug whose colour lies under ``step`` but ends in a sharp
    fall to the cable's own."""
    s, colour, width = st.s, st.colour, st.width
    wide, local, dcol, coloured, flag = cues
    # the run starts at the tip, give or take the blurred end face (a slanted plug face
    # cuts the first cross-sections short for up to a width)
    window = max(3, int(opts.min_connector_px), round(1.0 * cable_width_px))
    shortest = max(opts.min_connector_px, cable_width_px)
    first, last, reaches, w_first, w_last, least = _tip_runs(
        flag, wide, st.ok, coloured, s, np.ascontiguousarray(width, np.float64), window,
        shortest, opts.max_connector_px, max(3, round(0.75 * cable_width_px)),
        max(opts.min_connector_px, SHORT_PLUG_WIDTHS * cable_width_px))
    rejected = False  # a run of the colour cue found to be the cable's own colour drifting
    # (past a plug's shoulder its colour bleeds into the cable for a few pixels: blur,
    # JPEG's halved chroma; where the two runs differ by more than half a width, the
    # shoulder is where the plug ends)
    if w_last > w_first and (last == first or last > w_last + 0.5 * cable_width_px):
        # the colour cue runs on far past the wide run (or to the end of the stretch):
        # the cable's own colour drifts (shade, light), the wide run is the plug
        first, last = (w_first if last == first or reaches else min(first, w_first)), w_last
    elif last > first and _share(wide[first:last]) <= 0.5 and last < len(s):
        # a connector by colour alone must end in a seam, a step of colour within
        # max(4 px, 0.75 widths) (samples are 1 px apart); the cable's colour drifting
        # through a soft shade changes over many pixels
        plateau = float(median(dcol[first:last]))
        k, f = _seam(dcol, plateau, first, last)
        # ... and the cable behind it must be of the cable's colour: where the colour cue
        # comes back within two widths after a short gap (most of those samples), it is
        # the cable's own colour drifting (a highlight wandering across it)
        after = coloured[last:last + round(2.0 * cable_width_px)]
        if f - k > max(4.0, 0.75 * cable_width_px) or (
                after.size >= 3 and _share(after) > 0.5):
            # ... unless a shade falls across the plug's end: the cable behind a plug
            # in a shadow's soft rim differs from the lit cable's colour by as much as
            # the plug, but not in hue; relit to the cable's brightness, the plug's
            # colour still ends in a seam
            seam = _hue_seam(colour, local, first, last, step, cable_width_px)
            if seam is None:
                first = last = 0
                rejected = True
            else:
                last = seam
        elif _shade_edge(image, st.pts, st.tan, colour, width, first, last, cable_width_px):
            # a shadow's edge across a bare end (its seam as sharp as a plug's): the table
            # beside the run is darker, or lighter, than beside the cable behind it, by
            # as much as the cable is; a plug leaves the table beside it as it is
            first = last = 0
            rejected = True
    if last == first and not rejected:
        # neither cue held (nor was a run of colour rejected): a plug whose colour lies
        # under the step from the cable's, by up to half of it (under strong light both
        # wash out towards white: a grey plug on a white cable differs by 25-35 levels)
        # and whose ragged mask is no wider than the cable; its colour change is
        # still steady along it (a striped cable's or a shade's is not), and it ends in a
        # seam, a sharp fall down to the cable's own level, which stays there behind it
        reach = math.ceil(shortest)
        if dcol.size > reach and float(median(dcol[1:reach + 1])) >= 0.5 * step:
            cut = _sharp_step(dcol, 0, min(dcol.size, math.ceil(opts.max_connector_px) + 1),
                              shortest, cable_width_px)
            if cut >= 0:
                run = np.sort(dcol[1:cut])  # (the end face's blurred sample left out)
                level = float(median(run))
                # (under 3/4 of the step, a plug at least 1.5 widths long: a bare tip's
                # end face, shaded, can differ by as much over a width)
                if (level >= 0.75 * step or (level >= 0.5 * step
                                             and cut - 1 >= 1.5 * cable_width_px)) \
                        and float(run[run.size // 10]) >= 0.6 * level:
                    first, last = 0, cut
    return first, last, least


def _end_axis(st: _Stretch, cues: _Cues, first: int, last: int, mask: np.ndarray,
              image: np.ndarray, half: int, cable_width_px: float, opts: GraspOptions,
              step: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """An end's axis, pointing out of the cable, with the connector's samples
    ``[first, last)`` of ``st`` (none: a bare end): ``(c, axis, base, centres)``, a point
    ``c`` on the axis, the point ``base`` from which the tip is looked for along it, and
    the re-centred samples used (``st.centres``, or a copy with the wide samples of a
    short stub past a crossing put back on the trace).

    The axis is the direction of the plain cable just behind the connector (a plug is
    often nearly square, its own samples fix its axis poorly), through the connector's
    re-centred samples and then the middle of chords square to it across the plug
    (:func:`_axis_line`); for a bare end, the last two widths of cable, bent by a
    parabola up to the tip (:func:`_axis_base`). Compiled but for the rare check of a
    plug split along its length: in NumPy it was some forty calls on a few dozen samples.
    """
    found = last > first
    c, axis, sel, centres, chords, along, shift = _axis_line(
        _mask_bytes(mask), st.pts, st.s, st.tan, st.ok, cues.flag, cues.wide, st.centres,
        first, last, half, cable_width_px, opts.connector_width_factor * cable_width_px)
    if found and chords.shape[0] and not math.isfinite(shift) \
            and _share(cues.wide[first:last]) <= 0.5:
        # a plug seen by its colour whose lighter ridge matches the table: the mask splits
        # it along its length into two strips (a fork), the trace follows one, and the
        # chords read one strip; across the slit closed (both strips are of the plug's
        # colour: a strand of cable beside a plug whose mask is a thin line, closed onto
        # it, is not)
        off_c, wid_c = _closed_sections(mask, chords, along, half, cable_width_px)
        wide_c = np.isfinite(off_c) & (wid_c > opts.connector_width_factor * cable_width_px)
        if np.count_nonzero(wide_c) >= 3:
            nrm = np.array([-axis[1], axis[0]])
            on_plug = chords[wide_c]
            mid = on_plug[len(on_plug) // 2]
            o, q = float(median(off_c[wide_c])), 0.25 * float(median(wid_c[wide_c]))
            strips = _bilinear_colour(image, np.array([mid + (o - q) * nrm,
                                                       mid + (o + q) * nrm]))
            plug_colour = median(st.colour[first:last], axis=0)
            if float(np.max(np.abs(strips - plug_colour))) <= step:
                shift = o  # (the closed chords' median offset)
    if math.isfinite(shift):
        c = c + shift * np.array([-axis[1], axis[0]])
    base, axis = _axis_base(c, axis, centres, sel, found, cable_width_px)
    return c, axis, base, centres


@njit(cache=True, nogil=True)
def _between(s: np.ndarray, lo: float, hi: float, ok: np.ndarray | None,
             flag: np.ndarray | None) -> np.ndarray:
    """The indices where ``lo <= s <= hi`` (and, given them, ``ok`` and not ``flag``)
    (loops: Numba compiles array expressions for seconds)."""
    out = np.empty(len(s), np.int64)
    m = 0
    for i in range(len(s)):
        if lo <= s[i] <= hi and (ok is None or (ok[i] and not flag[i])):
            out[m] = i
            m += 1
    return out[:m]


@njit(cache=True, nogil=True)
def _kept(idx: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """The indices ``idx`` where ``keep``, in order."""
    out = np.empty(len(idx), np.int64)
    m = 0
    for i in idx:
        if keep[i]:
            out[m] = i
            m += 1
    return out[:m]


@njit(cache=True, nogil=True)
def _any_of(flags: np.ndarray, idx: np.ndarray) -> bool:
    """Whether any of ``flags[idx]``."""
    for i in idx:  # noqa: SIM110 (compiled: a loop, not a generator)
        if flags[i]:
            return True
    return False


@njit(cache=True, nogil=True)
def _mean_rows(points: np.ndarray, idx: np.ndarray) -> tuple[float, float]:
    """The mean of the rows ``idx`` of (N, 2) points, by a running sum (as NumPy's
    ``sum(axis=0)`` over rows)."""
    cu = cv = 0.0
    for i in idx:
        cu += points[i, 0]
        cv += points[i, 1]
    return cu / len(idx), cv / len(idx)


@njit(cache=True, nogil=True)
def _principal_of(points: np.ndarray, idx: np.ndarray, cu: float, cv: float) -> np.ndarray:
    """:func:`principal_direction` of the rows ``idx`` of (N, 2) points about
    ``(cu, cv)``."""
    q = np.empty((len(idx), 2))
    for k in range(len(idx)):
        q[k, 0] = points[idx[k], 0] - cu
        q[k, 1] = points[idx[k], 1] - cv
    return _principal_direction(q)


@njit(cache=True, nogil=True)
def _along_rows(points: np.ndarray, idx: np.ndarray, cu: float, cv: float, du: float,
                dv: float) -> np.ndarray:
    """``(points[idx] - (cu, cv)) @ (du, dv)``."""
    out = np.empty(len(idx))
    for k in range(len(idx)):
        out[k] = (points[idx[k], 0] - cu) * du + (points[idx[k], 1] - cv) * dv
    return out


@njit(cache=True, nogil=True)
def _axis_line(mask: np.ndarray, pts: np.ndarray, s: np.ndarray, tan: np.ndarray,
               ok: np.ndarray, flag: np.ndarray, wide: np.ndarray, centres: np.ndarray,
               first: int, last: int, half: int, width: float, wide_px: float):
    """The axis of :func:`_end_axis` before its look at a split plug and its tip:
    ``(c, axis, sel, centres, chords, along, shift)``, the point ``c`` on the axis, the
    connector's (or the bare end's) samples ``sel`` on the mask, the re-centred samples,
    and where a connector was found the chords across it (their centres and directions)
    with ``shift``, the median :func:`cross_sections` offset of those that read wider
    than ``wide_px`` (NaN where fewer than three: ``c`` is then not moved across)."""
    n = len(s)
    found = last > first
    if found:
        sel = np.arange(first, last)
        lo, hi = s[min(last, n - 1)] + 1.0, s[min(last, n - 1)] + 3.0 * width
        behind = _between(s, lo, hi, ok, flag)
    else:
        # away from the end face, where slanted sections are cut short
        sel = _between(s, s[0] + 0.75 * width, s[0] + max(3.0 * width, 6.0), None, None)
        behind = sel
        if _any_of(wide, sel):
            # a short stub past a crossing (the trace came through it to a bare tip, or
            # to a plug the mask missed): the crossing's runs are wide, their centres lie
            # off the end's axis, and its axis and bend read from them point along the
            # other strand; the trace's own points stand in for them there (through a
            # crossing the windows go straight on)
            centres = centres.copy()
            for i in range(n):
                if wide[i]:
                    centres[i, 0], centres[i, 1] = pts[i, 0], pts[i, 1]
    sel = _kept(sel, ok)
    bu = bv = 0.0
    if behind.size >= 3:
        bu, bv = _mean_rows(centres, behind)
        axis = _principal_of(centres, behind, bu, bv)
        cu, cv = bu, bv
        if sel.size:  # the connector's samples fix the axis's position across
            m = _median_value(_along_rows(centres, sel, bu, bv, -axis[1], axis[0]))
            cu, cv = bu + m * -axis[1], bv + m * axis[0]
    elif sel.size >= 3:
        cu, cv = _mean_rows(centres, sel)
        axis = _principal_of(centres, sel, cu, cv)
    else:
        at = int(np.argmax(ok))
        cu, cv = centres[at, 0], centres[at, 1]
        axis = tan[0].copy()
    # outwards: from the cable a few widths in to the tip (the tangent at the tip itself
    # follows the trace's last, shortest step, which may point anywhere); past a
    # connector, from the cable behind it to the connector's samples (the trace may hook
    # round inside a wide plug, out to a corner of its face or a spur of its mask there,
    # and its tip then lies aside of the axis or even behind the connector's centre)
    if found and behind.size >= 3 and sel.size:
        su, sv = _mean_rows(centres, sel)
        ou, ov = su - bu, sv - bv
    else:
        on_cable = np.flatnonzero(ok)
        back = on_cable[min(len(on_cable) - 1, max(2, int(3.0 * width)))]
        ou = centres[on_cable[0], 0] - centres[back, 0]
        ov = centres[on_cable[0], 1] - centres[back, 1]
    if not (ou or ov):
        ou, ov = -tan[0, 0], -tan[0, 1]
    if axis[0] * ou + axis[1] * ov < 0:
        axis = -axis
    chords = np.empty((0, 2))
    along = np.empty((0, 2))
    shift = np.nan
    if found and sel.size >= 3:
        # the axis across: chords square to the axis through the plug's middle (the
        # trace may run slanted through a plug wider than its windows, and slanted
        # chords near the end face lean towards a corner)
        t_sel = _along_rows(centres, sel, cu, cv, axis[0], axis[1])
        start, stop = t_sel.min() + 2.0, t_sel.max() - 2.0 + 1e-9
        k = max(0, math.ceil(stop - start))  # (np.arange's count and values, step 1)
        if k >= 3:
            chords = np.empty((k, 2))
            along = np.empty((k, 2))
            for i in range(k):
                t = start + i
                chords[i, 0], chords[i, 1] = cu + t * axis[0], cv + t * axis[1]
                along[i, 0], along[i, 1] = axis[0], axis[1]
            off, wid = _nearest_runs(mask, chords, along, half)
            on_plug = np.empty(k)
            m = 0
            for i in range(k):
                if math.isfinite(off[i]) and wid[i] > wide_px:
                    on_plug[m] = off[i]
                    m += 1
            if m >= 3:
                shift = _median_value(on_plug[:m])
    return np.array([cu, cv]), axis, sel, centres, chords, along, shift


@njit(cache=True, nogil=True)
def _axis_base(c: np.ndarray, axis: np.ndarray, centres: np.ndarray, sel: np.ndarray,
               found: bool, width: float) -> tuple[np.ndarray, np.ndarray]:
    """The point from which :func:`_end_axis` looks for the tip, and the axis there.

    From the last of the samples ``sel``, projected on the axis; a bare end may bend right
    up to its tip: a parabola across the axis through its re-centred samples, followed
    from the one nearest the tip along its tangent."""
    at = centres[sel[-1]] if sel.size else centres[0]
    along = (at[0] - c[0]) * axis[0] + (at[1] - c[1]) * axis[1]
    base = c + along * axis
    if found or sel.size < 5:
        return base, axis
    nu, nv = -axis[1], axis[0]
    t = _along_rows(centres, sel, c[0], c[1], axis[0], axis[1])
    n = _along_rows(centres, sel, c[0], c[1], nu, nv)
    t0 = t.max()
    if t0 - t.min() <= width:
        return base, axis
    q2, q1, q0 = _fit_parabola(t, n)
    bend = q2 * t0 * t0 + q1 * t0 + q0
    base = np.array([c[0] + t0 * axis[0] + bend * nu, c[1] + t0 * axis[1] + bend * nv])
    slope = 2.0 * q2 * t0 + q1
    du, dv = axis[0] + slope * nu, axis[1] + slope * nv
    norm = math.hypot(du, dv)
    return base, np.array([du / norm, dv / norm])


def _closed_sections(mask: np.ndarray, points: np.ndarray, tangents: np.ndarray, half: int,
                     width: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`cross_sections` of ``mask`` closed (an ellipse ``max(3, 0.6 width)`` across,
    odd) over the sections' box only: slits narrower than that close."""
    side = max(3, math.ceil(0.6 * width) | 1)
    h, w = mask.shape
    reach = half + side
    u_lo, v_lo, u_hi, v_hi = _bounds(np.ascontiguousarray(points, dtype=np.float64))
    u0, v0 = max(0, math.floor(u_lo) - reach), max(0, math.floor(v_lo) - reach)
    u1, v1 = min(w, math.ceil(u_hi) + reach + 1), min(h, math.ceil(v_hi) + reach + 1)
    box = np.ascontiguousarray(mask[v0:v1, u0:u1]).astype(np.uint8)
    closed = cv2.morphologyEx(box, cv2.MORPH_CLOSE,
                              cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (side, side)))
    return cross_sections(closed, points - np.array([u0, v0], dtype=np.float64), tangents,
                          half)


def recentre_near_end(mask: np.ndarray, from_end: np.ndarray, upto_px: float,
                      cable_width_px: float, spacing_px: float, from_px: float = 0.0
                      ) -> np.ndarray:
    """The centerline from the tip to ``upto_px`` moved onto the middle of the cable.

    The trace's vertices lie a cable width or more apart: where the cable hooks near its
    end the chords cut the corner, so arc lengths along them come out short and their
    normals slant. The stretch is resampled every ``spacing_px`` and each sample moved to
    the middle of its cross-section (:func:`cross_sections`); samples whose run is wider
    than the cable (a crossing, a plug), narrower than 0.7 of it (a sliver at the end
    face), or whose middle lies more than a cable width off (another stretch of cable
    beside a chord that left the mask) are dropped, and so are sections the picture's
    border cuts short. The centerline up to ``from_px`` (the connector: a plug's stripes
    split its runs in two) and beyond the stretch is kept; where no middle lies more
    than a quarter of a width (plus a pixel) off the chords, the centerline comes back
    unchanged (moving it would add only the runs' pixel steps), else the moved points
    are smoothed over three samples.

    Parameters
    ----------
    mask : ndarray of bool, shape (H, W)
    from_end : ndarray of shape (N, 2)
        The centerline starting at the tip, ``uv``.
    upto_px : float
        Arc length from the tip re-centred, pixels.
    cable_width_px : float
    spacing_px : float
        Spacing of the samples, pixels.
    from_px : float
        Arc length from the tip kept as it is, pixels.

    Returns
    -------
    ndarray of shape (M, 2)
        The centerline from the same tip.
    """
    line = np.ascontiguousarray(from_end, dtype=np.float64)
    out = _recentre(_mask_bytes(mask), line, float(upto_px), float(cable_width_px),
                    float(spacing_px), float(from_px))
    return from_end if out is line else out  # (unmoved: the caller's own array)


@njit(cache=True, nogil=True)
def _recentre(mask: np.ndarray, from_end: np.ndarray, upto_px: float, cable_width_px: float,
              spacing_px: float, from_px: float) -> np.ndarray:
    """:func:`recentre_near_end` on a uint8 mask (:func:`_mask_bytes`) and float64
    points (compiled: it runs twice an end, in :func:`_grasp_samples`)."""
    cum = _arc_length(from_end)
    upto = min(upto_px, cum[-1])
    first = max(from_px, 0.0) + spacing_px
    if upto < first + spacing_px:
        return from_end
    pts, s, tan = _resample(from_end, spacing_px, first, upto)
    half = math.ceil(1.5 * cable_width_px) + 1
    off, width = _nearest_runs(mask, pts, tan, half)
    moved, line = _recentred(from_end, cum, pts, s[-1], tan, off, width, cable_width_px, half,
                             mask.shape[1], mask.shape[0], first, spacing_px)
    return line if moved else from_end


@njit(cache=True, nogil=True)
def _recentred(from_end: np.ndarray, cum: np.ndarray, pts: np.ndarray, s_last: float,
               tan: np.ndarray, off: np.ndarray, width: np.ndarray, cable_width_px: float,
               half: int, w: int, h: int, first: float, spacing_px: float
               ) -> tuple[bool, np.ndarray]:
    """:func:`recentre_near_end` from its samples' cross-sections: (whether the
    centerline moved, the moved centerline).

    Compiled: a dozen NumPy calls on some forty samples and three gathers, 40 us an end;
    the same arithmetic in the same order (the normal ``(-t_v, t_u)``, the three-sample
    mean of the unsmoothed points).
    """
    n = len(off)
    good = np.empty(n, dtype=np.bool_)
    n_good = 0
    most = 0.0
    for i in range(n):
        # (a section the picture's border cuts short has its middle off the cable's)
        inside = half <= pts[i, 0] <= w - 1 - half and half <= pts[i, 1] <= h - 1 - half
        good[i] = np.isfinite(off[i]) and width[i] <= 1.3 * cable_width_px + 1.0 \
            and inside and width[i] >= 0.7 * cable_width_px and abs(off[i]) <= cable_width_px
        if good[i]:
            n_good += 1
            most = max(most, abs(off[i]))
    if n_good < 3 or most < 0.25 * cable_width_px + 1.0:
        return False, from_end  # (the chords follow the cable: moving them adds noise)
    moved = np.empty((n_good, 2))
    m = 0
    for i in range(n):
        if good[i]:
            moved[m, 0] = pts[i, 0] + off[i] * -tan[i, 1]
            moved[m, 1] = pts[i, 1] + off[i] * tan[i, 0]
            m += 1
    n_head = n_beyond = 0
    for i in range(len(cum)):
        n_head += cum[i] < first - 0.5 * spacing_px
        n_beyond += cum[i] > s_last + 0.5 * spacing_px
    # (scalar loops throughout: array assignments compile for seconds)
    out = np.empty((n_head + n_good + n_beyond, 2))
    m = 0
    for i in range(len(cum)):
        if cum[i] < first - 0.5 * spacing_px:
            out[m, 0], out[m, 1] = from_end[i, 0], from_end[i, 1]
            m += 1
    for j in range(n_good):  # the runs' pixel steps smoothed over three samples
        for k in range(2):
            out[m + j, k] = moved[j, k] if j == 0 or j == n_good - 1 else \
                (moved[j - 1, k] + moved[j, k] + moved[j + 1, k]) / 3.0
    m += n_good
    for i in range(len(cum)):
        if cum[i] > s_last + 0.5 * spacing_px:
            out[m, 0], out[m, 1] = from_end[i, 0], from_end[i, 1]
            m += 1
    return True, out


def grasp_tangent(mask: np.ndarray, from_end: np.ndarray, s_grasp: float,
                  cable_width_px: float, options: GraspOptions | None = None,
                  tangent_options: TangentOptions | None = None, connector_px: float = 0.0
                  ) -> tuple[np.ndarray, Tangent, float] | None:
    """Stages 5 and 6: the grasp point ``s_grasp`` along the centerline, and the tangent.

    The centerline around the grasp point is resampled every ``sample_spacing_px`` and
    re-centred across the cable (:func:`cross_sections`); samples in crossings or with
    no run are dropped; the rest feed :func:`tangent_at`.

    Parameters
    ----------
    mask : ndarray of bool, shape (H, W)
    from_end : ndarray of shape (N, 2)
        The centerline starting at this end's tip.
    s_grasp : float
        Arc length of the grasp point from the tip, pixels.
    cable_width_px : float
    options, tangent_options : optional
    connector_px : float
        Length of the connector at the tip, pixels: the centerline along it is not
        re-centred (``GraspOptions.recentre_passes``).

    Returns
    -------
    (grasp_uv (2,), Tangent with its direction pointing towards the end, clean share)
        or None where too few samples are left.
    """
    opts = options or GraspOptions()
    t_opts = tangent_options or TangentOptions()
    found, grasp_uv, centred, sg, clean, s_grasp = _grasp_samples(
        _mask_bytes(mask), np.ascontiguousarray(from_end, dtype=np.float64), float(s_grasp),
        float(cable_width_px), float(connector_px), opts.recentre_passes,
        float(opts.fit_radius_px), float(opts.sample_spacing_px),
        float(opts.single_width_factor), float(opts.curved_fit_radius_px),
        float(t_opts.straight_tol_px))
    if not found:
        return None
    tangent = tangent_at(centred, sg, s_grasp, grasp_uv, t_opts,
                         min_radius_px=0.5 * cable_width_px)
    # ``tangent_at`` points along increasing s (away from the tip): turn it round
    tangent = Tangent(tangent.point, -tangent.direction, tangent.method, tangent.residual_px,
                      tangent.ellipse, tangent.arc_span_deg, tangent.note)
    return grasp_uv, tangent, clean


@njit(cache=True, nogil=True)
def _grasp_samples(mask: np.ndarray, from_end: np.ndarray, s_grasp: float,
                   cable_width_px: float, connector_px: float, passes: int,
                   fit_radius_px: float, spacing_px: float, single_width_factor: float,
                   curved_fit_radius_px: float, straight_tol_px: float):
    """The samples :func:`grasp_tangent` fits its tangent to: ``(found, grasp_uv,
    centred, s, clean, s_grasp)``, whether five or more are left, the grasp point, the
    re-centred samples and their arc lengths (only those within ``curved_fit_radius_px``
    of the grasp point where the stretch bends: its line fit's RMS residual reaches
    ``straight_tol_px``), the share of clean ones (:func:`_clean_samples`) and the grasp
    point's arc length (clamped to the centerline).

    Compiled: the re-centring passes, the resampling, the cross-sections and the choice
    of samples made some thirty NumPy calls an end between their compiled kernels.
    """
    for _ in range(passes):
        from_end = _recentre(mask, from_end, s_grasp + fit_radius_px, cable_width_px,
                             spacing_px, connector_px)
    s_grasp = min(s_grasp, _arc_length(from_end)[-1])
    pts, s, tan = _resample(from_end, spacing_px, s_grasp - fit_radius_px,
                            s_grasp + fit_radius_px)
    off, width = _nearest_runs(mask, pts, tan, math.ceil(1.5 * cable_width_px) + 1)
    good, clean = _clean_samples(off, width, s, cable_width_px, s_grasp, single_width_factor)
    idx = np.flatnonzero(good)
    if len(idx) < 5:
        return False, np.zeros(2), np.zeros((0, 2)), np.zeros(0), clean, s_grasp
    centred = np.empty((len(idx), 2))
    sg = np.empty(len(idx))
    n_near = 0
    for k in range(len(idx)):
        i = idx[k]  # moved across by the run's offset, along the normal (-t_v, t_u)
        centred[k, 0] = pts[i, 0] + off[i] * -tan[i, 1]
        centred[k, 1] = pts[i, 1] + off[i] * tan[i, 0]
        sg[k] = s[i]
        n_near += abs(s[i] - s_grasp) <= curved_fit_radius_px
    grasp_uv = np.array(_interp_at(centred, sg, s_grasp))  # (np.interp, per column)
    if 5 <= n_near < len(sg):
        _, q, d = _fit_line(centred)
        acc = 0.0
        for k in range(len(sg)):
            r = q[k, 0] * -d[1] + q[k, 1] * d[0]
            acc += r * r
        if math.sqrt(acc / len(sg)) >= straight_tol_px:  # it bends
            keep_c, keep_s = np.empty((n_near, 2)), np.empty(n_near)
            m = 0
            for k in range(len(sg)):
                if abs(sg[k] - s_grasp) <= curved_fit_radius_px:
                    keep_c[m, 0], keep_c[m, 1], keep_s[m] = centred[k, 0], centred[k, 1], sg[k]
                    m += 1
            centred, sg = keep_c, keep_s
    return True, grasp_uv, centred, sg, clean, s_grasp


@njit(cache=True, nogil=True)
def _clean_samples(off: np.ndarray, width: np.ndarray, s: np.ndarray, cable_width_px: float,
                   s_grasp: float, single_width_factor: float) -> tuple[np.ndarray, float]:
    """The samples of :func:`grasp_tangent` that fit the tangent (a bool per sample),
    and the share of clean ones.

    Samples with a run (``off`` finite) at most 1.3 widths (+ 1 px) wide are clean, but
    for one strip of a mask split along the cable (by a highlight or a dark core as
    light as the table): a run narrower than 0.7 widths whose middle lies more than
    0.15 widths aside from the others' (their median), where five others are left.
    Where another strand touches the cable or crosses it at a shallow angle, the run
    holds both and its middle lies off the cable's, yet it may be under 1.3 widths:
    runs wider than ``single_width_factor`` times the cable's own width here (the lower
    quartile of the clean runs: a strand beside only adds) are left out, where at least
    five samples and half the clean ones stay, and on each side of the grasp point
    three (or all that side's clean ones; else the fit would be extrapolated). Fewer
    than five left: every sample with a run.

    Compiled: two dozen NumPy calls on some forty samples cost 40 us an end.
    """
    n = len(off)
    good = np.empty(n, dtype=np.bool_)
    strip = np.empty(n, dtype=np.bool_)
    n_strip = n_plain = 0
    for i in range(n):
        good[i] = np.isfinite(off[i]) and width[i] <= 1.3 * cable_width_px + 1.0
        strip[i] = good[i] and width[i] < 0.7 * cable_width_px
        n_strip += strip[i]
        n_plain += good[i] and not strip[i]
    if n_strip and n_plain >= 5:
        plain = np.empty(n_plain)
        m = 0
        for i in range(n):
            if good[i] and not strip[i]:
                plain[m] = off[i]
                m += 1
        ref = _median_value(plain)
        for i in range(n):
            if strip[i] and abs(off[i] - ref) > 0.15 * cable_width_px:
                good[i] = False
    n_good = 0
    for i in range(n):  # (counts by loops: array reductions compile for long)
        n_good += good[i]
    clean = n_good / n if n else 0.0
    if single_width_factor > 0 and n_good >= 5:
        runs = np.empty(n_good)
        m = 0
        for i in range(n):
            if good[i]:
                runs[m] = width[i]
                m += 1
        own = max(cable_width_px, _kth_smallest(runs, n_good // 4))
        single = np.empty(n, dtype=np.bool_)
        n_single = single_before = single_after = good_before = good_after = 0
        for i in range(n):
            single[i] = good[i] and width[i] <= single_width_factor * own + 1.0
            n_single += single[i]
            if s[i] < s_grasp:
                single_before += single[i]
                good_before += good[i]
            if s[i] > s_grasp:
                single_after += single[i]
                good_after += good[i]
        if n_single >= max(5, 0.5 * n_good) and single_before >= min(3, good_before) \
                and single_after >= min(3, good_after):
            good, n_good = single, n_single
    if n_good < 5:
        for i in range(n):
            good[i] = np.isfinite(off[i])
    return good, clean


def world_pose(camera: Any, grasp_uv: np.ndarray, direction: np.ndarray, table_z: float,
               cam2world: np.ndarray | None = None) -> GraspPose | None:
    """Stage 7 (world): intersect the grasp point's viewline with the table ``z = table_z``.

    Parameters
    ----------
    camera : sensorimotor.camera.CameraModel
        Anything with ``viewline(uv, cam2world) -> Viewline(origin, direction)``.
    grasp_uv : ndarray of shape (2,)
    direction : ndarray of shape (2,)
        The cable's unit direction in the image at the grasp point.
    table_z : float
        Height of the table plane in the world frame, metres.
    cam2world : ndarray of shape (4, 4), optional
        The camera's pose in the world (identity: the world is the camera frame).

    Returns
    -------
    GraspPose or None
        None where the viewline misses the plane (parallel, or the plane behind).
    """
    uv = np.array([grasp_uv, np.asarray(grasp_uv) + 5.0 * np.asarray(direction)],
                  dtype=np.float64)
    line = camera.viewline(uv, cam2world)
    origin = np.asarray(line.origin, dtype=np.float64).reshape(-1, 3)
    ray = np.asarray(line.direction, dtype=np.float64).reshape(-1, 3)
    if np.any(np.abs(ray[:, 2]) < 1e-9):
        return None
    t = (table_z - origin[:, 2]) / ray[:, 2]
    if np.any(t <= 0) or not np.all(np.isfinite(t)):
        return None
    points = origin + t[:, None] * ray
    d = points[1] - points[0]
    cable_yaw = _half_turn(math.atan2(d[1], d[0]))
    return GraspPose(position=points[0], yaw=_half_turn(cable_yaw + math.pi / 2),
                     cable_yaw=cable_yaw)
