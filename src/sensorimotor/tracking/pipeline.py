"""From camera frames to hit predictions: segmentation, trajectories and the board, per frame.

:class:`Tracker` is a ``step()`` automaton: each :class:`FrameSet` (one frame per camera,
with timestamps) is segmented - on the full frame, or in ROI mode only inside the gate
windows around the trajectories' predicted projections (Linderoth et al., Sec. 6) with a
full-frame search every few frames to find new darts - and handed to the
:class:`~sensorimotor.tracking.manager.TrajectoryManager`; the result is one
:class:`FramePrediction`. Cameras whose timestamps differ (unsynchronised) are fed to the
manager one after another in time order. :func:`track_sequence` runs it over any
:class:`FrameSource`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from functools import cached_property
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from sensorimotor.tracking import kalman
from sensorimotor.tracking.impact import Board, Impact, NoImpact
from sensorimotor.tracking.manager import (
    CameraObservation,
    ManagerOptions,
    StepResult,
    TrackReport,
    TrajectoryManager,
)
from sensorimotor.tracking.orientation import image_axis
from sensorimotor.tracking.segment import (
    Detections,
    SegmentOptions,
    detect_darts,
    segment_window,
)

__all__ = ["FramePrediction", "FrameSet", "FrameSource", "StepTiming", "Tracker",
           "TrackerOptions", "track_sequence"]


@dataclass(frozen=True)
class TrackerOptions:
    """Options of the whole tracker."""

    segment: SegmentOptions = field(default_factory=SegmentOptions)
    filter: kalman.FilterOptions = field(default_factory=kalman.FilterOptions)
    manager: ManagerOptions = field(default_factory=ManagerOptions)
    roi: bool = True  # analyse only windows around predicted projections while tracking
    roi_sigma: float | None = None  # half window, per image axis, in innovation standard
    # deviations; None: the per-camera gate's, sqrt(chi2_2(filter.gate_probability)), so
    # the window is the bounding box of the gate ellipse
    roi_margin_px: float | None = None  # added to the half window [px]; None: what a
    # detection at the gate's edge needs to be counted as in the whole frame (half a box,
    # one pixel for the Bayer filter's 3x3 box, one for demosaicing's), segment.box_px // 2 + 2
    full_frame_every: int = 8  # while tracking in ROI mode, a full-frame search every n frames
    axis_radius_px: float = 40.0  # orientation: half window of pixels for the image axis
    sync_tolerance_s: float = 1e-4  # cameras within this are one synchronous instant [s]

    def __post_init__(self) -> None:
        if self.full_frame_every < 1:
            raise ValueError(f"full_frame_every: expected >= 1, got {self.full_frame_every}")
        if (self.roi_sigma is not None and not self.roi_sigma > 0) or (
                self.roi_margin_px is not None and not self.roi_margin_px >= 0):
            raise ValueError(f"roi_sigma, roi_margin_px: expected > 0 and >= 0 (or None), "
                             f"got {self.roi_sigma}, {self.roi_margin_px}")

    @cached_property
    def window_sigma(self) -> float:
        """The gate window's half size in innovation standard deviations (computed once;
        inf without a gate)."""
        if self.roi_sigma is not None:
            return self.roi_sigma
        return math.sqrt(kalman.gate_threshold(2, self.filter.gate_probability))

    @property
    def window_margin_px(self) -> float:
        """The pixels added to each side of the gate window."""
        if self.roi_margin_px is not None:
            return self.roi_margin_px
        return self.segment.box_px // 2 + 2.0


@dataclass(frozen=True)
class FrameSet:
    """One frame per camera (None where a camera delivered none) and their timestamps.

    Attributes
    ----------
    times : ndarray of shape (C,)
        Capture times [s]; NaN where a camera has no frame.
    images : tuple of ndarray or None
        BGR (H, W, 3) or raw Bayer (H, W) uint8 frames.
    """

    times: NDArray[np.float64]
    images: tuple[NDArray[np.uint8] | None, ...]

    def __post_init__(self) -> None:
        times = np.asarray(self.times, dtype=np.float64).ravel()
        images = tuple(self.images)
        if times.shape[0] != len(images):
            raise ValueError(f"times: expected {len(images)} values, got {times.shape[0]}")
        times = np.where([im is None for im in images], np.nan, times)
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "images", images)


class FrameSource(Protocol):
    """Anything that yields :class:`FrameSet` in time order (a folder, a video, a simulator)."""

    def __iter__(self) -> Iterator[FrameSet]: ...


@dataclass(frozen=True)
class StepTiming:
    """Where the time of one :meth:`Tracker.step` went (wall clock, seconds)."""

    segment_s: float  # gate windows, segmentation and dart axes of every camera
    manager_s: float  # prediction, association, updates, bookkeeping and hit predictions
    full_frame: bool  # whether the frames were searched whole (else only gate windows)

    @property
    def total_s(self) -> float:
        return self.segment_s + self.manager_s


@dataclass(frozen=True)
class FramePrediction:
    """The hit prediction after one frame set."""

    t: float  # time of the frame set [s]
    impact: Impact | NoImpact  # the primary trajectory's predicted hit, or why there is none
    track_id: int | None  # the primary trajectory
    tracks: tuple[TrackReport, ...]  # every trajectory
    detections: tuple[Detections | None, ...]  # per camera
    outliers: int = 0  # associated measurements rejected by the gate
    used: int = 0  # measurements used by updates
    skipped: str = ""  # non-empty: the frame set was not used, and why
    timing: StepTiming | None = None  # where the step's time went; None without frames

    def to_dict(self) -> dict:
        d = {"t": self.t, "track": self.track_id, "skipped": self.skipped,
             "outliers": self.outliers,
             "detections": [None if det is None else det.uv.tolist() for det in
                            self.detections],
             "tracks": [{"id": tr.id, "confirmed": tr.confirmed, "x": tr.x.tolist(),
                         "impact": tr.impact.to_dict()} for tr in self.tracks]}
        d["impact"] = self.impact.to_dict()
        if self.timing is not None:
            d["timing_ms"] = {"segment": self.timing.segment_s * 1e3,
                              "manager": self.timing.manager_s * 1e3,
                              "full_frame": self.timing.full_frame}
        return d

    def describe(self) -> str:
        """One line for people."""
        head = f"t={self.t:.4f} s"
        if self.skipped:
            return f"{head} skipped: {self.skipped}"
        imp = self.impact
        if not imp:
            return f"{head} no prediction: {imp.reason}"
        sx, sy = np.sqrt(np.diag(imp.cov_board))
        return (f"{head} track {self.track_id}: hit ({imp.hit_board[0] * 100:+.1f}, "
                f"{imp.hit_board[1] * 100:+.1f}) cm +- ({sx * 100:.1f}, {sy * 100:.1f}) cm "
                f"in {imp.time_to_impact * 1000:.0f} ms"
                + ("" if imp.on_board else " (off the board)"))


class Tracker:
    """Frames to hit predictions (a ``step()`` / ``run()`` automaton).

    Parameters
    ----------
    rig : sensorimotor.camera.CameraRig
    board : Board
    options : TrackerOptions
    """

    def __init__(self, rig, board: Board, options: TrackerOptions | None = None) -> None:
        self.options = options or TrackerOptions()
        self.rig = rig
        self.board = board
        self.manager = TrajectoryManager(rig, board, self.options.filter, self.options.manager)
        self.frames = 0
        self._predicted: dict[tuple[int, float], tuple[NDArray[np.float64],
                                                       NDArray[np.float64]]] = {}

    def _windows(self, t: float, camera: int) -> dict[int, tuple[int, int, int, int]]:
        """The gate window (u0, v0, u1, v1) of every trajectory in one camera at time ``t``:
        the bounding box of its ``window_sigma`` innovation ellipse (half widths ``sigma
        sqrt(S_uu)``, ``sigma sqrt(S_vv)``) plus ``window_margin_px``. By default that
        ellipse is the manager's per-camera gate, whose S this is, so every detection the
        gate can accept lies in the window with the pixels its box count needs: the darts
        found are those a whole-frame search finds inside the gate. Returns ``{trajectory
        id: window}`` (none for a trajectory predicted behind the camera)."""
        opt = self.options
        sigma, margin = opt.window_sigma, opt.window_margin_px
        out = {}
        m = self.manager
        geom = m.geom[camera]
        cam = self.rig.cameras[camera]
        w, h = cam.image_size
        for tr in m.tracks:
            key = (tr.id, t)  # synchronised cameras share one prediction per trajectory
            if key not in self._predicted:
                self._predicted[key] = kalman.predict(
                    tr.x, tr.P, max(t - tr.t, 0.0), m.g, m.fopt.accel_noise,
                    m.fopt.drag_per_m)[:2]
            x, P = self._predicted[key]
            pc = geom.R.dot(x[:3]) + geom.t
            if pc[2] <= 1e-3:
                continue
            uv = cam.project(pc[None])[0]
            if not np.all(np.isfinite(uv)):
                continue
            _, H, R = kalman.pinhole_rows([geom], np.zeros((1, 2)), x, m.fopt.pixel_sigma_px,
                                         kalman.body_covariance(x, m.fopt),
                                         m.fopt.body_cap_px)
            S = H.dot(P).dot(H.T)
            S += R
            if math.isinf(sigma):  # no gate: the whole view
                hu, hv = float(w), float(h)
            else:
                hu = min(sigma * math.sqrt(S[0, 0]) + margin, w)
                hv = min(sigma * math.sqrt(S[1, 1]) + margin, h)
            out[tr.id] = (int(uv[0] - hu), int(uv[1] - hv), int(uv[0] + hu) + 1,
                          int(uv[1] + hv) + 1)
        return out

    def _detect(self, image: NDArray[np.uint8], t: float, camera: int, full: bool
                ) -> Detections:
        sopt = self.options.segment
        if full:
            return detect_darts(image, sopt)
        dets = [detect_darts(image, sopt, roi=w) for w in self._windows(t, camera).values()]
        if len(dets) == 1:
            return dets[0]
        uv = np.concatenate([d.uv for d in dets]) if dets else np.zeros((0, 2))
        cnt = np.concatenate([d.count for d in dets]) if dets else np.zeros(0, np.int64)
        keep = []  # overlapping windows can find a dart twice (at about the same pixel)
        for k in range(uv.shape[0]):
            if all(np.linalg.norm(uv[k] - uv[j]) > sopt.box_px for j in keep):
                keep.append(k)
        mask = dets[0].mask if dets else np.zeros((0, 0), np.uint8)
        off = dets[0].offset if dets else (0, 0)
        return Detections(uv[keep], cnt[keep], mask, off)

    def _observation(self, det: Detections, image, roi_used: bool) -> CameraObservation:
        if not self.options.manager.orientation or len(det) == 0:
            return CameraObservation(det.uv)
        axes = []
        for uv in det.uv:
            if roi_used:  # the mask of one window: redo the axis on a local segmentation
                r = self.options.axis_radius_px
                mask, offset = segment_window(
                    image, self.options.segment,
                    roi=(uv[0] - r, uv[1] - r, uv[0] + r + 1, uv[1] + r + 1))
                axes.append(image_axis(mask, offset, uv, r))
            else:
                axes.append(image_axis(det.mask, det.offset, uv, self.options.axis_radius_px))
        return CameraObservation(det.uv, np.array(axes).reshape(-1, 2))

    def step(self, frames: FrameSet) -> FramePrediction:
        """Segment the frame set, update the trajectories, predict the hit."""
        C = len(self.rig)
        if len(frames.images) != C:
            raise ValueError(f"frames: expected {C} images, got {len(frames.images)}")
        present = np.isfinite(frames.times)
        if not present.any():
            return self._result(float("nan"), None, (None,) * C, "no frame from any camera")
        t_ref = float(np.nanmax(frames.times))
        self.frames += 1
        self._predicted.clear()
        full = (not self.options.roi or not self.manager.tracks
                or self.frames % self.options.full_frame_every == 0)
        dets: list[Detections | None] = [None] * C
        obs: list[CameraObservation | None] = [None] * C
        t0 = time.perf_counter()
        for c in range(C):
            if present[c]:
                dets[c] = self._detect(frames.images[c], float(frames.times[c]), c, full)
                obs[c] = self._observation(dets[c], frames.images[c], not full)
        times = frames.times[present]
        t1 = time.perf_counter()
        result = None
        if float(times.max() - times.min()) <= self.options.sync_tolerance_s:
            result = self.manager.step(float(np.mean(times)), obs)
        else:  # unsynchronised: one camera (or group) after the other
            order = np.argsort(np.where(present, frames.times, np.inf))
            for c in order[:int(present.sum())]:
                single = [obs[c] if i == c else None for i in range(C)]
                result = self.manager.step(float(frames.times[c]), single)
        timing = StepTiming(t1 - t0, time.perf_counter() - t1, full)
        return self._result(t_ref, result, tuple(dets), "", timing)

    def _result(self, t: float, result: StepResult | None, dets, skipped: str,
                timing: StepTiming | None = None) -> FramePrediction:
        if result is None:
            return FramePrediction(t, NoImpact(skipped or "no frame"), None, (), dets,
                                   skipped=skipped)
        prim = result.primary
        if prim is not None:
            impact: Impact | NoImpact = prim.impact
        elif result.skipped:
            impact = NoImpact(result.skipped)
        elif any(tr.confirmed for tr in result.tracks):
            why = [tr.impact.reason for tr in result.tracks if tr.confirmed and not tr.impact]
            impact = NoImpact(why[0] if why else "no confirmed trajectory")
        else:
            impact = NoImpact("no confirmed trajectory")
        return FramePrediction(result.t, impact, None if prim is None else prim.id,
                               result.tracks, dets, result.rejected, result.used,
                               result.skipped, timing)

    def run(self, source: Iterable[FrameSet],
            callback: Callable[[FramePrediction], None] | None = None
            ) -> list[FramePrediction]:
        """Step through every frame set of ``source``; ``callback`` sees each prediction."""
        out = []
        for frames in source:
            pred = self.step(frames)
            if callback is not None:
                callback(pred)
            out.append(pred)
        return out


def track_sequence(source: Iterable[FrameSet], rig, board: Board,
                   options: TrackerOptions | None = None,
                   callback: Callable[[FramePrediction], None] | None = None
                   ) -> list[FramePrediction]:
    """Track every frame set of ``source`` with a fresh :class:`Tracker`."""
    return Tracker(rig, board, options).run(source, callback)
