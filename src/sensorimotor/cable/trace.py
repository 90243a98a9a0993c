"""Stages 2 and 3: an automatic start point and the bidirectional sliding-window trace.

The paper (section II-B) places a window on the cable, moves it along the cable's
current direction, re-centres it on the cable pixels it holds and repeats, in both
directions from the start, until the cable ends. Here a window is an oriented rectangle
``step`` long and ``2 * half_width + 1`` wide, read as ``rows`` cross-sections normal to
the direction; its new centre is the mean centre of the cable run nearest the predicted
point in each row. A run much wider than the cable means a self-crossing (or a
connector): the window then goes straight on without re-centring, so the trace keeps the
branch that bends least and comes out on the far side. Each step may turn by at most
``max_turn_deg``. A trace that then runs along cable already traced (by either side, for
four steps, within 20 degrees of its direction) took a wrong way through the crossing
(a tight loop) or turned round at a plug or where the cable touches itself: it goes back
to where it entered the crossing and tries the other bends through it, and where none
helps it ends before the retraced stretch. A trace that ends inside a crossing it
entered while bending may instead have cut a tight bend at a slant (the window reads the
cable as wide there): it goes back once and takes that run for a slanted cut, turning on
the way it bends where a window there reads a run of plain width within the bound.

Windows a cable width long cannot follow a bend much tighter than that (the simulator's
loops bend down to one and a half widths radius): the re-centred point needs more than
the bounded turn, or the window cuts the cable at a slant and reads it as wide, and the
trace drifts off the cable. Where a trace's points leave the mask, it is traced again
with half steps in such bends (:func:`_shorter_in_bend`) and, only on that retry, with
turns up to twice the bound where the bounded step would land off the mask; the retry is
kept where fewer of its points lie off the mask and it is no more than a step shorter (on
the mask: steps to points off it do not count).

The per-step logic is plain Python; what it reads of the mask (a window is a few dozen
pixels, a step tries up to a dozen windows) is done by small Numba kernels on a flat
byte buffer of the mask, where NumPy's per-call overhead would dominate
(:func:`_next_window`, :func:`_window_kernel`, :func:`_path_on_mask`, :func:`_retraces`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np
from numba import njit

__all__ = [
    "Trace",
    "TraceOptions",
    "arc_length",
    "cross_sections",
    "find_start",
    "median",
    "point_at_arc_length",
    "project_to_polyline",
    "resample_polyline",
    "trace_cable",
]


@dataclass(frozen=True)
class TraceOptions:
    """Options of :func:`find_start` and :func:`trace_cable`."""

    step_per_width: float = 1.0  # window length (step) per cable width
    min_step_px: float = 4.0  # shortest step, pixels
    window_per_width: float = 1.5  # half the window's width per cable width
    rows: int = 2  # cross-sections read per window
    max_turn_deg: float = 35.0  # largest change of direction per step, degrees
    wide_factor: float = 1.6  # a run wider than this many cable widths is a crossing
    max_length_factor: float = 2.5  # the trace stops after this many cable lengths
    halve_off_mask: bool = True  # where a trace has points off the mask, trace again
    # with half steps in tight bends; that trace is kept where fewer of its points lie
    # off the mask and it is no more than a step shorter
    slant_bends: bool = False  # a wide run where the trace bends hard is first tried as
    # the cable cut at a slant, not a crossing (for a retry where a trace came out short:
    # on plain traces it takes crossings in loops for bends as often as it helps)

    def __post_init__(self) -> None:
        for name in ("step_per_width", "min_step_px", "window_per_width", "wide_factor",
                     "max_length_factor"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: must be positive, got {getattr(self, name)}")
        if self.rows < 1:
            raise ValueError(f"rows: must be >= 1, got {self.rows}")
        if not 0 < self.max_turn_deg < 90:
            raise ValueError(f"max_turn_deg: must lie in (0, 90), got {self.max_turn_deg}")


@dataclass(frozen=True)
class Trace:
    """An ordered centerline from end A to end B and the windows that traced it.

    Attributes
    ----------
    centerline : ndarray of shape (N, 2)
        ``uv`` points from end A (index 0) to end B, both end points included.
    widths : ndarray of shape (N,)
        The cable run's width at each point, pixels (the ends' copy their neighbour).
    wide : ndarray of bool, shape (N,)
        Points where the run was too wide to re-centre (crossings, connectors).
    window_centers : ndarray of shape (K, 2)
        Each window's centre, ``uv``.
    window_directions : ndarray of shape (K, 2)
        Each window's unit direction (its long axis).
    window_size : tuple of float
        ``(length, width)`` of every window, pixels.
    start_uv : ndarray of shape (2,)
    truncated : ndarray of bool, shape (2,)
        Whether end A / end B is cut by the image border.
    """

    centerline: np.ndarray
    widths: np.ndarray
    wide: np.ndarray
    window_centers: np.ndarray
    window_directions: np.ndarray
    window_size: tuple[float, float]
    start_uv: np.ndarray
    truncated: np.ndarray

    def __post_init__(self) -> None:
        n = self.centerline.shape[0]
        if self.centerline.shape != (n, 2) or n < 2:
            raise ValueError(f"centerline: must have shape (N>=2, 2), got "
                             f"{self.centerline.shape}")
        if self.widths.shape != (n,) or self.wide.shape != (n,):
            raise ValueError("widths, wide: must have shape (N,) like the centerline")
        k = self.window_centers.shape[0]
        if self.window_centers.shape != (k, 2) or self.window_directions.shape != (k, 2):
            raise ValueError("window_centers, window_directions: must have shape (K, 2)")
        if self.truncated.shape != (2,):
            raise ValueError("truncated: must have shape (2,)")


class _Mask:
    """A mask as the compiled trace reads it: its box of on-pixels, padded, as flat bytes.

    ``flat`` holds the mask's bounding box of on-pixels (the rest of the mask is off)
    inside a border of ``pad`` zeros, ``pw`` bytes a row; pixel ``(u, v)`` of the mask
    is byte ``(v + oy) * pw + u + ox``. A read reaching at most ``pad - 1`` px beyond
    the box (or the picture) needs no bounds check. (Only the box is copied: copying
    and padding a whole 640x480 mask took longer than a trace's reads.)
    """

    __slots__ = ("bytes", "flat", "h", "mask", "ox", "oy", "pad", "ph", "pw", "w")

    def __init__(self, mask: np.ndarray, pad: int = 0,
                 box: tuple[int, int, int, int] | None = None) -> None:
        self.h, self.w = mask.shape
        pad = int(pad)
        self.mask, self.pad = mask, pad  # (the caller's mask and border: see _padded)
        bytes_ = _mask_bytes(mask)
        self.bytes = bytes_  # the mask as bytes, non-zero on, (H, W)
        # (the caller's box of the on-pixels spares a scan of the whole mask, 50 us)
        u0, v0, bw, bh = cv2.boundingRect(bytes_) if box is None else _clipped(box, mask.shape)
        if bw == 0 or bh == 0:
            u0, v0, bw, bh = 0, 0, 1, 1
        self.ox, self.oy = pad - u0, pad - v0
        self.pw, self.ph = bw + 2 * pad, bh + 2 * pad
        self.flat = cv2.copyMakeBorder(bytes_[v0:v0 + bh, u0:u0 + bw], pad, pad, pad, pad,
                                       cv2.BORDER_CONSTANT, value=0).ravel()

    def at(self, x: float, y: float) -> bool:
        """Whether the pixel nearest (x, y) is on (:func:`_at`)."""
        return _at(_reader(self), x, y)


def _padded(mask: np.ndarray, pad: int, box: tuple[int, int, int, int] | None,
            grid: _Mask | None) -> _Mask:
    """``grid`` where it pads ``mask`` by ``pad`` or more (a caller's, built once for
    several stages: a wider border of zeros reads the same), else a new :class:`_Mask`."""
    if grid is not None and grid.mask is mask and grid.pad >= pad:
        return grid
    return _Mask(mask, pad, box)


def _clipped(box: tuple[int, int, int, int], shape: tuple[int, int]
             ) -> tuple[int, int, int, int]:
    """``(u0, v0, width, height)`` cut to a picture of ``shape`` (H, W)."""
    u0, v0 = max(0, int(box[0])), max(0, int(box[1]))
    u1 = min(shape[1], int(box[0]) + int(box[2]))
    v1 = min(shape[0], int(box[1]) + int(box[3]))
    return u0, v0, max(0, u1 - u0), max(0, v1 - v0)


class _Visited:
    """The points traced so far: whether a new point lies on cable already traced,
    running the same way (or back).

    Rows of ``points`` are (x, y, dx, dy, side, index); a trace has a few hundred, so
    the compiled query scans them all (:func:`_retraces`).
    """

    __slots__ = ("n", "points", "radius2")

    def __init__(self, width: float) -> None:
        self.radius2 = (0.75 * width) ** 2
        self.points = np.empty((256, 6))
        self.n = 0

    def reserve(self, more: int) -> None:
        """Room for ``more`` points beyond those held (the compiled trace adds them)."""
        if self.n + more > len(self.points):
            grown = np.empty((max(2 * len(self.points), self.n + more), 6))
            grown[:self.n] = self.points[:self.n]
            self.points = grown

    def add(self, x: float, y: float, dx: float, dy: float, side: int, index: int) -> None:
        self.reserve(1)
        self.points[self.n] = (x, y, dx, dy, side, index)
        self.n += 1

    def forget(self, side: int, index: int) -> None:
        """Drop this side's points from ``index`` on."""
        p = self.points[:self.n]
        keep = p[(p[:, 4] != side) | (p[:, 5] < index)]
        self.points[:len(keep)] = keep
        self.n = len(keep)

    def retraces(self, x: float, y: float, dx: float, dy: float, side: int,
                 recent: int, cos_min: float) -> bool:
        """A traced point within 0.75 widths whose direction is within ``acos(cos_min)``
        of (dx, dy) or of its reverse, not one of this side's last ``recent`` points."""
        return _retraces(self.points, self.n, x, y, dx, dy, side, recent, cos_min,
                         self.radius2)


@njit(cache=True, nogil=True)
def _retraces(points: np.ndarray, n: int, x: float, y: float, dx: float, dy: float,
              side: int, recent: int, cos_min: float, radius2: float) -> bool:
    """:meth:`_Visited.retraces` over the first ``n`` rows (compiled: it runs once a
    step, and a grid of Python lists took 0.15 ms an image)."""
    for i in range(n):
        ps, pk = points[i, 4], points[i, 5]
        if (pk >= recent) if ps == side else (pk < 2):
            continue  # this side's last points, the other's first
        if (points[i, 0] - x) ** 2 + (points[i, 1] - y) ** 2 <= radius2 \
                and abs(points[i, 2] * dx + points[i, 3] * dy) >= cos_min:
            return True
    return False


@njit(cache=True, nogil=True)
def _split(x: float) -> tuple[float, float]:
    """Veltkamp's split of ``x`` into two halves of 26 bits (Dekker 5.5, 5.6)."""
    t = x * 134217729.0  # 2 ** 27 + 1
    hi = t - (t - x)
    return hi, x - hi


@njit(cache=True, nogil=True)
def _exact_mul(x: float, y: float) -> tuple[float, float]:
    """``x * y`` as a sum of two doubles, exactly (Dekker 5.12)."""
    xh, xl = _split(x)
    yh, yl = _split(y)
    p = xh * yh
    q = xh * yl + xl * yh
    z = p + q
    return z, p - z + q + xl * yl


@njit(cache=True, nogil=True)
def _hypot(x: float, y: float) -> float:
    """``math.hypot`` as CPython 3.11 computes it (vector_norm: scaled, with lossless
    squares and sums and a differential correction), to the last bit.

    The trace's decisions were tuned with CPython's hypot, which is correctly rounded
    in nearly every case; Numba's ``math.hypot`` calls the C library's, which differs
    in the last bit for about one pair in 200, enough to move a traced point.
    """
    x, y = abs(x), abs(y)
    big = max(x, y)
    if math.isinf(big):
        return big
    if math.isnan(x) or math.isnan(y):
        return math.nan
    if big == 0.0:
        return big
    e = math.frexp(big)[1]
    if e < -1023:  # subnormal (CPython rescales by DBL_MIN first): never a pixel distance
        return math.hypot(x, y)
    scale = math.ldexp(1.0, -e)
    csum, frac1, frac2 = 1.0, 0.0, 0.0
    for v in (x * scale, y * scale):
        hi, lo = _exact_mul(v, v)
        total = csum + hi
        frac2 += (csum - total) + hi
        csum = total
        frac1 += lo
    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
    hi, lo = _exact_mul(-h, h)
    total = csum + hi
    frac2 += (csum - total) + hi
    csum = total
    frac1 += lo
    h += (csum - 1.0 + (frac1 + frac2)) / (2.0 * h)
    return h / scale


@njit(cache=True, nogil=True)
def _section(buf: np.ndarray, pw: int, bx: float, by: float, nx: float, ny: float,
             r: int) -> tuple[float, int]:
    """The cable run nearest buffer point ``(bx, by)`` along the normal: (centre offset,
    width), width 0 where there is none within ``r`` px.

    ``(bx, by)`` is in padded-buffer coordinates plus 0.5, so that ``int()`` truncates
    like ``floor()`` would round (the coordinates are positive in the padding).
    """
    if buf[int(by) * pw + int(bx)]:
        t0 = 0
    else:
        t0 = r + 1
        for k in range(1, r + 1):
            if buf[int(by + k * ny) * pw + int(bx + k * nx)]:
                t0 = k
                break
            if buf[int(by - k * ny) * pw + int(bx - k * nx)]:
                t0 = -k
                break
        if t0 == r + 1:
            return 0.0, 0
    lo = t0
    while lo > -r and buf[int(by + (lo - 1) * ny) * pw + int(bx + (lo - 1) * nx)]:
        lo -= 1
    hi = t0
    while hi < r and buf[int(by + (hi + 1) * ny) * pw + int(bx + (hi + 1) * nx)]:
        hi += 1
    return 0.5 * (lo + hi), hi - lo + 1


@njit(cache=True, nogil=True)
def _window_kernel(buf: np.ndarray, pw: int, ox: int, oy: int, x: float, y: float,
                   dx: float, dy: float, step: float, r: int,
                   rows: int) -> tuple[float, float]:
    """:func:`_window` on the padded buffer: (lateral offset, width), width 0 for none.

    Compiled: the trace's innermost loop, a few dozen byte reads per row and some 130
    windows an image, took 2 ms an image as Python (0.1 ms compiled).
    """
    nx, ny = -dy, dx
    total = 0.0
    count = 0
    widths = np.empty(rows, np.int64)
    for i in range(rows):
        a = 0.0 if rows == 1 else step * (i / (rows - 1) - 0.5) * 0.66
        off, wid = _section(buf, pw, x + a * dx + ox + 0.5, y + a * dy + oy + 0.5, nx, ny, r)
        if wid > 0:
            total += off  # (in row order, as a Python sum of the offsets would)
            widths[count] = wid
            count += 1
    if count == 0:
        return 0.0, 0.0
    for i in range(1, count):  # an insertion sort of a few widths (np.sort compiles in 2 s)
        v, j = widths[i], i
        while j > 0 and widths[j - 1] > v:
            widths[j] = widths[j - 1]
            j -= 1
        widths[j] = v
    return total / count, float(widths[count // 2])


def _window(m: _Mask, x: float, y: float, dx: float, dy: float, step: float, r: int,
            rows: int) -> tuple[float, float] | None:
    """Read one window centred at (x, y) along (dx, dy): (lateral offset, width) or None.

    The window is ``rows`` cross-sections normal to (dx, dy), spread over two thirds of
    ``step``; each gives the centre and width of the cable run nearest its point, the
    window their mean offset and median width.
    """
    off, wid = _window_kernel(m.flat, m.pw, m.ox, m.oy, x, y, dx, dy, step, r, rows)
    return (off, wid) if wid > 0.0 else None


@njit(cache=True, nogil=True)
def _path_on_mask(buf: np.ndarray, pw: int, ph: int, ox: int, oy: int, w: int, h: int,
                  x0: float, y0: float, x1: float, y1: float) -> bool:
    """Whether the straight path from (x0, y0) to (x1, y1), read every pixel, is off
    the mask for no two pixels running (compiled: :func:`_joined` reads it for every
    window the trace takes, 0.3 ms an image as Python)."""
    n = math.ceil(_hypot(x1 - x0, y1 - y0))
    ddx, ddy = (x1 - x0) / max(n, 1), (y1 - y0) / max(n, 1)
    bx, by = x0 + ox + 0.5, y0 + oy + 0.5
    # on the picture and in the buffer (beyond it the mask is off)
    lo_u, hi_u = max(0, ox), min(pw, w + ox)
    lo_v, hi_v = max(0, oy), min(ph, h + oy)
    # every second pixel first (a gap of two pixels or more holds one of them): the
    # common case, cable all along, costs half the reads
    for k in range(2, n + 1, 2):
        u, v = int(bx + k * ddx), int(by + k * ddy)  # truncation: floor (padding)
        if not (lo_u <= u < hi_u and lo_v <= v < hi_v and buf[v * pw + u]):
            break
    else:
        return True
    off = 0
    for k in range(1, n + 1):
        u, v = int(bx + k * ddx), int(by + k * ddy)
        if lo_u <= u < hi_u and lo_v <= v < hi_v and buf[v * pw + u]:
            off = 0
        else:
            off += 1
            if off == 2:
                return False
    return True


_NONE, _FOUND, _ACROSS_TABLE, _LEAVES = 0, 1, 2, 3  # what _next_window found


@njit(cache=True, nogil=True)
def _next_window(buf: np.ndarray, pw: int, ph: int, ox: int, oy: int, w: int, h: int,
                 x: float, y: float, dx: float, dy: float, step: float, r: int, rows: int,
                 min_width: float, ax: float, ay: float, turn_cos: np.ndarray,
                 turn_sin: np.ndarray, fracs: np.ndarray, k0: int, n: int) -> tuple:
    """The trace's search for its next window: from try ``k0`` on, the first window a
    step ``fracs[k]`` ahead, turned by the angle of ``turn_cos[k]``, ``turn_sin[k]``,
    that reads a run at least ``min_width`` wide joined to (ax, ay) along the mask.

    Returns ``(k, what, qx, qy, ex, ey, offset, width)``: ``what`` is ``_FOUND``;
    ``_ACROSS_TABLE`` where the path to the run leaves the mask (the caller asks the
    mask's connectivity, :func:`_near_connected`, and goes on from ``k + 1`` if not);
    ``_LEAVES`` where the straight step (try 0) leaves the picture; ``_NONE``.
    (Compiled: a dozen windows a step were 0.4 ms an image of Python calls.)
    """
    for k in range(k0, n):
        c, s = turn_cos[k], turn_sin[k]
        ex, ey = c * dx - s * dy, s * dx + c * dy
        qx, qy = x + step * fracs[k] * ex, y + step * fracs[k] * ey
        if not (-0.5 <= qx <= w - 0.5 and -0.5 <= qy <= h - 0.5):
            if k == 0:  # straight on, a full step
                return k, _LEAVES, qx, qy, ex, ey, 0.0, 0.0
            continue
        off, wid = _window_kernel(buf, pw, ox, oy, qx, qy, ex, ey, step * fracs[k], r, rows)
        # a sliver (the corner of the end face) is no continuation, nor is cable across
        # a strip of table
        if wid > 0.0 and wid >= min_width:
            if _path_on_mask(buf, pw, ph, ox, oy, w, h, ax, ay, qx - off * ey, qy + off * ex):
                return k, _FOUND, qx, qy, ex, ey, off, wid
            return k, _ACROSS_TABLE, qx, qy, ex, ey, off, wid
    return n, _NONE, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0


# ---- the per-step trace, compiled ------------------------------------------------------
# ``mk`` below is a mask as the compiled code reads it: (flat padded bytes, pw, ph, ox, oy,
# w, h, the (H, W) bytes), see :class:`_Mask` and :func:`_reader`.


def _reader(m: _Mask) -> tuple:
    """The mask ``m`` as the compiled trace reads it (``mk``)."""
    return (m.flat, m.pw, m.ph, m.ox, m.oy, m.w, m.h, m.bytes)


@njit(cache=True, nogil=True)
def _at(mk: tuple, x: float, y: float) -> bool:
    """:meth:`_Mask.at`: whether the pixel nearest (x, y) is on."""
    buf, pw, ph, ox, oy, w, h, _ = mk
    u = math.floor(x + 0.5)
    v = math.floor(y + 0.5)
    bu, bv = u + ox, v + oy
    return 0 <= u < w and 0 <= v < h and 0 <= bu < pw and 0 <= bv < ph \
        and buf[bv * pw + bu] != 0


@njit(cache=True, nogil=True)
def _inside(mk: tuple, x: float, y: float) -> bool:
    """:meth:`_Mask.inside`: whether (x, y) lies on the pixel grid."""
    return -0.5 <= x <= mk[5] - 0.5 and -0.5 <= y <= mk[6] - 0.5


@njit(cache=True, nogil=True)
def _march(mk: tuple, x: float, y: float, dx: float, dy: float, limit: float) -> float:
    """How far the mask stays on from (x, y) along (dx, dy), in half-pixel steps."""
    t = 0.0
    while t + 0.5 <= limit and _at(mk, x + (t + 0.5) * dx, y + (t + 0.5) * dy):
        t += 0.5
    return t


@njit(cache=True, nogil=True)
def _border_exit(mk: tuple, x: float, y: float, dx: float, dy: float) -> float:
    """Distance along (dx, dy) from (x, y) to the border of the pixel grid."""
    t, any_ = np.inf, False
    for p, d, hi in ((x, dx, mk[5] - 0.5), (y, dy, mk[6] - 0.5)):
        if d > 1e-12:
            t, any_ = min(t, (hi - p) / d), True
        elif d < -1e-12:
            t, any_ = min(t, (-0.5 - p) / d), True
    return max(0.0, t) if any_ else 0.0


@njit(cache=True, nogil=True)
def _nearest_on(img: np.ndarray, a: int, b: int, c: int, d: int, u: int, v: int,
                g: int) -> tuple[int, int]:
    """The on-pixel of ``img[c:d, a:b]`` nearest (u, v) (box coordinates) within ``g``
    px along each axis, the first in row order of equally near ones; (-1, -1) if none."""
    best, bu, bv = -1, -1, -1
    for i in range(max(0, v - g), min(d - c, max(0, v + g + 1))):
        for j in range(max(0, u - g), min(b - a, max(0, u + g + 1))):
            if img[c + i, a + j]:
                d2 = (i - v) ** 2 + (j - u) ** 2
                if best < 0 or d2 < best:
                    best, bu, bv = d2, j, i
    return bu, bv


@njit(cache=True, nogil=True)
def _near_connected(mk: tuple, x0: float, y0: float, x1: float, y1: float,
                    margin: float) -> bool:
    """Whether two points lie on mask connected within their bounding box grown by
    ``margin`` pixels; a point off the mask (a window centred between two strands, a
    point past an end face) stands for the mask pixel nearest it within ``margin``.

    (A straight path may cut across the notch of table where two strands meet at an
    acute crossing; the mask joins them there.) Eight-connected, as
    ``cv2.connectedComponents(..., connectivity=8)`` labels the box: a flood fill from
    the first point's pixel.
    """
    img, h, w = mk[7], mk[6], mk[5]
    g = math.ceil(margin)
    a = max(0, math.floor(min(x0, x1) + 0.5) - g)
    b = min(w, math.floor(max(x0, x1) + 0.5) + g + 1)
    c = max(0, math.floor(min(y0, y1) + 0.5) - g)
    d = min(h, math.floor(max(y0, y1) + 0.5) + g + 1)
    if a >= b or c >= d:
        return False
    u0, v0 = _nearest_on(img, a, b, c, d, math.floor(x0 + 0.5) - a,
                         math.floor(y0 + 0.5) - c, g)
    u1, v1 = _nearest_on(img, a, b, c, d, math.floor(x1 + 0.5) - a,
                         math.floor(y1 + 0.5) - c, g)
    if u0 < 0 or u1 < 0:
        return False
    seen = np.zeros((d - c, b - a), np.uint8)
    stack = np.empty(((d - c) * (b - a), 2), np.int64)
    stack[0, 0], stack[0, 1] = v0, u0
    seen[v0, u0] = 1
    n = 1
    while n:
        n -= 1
        i, j = stack[n, 0], stack[n, 1]
        if i == v1 and j == u1:
            return True
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                p, q = i + di, j + dj
                if 0 <= p < d - c and 0 <= q < b - a and not seen[p, q] \
                        and img[c + p, a + q]:
                    seen[p, q] = 1
                    stack[n, 0], stack[n, 1] = p, q
                    n += 1
    return False


@njit(cache=True, nogil=True)
def _joined(mk: tuple, x0: float, y0: float, x1: float, y1: float, margin: float) -> bool:
    """Whether the cable runs from (x0, y0) (the last traced point on the mask) on to
    (x1, y1), not across table.

    A window may find cable across a strip of table (the other end lying next to a
    plug, a strand beside the one traced): that is no continuation. The straight path
    is read every pixel; where it is off the mask for two pixels or more, the two
    points must be connected in the mask near them (:func:`_near_connected`).
    """
    return _path_on_mask(mk[0], mk[1], mk[2], mk[3], mk[4], mk[5], mk[6], x0, y0, x1, y1) \
        or _near_connected(mk, x0, y0, x1, y1, margin)


@njit(cache=True, nogil=True)
def _window_at(mk: tuple, x: float, y: float, dx: float, dy: float, step: float, r: int,
               rows: int) -> tuple[float, float]:
    """:func:`_window_kernel` on ``mk``: (lateral offset, width), width 0 for none."""
    return _window_kernel(mk[0], mk[1], mk[3], mk[4], x, y, dx, dy, step, r, rows)


@njit(cache=True, nogil=True)
def _sum_last3(turns: np.ndarray, n: int) -> float:
    """The sum of the last (up to) three of ``turns[:n]``, in order (as Python's sum)."""
    total = 0.0
    for i in range(n - min(3, n), n):
        total += turns[i]
    return total


@njit(cache=True, nogil=True)
def _mean_last3(turns: np.ndarray, n: int) -> float:
    """The mean of the last (up to) three of ``turns[:n]`` (0 for none)."""
    return _sum_last3(turns, n) / max(1, min(3, n))


@njit(cache=True, nogil=True)
def _shorter_in_bend(mk: tuple, x: float, y: float, dx: float, dy: float, found: tuple,
                     turns: np.ndarray, n_turns: int, ax: float, ay: float, step: float,
                     r: int, width: float, rows: int, wide_thr: float, max_turn: float,
                     edge_slack: float) -> tuple:
    """Half a step instead of a full one where the cable bends tighter than a full step
    follows.

    A full step's window in a tight bend (a small loop, a hooked end) lies so far
    outside the cable's curve that its re-centred point needs a turn beyond the bound
    (the bounded step then lands beside the cable and the trace drifts off it), or it
    cuts the cable at a slant and reads it as wide where the trace has been bending
    (taken for a crossing, the trace goes straight on, off the cable). Half a step
    ahead, straight on or turned the way the cable bends, the window needs half the
    turn: it is taken where it reads a run of plain width within the bound. ``found``
    is the full step's ``(qx, qy, ex, ey, offset, width, frac)``; returns it or the
    half step's (``frac`` -0.5).
    """
    qx, qy, ex, ey, off, wid, _ = found
    cos_max = math.cos(max_turn)
    if wid > wide_thr:
        if n_turns == 0:
            return found
        bend = _mean_last3(turns, n_turns)
        if abs(bend) <= 0.25 * max_turn:
            return found
        sgn = 1.0 if bend > 0 else -1.0
    else:
        vx, vy = qx - off * ey - x, qy + off * ex - y
        norm = _hypot(vx, vy)
        if norm < 1e-9 or (vx * dx + vy * dy) / norm >= cos_max:
            return found
        sgn = 1.0 if dx * vy - dy * vx > 0 else -1.0
    for ang in (0.0, 0.5 * sgn * max_turn, sgn * max_turn):
        c, s = math.cos(ang), math.sin(ang)
        ex, ey = c * dx - s * dy, s * dx + c * dy
        qx, qy = x + 0.5 * step * ex, y + 0.5 * step * ey
        if not _inside(mk, qx, qy):
            continue
        off, wid = _window_at(mk, qx, qy, ex, ey, 0.5 * step, r, rows)
        if wid == 0.0 or not 0.6 * width <= wid <= wide_thr:
            continue
        cx, cy = qx - off * ey, qy + off * ex
        vx, vy = cx - x, cy - y
        norm = _hypot(vx, vy)
        if norm > 1e-9 and (vx * dx + vy * dy) / norm >= cos_max \
                and _joined(mk, ax, ay, cx, cy, edge_slack):
            return (qx, qy, ex, ey, off, wid, -0.5)
    return found


@njit(cache=True, nogil=True)
def _cut_tail(n: int, k: int) -> int:
    """The length of a list of ``n`` after ``del lst[n - k:]`` (Python's slice rules: a
    negative start counts from the end)."""
    start = n - k
    if start < 0:
        start = max(0, start + n)
    return min(n, start)


@njit(cache=True, nogil=True)
def _forget(vis: np.ndarray, n_vis: int, side: int, index: int) -> int:
    """Drop this side's visited points from ``index`` on; the new count."""
    kept = 0
    for i in range(n_vis):
        if vis[i, 4] != side or vis[i, 5] < index:
            for c in range(6):  # (element by element: a row assignment compiles in 2 s)
                vis[kept, c] = vis[i, c]
            kept += 1
    return kept


@njit(cache=True, nogil=True)
def _trace_side_kernel(mk: tuple, x: float, y: float, dx: float, dy: float, width: float,
                       step: float, r: int, rows: int, wide_factor: float, max_turn: float,
                       slant_bends: bool, max_steps: int, vis: np.ndarray, n_vis: int,
                       radius2: float, side: int, halve: bool, turn_cos: np.ndarray,
                       turn_sin: np.ndarray, fracs: np.ndarray, n_tries: int, n_far: int,
                       pts: np.ndarray, wids: np.ndarray, wides: np.ndarray,
                       wins: np.ndarray) -> tuple[int, int, bool, int]:
    """One side of the trace (see :func:`_trace_side`), into ``pts``, ``wids``, ``wides``
    and ``wins`` (each with room for ``2 max_steps + 4`` rows); returns the numbers of
    points and windows, whether the side was cut by the border, and the new count of
    the visited points ``vis`` (rows (x, y, dx, dy, side, index), shared by both sides).
    """
    wide_thr = wide_factor * width
    narrow = math.ceil(0.75 * width) + 1
    edge_slack = 0.5 * width + 1.0  # off-mask pixels forgiven at a path's ends (_joined)
    cos_max = math.cos(max_turn)
    cos_max2 = math.cos(2.0 * max_turn)
    n_pts, n_win = 0, 0
    turns = np.empty(max_steps + 1)  # signed turn of the plain steps so far, radians
    n_turns = 0
    in_crossing = 0
    truncated = False
    # a trace that meets cable it has already traced, running along it (not across, as
    # at a crossing), took a wrong turn (at a plug, or where the cable touches itself)
    recent_gap = math.ceil(4.0 * width / step) + 2
    cos_parallel = math.cos(math.radians(20.0))
    retraced = 0
    # the state on entering the last crossing: x, y, dx, dy and the counts of points,
    # windows and turns then (turns since are appended to those)
    has_snap = False
    snap_x = snap_y = snap_dx = snap_dy = 0.0
    snap_pts = snap_win = snap_turns = 0
    alternatives = np.empty(3)  # bends through it not yet tried, radians (None: -1)
    n_alt = -1
    has_override, override = False, 0.0  # the bend to take through it on a retry
    # a trace that dead-ends in a crossing may have cut a tight bend at a slant: once per
    # crossing it goes back and takes that wide run for a slanted cut (as slant_bends)
    slant_at = -1  # the crossing (its snapshot's point count) so retried
    slant_now = False  # this step is that retry
    ax, ay = x, y  # the last traced point on the mask (see _joined)
    for _ in range(max_steps):
        if _at(mk, x, y):
            ax, ay = x, y
        has_found = False
        found = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        leaves = False
        k, n = 0, n_tries + (n_far if in_crossing else 0)
        while k < n:  # the first of the tries whose window finds the cable
            k, got, qx, qy, ex, ey, off, wid = _next_window(
                mk[0], mk[1], mk[2], mk[3], mk[4], mk[5], mk[6], x, y, dx, dy, step, r,
                rows, 0.6 * width, ax, ay, turn_cos, turn_sin, fracs, k, n)
            if got == _LEAVES:
                leaves = True
            elif got == _FOUND or (got == _ACROSS_TABLE and _near_connected(
                    mk, ax, ay, qx - off * ey, qy + off * ex, edge_slack)):
                has_found = True
                found = (qx, qy, ex, ey, off, wid, fracs[k])
            elif got == _ACROSS_TABLE:
                k += 1
                continue
            break
        if (slant_bends or slant_now) and has_found and found[5] > wide_thr \
                and not in_crossing and not has_override and n_turns >= 2:
            # a wide run in a tight bend may be the cable cut at a slant, not a crossing:
            # where a window turned further the way the trace has been bending reads a
            # run as wide as the cable, that is the way on
            bend = _mean_last3(turns, n_turns)
            if abs(bend) > 0.25 * max_turn:
                sgn = 1.0 if bend > 0 else -1.0
                for ang, frac in ((0.5, 1.0), (1.0, 1.0), (1.0, 0.5), (1.5, 0.5)):
                    c, s = math.cos(sgn * ang * max_turn), math.sin(sgn * ang * max_turn)
                    ex, ey = c * dx - s * dy, s * dx + c * dy
                    qx, qy = x + step * frac * ex, y + step * frac * ey
                    if not _inside(mk, qx, qy):
                        continue
                    off, wid = _window_at(mk, qx, qy, ex, ey, step * frac, r, rows)
                    if wid > 0.0 and 0.6 * width <= wid <= 1.4 * width + 1.0:
                        found = (qx, qy, ex, ey, off, wid, frac)
                        break
        if halve and has_found and not leaves and found[6] == 1.0 \
                and not in_crossing and not has_override:
            found = _shorter_in_bend(mk, x, y, dx, dy, found, turns, n_turns, ax, ay, step,
                                     r, width, rows, wide_thr, max_turn, edge_slack)
        if leaves:
            t_exit = _border_exit(mk, x, y, dx, dy)
            run = _march(mk, x, y, dx, dy, t_exit + 1.0)
            if run >= t_exit - 1.0:  # the cable runs on to the border: cut there
                t = min(run, t_exit)
                pts[n_pts, 0], pts[n_pts, 1] = x + t * dx, y + t * dy
                wids[n_pts] = wids[n_pts - 1] if n_pts else width
                wides[n_pts] = False
                n_pts += 1
                return n_pts, n_win, True, n_vis
            has_found = False
            # the cable ends before the border: fall through to the tip search below
        slant_now = False
        if not has_found and in_crossing and has_snap and snap_pts != slant_at \
                and not slant_bends and snap_turns >= 2 \
                and abs(_sum_last3(turns, snap_turns)) > 0.25 * max_turn * min(3, snap_turns):
            # (only where the trace was bending: elsewhere the retry would repeat it)
            x, y, dx, dy = snap_x, snap_y, snap_dx, snap_dy  # back to the crossing
            n_vis = _forget(vis, n_vis, side, snap_pts)
            n_pts, n_win, n_turns = snap_pts, snap_win, snap_turns
            ax, ay = x, y
            in_crossing = 0
            retraced = 0
            n_alt = -1
            slant_at, slant_now = snap_pts, True
            continue
        if not has_found:
            backed = not _at(mk, x, y)
            if backed:  # a window's outer row reached past the end: back off
                back = 0.5
                while back < step and not _at(mk, x - back * dx, y - back * dy):
                    back += 0.5
                x, y = x - back * dx, y - back * dy
                if n_pts:
                    n_pts -= 1
            t = _march(mk, x, y, dx, dy, step + r)
            tx, ty = x + (t + 0.25) * dx, y + (t + 0.25) * dy
            if t > 0.0 or backed:
                pts[n_pts, 0], pts[n_pts, 1] = tx, ty
                wids[n_pts] = wids[n_pts - 1] if n_pts else width
                wides[n_pts] = False
                n_pts += 1
            truncated = not _inside(mk, tx + 1.5 * dx, ty + 1.5 * dy)
            return n_pts, n_win, truncated, n_vis
        qx, qy, ex, ey, off, wid, frac = found
        wins[n_win, 0], wins[n_win, 1], wins[n_win, 2], wins[n_win, 3] = qx, qy, ex, ey
        n_win += 1
        if wid > wide_thr:  # crossing or connector: on along the recent curvature (the
            # branch that bends least), re-centred only as far as needed to stay on the
            # run (a crossing's run is lopsided)
            if not in_crossing and not has_override:  # entering: remember the way back
                has_snap = True
                snap_x, snap_y, snap_dx, snap_dy = x, y, dx, dy
                snap_pts, snap_win, snap_turns = n_pts, n_win, n_turns
                n_alt = -1
            slack = 0.5 * (wid - width)
            shift = min(max(0.0, off - slack), off + slack)
            x, y = qx - shift * ey, qy + shift * ex
            bend = _mean_last3(turns, n_turns)
            bend = max(-0.5 * max_turn, min(0.5 * max_turn, bend))
            if has_override:
                bend, has_override = override, False
            elif n_alt < 0 and has_snap:
                # the other bends, the furthest from this one first (a stable sort)
                n_alt = 0
                for b in (-0.5 * max_turn, 0.0, 0.5 * max_turn):
                    if abs(b - bend) > 0.2 * max_turn:
                        i = n_alt
                        while i > 0 and abs(alternatives[i - 1] - bend) < abs(b - bend):
                            alternatives[i] = alternatives[i - 1]
                            i -= 1
                        alternatives[i] = b
                        n_alt += 1
            c, s = math.cos(bend), math.sin(bend)
            dx, dy = c * ex - s * ey, s * ex + c * ey
            pts[n_pts, 0], pts[n_pts, 1] = x, y
            wids[n_pts] = wid
            wides[n_pts] = True
            n_pts += 1
            in_crossing = 4
            # look past the crossing for the plain stretch that continues this branch
            # (a narrow search across, so the other branch is not taken)
            if _at(mk, x, y):
                ax, ay = x, y
            for ahead in (1.0, 1.5, 2.0, 2.5, 3.0):
                jx, jy = x + ahead * step * dx, y + ahead * step * dy
                if not _inside(mk, jx, jy):
                    break
                off, wid = _window_at(mk, jx, jy, dx, dy, step, narrow, rows)
                if wid > 0.0 and 0.6 * width <= wid <= 1.4 * width + 1.0 \
                        and abs(off) <= 0.5 * width and _joined(
                            mk, ax, ay, jx - off * dy, jy + off * dx, edge_slack):
                    wins[n_win, 0], wins[n_win, 1] = jx, jy
                    wins[n_win, 2], wins[n_win, 3] = dx, dy
                    n_win += 1
                    x, y = jx - off * dy, jy + off * dx
                    pts[n_pts, 0], pts[n_pts, 1] = x, y
                    wids[n_pts] = wid
                    wides[n_pts] = False
                    n_pts += 1
                    in_crossing = 0
                    break
            continue
        in_crossing = max(0, in_crossing - 1)
        cx, cy = qx - off * ey, qy + off * ex
        vx, vy = cx - x, cy - y
        norm = _hypot(vx, vy)
        if norm < 1e-9:
            break
        nx_, ny_ = vx / norm, vy / norm
        if nx_ * dx + ny_ * dy < cos_max:  # bound the turn
            sgn = 1.0 if dx * ny_ - dy * nx_ > 0 else -1.0
            c, s = math.cos(sgn * max_turn), math.sin(sgn * max_turn)
            bx, by = c * dx - s * dy, s * dx + c * dy
            # ... unless (on the retry with half steps) the bounded step lands off the
            # cable and the re-centred point, on it, needs at most twice the bound
            if not halve or _at(mk, x + norm * bx, y + norm * by) or not _at(mk, cx, cy) \
                    or nx_ * dx + ny_ * dy < cos_max2:
                nx_, ny_ = bx, by
                cx, cy = x + norm * nx_, y + norm * ny_
        if _retraces(vis, n_vis, cx, cy, nx_, ny_, side, n_pts - recent_gap, cos_parallel,
                     radius2):
            retraced += 1
            if retraced >= 4 and has_snap and n_alt > 0:
                # the crossing sent the trace back along itself: go back there and take
                # the next way through it
                x, y, dx, dy = snap_x, snap_y, snap_dx, snap_dy
                n_vis = _forget(vis, n_vis, side, snap_pts)
                n_pts, n_win, n_turns = snap_pts, snap_win, snap_turns
                has_override, override = True, alternatives[0]
                for i in range(n_alt - 1):
                    alternatives[i] = alternatives[i + 1]
                n_alt -= 1
                in_crossing = 0
                retraced = 0
                continue
            if retraced >= 4:  # four steps along traced cable: not a shallow crossing
                n_pts = _cut_tail(n_pts, 3)
                n_win = _cut_tail(n_win, 4)
                while n_pts and wides[n_pts - 1]:  # back out of the plug or crossing
                    n_pts -= 1
                return n_pts, n_win, False, n_vis
        else:
            retraced = 0
        # (per full step: a half step in a tight bend turns half as far)
        turns[n_turns] = math.atan2(dx * ny_ - dy * nx_, dx * nx_ + dy * ny_) \
            * (2.0 if frac < 0.0 else 1.0)
        n_turns += 1
        x, y, dx, dy = cx, cy, nx_, ny_
        vis[n_vis, 0], vis[n_vis, 1], vis[n_vis, 2], vis[n_vis, 3] = x, y, dx, dy
        vis[n_vis, 4], vis[n_vis, 5] = side, n_pts
        n_vis += 1
        pts[n_pts, 0], pts[n_pts, 1] = x, y
        wids[n_pts] = wid
        wides[n_pts] = False
        n_pts += 1
    return n_pts, n_win, truncated, n_vis


@functools.lru_cache(maxsize=8)
def _turns(max_turn: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, int]:
    """The turns a window tries, in order: ``(cos, sin, step fraction, n_tries, n_far)``,
    first the ``n_tries`` of a plain step (straight on, then half and all of
    ``max_turn`` either way, each at a whole and a half step), then the ``n_far`` looks
    further ahead after a crossing, before calling it an end (read-only: shared
    between calls)."""
    tries = [(0.0, 1.0), (0.0, 0.5)]
    for frac in (0.5, 1.0):
        tries += [(frac * max_turn, 1.0), (-frac * max_turn, 1.0),
                  (frac * max_turn, 0.5), (-frac * max_turn, 0.5)]
    far = [(0.0, 1.5), (0.0, 2.0), (0.25 * max_turn, 1.5), (-0.25 * max_turn, 1.5),
           (0.5 * max_turn, 2.0), (-0.5 * max_turn, 2.0)]
    turn_cos = np.array([math.cos(a) for a, _ in tries + far])
    turn_sin = np.array([math.sin(a) for a, _ in tries + far])
    fracs = np.array([f for _, f in tries + far])
    for a in (turn_cos, turn_sin, fracs):
        a.setflags(write=False)
    return turn_cos, turn_sin, fracs, len(tries), len(far)


def _trace_side(m: _Mask, x: float, y: float, dx: float, dy: float, width: float,
                opts: TraceOptions, max_steps: int, visited: _Visited,
                side: int = 0, halve: bool = False) -> tuple:
    """One side of the trace from (x, y) along (dx, dy): ``(points, widths, wide,
    windows, truncated)``, arrays of (x, y) (N, 2), widths and crossing flags (N,) and
    (x, y, dx, dy) windows (K, 4), and whether the border cut it. ``visited`` holds
    both sides' points (this side's are added); the steps themselves are
    :func:`_trace_side_kernel`."""
    step = max(opts.min_step_px, opts.step_per_width * width)
    r = math.ceil(opts.window_per_width * width) + 1
    max_turn = math.radians(opts.max_turn_deg)
    turn_cos, turn_sin, fracs, n_tries, n_far = _turns(max_turn)
    room = 2 * max_steps + 4
    visited.reserve(room)
    pts, wids = np.empty((room, 2)), np.empty(room)
    wides, wins = np.empty(room, np.bool_), np.empty((room, 4))
    n_pts, n_win, truncated, visited.n = _trace_side_kernel(
        _reader(m), x, y, dx, dy, width, step, r, opts.rows, opts.wide_factor, max_turn,
        opts.slant_bends, max_steps, visited.points, visited.n, visited.radius2, side,
        halve, turn_cos, turn_sin, fracs, n_tries, n_far, pts, wids, wides, wins)
    return pts[:n_pts], wids[:n_pts], wides[:n_pts], wins[:n_win], bool(truncated)


def _trace_both(m: _Mask, x0: float, y0: float, dx: float, dy: float, width: float,
                opts: TraceOptions, max_steps: int, halve: bool) -> tuple:
    """Both sides of a trace from (x0, y0): (forward, backward) :func:`_trace_side`."""
    visited = _Visited(width)
    fwd = _trace_side(m, x0, y0, dx, dy, width, opts, max_steps, visited, 0, halve)
    bwd = _trace_side(m, x0, y0, -dx, -dy, width, opts, max_steps, visited, 1, halve)
    return fwd, bwd


def _side_length(m: _Mask, points: np.ndarray | list, x0: float,
                 y0: float) -> float:
    """Length of a side's polyline from the start (x0, y0) on the mask: steps to a point
    off it (a trace drifting beside the cable) do not count; the tip's does
    (:func:`_on_mask_length`)."""
    return _on_mask_length(_reader(m), np.asarray(points, dtype=np.float64).reshape(-1, 2),
                           float(x0), float(y0))


@njit(cache=True, nogil=True)
def _on_mask_length(mk: tuple, points: np.ndarray, x0: float, y0: float) -> float:
    """:func:`_side_length` over (N, 2) ``points``. (Compiled: a mask read per point from
    Python took 0.1 ms a side; the steps by CPython's hypot, :func:`_hypot`.)"""
    total, px, py = 0.0, x0, y0
    last = len(points) - 1
    for k in range(len(points)):
        x, y = points[k, 0], points[k, 1]
        if k == last or _at(mk, x, y):
            total += _hypot(x - px, y - py)
        px, py = x, y
    return total


@njit(cache=True, nogil=True)
def _off_mask(mk: tuple, points: np.ndarray) -> int:
    """How many of a side's points (N, 2) lie off the mask (the last, the tip, which may
    lie a fraction of a pixel past the end face, read a pixel back towards its
    neighbour)."""
    n = len(points)
    off = 0
    for i in range(n - 1):
        off += not _at(mk, points[i, 0], points[i, 1])
    if n >= 2:
        px, py, x, y = points[n - 2, 0], points[n - 2, 1], points[n - 1, 0], points[n - 1, 1]
        d = _hypot(x - px, y - py)
        f = min(1.0, 1.0 / d) if d > 1e-9 else 0.0
        off += not _at(mk, x + f * (px - x), y + f * (py - y))
    return off


def _start_pad(width_px: float, opts: TraceOptions) -> int:
    """The border :func:`find_start` reads past the mask's box."""
    r = math.ceil(opts.window_per_width * width_px) + 1
    return r + math.ceil(3.0 * width_px + opts.min_step_px) + 4


def _trace_pad(width_px: float, opts: TraceOptions) -> int:
    """The border :func:`trace_cable` reads past the mask's box."""
    step = max(opts.min_step_px, opts.step_per_width * width_px)
    return math.ceil(opts.window_per_width * width_px + 3.0 * step) + 4


def _mask_grid(mask: np.ndarray, width_px: float, options: TraceOptions | None = None,
              box: tuple[int, int, int, int] | None = None) -> _Mask:
    """``mask`` as the compiled start search and trace read it, for a cable ``width_px``
    wide, to pass to several calls of :func:`find_start` and :func:`trace_cable` (its
    box padded once: a copy of the mask's box each call took some 30 us)."""
    opts = options or TraceOptions()
    return _Mask(mask, max(_start_pad(width_px, opts), _trace_pad(width_px, opts)), box)


def find_start(mask: np.ndarray, contour: np.ndarray, width_px: float,
               options: TraceOptions | None = None,
               avoid: list[np.ndarray] | None = None, *,
               box: tuple[int, int, int, int] | None = None, grid: _Mask | None = None
               ) -> tuple[np.ndarray, np.ndarray] | None:
    """Stage 2: a start point on the cable's centre line and the direction there.

    Candidates are taken along the outer contour (a quarter, three quarters, half way,
    ... of its length: on a strip's outline these lie mid-way along a side, away from
    the ends), moved half a width inwards, re-centred across the cable and accepted
    where the cable's run there is as wide as the cable (not a crossing, not a
    connector), and as wide two widths before and after along its direction. Of
    those, the first where the cable two widths before and after lies within a quarter
    width (+ 1 px) of the start's tangent is taken, else the straightest: a start in a
    tight loop (whose bend may be tighter than the windows follow) must find its way
    out through the loop's crossing from inside, while a trace from a straight stretch
    meets the crossing from outside and may go straight through it.

    Parameters
    ----------
    mask : ndarray of bool, shape (H, W)
    contour : ndarray of shape (M, 2)
        The outer contour, ``uv``.
    width_px : float
    options : TraceOptions, optional
    avoid : list of ndarray of shape (M, 2), optional
        Polylines (earlier traces) whose neighbourhood, within two widths, is no
        candidate: for another try where a trace from the first start came out short.
    box : tuple of int, optional
        ``(u0, v0, width, height)`` holding every on-pixel of the mask (the
        segmentation's ``bbox``); found by a scan of the mask if not given.
    grid : _Mask, optional
        ``mask`` as the compiled code reads it (:func:`_mask_grid`; internal), built
        once for several calls.

    Returns
    -------
    (start_uv (2,), direction (2,)) or None
        None where no candidate lies on a plain stretch of cable.
    """
    opts = options or TraceOptions()
    k = max(2, round(width_px))
    r = math.ceil(opts.window_per_width * width_px) + 1
    m = _padded(mask, _start_pad(width_px, opts), box, grid)
    n = len(contour)
    if n < 8:
        return None
    fractions = [0.25, 0.75, 0.5, 0.0, 0.125, 0.375, 0.625, 0.875]
    fractions += [i / 32 for i in range(1, 32, 2)]
    near = np.concatenate([np.asarray(p, np.float64).reshape(-1, 2) for p in avoid]) \
        if avoid else np.empty((0, 2))
    kind, sx, sy, tx, ty = _start_search(
        _reader(m), np.ascontiguousarray(contour, dtype=np.float64), k, r, opts.rows,
        float(width_px), max(opts.min_step_px, width_px), np.array(fractions), near)
    return None if kind == 0 else (np.array([sx, sy]), np.array([tx, ty]))


@njit(cache=True, nogil=True)
def _start_search(mk: tuple, c: np.ndarray, k: int, r: int, rows: int, width: float,
                  step: float, fractions: np.ndarray, avoid: np.ndarray) -> tuple:
    """:func:`find_start`'s search over the contour's candidates (compiled: three
    windows and a few NumPy calls a candidate were 0.1 ms an image of Python).

    Returns ``(kind, sx, sy, tx, ty)``: kind 0 for no candidate on a plain stretch,
    else the start and the direction there.
    """
    n = len(c)
    straight = 0.25 * width + 1.0  # off the tangent two widths away: straight, px
    # the straightest plain candidate, and the first of plain width (if none is plain
    # around too)
    has_best, best = False, (0.0, 0.0, 0.0, 0.0, 0.0)
    has_first, first = False, (0.0, 0.0, 0.0, 0.0)
    for f in fractions:
        i = int(f * n) % n
        t0, t1 = c[(i + k) % n, 0] - c[(i - k) % n, 0], c[(i + k) % n, 1] - c[(i - k) % n, 1]
        norm = math.hypot(t0, t1)
        if norm < 1e-9:
            continue
        tx, ty = t0 / norm, t1 / norm
        for sgn in (1.0, -1.0):
            nx, ny = -ty * sgn, tx * sgn
            px, py = c[i, 0] + nx * 0.5 * width, c[i, 1] + ny * 0.5 * width
            if not _at(mk, px, py):
                continue
            off, wid = _window_at(mk, px, py, tx, ty, step, r, rows)
            if wid == 0.0 or not 0.5 * width <= wid <= 1.4 * width + 1.0:
                continue
            sx, sy = px - off * ty, py + off * tx
            taken = False  # near an earlier trace (within two widths): no candidate
            for j in range(len(avoid)):
                if math.hypot(avoid[j, 0] - sx, avoid[j, 1] - sy) < 2.0 * width:
                    taken = True
                    break
            if taken:
                continue
            # plain a little way both sides too: not on the edge of a crossing
            plain = True
            dev = 0.0  # how far the cable there lies off the start's tangent
            for a in (-2.0 * width, 2.0 * width):
                o, wd = _window_at(mk, sx + a * tx, sy + a * ty, tx, ty, step, r, rows)
                if wd == 0.0 or wd > 1.4 * width + 1.0:
                    plain = False
                else:
                    dev = max(dev, abs(o))
            if plain and dev <= straight:
                return 1, sx, sy, tx, ty
            if plain and (not has_best or dev < best[0]):
                has_best, best = True, (dev, sx, sy, tx, ty)
            if not has_first:
                has_first, first = True, (sx, sy, tx, ty)
    if has_best:
        return 1, best[1], best[2], best[3], best[4]
    if has_first:
        return 1, first[0], first[1], first[2], first[3]
    return 0, 0.0, 0.0, 0.0, 0.0


def trace_cable(mask: np.ndarray, start_uv: np.ndarray, direction: np.ndarray,
                width_px: float, options: TraceOptions | None = None,
                length_px: float | None = None, *,
                box: tuple[int, int, int, int] | None = None,
                grid: _Mask | None = None) -> Trace:
    """Stage 3: trace the cable both ways from ``start_uv`` with sliding windows.

    Parameters
    ----------
    mask : ndarray of bool, shape (H, W)
    start_uv : ndarray of shape (2,)
    direction : ndarray of shape (2,)
        The cable's direction at the start (either sense).
    width_px : float
        The cable's width: sizes the windows.
    options : TraceOptions, optional
    length_px : float, optional
        The cable's length; bounds the number of steps (default: the image diagonal).
    box : tuple of int, optional
        ``(u0, v0, width, height)`` holding every on-pixel of the mask (the
        segmentation's ``bbox``); found by a scan of the mask if not given.
    grid : _Mask, optional
        ``mask`` as the compiled code reads it (:func:`_mask_grid`; internal), built
        once for several calls.

    Returns
    -------
    Trace
    """
    opts = options or TraceOptions()
    if mask.ndim != 2:
        raise ValueError(f"mask: must be 2-D, got shape {mask.shape}")
    if not width_px > 0:
        raise ValueError(f"width_px: must be positive, got {width_px}")
    start = np.asarray(start_uv, dtype=np.float64).reshape(2)
    d = np.asarray(direction, dtype=np.float64).reshape(2)
    d = d / np.linalg.norm(d)
    step = max(opts.min_step_px, opts.step_per_width * width_px)
    m = _padded(mask, _trace_pad(width_px, opts), box, grid)
    length = float(length_px) if length_px else float(math.hypot(m.w, m.h))
    max_steps = int(opts.max_length_factor * length / step) + 10
    x0, y0 = float(start[0]), float(start[1])
    fwd, bwd = _trace_both(m, x0, y0, float(d[0]), float(d[1]), width_px, opts, max_steps,
                           False)
    if opts.halve_off_mask:
        mk = _reader(m)
        off = _off_mask(mk, fwd[0]) + _off_mask(mk, bwd[0])
        if off:
            # the windows left the cable somewhere (a bend tighter than they follow):
            # again with half steps there, kept where fewer points lie off the mask and
            # not shorter by more than a step (not cut short in a loop)
            again = _trace_both(m, x0, y0, float(d[0]), float(d[1]), width_px, opts,
                                max_steps, True)
            # (lengths on the mask: a trace that drifted off the cable is not longer)
            if _off_mask(mk, again[0][0]) + _off_mask(mk, again[1][0]) < off \
                    and _side_length(m, again[0][0], x0, y0) \
                    + _side_length(m, again[1][0], x0, y0) \
                    >= _side_length(m, fwd[0], x0, y0) + _side_length(m, bwd[0], x0, y0) - step:
                fwd, bwd = again
    centerline = np.vstack([bwd[0][::-1], [(x0, y0)], fwd[0]])
    wid = np.concatenate([bwd[1][::-1], [width_px], fwd[1]])
    wide = np.concatenate([bwd[2][::-1], [False], fwd[2]])
    win = np.vstack([bwd[3][::-1], fwd[3]])
    if len(centerline) < 2:
        centerline = np.vstack([centerline, centerline])
        wid = np.concatenate([wid, wid])
        wide = np.concatenate([wide, wide])
    r = math.ceil(opts.window_per_width * width_px) + 1
    return Trace(centerline=centerline, widths=wid, wide=wide, window_centers=win[:, :2],
                 window_directions=win[:, 2:], window_size=(step, 2.0 * r + 1.0),
                 start_uv=start, truncated=np.array([bwd[4], fwd[4]]))


def arc_length(points: np.ndarray) -> np.ndarray:
    """Cumulative arc length along a polyline.

    Parameters
    ----------
    points : ndarray of shape (N, 2)

    Returns
    -------
    ndarray of shape (N,)
        0 at the first point.
    """
    if points.dtype == np.float64 and points.ndim == 2 and len(points):
        return _arc_length(points)
    d = points[1:] - points[:-1]
    out = np.empty(len(points))
    out[0] = 0.0
    np.cumsum(np.hypot(d[:, 0], d[:, 1]), out=out[1:])
    return out


@njit(cache=True, nogil=True)
def _arc_length(points: np.ndarray) -> np.ndarray:
    """:func:`arc_length` of float64 points, bit for bit as NumPy's ``hypot`` (the C
    library's, as Numba's) and ``cumsum`` (a running sum) give it; compiled: it runs a
    dozen times an image, and NumPy's five calls cost some 15 microseconds each time."""
    out = np.empty(len(points))
    out[0] = 0.0
    for i in range(1, len(points)):
        out[i] = out[i - 1] + math.hypot(points[i, 0] - points[i - 1, 0],
                                         points[i, 1] - points[i - 1, 1])
    return out


def median(values: np.ndarray, axis: int | None = None) -> np.ndarray | float:
    """``np.median`` for the small arrays of the pipeline, without its overhead.

    Sorts and takes the middle element (the mean of the middle two for an even count),
    exactly as ``np.median`` does; NaN-free input is assumed.

    Parameters
    ----------
    values : ndarray of shape (N,) or (N, C)
    axis : None or 0
        None: over all values; 0: per column.
    """
    n = values.size if axis is None else values.shape[0]
    if n == 0:
        return np.median(values, axis=axis)
    if values.dtype == np.float64 or values.dtype == np.float32:
        # (compiled: NumPy's calls cost more than the selection)
        if axis is None and values.ndim == 1:
            return _median_value(values)
        if axis == 0 and values.ndim == 2 and values.dtype == np.float64:
            return _median_columns(values)
    k = n // 2
    if n <= 64:
        a = np.sort(values, axis=None if axis is None else 0)
    else:  # only the middle two in place: O(n)
        a = np.partition(values, (k - 1, k) if n > 1 else k, axis=None if axis is None else 0)
    if n % 2:
        return a[k] if axis is not None else float(a[k])
    lo, hi = a[k - 1], a[k]
    if a.dtype.kind != "f":  # like np.mean: integers in float64
        lo, hi = np.float64(lo) if axis is None else lo.astype(np.float64), hi
    mid = (lo + hi) / 2
    return mid if axis is not None else float(mid)


@njit(cache=True, nogil=True)
def _select(a: np.ndarray, k: int) -> None:
    """Reorder ``a`` in place so that ``a[k]`` is its k-th smallest, none before it
    larger, none after it smaller (quickselect: Hoare's partition around the middle
    element, then the side that holds ``k``).

    Hand-written, not ``np.sort``, ``np.partition`` or ``np.median`` in Numba: those
    compile for seconds per dtype (a sort of the few dozen values here is no faster).
    """
    lo, hi = 0, len(a) - 1
    while lo < hi:
        pivot = a[(lo + hi) // 2]
        i, j = lo, hi
        while i <= j:
            while a[i] < pivot:
                i += 1
            while a[j] > pivot:
                j -= 1
            if i <= j:
                a[i], a[j] = a[j], a[i]
                i += 1
                j -= 1
        if k <= j:
            hi = j
        elif k >= i:
            lo = i
        else:
            return  # a[k] equals the pivot, between the two sides


@njit(cache=True, nogil=True)
def _kth_smallest(values: np.ndarray, k: int) -> float:
    """``np.sort(values)[k]`` of a vector (on a copy)."""
    a = values.copy()
    _select(a, k)
    return a[k]


@njit(cache=True, nogil=True)
def _middle_two(values: np.ndarray) -> tuple:
    """The ``n // 2 - 1``-th and ``n // 2``-th smallest of a non-empty vector (the
    same one twice for odd ``n``), on a copy."""
    a = values.copy()
    n = len(a)
    k = n // 2
    _select(a, k)
    if n % 2:
        return a[k], a[k]
    below = a[0]  # everything before k is at most a[k]: the largest of it is next
    for m in range(1, k):
        below = max(below, a[m])
    return below, a[k]


@njit(cache=True, nogil=True)
def _median_value(values: np.ndarray) -> float:
    """:func:`median` of a non-empty vector, in compiled code (the middle two's mean
    in the values' own float type, as NumPy's)."""
    lo, hi = _middle_two(values)
    return float(lo) if len(values) % 2 else float((lo + hi) / 2)


@njit(cache=True, nogil=True)
def _median_columns(values: np.ndarray) -> np.ndarray:
    """:func:`median` per column of an (N, C) array, N > 0."""
    out = np.empty(values.shape[1])
    column = np.empty(values.shape[0])  # (contiguous: no strided build of the selection)
    for j in range(values.shape[1]):
        for i in range(values.shape[0]):
            column[i] = values[i, j]
        out[j] = _median_value(column)
    return out


def point_at_arc_length(points: np.ndarray, s: np.ndarray | float) -> np.ndarray:
    """Points of a polyline at arc lengths ``s`` (clamped to the polyline).

    Parameters
    ----------
    points : ndarray of shape (N, 2)
    s : float or ndarray of shape (K,)

    Returns
    -------
    ndarray of shape (2,) or (K, 2)
    """
    return _at_arc_length(points, arc_length(points), s)


def _at_arc_length(points: np.ndarray, cum: np.ndarray, s: np.ndarray | float) -> np.ndarray:
    """:func:`point_at_arc_length` with the cumulative arc length ``cum`` given."""
    s_arr = np.clip(np.asarray(s, dtype=np.float64), 0.0, cum[-1])
    out = np.empty((*np.shape(s_arr), 2))
    out[..., 0] = np.interp(s_arr, cum, points[:, 0])
    out[..., 1] = np.interp(s_arr, cum, points[:, 1])
    return out


def project_to_polyline(points: np.ndarray, query: np.ndarray) -> tuple[float, float]:
    """Arc length of the point of a polyline closest to ``query``, and the distance.

    Parameters
    ----------
    points : ndarray of shape (N, 2)
    query : ndarray of shape (2,)

    Returns
    -------
    s : float
    distance : float
    """
    points = np.ascontiguousarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 2 or len(points) < 2:
        raise ValueError(f"points: must have shape (N >= 2, 2), got {points.shape}")
    return _project(points, float(query[0]), float(query[1]))


@njit(cache=True, nogil=True)
def _project(points: np.ndarray, qx: float, qy: float) -> tuple[float, float]:
    """:func:`project_to_polyline` (compiled: a dozen NumPy calls on a short polyline
    took 60 us, twice an image)."""
    s = 0.0
    best_s, best_d = 0.0, np.inf
    for i in range(len(points) - 1):
        ax, ay = points[i, 0], points[i, 1]
        abx, aby = points[i + 1, 0] - ax, points[i + 1, 1] - ay
        len2 = abx * abx + aby * aby
        f = 0.0
        if len2 > 0.0:
            f = min(max(((qx - ax) * abx + (qy - ay) * aby) / len2, 0.0), 1.0)
        d = math.hypot(ax + f * abx - qx, ay + f * aby - qy)
        if d < best_d:  # (the first of equal distances, as argmin takes)
            best_s, best_d = s + f * math.sqrt(len2), d
        s += math.hypot(abx, aby)
    return best_s, best_d


def resample_polyline(points: np.ndarray, spacing: float,
                      s_range: tuple[float, float] | None = None
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Evenly spaced points, their arc lengths and unit tangents along a polyline.

    Parameters
    ----------
    points : ndarray of shape (N, 2)
    spacing : float
        Pixels between samples.
    s_range : (float, float), optional
        Arc-length interval to sample (default: all of it).

    Returns
    -------
    samples : ndarray of shape (K, 2)
    s : ndarray of shape (K,)
    tangents : ndarray of shape (K, 2)
    """
    points = np.ascontiguousarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 2 or len(points) < 1:
        raise ValueError(f"points: must have shape (N >= 1, 2), got {points.shape}")
    lo, hi = (0.0, np.inf) if s_range is None else s_range
    return _resample(points, float(spacing), float(lo), float(hi))


@njit(cache=True, nogil=True)
def _interp_at(points: np.ndarray, cum: np.ndarray, s: float) -> tuple[float, float]:
    """The point at arc length ``s`` (clamped to ``cum``'s range), as ``np.interp`` on
    each coordinate gives it: from the last vertex at or before ``s``, to the last one
    (``cum`` rising; it need not start at 0)."""
    s = min(max(s, cum[0]), cum[-1])
    j = np.searchsorted(cum, s, side="right") - 1
    if j >= len(cum) - 1 or cum[j] == s:
        return points[j, 0], points[j, 1]
    ds = cum[j + 1] - cum[j]
    x = (points[j + 1, 0] - points[j, 0]) / ds * (s - cum[j]) + points[j, 0]
    y = (points[j + 1, 1] - points[j, 1]) / ds * (s - cum[j]) + points[j, 1]
    return x, y


@njit(cache=True, nogil=True)
def _resample(points: np.ndarray, spacing: float, lo: float, hi: float) -> tuple:
    """:func:`resample_polyline` (compiled: linspace, three interpolations per
    coordinate and the tangents' norms took 45 us a call, six calls an image; each
    value is computed as NumPy computes it)."""
    n = len(points)
    cum = np.empty(n)
    cum[0] = 0.0
    for i in range(1, n):
        cum[i] = cum[i - 1] + math.hypot(points[i, 0] - points[i - 1, 0],
                                         points[i, 1] - points[i - 1, 1])
    lo, hi = max(0.0, lo), min(cum[-1], hi)
    count = max(2, math.floor((hi - lo) / spacing) + 1)
    s = np.empty(count)  # np.linspace(lo, hi, count)
    step = (hi - lo) / (count - 1)
    for i in range(count):
        s[i] = (i / (count - 1)) * (hi - lo) + lo if step == 0.0 else i * step + lo
    s[count - 1] = hi
    samples = np.empty((count, 2))
    tangents = np.zeros((count, 2))
    for i in range(count):
        samples[i, 0], samples[i, 1] = _interp_at(points, cum, s[i])
        ax, ay = _interp_at(points, cum, s[i] + spacing)
        bx, by = _interp_at(points, cum, s[i] - spacing)
        tx, ty = ax - bx, ay - by
        norm = math.hypot(tx, ty)
        if norm > 1e-12:
            tangents[i, 0], tangents[i, 1] = tx / norm, ty / norm
    return samples, s, tangents


def cross_sections(mask: np.ndarray, points: np.ndarray, tangents: np.ndarray,
                   half_width: int) -> tuple[np.ndarray, np.ndarray]:
    """The cable run nearest each point across the cable, all points at once.

    Parameters
    ----------
    mask : ndarray of bool, shape (H, W)
    points : ndarray of shape (K, 2)
        ``uv``.
    tangents : ndarray of shape (K, 2)
        Unit directions of the cable; the sections run along their normals.
    half_width : int
        Pixels read on each side of a point.

    Returns
    -------
    offset : ndarray of shape (K,)
        Signed distance along the normal ``(-t_v, t_u)`` from the point to the run's
        centre (NaN where no run was seen).
    width : ndarray of shape (K,)
        The run's width, pixels (0 where none).
    """
    return _nearest_runs(_mask_bytes(mask), np.ascontiguousarray(points, dtype=np.float64),
                         np.ascontiguousarray(tangents, dtype=np.float64), int(half_width))


def _mask_bytes(mask: np.ndarray) -> np.ndarray:
    """A mask as C-contiguous uint8, any non-zero on (a bool mask's own bytes, no copy):
    the one layout the compiled kernels that read masks take."""
    m = np.ascontiguousarray(mask)
    if m.dtype == np.bool_:
        return m.view(np.uint8)
    return m if m.dtype == np.uint8 else (m != 0).view(np.uint8)


@njit(cache=True)
def _nearest_runs(mask: np.ndarray, points: np.ndarray, tangents: np.ndarray,
                  half_width: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`cross_sections` on a C-contiguous 0/1 (or 0/255) uint8 mask and float64
    points and tangents.

    Compiled: a section is a few dozen pixels, and its run is found by stepping out from
    the point pixel by pixel, reading only those it needs (about a cable's width); the
    array formula took some twenty whole-array NumPy calls per batch of sections.
    """
    offset = np.full(len(points), np.nan)
    width = np.zeros(len(points))
    for k in range(len(points)):
        x, y = points[k, 0], points[k, 1]
        nx, ny = -tangents[k, 1], tangents[k, 0]
        # the on-pixel nearest the point (ties: the negative side first)
        nearest = half_width + 1
        for d in range(half_width + 1):
            if _on(mask, x, y, nx, ny, -d):
                nearest = -d
                break
            if _on(mask, x, y, nx, ny, d):
                nearest = d
                break
        if nearest > half_width:
            continue
        # the run through it: from just past the last off-pixel before it to just before
        # the first one after it
        before = nearest - 1
        while before >= -half_width and _on(mask, x, y, nx, ny, before):
            before -= 1
        after = nearest + 1
        while after <= half_width and _on(mask, x, y, nx, ny, after):
            after += 1
        width[k] = after - before - 1
        offset[k] = 0.5 * (before + after)
    return offset, width


@njit(cache=True)
def _on(mask: np.ndarray, x: float, y: float, nx: float, ny: float, t: int) -> bool:
    """Whether the pixel nearest ``(x, y) + t (nx, ny)`` is on (``floor(. + 0.5)``, in
    that order of operations, as the array formula had it); off outside the picture."""
    u = math.floor(x + t * nx + 0.5)
    v = math.floor(y + t * ny + 0.5)
    return 0 <= u < mask.shape[1] and 0 <= v < mask.shape[0] and mask[v, u] != 0
