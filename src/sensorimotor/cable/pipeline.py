"""The entry point: one RGB image in, a grasp at each end of the cable out.

:func:`estimate_grasps` chains the stages of "Estimation of Grasping Position and
Orientation Based on Sliding Window and Ellipse Fitting": segmentation
(:func:`~sensorimotor.cable.segment.segment_cable`), start point and bidirectional
sliding-window trace (:mod:`sensorimotor.cable.trace`), ends and connectors, grasp
points and tangents (:mod:`sensorimotor.cable.grasp`, :mod:`sensorimotor.cable.ellipse`).
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import cv2
import numpy as np
from numba import njit

from sensorimotor.cable.ellipse import Ellipse, TangentOptions, principal_direction
from sensorimotor.cable.grasp import (
    ConnectorEstimate,
    GraspOptions,
    GraspPose,
    _bilinear_colour,
    _largest_gap,
    colour_step,
    find_connector,
    grasp_tangent,
    undirected_angle_deg,
    world_pose,
)
from sensorimotor.cable.segment import (
    NoCable,
    Segmentation,
    SegmentOptions,
    as_bgr_uint8,
    segment_cable,
)
from sensorimotor.cable.trace import (
    Trace,
    TraceOptions,
    _arc_length,
    _interp_at,
    _mask_grid,
    _median_columns,
    _project,
    arc_length,
    cross_sections,
    find_start,
    median,
    resample_polyline,
    trace_cable,
)

__all__ = ["CableEnd", "CableGrasps", "CableOptions", "EndCues", "NoCable",
           "confidence_inputs", "end_confidence", "estimate_grasps"]


@dataclass(frozen=True)
class CableOptions:
    """All options of :func:`estimate_grasps`, one group per stage."""

    segment: SegmentOptions = field(default_factory=SegmentOptions)  # stage 1
    trace: TraceOptions = field(default_factory=TraceOptions)  # stages 2-3
    grasp: GraspOptions = field(default_factory=GraspOptions)  # stages 4-5
    tangent: TangentOptions = field(default_factory=TangentOptions)  # stage 6

    def __post_init__(self) -> None:
        for name, kind in (("segment", SegmentOptions), ("trace", TraceOptions),
                           ("grasp", GraspOptions), ("tangent", TangentOptions)):
            if not isinstance(getattr(self, name), kind):
                raise ValueError(f"{name}: must be a {kind.__name__}")


@dataclass(frozen=True)
class EndCues:
    """What an end's confidence is computed from (:func:`end_confidence`).

    Attributes
    ----------
    clean_share : float
        The share of clean cross-sections (one cable wide, off any crossing) around
        the grasp point.
    residual_px : float
        RMS distance of the centerline samples to the fitted tangent curve.
    against_strand_widths : float
        Distance from the end to the rest of the centerline (more than four widths
        along it), in cable widths: an end lying against another strand of the cable
        is where traces most often go wrong (a tip butting against a strand reads as a
        junction).
    truncated : bool
        The border cuts this end.
    missed_widths : float
        How far, in cable widths, mask the trace did not cover reaches on from the end
        (:func:`_missed_tips`): a trace that stopped short of the tip leaves it.
    untraced_strand_widths : float
        The longest strand of the mask the whole trace left out
        (:func:`_untraced_strand`).
    """

    clean_share: float
    residual_px: float
    against_strand_widths: float
    truncated: bool
    missed_widths: float
    untraced_strand_widths: float

    def to_dict(self) -> dict[str, Any]:
        return {"clean_share": round(self.clean_share, 3),
                "residual_px": round(self.residual_px, 3),
                "against_strand_widths": round(self.against_strand_widths, 2),
                "truncated": bool(self.truncated),
                "missed_widths": round(self.missed_widths, 2),
                "untraced_strand_widths": round(self.untraced_strand_widths, 2)}


# A logistic model of an end being right (tip and connector within 5 px, direction within
# 5 degrees): intercept, then the weights of log(clean_share), residual_px (up to 3),
# against_strand_widths (up to 2.5), truncated, missed_widths (up to 4) and
# untraced_strand_widths (up to 10). Fitted by maximum likelihood on the simulated bench
# draws of seeds 0-7, all six conditions (7 998 ends); `python benchmarks/cable_confidence.py`
# fits it again. (A truncated end is right more often: its tip is where the border cuts it.)
CONFIDENCE_WEIGHTS = (-0.99, 9.44, -0.12, 2.36, 2.63, -0.36, -0.22)


def end_confidence(cues: EndCues, weights: tuple[float, ...] = CONFIDENCE_WEIGHTS) -> float:
    """How likely an end is right, in [0, 1], from its cues (:data:`CONFIDENCE_WEIGHTS`).

    On the bench draws of seeds 8-15, held out from the fit, ranking ends by it puts a
    failed end below a right one 86 % of the time (the area under the ROC curve; 62 % for
    the share of clean samples times ``exp(-residual)`` it replaced).
    """
    z = sum(w * x for w, x in zip(weights, confidence_inputs(cues), strict=True))
    return 1.0 / (1.0 + math.exp(-z)) if z > -700.0 else 0.0


def confidence_inputs(cues: EndCues) -> list[float]:
    """The inputs the weights of :func:`end_confidence` multiply: 1 (the intercept's),
    then the cues, clipped as :data:`CONFIDENCE_WEIGHTS` says."""
    return [1.0, math.log(min(max(cues.clean_share, 1e-3), 1.0)), min(cues.residual_px, 3.0),
            min(cues.against_strand_widths, 2.5), float(cues.truncated),
            min(max(cues.missed_widths, 0.0), 4.0), min(cues.untraced_strand_widths, 10.0)]


@dataclass(frozen=True)
class CableEnd:
    """One end of the cable and the grasp behind it.

    Attributes
    ----------
    end_uv : ndarray of shape (2,)
        The tip of the cable (or the point where it leaves the image), ``uv``.
    connector_uv : ndarray of shape (2,)
        The connector's centre, NaN where no connector is seen.
    truncated : bool
        The cable leaves the image here: ``end_uv`` is on the border, not the real end.
    grasp_uv : ndarray of shape (2,)
        The grasp point, ``grasp_distance_px`` along the cable behind the connector's
        centre (or the tip).
    direction : ndarray of shape (2,)
        Unit direction of the cable at the grasp point, pointing towards this end.
    cable_angle_deg : float
        The cable's undirected angle at the grasp point, degrees in (-90, 90], 0 along
        +u, positive towards +v.
    closing_angle_deg : float
        The gripper's closing direction (across the cable), same convention.
    tangent_method : str
        ``"ellipse"``, ``"line"`` or ``"spline"``.
    fit_residual_px : float
        RMS distance of the fitted centerline samples to the curve used.
    confidence : float
        In [0, 1]: how likely this end is right (its tip and connector within 5 px,
        its direction within 5 degrees) from the cues in ``cues``
        (:func:`end_confidence`).
    ellipse : Ellipse or None
        The fitted ellipse (also where it was rejected for a fallback).
    note : str
        Why a fallback tangent was used.
    world : GraspPose or None
        The grasp on the table in the world frame, where a camera was given.
    cues : EndCues or None
        What the confidence was computed from.
    """

    end_uv: np.ndarray
    connector_uv: np.ndarray
    truncated: bool
    grasp_uv: np.ndarray
    direction: np.ndarray
    cable_angle_deg: float
    closing_angle_deg: float
    tangent_method: str
    fit_residual_px: float
    confidence: float
    ellipse: Ellipse | None = None
    note: str = ""
    world: GraspPose | None = None
    cues: EndCues | None = None

    def __post_init__(self) -> None:
        for name in ("end_uv", "connector_uv", "grasp_uv", "direction"):
            if np.shape(getattr(self, name)) != (2,):
                raise ValueError(f"{name}: must have shape (2,)")

    @property
    def has_connector(self) -> bool:
        return bool(np.all(np.isfinite(self.connector_uv)))

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        ell = None
        if self.ellipse is not None:
            ell = {"center": self.ellipse.center.tolist(), "axes": self.ellipse.axes.tolist(),
                   "angle_deg": math.degrees(self.ellipse.angle)}
        return {
            "end_uv": [round(float(x), 2) for x in self.end_uv],
            "connector_uv": ([round(float(x), 2) for x in self.connector_uv]
                             if self.has_connector else None),
            "truncated": bool(self.truncated),
            "grasp_uv": [round(float(x), 2) for x in self.grasp_uv],
            "cable_angle_deg": round(self.cable_angle_deg, 2),
            "closing_angle_deg": round(self.closing_angle_deg, 2),
            "tangent_method": self.tangent_method,
            "fit_residual_px": round(self.fit_residual_px, 3),
            "confidence": round(self.confidence, 3),
            "cues": self.cues.to_dict() if self.cues is not None else None,
            "ellipse": ell,
            "note": self.note,
            "world": self.world.to_dict() if self.world is not None else None,
        }


@dataclass(frozen=True)
class CableGrasps:
    """What :func:`estimate_grasps` found: both ends, the trace and the mask.

    Attributes
    ----------
    ends : tuple of CableEnd
        End A (the centerline's first point) and end B (its last).
    trace : Trace
        The centerline and the sliding windows.
    segmentation : Segmentation
        The mask, contour, width and binarisation method.
    width_px : float
        The cable's width measured along the trace, pixels.
    timings : dict of str to float
        Seconds per stage.
    """

    ends: tuple[CableEnd, CableEnd]
    trace: Trace
    segmentation: Segmentation
    width_px: float
    timings: dict[str, float]

    def __post_init__(self) -> None:
        if len(self.ends) != 2:
            raise ValueError("ends: must hold two CableEnd")

    def __bool__(self) -> bool:
        return True

    @property
    def centerline(self) -> np.ndarray:
        """The ordered centerline, shape (N, 2), from end A to end B."""
        return self.trace.centerline

    @property
    def mask(self) -> np.ndarray:
        return self.segmentation.mask

    @property
    def n_cables(self) -> int:
        return self.segmentation.n_cables

    @property
    def several_cables(self) -> bool:
        """More than one cable-like blob was seen; the most prominent one was used."""
        return self.segmentation.n_cables > 1

    def to_dict(self, centerline: bool = True) -> dict[str, Any]:
        """A JSON-ready dict (without the mask)."""
        out: dict[str, Any] = {
            "found": True,
            "ends": [e.to_dict() for e in self.ends],
            "width_px": round(self.width_px, 2),
            "length_px": round(float(arc_length(self.trace.centerline)[-1]), 1),
            "segmentation": self.segmentation.method,
            "n_cables": self.n_cables,
            "several_cables": self.several_cables,
            "timings_ms": {k: round(v * 1e3, 3) for k, v in self.timings.items()},
        }
        if centerline:
            out["centerline_uv"] = np.round(self.trace.centerline, 2).tolist()
        return out


@functools.cache
def _default_options() -> CableOptions:
    """One shared default (the options are frozen; building them takes tens of us)."""
    return CableOptions()


def _cable_colour(image: np.ndarray, centerline: np.ndarray) -> np.ndarray:
    """The cable's median BGR colour, (3,): 25 pixels along the middle half of the
    centerline, each the one nearest its point."""
    line = np.ascontiguousarray(centerline, dtype=np.float64)
    return _colour_along(np.ascontiguousarray(image), line, arc_length(line))


@njit(cache=True, nogil=True)
def _colour_along(image: np.ndarray, line: np.ndarray, cum: np.ndarray) -> np.ndarray:
    """:func:`_cable_colour` (compiled: its nine NumPy calls took 40 us; the points
    interpolated as ``np.interp`` gives them, rounded half to even as ``np.rint``)."""
    h, w = image.shape[:2]
    rows = np.empty((25, 3))
    for i in range(25):
        x, y = _interp_at(line, cum, cum[-1] * (0.25 + 0.5 / 24 * i))
        u = min(max(int(np.rint(x)), 0), w - 1)
        v = min(max(int(np.rint(y)), 0), h - 1)
        for k in range(3):
            rows[i, k] = image[v, u, k]
    return _median_columns(rows)


@njit(cache=True, nogil=True)
def _median_colour(image: np.ndarray) -> np.ndarray:
    """The median BGR colour of an 8-bit image (any strides), shape (3,), from
    per-channel histograms (compiled: three histograms in one pass, where three calcHist
    calls took 60 us)."""
    n = image.shape[0] * image.shape[1]
    hist = np.zeros((3, 256), np.int64)
    for i in range(image.shape[0]):
        for j in range(image.shape[1]):
            for c in range(3):
                hist[c, image[i, j, c]] += 1
    out = np.empty(3)
    for c in range(3):  # the middle ranks: the first levels the running counts reach
        lo, hi, count = -1, -1, 0
        for level in range(256):
            count += hist[c, level]
            if lo < 0 and count >= (n - 1) // 2 + 1:
                lo = level
            if count >= n // 2 + 1:
                hi = level
                break
        out[c] = 0.5 * (lo + hi)
    return out


def _border_crossing(mask: np.ndarray, end_uv: np.ndarray, width: float) -> np.ndarray:
    """Where a cable cut by the border crosses it: the centre of the mask's run on the
    border row or column nearest ``end_uv`` (on the pixel grid's edge, like the truth),
    within two widths of it; ``end_uv`` itself where there is none.

    The trace reaches the border by extrapolating its last window's direction, which
    misses the crossing by pixels where the cable bends near the border.
    """
    h, w = mask.shape
    u, v = float(end_uv[0]), float(end_uv[1])
    gaps = (u + 0.5, w - 0.5 - u, v + 0.5, h - 0.5 - v)
    side = int(np.argmin(gaps))
    if gaps[side] > 2.0:
        return end_uv
    line = (mask[:, 0], mask[:, -1], mask[0, :], mask[-1, :])[side]
    along = v if side < 2 else u
    reach = 2.0 * width + 2.0
    lo, hi = max(0, math.floor(along - reach)), min(len(line), math.ceil(along + reach) + 1)
    idx = np.flatnonzero(line[lo:hi]) + lo
    if idx.size == 0:
        return end_uv
    breaks = np.flatnonzero(np.diff(idx) > 1)
    starts = np.concatenate([[0], breaks + 1])
    stops = np.concatenate([breaks, [idx.size - 1]])
    centres = 0.5 * (idx[starts] + idx[stops])
    c = float(centres[int(np.argmin(np.abs(centres - along)))])
    edge = (-0.5, w - 0.5, -0.5, h - 0.5)[side]
    return np.array([edge, c]) if side < 2 else np.array([c, edge])


def _against_strand(mask: np.ndarray, line: np.ndarray, wide: np.ndarray, width: float,
                    wide_factor: float) -> np.ndarray | None:
    """The tip of a bare end lying against another strand, or None.

    The trace runs from the cable into the strand (the vertices next to its tip wide,
    as in a crossing), finds nothing beyond and ends on the strand's far side. Marching
    from the last plain vertex towards the tip, the cable ends where the runs across it
    first widen past a crossing's width, or before that where they fall below half the
    cable's width (the end face blurred into the gap to the strand).

    Parameters
    ----------
    mask : ndarray of bool, shape (H, W)
    line : ndarray of shape (N, 2)
        The centerline from this end's tip, ``uv``.
    wide : ndarray of bool, shape (N,)
        The trace's wide flags along ``line``.
    width : float
        The cable's width, pixels.
    wide_factor : float
        Runs wider than this many cable widths are a crossing (TraceOptions).

    Returns
    -------
    ndarray of shape (2,) or None
        None where the trace does not end in a wide run.
    """
    if len(line) < 4 or not wide[1]:
        return None
    plain = np.flatnonzero(~wide[1:5])
    if plain.size == 0:
        return None
    j = int(plain[0]) + 1
    d = line[j - 1] - line[j]
    norm = float(np.hypot(d[0], d[1]))
    if norm < 1e-9:
        return None
    d = d / norm
    reach = float(np.sum(np.hypot(*np.diff(line[:j + 1], axis=0).T)))
    t = np.arange(0.0, reach + 0.25, 0.5)
    pts = line[j] + t[:, None] * d
    _, widths = cross_sections(mask, pts, np.tile(d, (len(t), 1)),
                               math.ceil(2.0 * width) + 1)
    over = np.flatnonzero(widths > wide_factor * width)
    if over.size == 0 or over[0] == 0:  # (no plain cable to march from)
        return None
    neck = np.flatnonzero(widths[:int(over[0])] < 0.5 * width)
    return pts[int(neck[0])] if neck.size else pts[max(0, int(over[0]) - 1)]


def _on_the_trace(line: np.ndarray, con: ConnectorEstimate, width: float) -> bool:
    """Whether a connector's centre lies within a cable width of the centerline ``line``
    (from this end) beyond the connector and four widths more: on another strand."""
    cum = arc_length(line)
    far = line[cum > con.length_px + 4.0 * width]
    if len(far) == 0:
        return False
    d2 = ((far - con.connector_uv) ** 2).sum(axis=1)
    return bool(d2.min() <= width * width)


OWN_STRETCH_WIDTHS = 4.0  # "another stretch" of the trace: this many widths on along it


def _off_own_stretch(line: np.ndarray, width: float) -> tuple[int, np.ndarray] | None:
    """Where the centerline from this end's tip leaves another stretch of itself, or
    None where its tip lies on no other stretch.

    An end that butts against a strand of its own cable (a plug's face against it, at
    a T or at a slant) is one blob with the strand in the mask; the trace runs on along
    the strand, up to where it traced it before, and ends there, on the strand. Its
    first vertices then lie within half a width of the centerline more than
    ``OWN_STRETCH_WIDTHS`` widths on. Returns the index of the first vertex off that
    stretch and the point, between it and the vertex before, where the line first
    lies half a width from it (0.5 px steps): the end's own tip, at the strand's edge.
    """
    if len(line) < 2:
        return None
    k, tx, ty = _leaves_stretch(np.ascontiguousarray(line, dtype=np.float64),
                                OWN_STRETCH_WIDTHS * width, 0.5 * width)
    return (k, np.array([tx, ty])) if k else None


@njit(cache=True, nogil=True)
def _distance_on(line: np.ndarray, cum: np.ndarray, least: float, x: float, y: float
                 ) -> float:
    """The distance from ``(x, y)`` to the segments of ``line`` that start more than
    ``least`` along it (inf for none)."""
    first = 0
    while first < len(cum) and cum[first] <= least:
        first += 1
    if first >= len(line) - 1:
        return math.inf
    return _project(line[first:], x, y)[1]


@njit(cache=True, nogil=True)
def _leaves_stretch(line: np.ndarray, least: float, near: float
                    ) -> tuple[int, float, float]:
    """:func:`_off_own_stretch`: ``(k, u, v)``, ``k`` 0 where the tip is off (compiled:
    it runs for every end, and nearly every tip is off at its first vertex)."""
    cum = _arc_length(line)
    k = 0
    while k < len(line) and _distance_on(line, cum, cum[k] + least, line[k, 0],
                                         line[k, 1]) < near:
        k += 1
    if k == 0 or k == len(line):
        return 0, math.nan, math.nan
    ax, ay = line[k - 1, 0], line[k - 1, 1]
    dx, dy = line[k, 0] - ax, line[k, 1] - ay
    seg = math.hypot(dx, dy)
    t = 0.5
    while t < seg:
        x, y = ax + t / seg * dx, ay + t / seg * dy
        if _distance_on(line, cum, cum[k - 1] + t + least, x, y) >= near:
            return k, x, y
        t += 0.5
    return k, line[k, 0], line[k, 1]


def _without_stretch(mask: np.ndarray, line: np.ndarray, width: float) -> np.ndarray:
    """A copy of ``mask`` with the other stretch that an end butts against taken out
    near its tip ``line[0]``: the centerline more than ``OWN_STRETCH_WIDTHS`` widths on,
    within 3.5 widths of the tip, drawn a width and 2 px thick. The end is then a blob
    of its own, and its connector, its axis and the march to its tip read it alone."""
    cum = arc_length(line)
    far = (cum > OWN_STRETCH_WIDTHS * width) & (np.hypot(*(line - line[0]).T) <= 3.5 * width)
    far[:-1] |= far[1:]  # (each run with a vertex more either side: whole segments)
    far[1:] |= far[:-1].copy()
    out = mask.astype(np.uint8)
    runs = np.flatnonzero(np.diff(np.concatenate([[0], far.astype(np.int8), [0]])))
    thick = round(width) + 2
    for a, b in zip(runs[::2], runs[1::2], strict=True):
        pts = np.round(line[a:b]).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(out, [pts], False, 0, thickness=thick)
    return out.view(bool)


def _turn(a: np.ndarray, b: np.ndarray) -> float:
    """How far (radians) a path turns coming in along ``-a`` and going out along ``b``
    (both pointing away from the junction): 0 straight through."""
    return math.acos(min(1.0, max(-1.0, -float(np.dot(a, b)))))


def _off_strand(line: np.ndarray, widths: np.ndarray, wide: np.ndarray, width: float,
                image: np.ndarray | None = None, step: float = 0.0
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The centerline from an end's tip, its widths and wide flags, where the tip lies
    on another stretch of the trace (:func:`_off_own_stretch`), or None elsewhere.

    Three branches meet at such a junction: the end's own (where the line leaves the
    other stretch), and the other stretch coming in and going on. The cable runs
    straight through two of them and the third ends there, against it:

    - the other stretch runs straight on (a plug's face butting against a strand passing
      by, the trace run on along the strand): the line starts where it leaves it;
    - the end's branch runs straight on into the stretch's outgoing branch (the trace
      took the wrong branch at a Y, the incoming one, whose plug lay against the
      strand): the incoming branch is the end, and the line is rerouted, from that
      branch's tip back along the trace to the junction, and on along the outgoing one;
    - the end's branch runs straight into the incoming one: the tip lies where the
      trace put it; nothing changes.

    Nor does anything change where, with ``image`` given, the colour along the tip's
    run on the stretch (its median) differs by more than ``step`` (largest channel) from
    the stretch's colour both before and after the junction: something else lies on top
    of the strand there (a plug across it, whose end lies beyond).
    """
    off = _off_own_stretch(line, width)
    if off is None:
        return None
    k, tip = off
    cum = arc_length(line)
    s_p = float(cum[k - 1] + math.hypot(*(tip - line[k - 1])))
    first = int(np.searchsorted(cum, s_p + OWN_STRETCH_WIDTHS * width, side="right"))
    if first >= len(line):
        return None
    s_j, _ = _project(np.ascontiguousarray(line[first - 1:]), float(tip[0]), float(tip[1]))
    s_j += float(cum[first - 1])
    reach = 2.5 * width
    junction = np.array(_interp_at(line, cum, s_j))

    def away(at: float, frm: np.ndarray) -> np.ndarray:
        d = np.array(_interp_at(line, cum, at)) - frm
        return d / max(math.hypot(d[0], d[1]), 1e-12)

    if image is not None:
        # (the run along the stretch up to where the end leaves it: on the strand, or
        # on what lies across it)
        run = np.array([_interp_at(line, cum, t) for t in np.linspace(0.0, s_p, 2 + int(s_p))])
        on = np.asarray(median(_bilinear_colour(image, run), axis=0))
        cols = _bilinear_colour(image, np.array([_interp_at(line, cum, s_j - reach),
                                                 _interp_at(line, cum, s_j + reach)]))
        if min(_largest_gap(on, cols[0]), _largest_gap(on, cols[1])) > step:
            return None
    own = away(s_p + reach, tip)
    incoming, outgoing = away(s_j - reach, junction), away(s_j + reach, junction)
    turns = (_turn(incoming, outgoing), _turn(own, outgoing), _turn(own, incoming))
    if s_j + reach > cum[-1] or turns[0] <= min(turns[1:]):
        return (np.vstack([tip, line[k:]]), np.concatenate([widths[k:k + 1], widths[k:]]),
                np.concatenate([[False], wide[k:]]))
    if turns[2] < turns[1]:
        return None
    # the incoming branch's tip: back from the junction, where it first lies half a
    # width from the strand (the end's own branch near the junction, and the outgoing
    # one from a width past it)
    near_own = np.flatnonzero(cum <= s_p + 3.0 * width)
    on_out = np.flatnonzero(cum >= s_j + width)
    ts = np.arange(0.0, min(4.0 * width, s_j - s_p - OWN_STRETCH_WIDTHS * width), 0.5)
    probe = np.array([_interp_at(line, cum, s_j - t) for t in ts]).reshape(-1, 2)
    gap = np.minimum(_distances(probe, line[near_own[0]:near_own[-1] + 2]),
                     _distances(probe, line[on_out[0] - 1:]) if on_out.size else np.inf)
    leaves = np.flatnonzero(gap >= 0.5 * width)
    s_tip = s_j - float(ts[leaves[0]]) if leaves.size else s_j
    # ... then back along the trace to its old tip, and on along the outgoing branch
    # from the old tip's place on it
    s_t, _ = _project(np.ascontiguousarray(line[first - 1:]), float(line[0, 0]),
                      float(line[0, 1]))
    before = np.flatnonzero(cum < s_tip)
    after = np.flatnonzero(cum > max(s_j, s_t + float(cum[first - 1])))
    order = np.concatenate([before[::-1], after])
    head = int(before[-1])
    return (np.vstack([_interp_at(line, cum, s_tip), line[order]]),
            np.concatenate([widths[head:head + 1], widths[order]]),
            np.concatenate([[False], wide[order]]))


def _distances(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """The distance from each of ``points`` (M, 2) to the polyline (K >= 2, 2)."""
    poly = np.ascontiguousarray(polyline, dtype=np.float64)
    return np.array([_project(poly, float(x), float(y))[1] for x, y in points])


def _start_at_tip(line: np.ndarray, widths: np.ndarray, wide: np.ndarray,
                  tip: np.ndarray, reach: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The centerline (N, 2) with its per-vertex widths and wide flags (N,) started at
    the refined ``tip``: the vertices up to the tip's projection onto the end's own
    stretch (the first ``2 reach`` px) dropped and the tip put first.

    A cable curling back near its end (or a trace that did) passes close to the tip
    further along; a projection onto the whole line cut everything up to there off.
    """
    points = np.ascontiguousarray(line, dtype=np.float64)
    if len(points) < 2:
        raise ValueError(f"line: must have shape (N >= 2, 2), got {points.shape}")
    first, new_line, new_widths, new_wide = _restarted(
        points, np.ascontiguousarray(widths, dtype=np.float64), np.ascontiguousarray(wide),
        float(tip[0]), float(tip[1]), float(reach))
    if first == len(line):
        return line, widths, wide
    return new_line, new_widths, new_wide


@njit(cache=True, nogil=True)
def _restarted(line: np.ndarray, widths: np.ndarray, wide: np.ndarray, tx: float, ty: float,
               reach: float) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_start_at_tip`: the first vertex beyond the tip's projection and the
    restarted line, widths and flags (compiled: its projection, searches and three
    concatenations cost 35 us an end)."""
    cum = _arc_length(line)
    s_tip = _head_projection(line, cum, tx, ty, reach)
    first = 0
    while first < len(cum) and cum[first] <= s_tip + 0.5:  # the first beyond it
        first += 1
    n = len(line) - first + 1
    out_line = np.empty((max(n, 1), 2))
    out_widths = np.empty(max(n, 1))
    out_wide = np.zeros(max(n, 1), dtype=np.bool_)
    out_line[0, 0], out_line[0, 1] = tx, ty
    if first < len(line):
        out_widths[0] = widths[first]
        for i in range(first, len(line)):
            out_line[i - first + 1, 0] = line[i, 0]
            out_line[i - first + 1, 1] = line[i, 1]
            out_widths[i - first + 1] = widths[i]
            out_wide[i - first + 1] = wide[i]
    return first, out_line, out_widths, out_wide


def _inner_edge_at(line: np.ndarray, con: ConnectorEstimate, reach: float) -> float:
    """Where along ``line`` (arc length from its first point, the far face) the end's
    connector ends: the projection of its inner edge (the centre's mirror image of the
    face) onto the line's first ``2 reach`` px; at least the connector's length.

    A plug is rigid, but the trace inside one wider than its windows may hook round, out
    to a corner of its face: the line there is then longer than the plug, and the grasp
    point, the grasp distance behind the connector's centre, fell short by as much as
    the hook is long when the centre was put half the plug's length along the line."""
    points = np.ascontiguousarray(line, dtype=np.float64)
    inner = 2.0 * con.connector_uv - con.end_uv
    s_inner = _head_projection(points, arc_length(points), float(inner[0]),
                               float(inner[1]), float(reach))
    return max(s_inner, con.length_px)


@njit(cache=True, nogil=True)
def _head_projection(line: np.ndarray, cum: np.ndarray, tx: float, ty: float,
                     reach: float) -> float:
    """The arc length of ``(tx, ty)``'s projection onto the end's own stretch: the
    vertices of ``line`` (its arc lengths ``cum``) less than ``2 reach`` px along it, and
    the one after them (a cable curling back near its end passes close further on)."""
    # (a search by a loop, the head by a slice of the rows: NumPy's search and a copy
    # compile for seconds in Numba)
    n_head = 0
    while n_head < len(cum) and cum[n_head] < 2.0 * reach:
        n_head += 1
    s, _ = _project(line[:min(len(line), n_head + 2)], tx, ty)
    return s


STRAND_WIDTHS = 7.0  # a strand left out this long (cable widths) asks for another trace


def _uncovered(mask: np.ndarray, centerline: np.ndarray, width: float,
               bbox: tuple[int, int, int, int]) -> tuple[np.ndarray, int, int]:
    """The mask in its blob's box ``bbox`` (uint8, a copy) with the trace's band, a width
    either side of the centerline, cleared: what the trace did not cover; and the box's
    corner ``(u0, v0)``."""
    u, v, bw, bh = bbox  # (the blob's box: the rest of the mask is off)
    u0, v0 = max(0, u), max(0, v)
    u1, v1 = min(mask.shape[1], u + bw), min(mask.shape[0], v + bh)
    left = mask[v0:v1, u0:u1].astype(np.uint8)  # (a copy: drawn on)
    cv2.polylines(left, [np.rint(centerline - (u0, v0)).astype(np.int32)], False, 0,
                  thickness=max(1, round(2.0 * width) | 1))
    return left, u0, v0


def _untraced_strand(mask: np.ndarray, centerline: np.ndarray, width: float,
                     bbox: tuple[int, int, int, int]) -> float:
    """The length, in cable widths, of the longest strand of the mask the trace left
    out: mask more than a width from the centerline, in a piece at most 1.6 widths
    thick (a plug's uncovered corners are short, a strand the trace missed at a
    crossing is long); 0 where there is none."""
    return _longest_strand(_uncovered(mask, centerline, width, bbox)[0], width)


def _longest_strand(left: np.ndarray, width: float) -> float:
    """:func:`_untraced_strand` of the uncovered mask ``left`` (:func:`_uncovered`)."""
    if cv2.countNonZero(left) < 3.0 * width * width:
        return 0.0
    contours, _ = cv2.findContours(left, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    longest = 0.0
    for c in contours:
        area = _pixels(c)
        if area < 3.0 * width * width:
            continue
        long_side = _long_side(c)
        if area / max(long_side, 1.0) <= STRAND_THICKNESS * width:
            longest = max(longest, long_side / width)
    return longest


STRAND_THICKNESS = 1.6  # a piece of uncovered mask at most this thick (cable widths: its
# pixels over its long side) is a strand (a plug's uncovered corners are squat)


def _pixels(contour: np.ndarray) -> float:
    """About how many pixels an outer contour holds: its area plus half its length."""
    return cv2.contourArea(contour) + 0.5 * cv2.arcLength(contour, True)


def _long_side(contour: np.ndarray) -> float:
    """The long side of a contour's smallest enclosing rectangle, pixels."""
    _, (a, b), _ = cv2.minAreaRect(contour)
    return max(a, b)


MISSED_WIDTHS = 2.5  # mask reaching this far (cable widths) past a trace's end: missed


@njit(cache=True, nogil=True)
def _farthest_from(left: np.ndarray, x: float, y: float, r: float
                   ) -> tuple[int, int, int]:
    """The pixel of ``left`` (uint8, on: non-zero) farthest, in eight-connected steps
    within ``left``, from those within ``r`` px of (x, y): ``(u, v, steps)``, or
    ``(-1, -1, -1)`` where none lies that near. (Compiled: a breadth-first search, which
    neither NumPy nor OpenCV has.)"""
    h, w = left.shape
    seen = np.zeros((h, w), np.uint8)
    queue = np.empty(h * w, np.int64)
    steps = np.empty(h * w, np.int64)
    n = 0
    a, b = max(0, math.floor(x - r)), min(w, math.ceil(x + r) + 1)
    c, d = max(0, math.floor(y - r)), min(h, math.ceil(y + r) + 1)
    for v in range(c, d):
        for u in range(a, b):
            if left[v, u] != 0 and (u - x) ** 2 + (v - y) ** 2 <= r * r:
                seen[v, u] = 1
                queue[n] = v * w + u
                steps[n] = 0
                n += 1
    if n == 0:
        return -1, -1, -1
    k = 0
    while k < n:
        q, s = queue[k], steps[k]
        k += 1
        v, u = q // w, q % w
        for dv in range(-1, 2):
            for du in range(-1, 2):
                vv, uu = v + dv, u + du
                if 0 <= vv < h and 0 <= uu < w and left[vv, uu] != 0 and seen[vv, uu] == 0:
                    seen[vv, uu] = 1
                    queue[n] = vv * w + uu
                    steps[n] = s + 1
                    n += 1
    q = queue[n - 1]  # (the queue runs in order of steps: its last is the farthest)
    return int(q % w), int(q // w), int(steps[n - 1])


def _missed_tips(mask: np.ndarray, centerline: np.ndarray, width: float,
                 bbox: tuple[int, int, int, int], uncovered: tuple | None = None
                 ) -> list[np.ndarray | None]:
    """For each end of the trace (A, B), the tip of a stretch of cable it missed there,
    ``uv``, or None.

    A trace that took a wrong branch at a crossing, or turned back along a strand it had
    traced, ends where the cable does not: mask it did not cover goes on from its end,
    out to the true tip. That tip is the mask pixel farthest, within the uncovered mask
    (more than a width from the centerline), from that mask next to the end, found where
    it lies over ``MISSED_WIDTHS`` widths away; a plug's corners or the rest of an end
    face, next to a true end, lie nearer. (``uncovered``: :func:`_uncovered` of the
    same, where the caller has it.)
    """
    left, u0, v0 = uncovered if uncovered is not None else \
        _uncovered(mask, centerline, width, bbox)
    return [np.array([u, v], np.float64) if steps >= MISSED_WIDTHS * width else None
            for u, v, steps in _past_ends(left, u0, v0, centerline, width)]


def _past_ends(left: np.ndarray, u0: int, v0: int, centerline: np.ndarray, width: float
               ) -> list[tuple[int, int, int]]:
    """For end A and end B of ``centerline``: the pixel of the uncovered mask ``left``
    (its box's corner at ``(u0, v0)``, :func:`_uncovered`) farthest from that mask next to
    the end, ``(u, v, steps)`` (:func:`_farthest_from`); steps -1 where there is none, or
    too little uncovered mask to hold a missed stretch."""
    if cv2.countNonZero(left) < 1.5 * width * width:  # a plug's corners at most
        return [(-1, -1, -1), (-1, -1, -1)]
    out = []
    for end in (centerline[0], centerline[-1]):
        x, y, steps = _farthest_from(left, float(end[0] - u0), float(end[1] - v0),
                                     2.0 * width)
        out.append((x + u0, y + v0, steps))
    return out


def _topology_cues(mask: np.ndarray, centerline: np.ndarray, ends_uv: list[np.ndarray],
                   width: float, bbox: tuple[int, int, int, int]
                   ) -> tuple[list[float], list[float], float]:
    """The trace's cues of a wrong end (see :class:`EndCues`): for end A and end B, the
    distance from ``ends_uv`` to the centerline more than four widths away along it, and
    how far uncovered mask reaches on from the centerline's end, both in widths; and the
    longest untraced strand."""
    cum = arc_length(centerline)
    against = [_nearest_beyond(centerline, cum, 4.0 * width, side == 1, float(end[0]),
                               float(end[1])) / width for side, end in enumerate(ends_uv)]
    left, u0, v0 = _uncovered(mask, centerline, width, bbox)
    missed = [max(steps, 0) / width for _, _, steps in _past_ends(left, u0, v0, centerline,
                                                                    width)]
    return against, missed, _longest_strand(left, width)


@njit(cache=True, nogil=True)
def _nearest_beyond(centerline: np.ndarray, cum: np.ndarray, least: float, from_last: bool,
                    x: float, y: float) -> float:
    """The distance from ``(x, y)`` to the nearest point of the centerline more than
    ``least`` along it from its first point (``from_last``: from its last); inf for none.
    (Compiled: a boolean gather and a strided sum of squares cost 30 us a call.)"""
    best = math.inf
    for i in range(len(centerline)):
        if (cum[-1] - cum[i] if from_last else cum[i]) > least:
            best = min(best, (centerline[i, 0] - x) ** 2 + (centerline[i, 1] - y) ** 2)
    return math.sqrt(best)


def _tip_start(mask: np.ndarray, tip: np.ndarray, width: float
               ) -> tuple[np.ndarray, np.ndarray] | None:
    """A start for a trace from a missed stretch's tip: the centre of the mask within
    two widths of it, heading from the tip towards that centre."""
    r = math.ceil(2.0 * width)
    x, y = int(tip[0]), int(tip[1])
    v0, u0 = max(0, y - r), max(0, x - r)
    vs, us = np.nonzero(mask[v0:y + r + 1, u0:x + r + 1])
    near = (us + u0 - x) ** 2 + (vs + v0 - y) ** 2 <= r * r
    if near.sum() < width:
        return None
    centre = np.array([us[near].mean() + u0, vs[near].mean() + v0])
    d = centre - tip
    norm = float(np.hypot(d[0], d[1]))
    if norm < 0.25 * width:  # the middle of a blob, not a strand's tip
        return None
    return centre, d / norm


def _spliced(first: Trace, second: Trace, width: float) -> Trace | None:
    """``first`` up to its end B, then ``second`` on from its point nearest there, where
    that lies within 1.5 cable widths (``first`` ended on the cable ``second`` traced
    on); None elsewhere."""
    d2 = ((second.centerline - first.centerline[-1]) ** 2).sum(axis=1)
    j = int(np.argmin(d2))
    if d2[j] > (1.5 * width) ** 2 or j >= len(second.centerline) - 2:
        return None
    return replace(
        first, centerline=np.vstack([first.centerline, second.centerline[j + 1:]]),
        widths=np.concatenate([first.widths, second.widths[j + 1:]]),
        wide=np.concatenate([first.wide, second.wide[j + 1:]]),
        window_centers=np.vstack([first.window_centers, second.window_centers]),
        window_directions=np.vstack([first.window_directions, second.window_directions]),
        truncated=np.array([first.truncated[0], second.truncated[1]]))


def _doubled(centerline: np.ndarray, width: float) -> float:
    """The share of a centerline that runs along another part of itself (within half a
    width of a point over three widths away along it): near 0 for a plain cable, up to
    0.8 for traces through knots, and 1 for a trace that went out along a strand and
    back (as where the mask is twice as wide as the width measured)."""
    pts, s, _ = resample_polyline(centerline, 0.5 * width)
    if len(pts) < 8:
        return 0.0
    near = ((pts[:, None, :] - pts[None, :, :]) ** 2).sum(axis=2) < 0.25 * width * width
    near &= np.abs(s[:, None] - s[None, :]) > 3.0 * width
    return float(near.any(axis=1).mean())


def _from_missed_tips(trace: Trace, strand: float, seg: Segmentation,
                      options: TraceOptions, uncovered: tuple | None = None) -> Trace:
    """``trace``, or a better one from the tip of a stretch it missed past one of its
    ends (:func:`_missed_tips`).

    Two candidates: the trace from that tip, and ``trace`` joined to it where its end
    lies on it (:func:`_spliced`: the trace from the tip stopped short of the cable's
    other end too). One wins where it leaves no long strand out (``strand``: what
    ``trace`` leaves, :func:`_untraced_strand`) while ``trace`` does, or else misses
    fewer ends, and is at least 0.8 times as long (a trace stuck at once near the tip
    misses nothing at its ends but the cable); a join must add four widths at least, and
    neither may run along itself nearly all the way (:func:`_doubled`). (``uncovered``:
    :func:`_uncovered` of ``trace``, where the caller has it.)
    """
    mask, width, box = seg.mask, seg.width_px, seg.bbox
    missed = _missed_tips(mask, trace.centerline, width, box, uncovered)
    side = next((k for k, t in enumerate(missed) if t is not None), None)
    if side is None:
        if strand >= MISSED_WIDTHS:
            return _from_free_tip(trace, seg, options, uncovered)
        return trace
    tip = missed[side]
    again = _tip_start(mask, tip, width)
    if again is None:
        return trace
    other = trace_cable(mask, again[0], again[1], width, options, seg.length_px, box=box)
    if math.dist(other.centerline[0], tip) < math.dist(other.centerline[-1], tip):
        other = _flipped(other)  # (its end B at the tip)
    length = float(arc_length(trace.centerline)[-1])
    joined = _spliced(trace if side == 1 else _flipped(trace), other, width)
    if joined is not None and arc_length(joined.centerline)[-1] < length + 4.0 * width:
        joined = None  # (the rest of an end face, or a plug's: no stretch missed)
    shortest = 0.8 * length
    best, score = trace, (strand >= STRAND_WIDTHS, sum(t is not None for t in missed))
    for cand in (other, joined):
        if cand is None or arc_length(cand.centerline)[-1] < shortest \
                or _doubled(cand.centerline, width) > 0.9:
            continue
        bare = _uncovered(mask, cand.centerline, width, box)
        got = (_longest_strand(bare[0], width) >= STRAND_WIDTHS,
               sum(t is not None for t in _missed_tips(mask, cand.centerline, width, box,
                                                       bare)))
        if got < score:
            best, score = cand, got
    return best


def _free_tips(mask: np.ndarray, centerline: np.ndarray, width: float,
               bbox: tuple[int, int, int, int], uncovered: tuple | None = None
               ) -> list[np.ndarray]:
    """The tips of the strands the trace left out that end free: ``uv`` each.

    A trace that took the wrong way at a crossing, back along a strand it had traced,
    may end in the middle of the cable, on cable it covered itself: :func:`_missed_tips`
    sees nothing past its ends, yet the stretch from that crossing out to the true tip
    is left out. Such a strand (uncovered mask at most ``STRAND_THICKNESS`` widths thick, over
    ``MISSED_WIDTHS`` widths long) touches the trace's band at one end only; its other
    end, over two widths from the centerline, is the tip. (A strand missed between two
    crossings touches it at both.) (``uncovered``: :func:`_uncovered` of the same, where
    the caller has it.)
    """
    left, u0, v0 = uncovered if uncovered is not None else \
        _uncovered(mask, centerline, width, bbox)
    if cv2.countNonZero(left) < 1.5 * width * width:
        return []
    contours, _ = cv2.findContours(left, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    tips = []
    for c in contours:
        pts = c.reshape(-1, 2).astype(np.float64)
        if len(pts) < 2.0 * MISSED_WIDTHS * width:
            continue
        long_side = _long_side(c)
        if long_side < MISSED_WIDTHS * width \
                or _pixels(c) / max(long_side, 1.0) > STRAND_THICKNESS * width:
            continue
        # its two extremes along its long axis, and how far each lies from the trace
        centre = pts.mean(axis=0)
        axis = principal_direction(pts - centre)
        t = (pts - centre) @ axis
        ends = (pts[int(np.argmin(t))] + (u0, v0), pts[int(np.argmax(t))] + (u0, v0))
        far = [float(np.sqrt(((centerline - e) ** 2).sum(axis=1).min())) > 2.0 * width
               for e in ends]
        if far[0] != far[1]:
            tips.append(ends[0] if far[0] else ends[1])
    return tips


FREE_TIP_SHARE = 0.6  # a trace from a free tip at least this share of the one it replaces
# (0.8 refused a trace that went straight through a crossing where the first had taken a
# loop round to it: the loop, left out, may be a third of the cable; 0.5 mends the same)


def _from_free_tip(trace: Trace, seg: Segmentation, options: TraceOptions,
                   uncovered: tuple | None = None) -> Trace:
    """``trace``, or the trace from the tip of a strand it left out that ends free
    (:func:`_free_tips`), where that one leaves no such strand out and misses no tip
    past its ends (:func:`_missed_tips`), is at least ``FREE_TIP_SHARE`` times as long
    and does not run along itself nearly all the way (:func:`_doubled`).
    (``uncovered``: :func:`_uncovered` of ``trace``, where the caller has it.)"""
    mask, width, box = seg.mask, seg.width_px, seg.bbox
    tips = _free_tips(mask, trace.centerline, width, box, uncovered)
    if not tips:
        return trace
    again = _tip_start(mask, tips[0], width)
    if again is None:
        return trace
    other = trace_cable(mask, again[0], again[1], width, options, seg.length_px, box=box)
    shortest = FREE_TIP_SHARE * arc_length(trace.centerline)[-1]
    if arc_length(other.centerline)[-1] < shortest or _doubled(other.centerline, width) > 0.9:
        return trace
    bare = _uncovered(mask, other.centerline, width, box)
    if _free_tips(mask, other.centerline, width, box, bare) \
            or any(t is not None for t in _missed_tips(mask, other.centerline, width, box,
                                                       bare)):
        return trace
    return other


def _flipped(trace: Trace) -> Trace:
    """The same trace run from its end B to its end A."""
    return replace(trace, centerline=trace.centerline[::-1].copy(),
                   widths=trace.widths[::-1].copy(), wide=trace.wide[::-1].copy(),
                   truncated=trace.truncated[::-1].copy())


def _stitched(traces: list[Trace], mask: np.ndarray, width: float,
              bbox: tuple[int, int, int, int]) -> Trace | None:
    """Two traces that each got stuck in the same knot (a loop about as tight as the
    cable is wide, which the windows cannot follow) from its two sides, joined there.

    Each covers the cable from one true end into the knot and leaves the other side out;
    they are joined where an end of one lies within four widths of an end of the other,
    their other ends lie apart, they share little (less than a third of either lies
    within a width of the other), and together they leave no long strand out. The
    knot's own shape is lost (the join is straight), not the ends, which are what the
    grasps need. Returns the longest such join, or None.
    """
    best, best_len = None, 0.0
    for i in range(len(traces)):
        for j in range(i + 1, len(traces)):
            a, b = traces[i].centerline, traces[j].centerline
            if len(a) < 2 or len(b) < 2:
                continue
            d2 = ((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=2)
            near = d2 < width * width
            if near.any(axis=1).mean() > 1 / 3 or near.any(axis=0).mean() > 1 / 3:
                continue  # the two traced the same stretch
            for ea, eb in ((-1, 0), (-1, -1), (0, 0), (0, -1)):
                if math.dist(a[ea], b[eb]) > 4.0 * width \
                        or math.dist(a[-1 - ea], b[-1 - eb]) <= 4.0 * width:
                    continue
                first = traces[i] if ea == -1 else _flipped(traces[i])
                second = traces[j] if eb == 0 else _flipped(traces[j])
                line = np.vstack([first.centerline, second.centerline])
                length = float(arc_length(line)[-1])
                if length <= best_len or _untraced_strand(mask, line, width, bbox) \
                        >= STRAND_WIDTHS:
                    continue
                best_len = length
                best = replace(
                    first, centerline=line,
                    widths=np.concatenate([first.widths, second.widths]),
                    wide=np.concatenate([first.wide, second.wide]),
                    window_centers=np.vstack([first.window_centers, second.window_centers]),
                    window_directions=np.vstack([first.window_directions,
                                                 second.window_directions]),
                    truncated=np.array([first.truncated[0], second.truncated[1]]))
    return best


def estimate_grasps(image: np.ndarray, options: CableOptions | None = None, *,
                    camera: Any = None, table_z: float | None = None,
                    cam2world: np.ndarray | None = None) -> CableGrasps | NoCable:
    """Find the cable in one RGB image and a grasp at each of its ends.

    Parameters
    ----------
    image : ndarray of shape (H, W, 3), (H, W, 4) or (H, W)
        BGR (OpenCV order), BGRA or grey; ``uint8``, ``uint16`` or float in [0, 1].
    options : CableOptions, optional
    camera : sensorimotor.camera.CameraModel, optional
        With ``table_z``: each end also gets its grasp pose on the table in the world
        frame (:func:`~sensorimotor.cable.grasp.world_pose`).
    table_z : float, optional
        Height of the table plane in the world frame, metres.
    cam2world : ndarray of shape (4, 4), optional
        The camera's pose in the world (default identity).

    Returns
    -------
    CableGrasps or NoCable
        ``NoCable`` (falsy) carries the reason and the stage that gave up.

    Raises
    ------
    ValueError
        For a caller's mistake: ``image`` not an array, empty, of a wrong shape or dtype;
        ``camera`` without ``table_z``.

    Examples
    --------
    >>> from sensorimotor.sim.cables import simulate_cable_scene
    >>> scene = simulate_cable_scene(np.random.default_rng(0))
    >>> result = estimate_grasps(scene.image)
    >>> [round(e.cable_angle_deg) for e in result.ends]  # doctest: +SKIP
    """
    opts = options if options is not None else _default_options()
    if not isinstance(opts, CableOptions):
        raise ValueError(f"options: must be a CableOptions, got {type(opts).__name__}")
    if (camera is None) != (table_z is None):
        raise ValueError("camera, table_z: give both or neither")
    if table_z is not None and not math.isfinite(float(table_z)):
        raise ValueError(f"table_z: must be finite, got {table_z}")
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    bgr = as_bgr_uint8(image)
    seg = segment_cable(bgr, opts.segment)
    t1 = time.perf_counter()
    timings["segment"] = t1 - t0
    if not seg:
        return NoCable(seg.reason, "segment", timings)
    # (the mask as the start search and the traces read it, built once for them all)
    grid = _mask_grid(seg.mask, seg.width_px, opts.trace, seg.bbox)
    start = find_start(seg.mask, seg.contour, seg.width_px, opts.trace, box=seg.bbox,
                       grid=grid)
    if start is None:
        timings["trace"] = time.perf_counter() - t1
        return NoCable("no plain stretch of cable to start the trace from", "start", timings)
    trace = trace_cable(seg.mask, start[0], start[1], seg.width_px, opts.trace,
                        seg.length_px, box=seg.bbox, grid=grid)
    # a trace much shorter than the blob got stuck (a start next to a tight loop): try
    # again from starts away from the traces so far
    starts = [trace]
    traces = [trace]
    lengths = [float(arc_length(trace.centerline)[-1])]
    while max(lengths) < 0.7 * seg.length_px and len(starts) < 3:
        again = find_start(seg.mask, seg.contour, seg.width_px, opts.trace,
                           [t.centerline for t in starts], box=seg.bbox, grid=grid)
        if again is None:
            break
        starts.append(trace_cable(seg.mask, again[0], again[1], seg.width_px, opts.trace,
                                  seg.length_px, box=seg.bbox, grid=grid))
        traces.append(starts[-1])
        lengths.append(float(arc_length(starts[-1].centerline)[-1]))
    if max(lengths) < 0.7 * seg.length_px and not opts.trace.slant_bends:
        # still short: a bend tighter than the windows follow, read as a crossing; once
        # more from the first start, taking hard-bent wide runs for slanted cuts
        traces.append(trace_cable(seg.mask, start[0], start[1], seg.width_px,
                                  replace(opts.trace, slant_bends=True), seg.length_px,
                                  box=seg.bbox, grid=grid))
        lengths.append(float(arc_length(traces[-1].centerline)[-1]))
    # the longest trace wins, unless it leaves a long thin strand of the mask out (it
    # ended in a crossing it did not get through) and another does not; where the one
    # kept leaves such a strand, one more start away from the traces so far may meet
    # that crossing the other way
    # (each trace's uncovered mask, kept for the look past its ends below)
    bare = [_uncovered(seg.mask, t.centerline, seg.width_px, seg.bbox) for t in traces]
    left = [_longest_strand(b[0], seg.width_px) for b in bare]
    if left[int(np.argmax(lengths))] >= STRAND_WIDTHS and len(starts) < 3 \
            and min(left) >= STRAND_WIDTHS:
        again = find_start(seg.mask, seg.contour, seg.width_px, opts.trace,
                           [t.centerline for t in starts], box=seg.bbox, grid=grid)
        if again is not None:
            traces.append(trace_cable(seg.mask, again[0], again[1], seg.width_px,
                                      opts.trace, seg.length_px, box=seg.bbox, grid=grid))
            lengths.append(float(arc_length(traces[-1].centerline)[-1]))
            bare.append(_uncovered(seg.mask, traces[-1].centerline, seg.width_px,
                                   seg.bbox))
            left.append(_longest_strand(bare[-1][0], seg.width_px))
    best = min(range(len(traces)), key=lambda k: (left[k] >= STRAND_WIDTHS, -lengths[k]))
    trace, strand, uncovered = traces[best], left[best], bare[best]
    if left[best] >= STRAND_WIDTHS and len(traces) > 1:  # every one got stuck somewhere
        joined = _stitched(traces, seg.mask, seg.width_px, seg.bbox)
        if joined is not None:
            trace, strand, uncovered = joined, 0.0, None  # (a join leaves no long strand)
    # a trace that ends where the cable does not (a wrong branch at a crossing, a bend
    # cut short) leaves the stretch out to the true tip beyond that end: trace from the
    # tip, and where that trace too stops short, join the two where the first one's end
    # lies on it; the one that misses fewest ends wins
    trace = _from_missed_tips(trace, strand, seg, opts.trace, uncovered)
    t2 = time.perf_counter()
    timings["trace"] = t2 - t1
    length = float(arc_length(trace.centerline)[-1])
    if length < 2.0 * seg.width_px:
        return NoCable(f"the trace is only {length:.0f} px long", "trace", timings)
    plain = trace.widths[~trace.wide]
    width = float(median(plain)) if plain.size else seg.width_px
    colour = _cable_colour(bgr, trace.centerline)
    step = max(1, int(math.sqrt(bgr.shape[0] * bgr.shape[1] / 4096)))
    # (most of the picture, read in place: NumPy's copy of the strided view took 0.1 ms)
    table = _median_colour(bgr[::step, ::step])
    step_colour = colour_step(opts.grasp, colour, table)  # (as find_connector's)
    ends = []
    line, widths, wide = trace.centerline, trace.widths, trace.wide
    for side in (0, 1):
        if side == 1:
            line, widths, wide = line[::-1], widths[::-1], wide[::-1]
        end_mask, moved = seg.mask, False
        rerouted = _off_strand(line, widths, wide, width, bgr, step_colour)
        if rerouted is not None:
            # the tip lies on another stretch of the trace: the end butts against a
            # strand of its own cable; the end is read where it leaves that stretch,
            # with the strand taken out of the mask
            line, widths, wide = rerouted
            end_mask, moved = _without_stretch(seg.mask, line, width), True
        con = find_connector(end_mask, bgr, line, width, colour, opts.grasp, seg.score,
                             table, beyond=not moved)
        if con.cue == "width" and _on_the_trace(line, con, width):
            # a "connector" of the cable's own colour, only wider, lying on another
            # stretch of the trace: a bare tip butting against a strand of its own
            # cable (a T), the two read as one wide run
            con = find_connector(end_mask, bgr, line, width, colour, opts.grasp,
                                 seg.score, table, bare=True, beyond=not moved)
        if not con.found:
            tip = _against_strand(end_mask, line, wide, width, opts.trace.wide_factor)
            if tip is not None:
                con = replace(con, end_uv=tip)
        reach = 2.0 * width + (con.length_px if con.found else 0.0)
        if np.hypot(*(con.end_uv - line[0])) > reach:  # a refinement gone astray
            con = replace(con, end_uv=line[0].copy(), connector_uv=np.full(2, np.nan),
                          length_px=0.0, cue="")
        line, widths, wide = _start_at_tip(line, widths, wide, con.end_uv, reach)
        h, w = seg.mask.shape
        # (a trace that ran past a plug's far face to the border, along a strip of mask
        # beyond it, is not cut: the face found lies over a cable width inside)
        inside = min(con.end_uv[0] + 0.5, w - 0.5 - con.end_uv[0], con.end_uv[1] + 0.5,
                     h - 0.5 - con.end_uv[1])
        cut = (bool(trace.truncated[side]) and not moved
               and not (con.found and inside > width)) \
            or not (0.5 <= con.end_uv[0] <= w - 1.5 and 0.5 <= con.end_uv[1] <= h - 1.5)
        if cut and con.found:  # a cut end shows no whole connector
            con = replace(con, connector_uv=np.full(2, np.nan), length_px=0.0, cue="")
        if cut:
            tip = _border_crossing(seg.mask, con.end_uv, width)
            line = np.vstack([tip, line[1:]])
            con = replace(con, end_uv=tip)
        # the grasp distance runs from the connector's centre: half its length before its
        # inner edge (not half its length along the line, which may hook round inside it)
        s_inner = _inner_edge_at(line, con, reach) if con.found else 0.0
        s_ref = s_inner - 0.5 * con.length_px if con.found else 0.0
        got = grasp_tangent(seg.mask, line, s_ref + opts.grasp.grasp_distance_px, width,
                            opts.grasp, opts.tangent, s_inner)
        if got is None:
            return NoCable(f"too few clean samples around the grasp point of end "
                           f"{'AB'[side]}", "grasp", timings)
        grasp_uv, tangent, clean = got
        angle = undirected_angle_deg(tangent.direction)
        closing = angle + 90.0 if angle <= 0.0 else angle - 90.0
        if closing <= -90.0:  # a tiny positive angle: -90 after rounding, which is +90
            closing += 180.0
        pose = None
        if camera is not None:
            pose = world_pose(camera, grasp_uv, tangent.direction, float(table_z), cam2world)
        ends.append(dict(  # (the confidence below, once both ends have fixed the trace)
            end_uv=con.end_uv, connector_uv=con.connector_uv, truncated=cut,
            grasp_uv=grasp_uv, direction=tangent.direction, cable_angle_deg=angle,
            closing_angle_deg=closing, tangent_method=tangent.method,
            fit_residual_px=tangent.residual_px, ellipse=tangent.ellipse, note=tangent.note,
            world=pose, clean=clean))
    trace = replace(trace, centerline=line[::-1].copy(), widths=widths[::-1].copy(),
                    wide=wide[::-1].copy())
    against, missed, strand = _topology_cues(seg.mask, trace.centerline,
                                             [e["end_uv"] for e in ends], width, seg.bbox)
    for side, e in enumerate(ends):
        cues = EndCues(clean_share=float(e.pop("clean")), residual_px=e["fit_residual_px"],
                       against_strand_widths=against[side], truncated=e["truncated"],
                       missed_widths=missed[side], untraced_strand_widths=strand)
        ends[side] = CableEnd(**e, confidence=end_confidence(cues), cues=cues)
    timings["grasp"] = time.perf_counter() - t2
    timings["total"] = time.perf_counter() - t0
    return CableGrasps(ends=(ends[0], ends[1]), trace=trace, segmentation=seg, width_px=width,
                       timings=timings)
