"""Simulated dart throws seen by high-speed colour cameras beside the board.

What the simulator emits is what the real system of Linderoth et al. ("Vision Based
Tracker for Dart-Catching Robot") receives: raw Bayer frames at 100-250 frame/s from two
or more cameras beside the board, with timestamps; plus the exact truth (positions of
the centre of mass, tail and tip, the hit point and the impact time).

* :func:`sample_throw` - a throw from 2-3 m (release position, speed and direction
  distributions, aimed around the board centre), with quadratic drag and a decaying
  wobble of the dart's axis around its velocity.
* :func:`flight` - centre of mass, velocity and axis at any times (ODE with dense output);
  :func:`impact_truth` - where and when the centre of mass crosses the board plane.
* :func:`dart_rig` - cameras with realistic intrinsics, distortion and poses.
* :func:`render_frame` - one raw Bayer frame: textured background, dart-coloured clutter,
  the dart's four flights and shaft projected exactly (anti-aliased polygons), motion blur
  over the exposure, Bayer mosaic, sensor noise.
* :func:`simulate_sequence` - frames of all cameras for one or more darts with timestamp
  jitter and dropped frames; :func:`analytic_observations` - the detections a perfect
  segmentation would make, with pixel noise (for fast filter studies).

World frame: the board centre at the origin, its normal +z towards the thrower, y up,
gravity -y.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from sensorimotor.camera import CameraModel, CameraRig
from sensorimotor.tracking.impact import Board
from sensorimotor.tracking.kalman import STANDARD_GRAVITY
from sensorimotor.tracking.manager import CameraObservation

__all__ = [
    "GRAVITY",
    "DartGeometry",
    "DartSequence",
    "DartTruth",
    "RenderOptions",
    "Scene",
    "Throw",
    "ThrowOptions",
    "analytic_observations",
    "dart_board",
    "dart_rig",
    "flight",
    "impact_truth",
    "make_scene",
    "render_frame",
    "sample_throw",
    "simulate_sequence",
    "simulate_throws",
]

GRAVITY = np.array([0.0, -STANDARD_GRAVITY, 0.0])


@dataclass(frozen=True)
class DartGeometry:
    """Offsets along the dart axis from the centre of mass (tip positive) [m]."""

    tip_m: float = 0.055  # tip
    flight_front_m: float = -0.055  # front edge of the flights
    flight_back_m: float = -0.09  # tail end
    flight_width_m: float = 0.03  # span of two opposite flights
    shaft_width_m: float = 0.007  # barrel and shaft diameter

    @property
    def tail_m(self) -> float:
        """Offset of the tracked tail point (centre of the flights), negative [m]."""
        return 0.5 * (self.flight_front_m + self.flight_back_m)


@dataclass(frozen=True)
class ThrowOptions:
    """Distributions of a throw (uniform between the bounds unless stated)."""

    distance_m: tuple[float, float] = (2.0, 3.0)  # release distance in front of the board
    release_height_m: tuple[float, float] = (0.0, 0.3)  # release height over the centre
    release_lateral_m: tuple[float, float] = (-0.2, 0.2)  # sideways release position
    speed: tuple[float, float] = (5.5, 8.0)  # release speed [m/s]
    aim_sigma_m: float = 0.07  # standard deviation of the aimed point on the board [m]
    drag_per_m: float = 0.008  # quadratic drag constant k, a = -k |v| v [1/m]
    wobble_rad: tuple[float, float] = (0.0, 0.0)  # amplitude of the axis wobble [rad]
    wobble_hz: tuple[float, float] = (8.0, 20.0)  # wobble frequency [Hz]
    wobble_decay_s: float = 0.4  # time constant of the wobble's decay [s]
    geometry: DartGeometry = field(default_factory=DartGeometry)


@dataclass(frozen=True)
class Throw:
    """One throw: release state and wobble."""

    t0: float  # release time [s]
    p0: NDArray[np.float64]  # (3,) centre of mass at release [m]
    v0: NDArray[np.float64]  # (3,) velocity at release [m/s]
    drag_per_m: float
    wobble_rad: float
    wobble_hz: float
    wobble_phase: float
    wobble_decay_s: float
    wobble_dir: NDArray[np.float64]  # (3,) unit direction of the wobble rotation axis
    roll: float  # roll angle of the flights [rad]
    geometry: DartGeometry


def dart_board() -> Board:
    """The simulated board: centre at the origin, normal +z, up +y."""
    return Board(point=np.zeros(3), normal=np.array([0.0, 0.0, 1.0]),
                 up=np.array([0.0, 1.0, 0.0]), radius_m=0.225)


def sample_throw(rng: np.random.Generator, options: ThrowOptions = ThrowOptions(),
                 board: Board | None = None, t0: float = 0.0) -> Throw:
    """Draw a throw aimed at a point near the board centre."""
    board = board or dart_board()
    u = rng.uniform
    dist = u(*options.distance_m)
    p0 = (board.point + board.normal * dist + board.up * u(*options.release_height_m)
          + board.axes[0] * u(*options.release_lateral_m))
    target = board.to_world(rng.normal(0.0, options.aim_sigma_m, 2))[0]
    speed = u(*options.speed)
    T = np.linalg.norm(target - p0) / speed
    for _ in range(3):  # the flight time for this speed under gravity
        v0 = (target - p0 - 0.5 * GRAVITY * T * T) / T
        T *= np.linalg.norm(v0) / speed
    v0 = (target - p0 - 0.5 * GRAVITY * T * T) / T
    k = rng.normal(size=3)
    k -= (k @ v0) / (v0 @ v0) * v0
    return Throw(t0=t0, p0=p0, v0=v0, drag_per_m=options.drag_per_m,
                 wobble_rad=u(*options.wobble_rad), wobble_hz=u(*options.wobble_hz),
                 wobble_phase=u(0, 2 * np.pi), wobble_decay_s=options.wobble_decay_s,
                 wobble_dir=k / np.linalg.norm(k), roll=u(0, np.pi / 2),
                 geometry=options.geometry)


_SOLUTIONS: dict[int, tuple[Throw, float, object]] = {}


def _solve(throw: Throw, t_end: float):
    hit = _SOLUTIONS.get(id(throw))
    if hit is not None and hit[0] is throw and hit[1] >= t_end:
        return hit[2]
    sol = _integrate(throw, t_end)
    if len(_SOLUTIONS) > 256:
        _SOLUTIONS.clear()
    _SOLUTIONS[id(throw)] = (throw, t_end, sol)
    return sol


def _integrate(throw: Throw, t_end: float):
    k = throw.drag_per_m

    def f(_t, s):
        v = s[3:]
        return np.concatenate([v, GRAVITY - k * np.linalg.norm(v) * v])

    return solve_ivp(f, (throw.t0, throw.t0 + t_end), np.concatenate([throw.p0, throw.v0]),
                     dense_output=True, rtol=1e-10, atol=1e-12)


def flight(throw: Throw, times: NDArray[np.float64], t_end: float = 1.5):
    """Centre of mass (N, 3), velocity (N, 3) and unit axis (N, 3, tip direction) at ``times``.

    Times before the release give the release state.
    """
    times = np.atleast_1d(np.asarray(times, dtype=np.float64))
    sol = _solve(throw, t_end).sol
    tt = np.clip(times, throw.t0, throw.t0 + t_end)
    s = sol(tt).T
    com, vel = s[:, :3], s[:, 3:]
    vhat = vel / np.linalg.norm(vel, axis=1, keepdims=True)
    tau = tt - throw.t0
    theta = (throw.wobble_rad * np.exp(-tau / throw.wobble_decay_s)
             * np.sin(2 * np.pi * throw.wobble_hz * tau + throw.wobble_phase))
    k = throw.wobble_dir - (vhat @ throw.wobble_dir)[:, None] * vhat
    k /= np.linalg.norm(k, axis=1, keepdims=True)
    axis = vhat * np.cos(theta)[:, None] + np.cross(k, vhat) * np.sin(theta)[:, None]
    return com, vel, axis


def impact_truth(throw: Throw, board: Board) -> tuple[float, NDArray[np.float64]]:
    """Time [s] and world point (3,) where the centre of mass crosses the board plane."""
    k = throw.drag_per_m
    n, p = board.normal, board.point

    def f(_t, s):
        v = s[3:]
        return np.concatenate([v, GRAVITY - k * np.linalg.norm(v) * v])

    def hit(_t, s):
        return float((s[:3] - p) @ n)

    hit.terminal = True
    hit.direction = -1
    sol = solve_ivp(f, (throw.t0, throw.t0 + 3.0), np.concatenate([throw.p0, throw.v0]),
                    events=hit, rtol=1e-11, atol=1e-12)
    if not sol.t_events[0].size:
        return float("nan"), np.full(3, np.nan)
    return float(sol.t_events[0][0]), sol.y_events[0][0][:3].copy()


def _look_at(position, target, up=(0.0, 1.0, 0.0)) -> NDArray[np.float64]:
    z = np.asarray(target, float) - position
    z /= np.linalg.norm(z)
    y = -np.asarray(up, float)
    y = y - (y @ z) * z
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, y, z], axis=1)
    T[:3, 3] = position
    return T


def dart_rig(n_cameras: int = 2, rng: np.random.Generator | None = None,
             image_size: tuple[int, int] = (640, 480)) -> CameraRig:
    """Cameras beside the board looking at the throwing line.

    Camera 0 left, 1 right (0.8 m apart), 2 above the board, 3 below; each aims at a point
    about 1.6 m in front of the board. Focal length about 600 px (a 56 degree horizontal
    field of view at 640x480), barrel distortion ``k1`` about -0.2. With ``rng`` the
    intrinsics, distortion and poses vary as between real units.
    """
    if not 1 <= n_cameras <= 4:
        raise ValueError(f"n_cameras: expected 1..4, got {n_cameras}")
    positions = np.array([[-0.4, 0.12, 0.05], [0.4, 0.12, 0.05], [0.0, 0.45, 0.05],
                          [0.0, -0.3, 0.05]])
    w, h = image_size
    cams, poses = [], []
    for i in range(n_cameras):
        jit = (lambda s, n=None: rng.normal(0, s, n)) if rng is not None else \
            (lambda s, n=None: np.zeros(n) if n else 0.0)
        f = 600.0 * w / 640 * (1 + jit(0.02))
        cam = CameraModel.from_intrinsics(
            f, f * (1 + jit(0.002)), (w - 1) / 2 + jit(4.0), (h - 1) / 2 + jit(4.0),
            image_size=(w, h),
            dist=np.array([-0.2 + jit(0.03), 0.06 + jit(0.01), jit(5e-4), jit(5e-4), 0.0]))
        target = np.array([0.0, 0.12, 1.6]) + jit(0.05, 3)
        cams.append(cam)
        poses.append(_look_at(positions[i] + jit(0.01, 3), target))
    names = ("left", "right", "top", "bottom")[:n_cameras]
    return CameraRig(cameras=tuple(cams), cam2world=np.stack(poses), names=names)


@dataclass(frozen=True)
class RenderOptions:
    """Options of the camera simulation."""

    fps: float = 200.0  # frame rate [1/s]
    exposure_s: float = 0.0006  # exposure time (motion blur) [s]
    blur_samples: int = 3  # dart poses averaged over the exposure
    noise_dn: float = 2.0  # sensor noise standard deviation [digital numbers]
    bayer_pattern: str = "BGGR"  # colour order of the top-left 2x2 block
    jitter_s: float = 0.0002  # standard deviation of the trigger time [s]
    drop_probability: float = 0.02  # chance that a camera drops a frame
    camera_offset_s: tuple[float, ...] = ()  # per-camera trigger offsets (unsynchronised)
    dart_bgr: tuple[int, int, int] = (25, 95, 235)  # dart colour (BGR): orange
    clutter: int = 0  # dart-coloured distractors in each camera's background
    clutter_px: tuple[float, float] = (6.0, 40.0)  # their sizes [px]
    distractors: int = 12  # other coloured objects in the background


@dataclass(frozen=True)
class Scene:
    """A rig, its board and the static backgrounds of every camera."""

    rig: CameraRig
    board: Board
    backgrounds: tuple[NDArray[np.uint8], ...]  # (H, W, 3) BGR per camera
    clutter_uv: tuple[NDArray[np.float64], ...]  # (M, 2) centres of dart-coloured clutter


def _background(rng: np.random.Generator, size: tuple[int, int], options: RenderOptions
                ) -> tuple[NDArray[np.uint8], NDArray[np.float64]]:
    w, h = size
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    base = rng.uniform(70, 150)
    img = np.empty((h, w, 3), np.float32)
    gx, gy = rng.normal(0, 30, 2)  # a brightness gradient (lighting) with a faint tint
    for c in range(3):
        tx, ty = rng.normal(0, 6, 2)
        img[..., c] = base + rng.normal(0, 8) + (gx + tx) * xx / w + (gy + ty) * yy / h
    small = rng.normal(0, 12, (h // 16 + 1, w // 16 + 1)).astype(np.float32)
    img += cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)[..., None]
    img = np.clip(img, 0, 255).astype(np.uint8)
    for _ in range(options.distractors):  # blue, green, grey, brown objects (not dart hue)
        hue = rng.choice([100.0, 60.0, 120.0, 150.0])
        col = cv2.cvtColor(np.uint8([[[hue, rng.uniform(40, 200), rng.uniform(60, 220)]]]),
                           cv2.COLOR_HSV2BGR)[0, 0].tolist()
        x0, y0 = rng.uniform(0, w), rng.uniform(0, h)
        cv2.rectangle(img, (int(x0), int(y0)),
                      (int(x0 + rng.uniform(10, 120)), int(y0 + rng.uniform(10, 120))),
                      col, -1)
    centres = []
    for _ in range(options.clutter):
        c = np.array([rng.uniform(20, w - 20), rng.uniform(20, h - 20)])
        s = rng.uniform(*options.clutter_px)
        col = tuple(int(v * rng.uniform(0.85, 1.0)) for v in options.dart_bgr)
        if rng.uniform() < 0.5:
            cv2.circle(img, (int(c[0]), int(c[1])), int(s / 2), col, -1, cv2.LINE_AA)
        else:
            cv2.rectangle(img, (int(c[0] - s / 2), int(c[1] - s / 4)),
                          (int(c[0] + s / 2), int(c[1] + s / 4)), col, -1)
        centres.append(c)
    return img, np.array(centres).reshape(-1, 2)


def make_scene(rng: np.random.Generator, n_cameras: int = 2,
               options: RenderOptions = RenderOptions(), vary_rig: bool = True) -> Scene:
    """A rig (varied with ``rng`` when ``vary_rig``), the board and backgrounds."""
    rig = dart_rig(n_cameras, rng if vary_rig else None)
    bgs, clutter = zip(*(_background(rng, cam.image_size, options) for cam in rig.cameras),
                       strict=True)
    return Scene(rig=rig, board=dart_board(), backgrounds=tuple(bgs),
                 clutter_uv=tuple(clutter))


def _dart_polygons(com, axis, roll, geom: DartGeometry, center_cam, view_pt=None):
    """3D polygons (list of (4, 3)) of the four flights and the shaft."""
    a = axis
    e1 = np.cross(a, [0.0, 1.0, 0.0] if abs(a[1]) < 0.9 else [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(a, e1)
    c, s = np.cos(roll), np.sin(roll)
    e1, e2 = c * e1 + s * e2, -s * e1 + c * e2
    front = com + geom.flight_front_m * a
    back = com + geom.flight_back_m * a
    r = geom.flight_width_m / 2
    polys = [np.array([front, back, back + r * e, front + r * e]) for e in (e1, e2, -e1, -e2)]
    tip = com + geom.tip_m * a
    view = com - center_cam
    perp = np.cross(a, view)
    perp /= max(np.linalg.norm(perp), 1e-12)
    hw = geom.shaft_width_m / 2
    polys.append(np.array([back - hw * perp, tip - hw * perp, tip + hw * perp,
                           back + hw * perp]))
    return polys


def render_frame(scene: Scene, camera: int, t: float, throws: list[Throw],
                 rng: np.random.Generator, options: RenderOptions = RenderOptions()
                 ) -> NDArray[np.uint8]:
    """One raw Bayer frame (H, W) uint8 of camera ``camera`` at time ``t``."""
    rig = scene.rig
    cam = rig.cameras[camera]
    w, h = cam.image_size
    img = scene.backgrounds[camera].astype(np.float32)
    center = rig.center(camera)
    times = t + np.linspace(-0.5, 0.5, options.blur_samples) * options.exposure_s
    for th in throws:
        com, _, axis = flight(th, times)
        polys2d = []
        for k in range(times.size):
            if times[k] < th.t0:
                continue
            for poly in _dart_polygons(com[k], axis[k], th.roll, th.geometry, center):
                uv = rig.project(camera, poly)
                if np.all(np.isfinite(uv)):
                    polys2d.append((k, uv))
        if not polys2d:
            continue
        allpts = np.concatenate([p for _, p in polys2d])
        x0 = int(max(0, np.floor(allpts[:, 0].min()) - 2))
        y0 = int(max(0, np.floor(allpts[:, 1].min()) - 2))
        x1 = int(min(w, np.ceil(allpts[:, 0].max()) + 3))
        y1 = int(min(h, np.ceil(allpts[:, 1].max()) + 3))
        if x1 <= x0 or y1 <= y0:
            continue
        cover = np.zeros((y1 - y0, x1 - x0), np.float32)
        for k in range(times.size):
            layer = np.zeros((y1 - y0, x1 - x0), np.uint8)
            for kk, uv in polys2d:
                if kk != k:
                    continue
                pts = np.round((uv - [x0, y0]) * 16).astype(np.int32)
                cv2.fillConvexPoly(layer, pts, 255, cv2.LINE_AA, shift=4)
            cover += layer
        alpha = (cover / (255.0 * options.blur_samples))[..., None]
        shade = rng.uniform(0.85, 1.0)
        col = np.array(options.dart_bgr, np.float32) * shade
        patch = img[y0:y1, x0:x1]
        img[y0:y1, x0:x1] = patch * (1 - alpha) + col * alpha
    return _mosaic(img, options, rng)


_LAYOUT = {"BGGR": ((0, 1), (1, 2)), "RGGB": ((2, 1), (1, 0)), "GBRG": ((1, 0), (2, 1)),
           "GRBG": ((1, 2), (0, 1))}


def _mosaic(img: NDArray[np.float32], options: RenderOptions, rng: np.random.Generator
            ) -> NDArray[np.uint8]:
    h, w = img.shape[:2]
    raw = np.empty((h, w), np.float32)
    lay = _LAYOUT[options.bayer_pattern]
    for r in range(2):
        for c in range(2):
            raw[r::2, c::2] = img[r::2, c::2, lay[r][c]]
    if options.noise_dn > 0:
        raw += rng.standard_normal((h, w), dtype=np.float32) * options.noise_dn
    return np.clip(raw + 0.5, 0, 255).astype(np.uint8)


@dataclass(frozen=True)
class DartTruth:
    """The exact truth of one dart."""

    throw: Throw
    t_impact: float  # when the centre of mass crosses the board plane [s]
    hit_world: NDArray[np.float64]  # (3,) where [m]
    hit_board: NDArray[np.float64]  # (2,) in board coordinates [m]
    com: NDArray[np.float64]  # (F, 3) centre of mass at the frame times (camera 0)
    tail: NDArray[np.float64]  # (F, 3) tracked tail point
    axis: NDArray[np.float64]  # (F, 3) unit axis (towards the tip)

    def to_dict(self) -> dict:
        th = self.throw
        return {"t_release": th.t0, "p0": th.p0.tolist(), "v0": th.v0.tolist(),
                "drag_per_m": th.drag_per_m, "wobble_rad": th.wobble_rad,
                "wobble_hz": th.wobble_hz, "t_impact": self.t_impact,
                "hit_world": self.hit_world.tolist(), "hit_board": self.hit_board.tolist(),
                "com": self.com.tolist(), "tail": self.tail.tolist(),
                "axis": self.axis.tolist()}


@dataclass(frozen=True)
class DartSequence:
    """Frames of every camera with timestamps, and the truth."""

    scene: Scene
    times: NDArray[np.float64]  # (F, C) capture times [s], NaN where a frame was dropped
    frames: list[list[NDArray[np.uint8] | None]]  # [F][C] raw Bayer frames or None
    darts: tuple[DartTruth, ...]
    options: RenderOptions


def frame_times(rng: np.random.Generator, n_frames: int, n_cameras: int,
                options: RenderOptions, t_start: float = 0.0) -> NDArray[np.float64]:
    """Capture times (F, C): a common trigger with jitter, per-camera offsets and drops."""
    k = np.arange(n_frames)
    trig = t_start + k / options.fps + rng.normal(0, options.jitter_s, n_frames)
    trig = np.maximum.accumulate(trig + 1e-6 * k)  # jitter never reorders the trigger
    offs = np.zeros(n_cameras)
    offs[:len(options.camera_offset_s)] = options.camera_offset_s[:n_cameras]
    times = trig[:, None] + offs[None, :]
    dropped = rng.uniform(size=times.shape) < options.drop_probability
    times[dropped] = np.nan
    return times


def _darts_truth(throws: list[Throw], board: Board, t_ref: NDArray[np.float64]
                 ) -> tuple[DartTruth, ...]:
    out = []
    for th in throws:
        ti, hit = impact_truth(th, board)
        com, _, axis = flight(th, t_ref)
        tail = com + th.geometry.tail_m * axis
        out.append(DartTruth(throw=th, t_impact=ti, hit_world=hit,
                             hit_board=board.to_board(hit)[0], com=com, tail=tail, axis=axis))
    return tuple(out)


def simulate_sequence(rng: np.random.Generator, scene: Scene, throws: list[Throw],
                      options: RenderOptions = RenderOptions(), *, render: bool = True,
                      before_s: float = 0.02, after_s: float = 0.02) -> DartSequence:
    """Render every camera from shortly before the first release to after the last impact.

    With ``render=False`` the frames are left None (timestamps and truth only, for
    :func:`analytic_observations`).
    """
    t_start = min(th.t0 for th in throws) - before_s
    t_end = max(impact_truth(th, scene.board)[0] for th in throws) + after_s
    n = int(np.ceil((t_end - t_start) * options.fps)) + 1
    C = len(scene.rig)
    times = frame_times(rng, n, C, options, t_start)
    frames: list[list[NDArray[np.uint8] | None]] = []
    for f in range(n):
        row = []
        for c in range(C):
            if render and np.isfinite(times[f, c]):
                row.append(render_frame(scene, c, float(times[f, c]), throws, rng, options))
            else:
                row.append(None)
        frames.append(row)
    seen = np.isfinite(times)
    t_ref = np.where(seen.any(axis=1),
                     np.where(seen, times, 0.0).sum(axis=1) / np.maximum(seen.sum(axis=1), 1),
                     t_start + np.arange(n) / options.fps)
    return DartSequence(scene=scene, times=times, frames=frames,
                        darts=_darts_truth(throws, scene.board, t_ref), options=options)


def analytic_observations(rng: np.random.Generator, seq: DartSequence, *,
                          pixel_sigma_px: float = 0.5, outlier_probability: float = 0.0,
                          axis_sigma_px: float = 1.0, merge_px: float = 6.0,
                          margin_px: float = 4.0, clutter: bool = True,
                          point_sigma_m: float = 0.0
                          ) -> list[list[CameraObservation | None]]:
    """Detections [F][C] a segmentation would make: projected tail points with noise.

    Each visible dart gives its tail point's projection plus Gaussian noise of
    ``pixel_sigma_px``; darts closer than ``merge_px`` in an image merge into one
    detection; with probability ``outlier_probability`` a detection is replaced by a
    uniformly random pixel; the scene's clutter (when ``clutter``) adds one detection
    each. ``point_sigma_m`` moves the tail point by a Gaussian 3D offset per camera and
    frame before projection (which body point a segmentation reports varies with the
    view; rendered frames show about 2-4 mm). The image axis is the projected dart
    direction with an angular noise of ``axis_sigma_px`` over the projected flight-to-tip
    length (NaN below 3 px).
    """
    rig = seq.scene.rig
    board = seq.scene.board
    F, C = seq.times.shape
    # per camera and dart: tail and tip pixels at every frame time
    proj = []
    for c in range(C):
        t = np.where(np.isfinite(seq.times[:, c]), seq.times[:, c], 0.0)
        per = []
        for d in seq.darts:
            th = d.throw
            com, _, axis = flight(th, t)
            tail = com + th.geometry.tail_m * axis
            tip = com + th.geometry.tip_m * axis
            seen = tail + rng.normal(0, point_sigma_m, tail.shape) if point_sigma_m else tail
            uv_tail = rig.project(c, seen)
            uv_tip = rig.project(c, tip)
            vis = (np.isfinite(seq.times[:, c]) & (t >= th.t0)
                   & (board.signed_distance(tail) > 0)
                   & np.all(np.isfinite(uv_tail), axis=1) & np.all(np.isfinite(uv_tip), axis=1))
            vis &= rig.cameras[c].in_image(np.nan_to_num(uv_tail, nan=-1e6), margin_px)
            per.append((uv_tail, uv_tip, vis))
        proj.append(per)
    out: list[list[CameraObservation | None]] = []
    for f in range(F):
        row: list[CameraObservation | None] = []
        for c, cam in enumerate(rig.cameras):
            if not np.isfinite(seq.times[f, c]):
                row.append(None)
                continue
            uvs, axs = [], []
            for uv_tail, uv_tip, vis in proj[c]:
                if not vis[f]:
                    continue
                seg = uv_tip[f] - uv_tail[f]
                length = float(np.linalg.norm(seg))
                if length >= 3.0:
                    ang = np.arctan2(seg[1], seg[0]) + rng.normal(0, axis_sigma_px / length)
                    axs.append([np.cos(ang), np.sin(ang)])
                else:
                    axs.append([np.nan, np.nan])
                uvs.append(uv_tail[f] + rng.normal(0, pixel_sigma_px, 2))
            uv_arr = np.array(uvs).reshape(-1, 2)
            ax_arr = np.array(axs).reshape(-1, 2)
            if uv_arr.shape[0] == 2 and np.linalg.norm(uv_arr[0] - uv_arr[1]) < merge_px:
                uv_arr = uv_arr.mean(axis=0, keepdims=True)
                ax_arr = np.full((1, 2), np.nan)
            if outlier_probability > 0:
                bad = rng.uniform(size=uv_arr.shape[0]) < outlier_probability
                uv_arr[bad] = rng.uniform([0, 0], cam.image_size, (int(bad.sum()), 2))
            if clutter and seq.scene.clutter_uv[c].shape[0]:
                cl = seq.scene.clutter_uv[c] + rng.normal(0, 0.3, seq.scene.clutter_uv[c].shape)
                uv_arr = np.concatenate([uv_arr, cl])
                ax_arr = np.concatenate([ax_arr, np.full(cl.shape, np.nan)])
            row.append(CameraObservation(uv=uv_arr, axis_uv=ax_arr))
        out.append(row)
    return out


def simulate_throws(rng: np.random.Generator, *, n_cameras: int = 2, n_darts: int = 1,
                    wobble: bool = False, clutter: int = 0, fps: float = 200.0,
                    render: bool = True, stagger_s: tuple[float, float] = (0.05, 0.15)
                    ) -> DartSequence:
    """One benchmark condition's sequence: a varied rig, ``n_darts`` throws (released
    ``stagger_s`` apart), wobbling or not, ``clutter`` dart-coloured objects per camera."""
    opts = RenderOptions(fps=fps, clutter=clutter)
    scene = make_scene(rng, n_cameras, opts)
    topt = ThrowOptions(wobble_rad=(0.08, 0.2) if wobble else (0.0, 0.0))
    throws = []
    t0 = 0.0
    for _ in range(n_darts):
        throws.append(sample_throw(rng, topt, scene.board, t0))
        t0 += rng.uniform(*stagger_s)
    return simulate_sequence(rng, scene, throws, opts, render=render)
