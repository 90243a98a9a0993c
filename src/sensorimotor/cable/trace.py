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

The per-step loop is plain Python on a flat byte buffer of the mask (a window reads a
few dozen pixels; NumPy's per-call overhead would dominate); the dense cross-sections
used afterwards are vectorised (:func:`cross_sections`).
"""

from __future__ import annotations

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
    """A bool mask as a flat byte string: fast single-pixel reads from Python.

    ``pbuf`` holds the mask's bounding box of on-pixels (the rest of the mask is off)
    inside a border of ``pad`` zeros, ``pw`` bytes a row; pixel ``(u, v)`` of the mask
    is byte ``(v + oy) * pw + u + ox``. A read reaching at most ``pad - 1`` px beyond
    the box (or the picture) needs no bounds check. (Only the box is copied: copying
    and padding a whole 640x480 mask took longer than a trace's reads.)
    """

    __slots__ = ("bytes", "h", "ox", "oy", "pbuf", "ph", "pw", "w")

    def __init__(self, mask: np.ndarray, pad: int = 0) -> None:
        self.h, self.w = mask.shape
        pad = int(pad)
        bytes_ = np.ascontiguousarray(mask).view(np.uint8) if mask.dtype == bool else \
            (mask != 0).view(np.uint8)
        self.bytes = bytes_  # the mask as 0/1 bytes, (H, W)
        u0, v0, bw, bh = cv2.boundingRect(bytes_)
        if bw == 0 or bh == 0:
            u0, v0, bw, bh = 0, 0, 1, 1
        self.ox, self.oy = pad - u0, pad - v0
        self.pw, self.ph = bw + 2 * pad, bh + 2 * pad
        self.pbuf = cv2.copyMakeBorder(bytes_[v0:v0 + bh, u0:u0 + bw], pad, pad, pad, pad,
                                       cv2.BORDER_CONSTANT, value=0).tobytes()

    def at(self, x: float, y: float) -> bool:
        u = math.floor(x + 0.5)
        v = math.floor(y + 0.5)
        bu, bv = u + self.ox, v + self.oy
        return 0 <= u < self.w and 0 <= v < self.h and 0 <= bu < self.pw \
            and 0 <= bv < self.ph and self.pbuf[bv * self.pw + bu] != 0

    def inside(self, x: float, y: float) -> bool:
        return -0.5 <= x <= self.w - 0.5 and -0.5 <= y <= self.h - 0.5


class _Visited:
    """The points traced so far on a grid of cells one cable width wide: whether a new
    point lies on cable already traced, running the same way (or back)."""

    __slots__ = ("cell", "cells", "radius2")

    def __init__(self, width: float) -> None:
        self.cell = max(1.0, width)
        self.radius2 = (0.75 * width) ** 2
        self.cells: dict[tuple[int, int], list[tuple[float, float, float, float, int, int]]] = {}

    def add(self, x: float, y: float, dx: float, dy: float, side: int, index: int) -> None:
        key = (math.floor(x / self.cell), math.floor(y / self.cell))
        self.cells.setdefault(key, []).append((x, y, dx, dy, side, index))

    def forget(self, side: int, index: int) -> None:
        """Drop this side's points from ``index`` on."""
        for key, items in self.cells.items():
            self.cells[key] = [p for p in items if p[4] != side or p[5] < index]

    def retraces(self, x: float, y: float, dx: float, dy: float, side: int,
                 recent: int, cos_min: float) -> bool:
        """A traced point within 0.75 widths whose direction is within ``acos(cos_min)``
        of (dx, dy) or of its reverse, not one of this side's last ``recent`` points."""
        i, j = math.floor(x / self.cell), math.floor(y / self.cell)
        for a in (i - 1, i, i + 1):
            for b in (j - 1, j, j + 1):
                for px, py, pdx, pdy, ps, pk in self.cells.get((a, b), ()):
                    if pk >= recent if ps == side else pk < 2:
                        continue  # this side's last points, the other's first
                    if (px - x) ** 2 + (py - y) ** 2 <= self.radius2 \
                            and abs(pdx * dx + pdy * dy) >= cos_min:
                        return True
        return False


def _section(m: _Mask, x: float, y: float, nx: float, ny: float,
             r: int) -> tuple[float, int] | None:
    """The cable run nearest ``(x, y)`` along the normal: (centre offset, width) or None."""
    buf, pw = m.pbuf, m.pw
    # int() truncates like floor() on the padded, positive coordinates; the reads are
    # written out (no helper function): this is the trace's innermost loop
    bx, by = x + m.ox + 0.5, y + m.oy + 0.5
    if buf[int(by) * pw + int(bx)]:
        t0 = 0
    else:
        for k in range(1, r + 1):
            if buf[int(by + k * ny) * pw + int(bx + k * nx)]:
                t0 = k
                break
            if buf[int(by - k * ny) * pw + int(bx - k * nx)]:
                t0 = -k
                break
        else:
            return None
    lo = t0
    while lo > -r and buf[int(by + (lo - 1) * ny) * pw + int(bx + (lo - 1) * nx)]:
        lo -= 1
    hi = t0
    while hi < r and buf[int(by + (hi + 1) * ny) * pw + int(bx + (hi + 1) * nx)]:
        hi += 1
    return 0.5 * (lo + hi), hi - lo + 1


def _window(m: _Mask, x: float, y: float, dx: float, dy: float, step: float, r: int,
            rows: int) -> tuple[float, float] | None:
    """Read one window centred at (x, y) along (dx, dy): (lateral offset, width) or None."""
    nx, ny = -dy, dx
    offsets = []
    widths = []
    for i in range(rows):
        a = 0.0 if rows == 1 else step * (i / (rows - 1) - 0.5) * 0.66
        sec = _section(m, x + a * dx, y + a * dy, nx, ny, r)
        if sec is not None:
            offsets.append(sec[0])
            widths.append(sec[1])
    if not offsets:
        return None
    widths.sort()
    return sum(offsets) / len(offsets), float(widths[len(widths) // 2])


def _joined(m: _Mask, x0: float, y0: float, x1: float, y1: float, margin: float) -> bool:
    """Whether the cable runs from (x0, y0) (the last traced point on the mask) on to
    (x1, y1), not across table.

    A window may find cable across a strip of table (the other end lying next to a
    plug, a strand beside the one traced): that is no continuation. The straight path
    is read every pixel; where it is off the mask for two pixels or more, the two
    points must be connected in the mask near them (:func:`_near_connected`).
    """
    n = math.ceil(math.hypot(x1 - x0, y1 - y0))
    ddx, ddy = (x1 - x0) / max(n, 1), (y1 - y0) / max(n, 1)
    buf, pw, ox, oy = m.pbuf, m.pw, m.ox, m.oy
    bx, by = x0 + ox + 0.5, y0 + oy + 0.5
    # on the picture and in the buffer (beyond it the mask is off)
    lo_u, hi_u = max(0, ox), min(pw, m.w + ox)
    lo_v, hi_v = max(0, oy), min(m.ph, m.h + oy)
    # every second pixel first (a gap of two pixels or more holds one of them): the
    # common case, cable all along, costs half the reads; where both ends lie in the
    # buffer, so does the path, and off the picture the buffer is off
    if 0.0 <= bx < pw and 0.0 <= by < m.ph and 0.0 <= bx + n * ddx < pw \
            and 0.0 <= by + n * ddy < m.ph:
        for k in range(2, n + 1, 2):
            if not buf[int(by + k * ddy) * pw + int(bx + k * ddx)]:
                break
        else:
            return True
    else:
        for k in range(2, n + 1, 2):
            u, v = int(bx + k * ddx), int(by + k * ddy)  # truncation: floor (padding)
            if not (lo_u <= u < hi_u and lo_v <= v < hi_v and buf[v * pw + u]):
                break
        else:
            return True
    off = 0
    for k in range(1, n + 1):
        u, v = int(bx + k * ddx), int(by + k * ddy)  # truncation: floor on the padding
        if lo_u <= u < hi_u and lo_v <= v < hi_v and buf[v * pw + u]:
            off = 0
        else:
            off += 1
            if off == 2:
                return _near_connected(m, x0, y0, x1, y1, margin)
    return True


def _near_connected(m: _Mask, x0: float, y0: float, x1: float, y1: float,
                    margin: float) -> bool:
    """Whether two points lie on mask connected within their bounding box grown by
    ``margin`` pixels; a point off the mask (a window centred between two strands, a
    point past an end face) stands for the mask pixel nearest it within ``margin``.

    (A straight path may cut across the notch of table where two strands meet at an
    acute crossing; the mask joins them there.)
    """
    g = math.ceil(margin)
    a = max(0, math.floor(min(x0, x1) + 0.5) - g)
    b = min(m.w, math.floor(max(x0, x1) + 0.5) + g + 1)
    c = max(0, math.floor(min(y0, y1) + 0.5) - g)
    d = min(m.h, math.floor(max(y0, y1) + 0.5) + g + 1)
    if a >= b or c >= d:
        return False
    _, labels = cv2.connectedComponents(np.ascontiguousarray(m.bytes[c:d, a:b]),
                                        connectivity=8)
    found = []
    for x, y in ((x0, y0), (x1, y1)):
        u, v = math.floor(x + 0.5) - a, math.floor(y + 0.5) - c
        lo_v, lo_u = max(0, v - g), max(0, u - g)
        near = labels[lo_v:max(0, v + g + 1), lo_u:max(0, u + g + 1)]
        on = np.argwhere(near > 0)
        if on.size == 0:
            return False
        k = int(np.argmin((on[:, 0] + lo_v - v) ** 2 + (on[:, 1] + lo_u - u) ** 2))
        found.append(near[on[k, 0], on[k, 1]])
    return bool(found[0] == found[1])


def _march(m: _Mask, x: float, y: float, dx: float, dy: float, limit: float) -> float:
    """How far the mask stays on from (x, y) along (dx, dy), in half-pixel steps."""
    t = 0.0
    while t + 0.5 <= limit and m.at(x + (t + 0.5) * dx, y + (t + 0.5) * dy):
        t += 0.5
    return t


def _border_exit(m: _Mask, x: float, y: float, dx: float, dy: float) -> float:
    """Distance along (dx, dy) from (x, y) to the border of the pixel grid."""
    ts = []
    for p, d, hi in ((x, dx, m.w - 0.5), (y, dy, m.h - 0.5)):
        if d > 1e-12:
            ts.append((hi - p) / d)
        elif d < -1e-12:
            ts.append((-0.5 - p) / d)
    return max(0.0, min(ts)) if ts else 0.0


def _shorter_in_bend(m: _Mask, x: float, y: float, dx: float, dy: float, found: tuple,
                     turns: list[float], ax: float, ay: float, step: float, r: int,
                     width: float, rows: int, wide_thr: float, max_turn: float,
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
        if not turns:
            return found
        bend = sum(turns[-3:]) / len(turns[-3:])
        if abs(bend) <= 0.25 * max_turn:
            return found
        sgn = 1.0 if bend > 0 else -1.0
    else:
        vx, vy = qx - off * ey - x, qy + off * ex - y
        norm = math.hypot(vx, vy)
        if norm < 1e-9 or (vx * dx + vy * dy) / norm >= cos_max:
            return found
        sgn = 1.0 if dx * vy - dy * vx > 0 else -1.0
    for ang in (0.0, 0.5 * sgn * max_turn, sgn * max_turn):
        c, s = math.cos(ang), math.sin(ang)
        ex, ey = c * dx - s * dy, s * dx + c * dy
        qx, qy = x + 0.5 * step * ex, y + 0.5 * step * ey
        if not m.inside(qx, qy):
            continue
        sec = _window(m, qx, qy, ex, ey, 0.5 * step, r, rows)
        if sec is None or not 0.6 * width <= sec[1] <= wide_thr:
            continue
        cx, cy = qx - sec[0] * ey, qy + sec[0] * ex
        vx, vy = cx - x, cy - y
        norm = math.hypot(vx, vy)
        if norm > 1e-9 and (vx * dx + vy * dy) / norm >= cos_max \
                and _joined(m, ax, ay, cx, cy, edge_slack):
            return (qx, qy, ex, ey, sec[0], sec[1], -0.5)
    return found


def _back_to(snapshot: tuple, side: int, visited: _Visited | None, points: list,
             widths: list, wide: list, windows: list
             ) -> tuple[float, float, float, float, list[float]]:
    """Go back to where the trace entered its last crossing: drop what was traced since
    (in place) and return the state then, (x, y, dx, dy, turns)."""
    x, y, dx, dy, n_pts, n_win, turns = snapshot
    if visited is not None:
        visited.forget(side, n_pts)
    del points[n_pts:], widths[n_pts:], wide[n_pts:], windows[n_win:]
    return x, y, dx, dy, list(turns)


def _trace_side(m: _Mask, x: float, y: float, dx: float, dy: float, width: float,
                opts: TraceOptions, max_steps: int, visited: _Visited | None = None,
                side: int = 0, halve: bool = False):
    step = max(opts.min_step_px, opts.step_per_width * width)
    r = math.ceil(opts.window_per_width * width) + 1
    wide_thr = opts.wide_factor * width
    narrow = math.ceil(0.75 * width) + 1
    edge_slack = 0.5 * width + 1.0  # off-mask pixels forgiven at a path's ends (_joined)
    max_turn = math.radians(opts.max_turn_deg)
    cos_max = math.cos(max_turn)
    cos_max2 = math.cos(2.0 * max_turn)
    tries = [(0.0, 1.0), (0.0, 0.5)]
    for frac in (0.5, 1.0):
        tries += [(frac * max_turn, 1.0), (-frac * max_turn, 1.0),
                  (frac * max_turn, 0.5), (-frac * max_turn, 0.5)]
    # after a crossing, look further ahead before calling it an end
    far = [(0.0, 1.5), (0.0, 2.0), (0.25 * max_turn, 1.5), (-0.25 * max_turn, 1.5),
           (0.5 * max_turn, 2.0), (-0.5 * max_turn, 2.0)]
    points, widths, wide, windows = [], [], [], []
    turns: list[float] = []  # signed turn of the last plain steps, radians
    in_crossing = 0
    truncated = False
    # a trace that meets cable it has already traced, running along it (not across, as
    # at a crossing), took a wrong turn (at a plug, or where the cable touches itself)
    recent_gap = math.ceil(4.0 * width / step) + 2
    cos_parallel = math.cos(math.radians(20.0))
    retraced = 0
    snapshot = None  # the state on entering the last crossing
    alternatives: list[float] | None = None  # bends through it not yet tried, radians
    override: float | None = None  # the bend to take through it on a retry
    # a trace that dead-ends in a crossing may have cut a tight bend at a slant: once per
    # crossing it goes back and takes that wide run for a slanted cut (as slant_bends)
    slant_at = -1  # the crossing (its snapshot's point count) so retried
    slant_now = False  # this step is that retry
    ax, ay = x, y  # the last traced point on the mask (see _joined)
    for _ in range(max_steps):
        if m.at(x, y):
            ax, ay = x, y
        found = None
        leaves = False
        for ang, frac in tries + (far if in_crossing else []):
            c, s = math.cos(ang), math.sin(ang)
            ex, ey = c * dx - s * dy, s * dx + c * dy
            qx, qy = x + step * frac * ex, y + step * frac * ey
            if not m.inside(qx, qy):
                if ang == 0.0 and frac == 1.0:
                    leaves = True
                    break
                continue
            sec = _window(m, qx, qy, ex, ey, step * frac, r, opts.rows)
            # a sliver (the corner of the end face) is no continuation, nor is cable
            # across a strip of table
            if sec is not None and sec[1] >= 0.6 * width and _joined(
                    m, ax, ay, qx - sec[0] * ey, qy + sec[0] * ex, edge_slack):
                found = (qx, qy, ex, ey, sec[0], sec[1], frac)
                break
        if (opts.slant_bends or slant_now) and found is not None and found[5] > wide_thr \
                and not in_crossing and override is None and len(turns) >= 2:
            # a wide run in a tight bend may be the cable cut at a slant, not a crossing:
            # where a window turned further the way the trace has been bending reads a
            # run as wide as the cable, that is the way on
            bend = sum(turns[-3:]) / len(turns[-3:])
            if abs(bend) > 0.25 * max_turn:
                sgn = 1.0 if bend > 0 else -1.0
                for ang, frac in ((0.5, 1.0), (1.0, 1.0), (1.0, 0.5), (1.5, 0.5)):
                    c, s = math.cos(sgn * ang * max_turn), math.sin(sgn * ang * max_turn)
                    ex, ey = c * dx - s * dy, s * dx + c * dy
                    qx, qy = x + step * frac * ex, y + step * frac * ey
                    if not m.inside(qx, qy):
                        continue
                    sec = _window(m, qx, qy, ex, ey, step * frac, r, opts.rows)
                    if sec is not None and 0.6 * width <= sec[1] <= 1.4 * width + 1.0:
                        found = (qx, qy, ex, ey, sec[0], sec[1], frac)
                        break
        if halve and found is not None and not leaves and found[6] == 1.0 \
                and not in_crossing and override is None:
            found = _shorter_in_bend(m, x, y, dx, dy, found, turns, ax, ay, step, r,
                                     width, opts.rows, wide_thr, max_turn, edge_slack)
        if leaves:
            t_exit = _border_exit(m, x, y, dx, dy)
            run = _march(m, x, y, dx, dy, t_exit + 1.0)
            if run >= t_exit - 1.0:  # the cable runs on to the border: cut there
                t = min(run, t_exit)
                points.append((x + t * dx, y + t * dy))
                widths.append(widths[-1] if widths else width)
                wide.append(False)
                truncated = True
                return points, widths, wide, windows, truncated
            found = None
            # the cable ends before the border: fall through to the tip search below
        slant_now = False
        if found is None and in_crossing and snapshot is not None \
                and snapshot[4] != slant_at and not opts.slant_bends \
                and len(snapshot[6]) >= 2 \
                and abs(sum(snapshot[6][-3:])) > 0.25 * max_turn * len(snapshot[6][-3:]):
            # (only where the trace was bending: elsewhere the retry would repeat it)
            x, y, dx, dy, turns = _back_to(snapshot, side, visited, points, widths, wide,
                                           windows)
            ax, ay = x, y
            in_crossing = 0
            retraced = 0
            alternatives = None
            slant_at, slant_now = snapshot[4], True
            continue
        if found is None:
            backed = not m.at(x, y)
            if backed:  # a window's outer row reached past the end: back off
                back = 0.5
                while back < step and not m.at(x - back * dx, y - back * dy):
                    back += 0.5
                x, y = x - back * dx, y - back * dy
                if points:
                    points.pop()
                    widths.pop()
                    wide.pop()
            t = _march(m, x, y, dx, dy, step + r)
            tx, ty = x + (t + 0.25) * dx, y + (t + 0.25) * dy
            if t > 0.0 or backed:
                points.append((tx, ty))
                widths.append(widths[-1] if widths else width)
                wide.append(False)
            truncated = not m.inside(tx + 1.5 * dx, ty + 1.5 * dy)
            return points, widths, wide, windows, truncated
        qx, qy, ex, ey, off, wid, frac = found
        windows.append((qx, qy, ex, ey))
        if wid > wide_thr:  # crossing or connector: on along the recent curvature (the
            # branch that bends least), re-centred only as far as needed to stay on the
            # run (a crossing's run is lopsided)
            if not in_crossing and override is None:  # entering: remember the way back
                snapshot = (x, y, dx, dy, len(points), len(windows), list(turns))
                alternatives = None
            slack = 0.5 * (wid - width)
            shift = min(max(0.0, off - slack), off + slack)
            x, y = qx - shift * ey, qy + shift * ex
            bend = sum(turns[-3:]) / max(1, len(turns[-3:]))
            bend = max(-0.5 * max_turn, min(0.5 * max_turn, bend))
            if override is not None:
                bend, override = override, None
            elif alternatives is None and snapshot is not None:
                alternatives = [b for b in (-0.5 * max_turn, 0.0, 0.5 * max_turn)
                                if abs(b - bend) > 0.2 * max_turn]
                alternatives.sort(key=lambda b: -abs(b - bend))
            c, s = math.cos(bend), math.sin(bend)
            dx, dy = c * ex - s * ey, s * ex + c * ey
            points.append((x, y))
            widths.append(wid)
            wide.append(True)
            in_crossing = 4
            # look past the crossing for the plain stretch that continues this branch
            # (a narrow search across, so the other branch is not taken)
            if m.at(x, y):
                ax, ay = x, y
            for k in (1.0, 1.5, 2.0, 2.5, 3.0):
                jx, jy = x + k * step * dx, y + k * step * dy
                if not m.inside(jx, jy):
                    break
                sec = _window(m, jx, jy, dx, dy, step, narrow, opts.rows)
                if sec is not None and 0.6 * width <= sec[1] <= 1.4 * width + 1.0 \
                        and abs(sec[0]) <= 0.5 * width and _joined(
                            m, ax, ay, jx - sec[0] * dy, jy + sec[0] * dx, edge_slack):
                    windows.append((jx, jy, dx, dy))
                    x, y = jx - sec[0] * dy, jy + sec[0] * dx
                    points.append((x, y))
                    widths.append(sec[1])
                    wide.append(False)
                    in_crossing = 0
                    break
            continue
        in_crossing = max(0, in_crossing - 1)
        cx, cy = qx - off * ey, qy + off * ex
        vx, vy = cx - x, cy - y
        norm = math.hypot(vx, vy)
        if norm < 1e-9:
            break
        nx_, ny_ = vx / norm, vy / norm
        if nx_ * dx + ny_ * dy < cos_max:  # bound the turn
            sgn = 1.0 if dx * ny_ - dy * nx_ > 0 else -1.0
            c, s = math.cos(sgn * max_turn), math.sin(sgn * max_turn)
            bx, by = c * dx - s * dy, s * dx + c * dy
            # ... unless (on the retry with half steps) the bounded step lands off the
            # cable and the re-centred point, on it, needs at most twice the bound
            if not halve or m.at(x + norm * bx, y + norm * by) or not m.at(cx, cy) \
                    or nx_ * dx + ny_ * dy < cos_max2:
                nx_, ny_ = bx, by
                cx, cy = x + norm * nx_, y + norm * ny_
        if visited is not None and visited.retraces(
                cx, cy, nx_, ny_, side, len(points) - recent_gap, cos_parallel):
            retraced += 1
            if retraced >= 4 and snapshot is not None and alternatives:
                # the crossing sent the trace back along itself: go back there and take
                # the next way through it
                x, y, dx, dy, turns = _back_to(snapshot, side, visited, points, widths,
                                               wide, windows)
                override = alternatives.pop(0)
                in_crossing = 0
                retraced = 0
                continue
            if retraced >= 4:  # four steps along traced cable: not a shallow crossing
                del points[len(points) - 3:], widths[len(widths) - 3:]
                del wide[len(wide) - 3:], windows[len(windows) - 4:]
                while points and wide[-1]:  # back out of the plug or crossing
                    points.pop()
                    widths.pop()
                    wide.pop()
                return points, widths, wide, windows, False
        else:
            retraced = 0
        # (per full step: a half step in a tight bend turns half as far)
        turns.append(math.atan2(dx * ny_ - dy * nx_, dx * nx_ + dy * ny_)
                     * (2.0 if frac < 0.0 else 1.0))
        x, y, dx, dy = cx, cy, nx_, ny_
        if visited is not None:
            visited.add(x, y, dx, dy, side, len(points))
        points.append((x, y))
        widths.append(wid)
        wide.append(False)
    return points, widths, wide, windows, truncated


def _trace_both(m: _Mask, x0: float, y0: float, dx: float, dy: float, width: float,
                opts: TraceOptions, max_steps: int, halve: bool) -> tuple:
    """Both sides of a trace from (x0, y0): (forward, backward) :func:`_trace_side`."""
    visited = _Visited(width)
    fwd = _trace_side(m, x0, y0, dx, dy, width, opts, max_steps, visited, 0, halve)
    bwd = _trace_side(m, x0, y0, -dx, -dy, width, opts, max_steps, visited, 1, halve)
    return fwd, bwd


def _side_length(m: _Mask, points: list[tuple[float, float]], x0: float,
                 y0: float) -> float:
    """Length of a side's polyline from the start (x0, y0) on the mask: steps to a point
    off it (a trace drifting beside the cable) do not count; the tip's does."""
    total, px, py = 0.0, x0, y0
    last = len(points) - 1
    for k, (x, y) in enumerate(points):
        if k == last or m.at(x, y):
            total += math.hypot(x - px, y - py)
        px, py = x, y
    return total


def _off_mask(m: _Mask, points: list[tuple[float, float]]) -> int:
    """How many of a side's points lie off the mask (the last, the tip, which may lie a
    fraction of a pixel past the end face, read a pixel back towards its neighbour)."""
    off = sum(1 for x, y in points[:-1] if not m.at(x, y))
    if len(points) >= 2:
        (px, py), (x, y) = points[-2], points[-1]
        d = math.hypot(x - px, y - py)
        f = min(1.0, 1.0 / d) if d > 1e-9 else 0.0
        off += not m.at(x + f * (px - x), y + f * (py - y))
    return off


def find_start(mask: np.ndarray, contour: np.ndarray, width_px: float,
               options: TraceOptions | None = None,
               avoid: list[np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray] | None:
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

    Returns
    -------
    (start_uv (2,), direction (2,)) or None
        None where no candidate lies on a plain stretch of cable.
    """
    opts = options or TraceOptions()
    k = max(2, round(width_px))
    r = math.ceil(opts.window_per_width * width_px) + 1
    m = _Mask(mask, r + math.ceil(3.0 * width_px + opts.min_step_px) + 4)
    n = len(contour)
    if n < 8:
        return None
    fractions = [0.25, 0.75, 0.5, 0.0, 0.125, 0.375, 0.625, 0.875]
    fractions += [i / 32 for i in range(1, 32, 2)]
    c = contour.astype(np.float64)
    fallback = None  # the first candidate of plain width, if none is plain around too
    straight = 0.25 * width_px + 1.0  # off the tangent two widths away: straight, px
    best = None  # (deviation, start, direction) of the straightest plain candidate
    for f in fractions:
        i = int(f * n) % n
        t = c[(i + k) % n] - c[(i - k) % n]
        norm = float(np.hypot(*t))
        if norm < 1e-9:
            continue
        tx, ty = t / norm
        for sgn in (1.0, -1.0):
            nx, ny = -ty * sgn, tx * sgn
            px, py = c[i, 0] + nx * 0.5 * width_px, c[i, 1] + ny * 0.5 * width_px
            if not m.at(px, py):
                continue
            sec = _window(m, px, py, tx, ty, max(opts.min_step_px, width_px), r, opts.rows)
            if sec is None:
                continue
            off, wid = sec
            if 0.5 * width_px <= wid <= 1.4 * width_px + 1.0:
                sx, sy = px - off * ty, py + off * tx
                if avoid and any(float(np.min(np.hypot(line[:, 0] - sx, line[:, 1] - sy)))
                                 < 2.0 * width_px for line in avoid):
                    continue
                # plain a little way both sides too: not on the edge of a crossing
                plain = True
                dev = 0.0  # how far the cable there lies off the start's tangent
                for a in (-2.0 * width_px, 2.0 * width_px):
                    near = _window(m, sx + a * tx, sy + a * ty, tx, ty,
                                   max(opts.min_step_px, width_px), r, opts.rows)
                    if near is None or near[1] > 1.4 * width_px + 1.0:
                        plain = False
                    else:
                        dev = max(dev, abs(near[0]))
                if plain and dev <= straight:
                    return np.array([sx, sy]), np.array([tx, ty])
                if plain and (best is None or dev < best[0]):
                    best = (dev, np.array([sx, sy]), np.array([tx, ty]))
                if fallback is None:
                    fallback = (np.array([sx, sy]), np.array([tx, ty]))
    if best is not None:
        return best[1], best[2]
    return fallback


def trace_cable(mask: np.ndarray, start_uv: np.ndarray, direction: np.ndarray,
                width_px: float, options: TraceOptions | None = None,
                length_px: float | None = None) -> Trace:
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
    m = _Mask(mask, math.ceil(opts.window_per_width * width_px + 3.0 * step) + 4)
    length = float(length_px) if length_px else float(math.hypot(m.w, m.h))
    max_steps = int(opts.max_length_factor * length / step) + 10
    x0, y0 = float(start[0]), float(start[1])
    fwd, bwd = _trace_both(m, x0, y0, float(d[0]), float(d[1]), width_px, opts, max_steps,
                           False)
    if opts.halve_off_mask:
        off = _off_mask(m, fwd[0]) + _off_mask(m, bwd[0])
        if off:
            # the windows left the cable somewhere (a bend tighter than they follow):
            # again with half steps there, kept where fewer points lie off the mask and
            # not shorter by more than a step (not cut short in a loop)
            again = _trace_both(m, x0, y0, float(d[0]), float(d[1]), width_px, opts,
                                max_steps, True)
            # (lengths on the mask: a trace that drifted off the cable is not longer)
            if _off_mask(m, again[0][0]) + _off_mask(m, again[1][0]) < off \
                    and _side_length(m, again[0][0], x0, y0) \
                    + _side_length(m, again[1][0], x0, y0) \
                    >= _side_length(m, fwd[0], x0, y0) + _side_length(m, bwd[0], x0, y0) - step:
                fwd, bwd = again
    pts = bwd[0][::-1] + [(x0, y0)] + fwd[0]
    wid = bwd[1][::-1] + [width_px] + fwd[1]
    wide = bwd[2][::-1] + [False] + fwd[2]
    windows = bwd[3][::-1] + fwd[3]
    win = np.asarray(windows, dtype=np.float64).reshape(-1, 4)
    centerline = np.asarray(pts, dtype=np.float64)
    if len(centerline) < 2:
        centerline = np.vstack([centerline, centerline])
        wid = wid * 2
        wide = wide * 2
    r = math.ceil(opts.window_per_width * width_px) + 1
    return Trace(centerline=centerline, widths=np.asarray(wid, dtype=np.float64),
                 wide=np.asarray(wide, dtype=bool), window_centers=win[:, :2],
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
    d = points[1:] - points[:-1]
    out = np.empty(len(points))
    out[0] = 0.0
    np.cumsum(np.hypot(d[:, 0], d[:, 1]), out=out[1:])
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
    k = n // 2
    if n <= 64:
        a = np.sort(values, axis=None if axis is None else 0)
    else:  # only the middle two in place: O(n)
        a = np.partition(values, (k - 1, k) if n > 1 else k, axis=None if axis is None else 0)
    if n % 2:
        return a[k] if axis is not None else float(a[k])
    lo, hi = a[k - 1], a[k]
    if not np.issubdtype(a.dtype, np.floating):  # like np.mean: integers in float64
        lo, hi = np.float64(lo) if axis is None else lo.astype(np.float64), hi
    mid = (lo + hi) / 2
    return mid if axis is not None else float(mid)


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
    a, b = points[:-1], points[1:]
    ab = b - a
    len2 = np.einsum("ij,ij->i", ab, ab)
    with np.errstate(invalid="ignore", divide="ignore"):
        f = np.clip(np.einsum("ij,ij->i", query - a, ab) / len2, 0.0, 1.0)
    f = np.where(len2 > 0, f, 0.0)
    foot = a + f[:, None] * ab
    d = np.hypot(*(foot - query).T)
    i = int(np.argmin(d))
    cum = arc_length(points)
    return float(cum[i] + f[i] * np.sqrt(len2[i])), float(d[i])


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
    cum = arc_length(points)
    lo, hi = (0.0, cum[-1]) if s_range is None else s_range
    lo, hi = max(0.0, lo), min(cum[-1], hi)
    count = max(2, math.floor((hi - lo) / spacing) + 1)
    s = np.linspace(lo, hi, count)
    # the samples, and one spacing ahead and behind (the tangents), in one pass
    at = _at_arc_length(points, cum, np.concatenate([s, s + spacing, s - spacing]))
    samples = at[:count]
    t = at[count:2 * count] - at[2 * count:]
    norm = np.hypot(t[:, 0], t[:, 1])[:, None]
    t = np.divide(t, norm, out=np.zeros_like(t), where=norm > 1e-12)
    return samples, s, t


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
