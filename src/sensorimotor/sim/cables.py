"""Simulated top-down photos of a cable on a table, with exact ground truth.

A cable is a smooth random curve (its curvature a sum of random sinusoids, optionally
with a full loop so that it crosses itself, optionally running out of the image),
drawn as a shaded tube with flat ends, with a plug (wider, another colour) at some ends,
on a textured table among distractor objects, under one of several lighting conditions
(normal, low, high, a gradient, a shadow), with sensor noise, blur and JPEG compression.

The truth is exact: the centerline the tube was drawn along (1 px arc-length steps), the
visible ends (the border crossing for a cable that leaves the image), the connectors'
centres, and (:func:`true_grasps`) the grasp point and the cable direction at any
distance behind each end, by the same definition that :mod:`sensorimotor.cable` uses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

__all__ = [
    "LIGHTING",
    "CableScene",
    "CableSceneOptions",
    "TrueGrasps",
    "render_cable",
    "simulate_cable_scene",
    "simulate_table_scene",
    "true_grasps",
    "write_cable_scenes",
]

#: Lighting conditions :func:`simulate_cable_scene` can render.
LIGHTING = ("normal", "low", "high", "gradient", "shadow")

_CABLE_COLOURS = np.array([  # BGR
    [40, 40, 200], [200, 90, 30], [30, 30, 30], [235, 235, 235], [40, 200, 230],
    [30, 140, 250], [60, 170, 60], [130, 130, 130], [180, 60, 160], [90, 200, 255],
], dtype=np.float64)
_PLUG_COLOURS = np.array([
    [25, 25, 25], [70, 70, 70], [240, 240, 240], [190, 190, 190], [170, 90, 20],
    [20, 20, 150],
], dtype=np.float64)
_TABLE_COLOURS = np.array([
    [70, 110, 150], [150, 150, 150], [90, 120, 80], [215, 215, 210], [60, 60, 60],
    [120, 150, 185], [170, 160, 140],
], dtype=np.float64)


@dataclass(frozen=True)
class CableSceneOptions:
    """What :func:`simulate_cable_scene` draws."""

    image_size: tuple[int, int] = (640, 480)  # (width, height), pixels
    lighting: str = "normal"  # one of LIGHTING, or "random"
    length_px: tuple[float, float] = (350.0, 750.0)  # cable length range, pixels
    width_px: tuple[float, float] = (5.0, 10.0)  # cable thickness range, pixels
    max_curvature: float = 1.0 / 45.0  # largest curvature of the random bends, 1/px
    p_crossing: float = 0.4  # probability of a full loop (a self-crossing)
    p_leave: float = 0.2  # probability that one end runs out of the image
    p_connector: float = 0.7  # probability of a plug at each (visible) end
    connector_length_px: tuple[float, float] = (14.0, 28.0)  # plug length range
    connector_width_factor: tuple[float, float] = (1.8, 2.6)  # plug width / cable width
    straight_end_px: float = 20.0  # the curve is straight this far behind each plug
    distractors: tuple[int, int] = (0, 0)  # range of the number of distractor objects
    noise_sigma: float = 2.0  # Gaussian sensor noise, grey levels (at normal light)
    blur_sigma: tuple[float, float] = (0.0, 1.0)  # Gaussian blur range, pixels
    jpeg_quality: tuple[int, int] | None = (70, 95)  # JPEG quality range; None: none

    def __post_init__(self) -> None:
        w, h = self.image_size
        if w < 64 or h < 64:
            raise ValueError(f"image_size: needs at least 64x64, got {self.image_size}")
        if self.lighting not in (*LIGHTING, "random"):
            raise ValueError(f"lighting: must be one of {LIGHTING} or 'random', "
                             f"got {self.lighting!r}")
        for name in ("length_px", "width_px", "connector_length_px",
                     "connector_width_factor", "blur_sigma", "distractors"):
            lo, hi = getattr(self, name)
            if not 0 <= lo <= hi:
                raise ValueError(f"{name}: need 0 <= low <= high, got {(lo, hi)}")
        if self.width_px[0] < 1.0:
            raise ValueError("width_px: the cable must be at least 1 px thick")
        for name in ("p_crossing", "p_leave", "p_connector"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name}: must lie in [0, 1]")


@dataclass(frozen=True)
class CableScene:
    """One simulated image and its truth.

    Attributes
    ----------
    image : ndarray of uint8, shape (H, W, 3)
        BGR.
    centerline : ndarray of shape (N, 2)
        The whole cable's centerline, ``uv``, 1 px apart, from end A to end B (parts
        outside the image included).
    ends_uv : ndarray of shape (2, 2)
        The visible ends: the cable's tips, or the border crossing where it leaves.
    ends_s : ndarray of shape (2,)
        Arc lengths of the visible ends along ``centerline``.
    truncated : ndarray of bool, shape (2,)
    connector_uv : ndarray of shape (2, 2)
        The plugs' centres (NaN rows where an end has none).
    connector_length_px : ndarray of shape (2,)
        The plugs' lengths (0 where none).
    width_px : float
    mask : ndarray of bool, shape (H, W)
        The cable's and plugs' pixels (more than half covered).
    lighting : str
    n_distractors : int
    """

    image: np.ndarray
    centerline: np.ndarray
    ends_uv: np.ndarray
    ends_s: np.ndarray
    truncated: np.ndarray
    connector_uv: np.ndarray
    connector_length_px: np.ndarray
    width_px: float
    mask: np.ndarray
    lighting: str
    n_distractors: int

    def __post_init__(self) -> None:
        h, w = self.image.shape[:2]
        if self.image.shape != (h, w, 3) or self.image.dtype != np.uint8:
            raise ValueError("image: must be uint8 of shape (H, W, 3)")
        if self.centerline.ndim != 2 or self.centerline.shape[1] != 2:
            raise ValueError("centerline: must have shape (N, 2)")
        for name, shape in (("ends_uv", (2, 2)), ("ends_s", (2,)), ("truncated", (2,)),
                            ("connector_uv", (2, 2)), ("connector_length_px", (2,))):
            if np.shape(getattr(self, name)) != shape:
                raise ValueError(f"{name}: must have shape {shape}")
        if self.mask.shape != (h, w):
            raise ValueError("mask: must have the image's shape")


@dataclass(frozen=True)
class TrueGrasps:
    """The true grasp points and cable directions, end A first.

    Attributes
    ----------
    grasp_uv : ndarray of shape (2, 2)
    direction : ndarray of shape (2, 2)
        Unit cable direction at each grasp point, pointing towards its end.
    angle_deg : ndarray of shape (2,)
        Undirected angle, (-90, 90] degrees, 0 along +u, positive towards +v.
    """

    grasp_uv: np.ndarray
    direction: np.ndarray
    angle_deg: np.ndarray


def _smooth_curvature(rng: np.random.Generator, n: int, kmax: float) -> np.ndarray:
    s = np.arange(n, dtype=np.float64)
    k = np.zeros(n)
    for _ in range(4):
        wavelength = rng.uniform(120.0, 600.0)
        k += rng.uniform(-1.0, 1.0) * np.sin(2 * np.pi * s / wavelength
                                             + rng.uniform(0, 2 * np.pi))
    return k * (kmax / max(4.0, np.abs(k).max()) * rng.uniform(1.0, 4.0))


def _curve(rng: np.random.Generator, opts: CableSceneOptions, length: float,
           plug_len: np.ndarray) -> np.ndarray:
    n = int(length) + 1
    kappa = _smooth_curvature(rng, n, opts.max_curvature)
    if rng.random() < opts.p_crossing:  # a loop: the curvature integrates to 2 pi
        radius = rng.uniform(30.0, 60.0)
        loop = 2.0 * np.pi * radius
        if loop < 0.6 * n:
            start = int(rng.uniform(0.2 * n, 0.8 * n - loop))
            sgn = rng.choice([-1.0, 1.0])
            ramp = np.sin(np.linspace(0, np.pi, int(loop))) ** 2
            kappa[start:start + len(ramp)] += sgn * ramp * (2 * np.pi / ramp.sum())
    s = np.arange(n, dtype=np.float64)
    # the plugs and a stretch behind them are straight
    for end, lp in ((0, plug_len[0]), (1, plug_len[1])):
        dist = s if end == 0 else s[-1] - s
        straight = lp + opts.straight_end_px if lp > 0 else 0.0
        kappa = np.where(dist < straight, 0.0, kappa)
    theta = rng.uniform(-np.pi, np.pi) + np.concatenate([[0.0], np.cumsum(kappa[:-1])])
    pts = np.stack([np.cumsum(np.cos(theta)), np.cumsum(np.sin(theta))], axis=1)
    return pts - pts[0]


def _inside(pts: np.ndarray, w: int, h: int, margin: float) -> np.ndarray:
    return ((pts[:, 0] >= margin - 0.5) & (pts[:, 0] <= w - 0.5 - margin)
            & (pts[:, 1] >= margin - 0.5) & (pts[:, 1] <= h - 0.5 - margin))


def _place(rng: np.random.Generator, pts: np.ndarray, w: int, h: int, margin: float,
           leave: bool) -> tuple[np.ndarray, int] | None:
    """Translate the curve into the image; ``leave``: end A runs out. (points, cut) or None."""
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    for _ in range(60):
        if not leave:
            if np.any(hi - lo > np.array([w, h]) - 2 * margin):
                return None
            off = rng.uniform([margin, margin], np.array([w, h]) - margin - (hi - lo)) - lo
            return pts + off, 0
        off = rng.uniform(-lo - 0.3 * (hi - lo), np.array([w, h]) - lo - 0.7 * (hi - lo))
        p = pts + off
        ins = _inside(p, w, h, 0.0)
        if ins[0] or not ins[-1]:
            continue
        cut = int(np.argmax(ins))  # the first point inside
        if not ins[cut:].all() or len(p) - cut < 200:
            continue
        if not _inside(p[cut + int(margin) + 5:], w, h, margin).all():
            continue
        return p, cut
    return None


def _exit_point(p_out: np.ndarray, p_in: np.ndarray, w: int, h: int) -> np.ndarray:
    """Where the segment from an outside point to an inside point crosses the border."""
    lo, hi = 0.0, 1.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        q = p_out + mid * (p_in - p_out)
        if _inside(q[None], w, h, 0.0)[0]:
            hi = mid
        else:
            lo = mid
    return p_out + hi * (p_in - p_out)


def _table(rng: np.random.Generator, w: int, h: int) -> tuple[np.ndarray, np.ndarray]:
    base = _TABLE_COLOURS[rng.integers(len(_TABLE_COLOURS))] + rng.uniform(-15, 15, 3)
    img = np.empty((h, w, 3), np.float64)
    img[:] = base
    low = cv2.resize(rng.normal(0, 1, (6, 8)), (w, h), interpolation=cv2.INTER_CUBIC)
    img += (rng.uniform(4, 12) * low)[:, :, None]
    if rng.random() < 0.5:  # wood-like grain
        ang = rng.uniform(0, np.pi)
        uu, vv = np.meshgrid(np.arange(w), np.arange(h))
        phase = (uu * np.cos(ang) + vv * np.sin(ang)) / rng.uniform(6, 14)
        wobble = cv2.resize(rng.normal(0, 1.5, (12, 16)), (w, h))
        img += (rng.uniform(3, 8) * np.sin(phase + wobble))[:, :, None]
    return img, base


#: How far OpenCV's anti-aliased polygon fill covers beyond the outline, pixels: the area
#: of filled rectangles exceeds the true area by 0.63 to 0.77 px per unit of perimeter
#: (0 to 90 degrees; 0.69 on average). The flat end faces are drawn this far inwards so
#: that the visible tips, like the truth, lie on the centerline's ends.
AA_GROWTH_PX = 0.7


def _draw_tube(img: np.ndarray, mask: np.ndarray, pts: np.ndarray, width: float,
               colour: np.ndarray) -> None:
    """A shaded tube with flat ends along ``pts`` (N, 2), 1 px apart."""
    layers = ((1.0, 0.7 * colour), (0.65, colour), (0.22, np.minimum(colour + 60, 255)))
    n = len(pts)
    for frac, col in layers:
        wd = max(1.0, frac * width)
        cut = math.ceil(wd / 2) + 1
        if n > 2 * cut + 2:
            inner = np.round(pts[cut:n - cut] * 16).astype(np.int32)
            cv2.polylines(img, [inner], False, col.tolist(), round(wd), cv2.LINE_AA, 4)
            if frac == 1.0:
                cv2.polylines(mask, [inner], False, 255, round(wd), cv2.LINE_8, 4)
        for k, seg in enumerate((pts[: cut + 2], pts[n - cut - 2:])):
            t = seg[-1] - seg[0]
            t = t / max(np.linalg.norm(t), 1e-9)
            nrm = np.array([-t[1], t[0]]) * wd / 2
            # the flat end face (seg[0] of the first piece, seg[-1] of the last) drawn
            # AA_GROWTH_PX inwards, so that the drawn tip lies on the true end
            a = seg[0] + (AA_GROWTH_PX * t if k == 0 else 0.0)
            b = seg[-1] - (AA_GROWTH_PX * t if k == 1 else 0.0)
            quad = np.array([a + nrm, b + nrm, b - nrm, a - nrm])
            q16 = np.round(quad * 16).astype(np.int32)
            cv2.fillConvexPoly(img, q16, col.tolist(), cv2.LINE_AA, 4)
            if frac == 1.0:
                cv2.fillConvexPoly(mask, q16, 255, cv2.LINE_8, 4)


def _plug(img: np.ndarray, mask: np.ndarray, tip: np.ndarray, inward: np.ndarray,
          length: float, width: float, colour: np.ndarray) -> np.ndarray:
    nrm = np.array([-inward[1], inward[0]]) * width / 2
    # both faces drawn AA_GROWTH_PX inside the true plug, so that the drawn plug spans it
    back = tip + inward * (length - AA_GROWTH_PX)
    face = tip + AA_GROWTH_PX * inward
    quad = np.array([face + nrm, back + nrm, back - nrm, face - nrm])
    q16 = np.round(quad * 16).astype(np.int32)
    cv2.fillConvexPoly(img, q16, colour.tolist(), cv2.LINE_AA, 4)
    cv2.fillConvexPoly(mask, q16, 255, cv2.LINE_8, 4)
    ridge = np.round(np.array([face + 0.3 * nrm, back + 0.3 * nrm, back - 0.1 * nrm,
                               face - 0.1 * nrm]) * 16).astype(np.int32)
    cv2.fillConvexPoly(img, ridge, np.minimum(colour + 35, 255).tolist(), cv2.LINE_AA, 4)
    return tip + inward * length / 2


def _distractors(rng: np.random.Generator, img: np.ndarray, count: int,
                 avoid: np.ndarray, table: np.ndarray, clearance: float) -> int:
    h, w = img.shape[:2]
    placed = 0
    for _ in range(count * 20):
        if placed >= count:
            break
        size = rng.uniform(12, 40)
        centre = rng.uniform([size, size], [w - size, h - size])
        if np.min(np.hypot(*(avoid - centre).T)) < size * 1.5 + clearance:
            continue
        colour = _contrasting(rng, _CABLE_COLOURS, table, 50)
        kind = rng.integers(3)
        c16 = np.round(centre * 16).astype(int)
        if kind == 0:
            axes = (int(size * 16), int(size * rng.uniform(0.5, 1.0) * 16))
            cv2.ellipse(img, (c16[0], c16[1]), axes, rng.uniform(0, 180), 0, 360,
                        colour.tolist(), -1, cv2.LINE_AA, 4)
        elif kind == 1:
            rect = ((float(centre[0]), float(centre[1])),
                    (size * 2, size * rng.uniform(0.6, 1.4)), rng.uniform(0, 180))
            box = np.round(cv2.boxPoints(rect) * 16).astype(np.int32)
            cv2.fillConvexPoly(img, box, colour.tolist(), cv2.LINE_AA, 4)
        else:  # a short pen
            ang = rng.uniform(0, np.pi)
            d = np.array([np.cos(ang), np.sin(ang)]) * size * 1.2
            a = np.round((centre - d) * 16).astype(int)
            b = np.round((centre + d) * 16).astype(int)
            cv2.line(img, (a[0], a[1]), (b[0], b[1]), colour.tolist(),
                     int(rng.uniform(9, 14)), cv2.LINE_AA, 4)
        placed += 1
    return placed


def _contrasting(rng: np.random.Generator, palette: np.ndarray, against: np.ndarray,
                 least: float, also: np.ndarray | None = None,
                 gain: float = 1.0) -> np.ndarray:
    """A palette colour that stays ``least`` (scaled by a dimming gain) away from
    ``against`` (and ``also``) after the light's gain and the sensor's clipping: a cable
    the camera cannot see is not a fair test."""
    def seen(c):
        return np.clip(np.asarray(c, dtype=np.float64) * gain, 0, 255)

    need = least * min(gain, 1.0)
    ok = np.max(np.abs(seen(palette) - seen(against)), axis=1) >= need
    if also is not None:
        ok &= np.max(np.abs(seen(palette) - seen(also)), axis=1) >= need
    choices = palette[ok] if ok.any() else palette
    return choices[rng.integers(len(choices))].copy()


def _light(rng: np.random.Generator, img: np.ndarray, lighting: str,
           noise: float, gain: float) -> np.ndarray:
    h, w = img.shape[:2]
    if lighting in ("low", "high"):
        img = img * gain
    elif lighting == "gradient":
        ang = rng.uniform(0, 2 * np.pi)
        uu, vv = np.meshgrid(np.linspace(-1, 1, w), np.linspace(-1, 1, h))
        ramp = (uu * np.cos(ang) + vv * np.sin(ang) + 1.4) / 2.8
        g0, g1 = rng.uniform(0.3, 0.6), rng.uniform(1.1, 1.5)
        img = img * (g0 + (g1 - g0) * ramp)[:, :, None]
    elif lighting == "shadow":
        shade = np.ones((h, w), np.float64)
        c = rng.uniform([0, 0], [w, h])
        poly = c + rng.uniform(-0.6, 0.6, (5, 2)) * np.array([w, h])
        poly = cv2.convexHull(poly.astype(np.float32)).reshape(-1, 2)
        cv2.fillPoly(shade, [np.round(poly).astype(np.int32)], rng.uniform(0.35, 0.6))
        shade = cv2.GaussianBlur(shade, (0, 0), rng.uniform(6, 20))
        img = img * shade[:, :, None]
    img = img + rng.normal(0.0, noise, img.shape)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def render_cable(centerline: np.ndarray, width_px: float,
                 image_size: tuple[int, int] = (640, 480),
                 cable_colour: tuple[float, float, float] = (40, 40, 200),
                 table_colour: tuple[float, float, float] = (150, 150, 150)
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Draw a given centerline as a shaded tube with flat ends on a plain table.

    For hand-made test images with known answers (a bar, an arc, an S, a loop).

    Parameters
    ----------
    centerline : ndarray of shape (N, 2)
        ``uv`` points; resampled to 1 px steps before drawing.
    width_px : float
    image_size : (int, int)
        ``(width, height)``.
    cable_colour, table_colour : BGR triples

    Returns
    -------
    image : ndarray of uint8, shape (H, W, 3)
    mask : ndarray of bool, shape (H, W)
    """
    pts = np.asarray(centerline, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
        raise ValueError(f"centerline: need shape (N>=2, 2), got {pts.shape}")
    if not width_px >= 1:
        raise ValueError(f"width_px: must be >= 1, got {width_px}")
    seg = np.hypot(*np.diff(pts, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.arange(0.0, cum[-1] + 1e-9, 1.0)
    dense = np.stack([np.interp(s, cum, pts[:, 0]), np.interp(s, cum, pts[:, 1])], axis=1)
    w, h = image_size
    img = np.empty((h, w, 3), np.float64)
    img[:] = table_colour
    mask = np.zeros((h, w), np.uint8)
    _draw_tube(img, mask, dense, float(width_px), np.asarray(cable_colour, dtype=np.float64))
    return np.clip(np.round(img), 0, 255).astype(np.uint8), mask > 0


def _photograph(rng: np.random.Generator, img: np.ndarray, lighting: str,
                opts: CableSceneOptions, gain: float) -> np.ndarray:
    """The scene ``img`` (float BGR) as the camera gives it: lit, noisy, blurred, and
    JPEG-compressed where ``opts`` asks for it."""
    image = _light(rng, img, lighting, opts.noise_sigma, gain)
    blur = rng.uniform(*opts.blur_sigma)
    if blur > 0.05:
        image = cv2.GaussianBlur(image, (0, 0), blur)
    if opts.jpeg_quality is not None:
        q = int(rng.integers(opts.jpeg_quality[0], opts.jpeg_quality[1] + 1))
        _ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, q])
        image = cv2.imdecode(buf, cv2.IMREAD_COLOR)
    return image


def simulate_table_scene(rng: np.random.Generator,
                         options: CableSceneOptions | None = None) -> np.ndarray:
    """A scene of :func:`simulate_cable_scene` with no cable: the textured table, its
    distractors, the light, noise, blur and JPEG compression alone (the cable's own
    options are not read). What a grasp pipeline must answer "no cable" to.

    Parameters
    ----------
    rng : numpy.random.Generator
    options : CableSceneOptions, optional

    Returns
    -------
    ndarray of uint8, shape (H, W, 3)
        BGR.
    """
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng: must be a numpy.random.Generator, got {type(rng).__name__}")
    opts = options or CableSceneOptions()
    w, h = opts.image_size
    lighting = opts.lighting if opts.lighting != "random" else str(rng.choice(LIGHTING))
    gain = {"low": rng.uniform(0.2, 0.35), "high": rng.uniform(1.5, 2.2)}.get(lighting, 1.0)
    img, table = _table(rng, w, h)
    lo, hi = opts.distractors
    count = int(rng.integers(lo, hi + 1)) if hi > 0 else 0
    if count:
        _distractors(rng, img, count, np.full((1, 2), -1e6), table, 0.0)
    return _photograph(rng, img, lighting, opts, gain)


def simulate_cable_scene(rng: np.random.Generator,
                         options: CableSceneOptions | None = None) -> CableScene:
    """Draw one cable scene with its truth.

    Parameters
    ----------
    rng : numpy.random.Generator
    options : CableSceneOptions, optional

    Returns
    -------
    CableScene
    """
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng: must be a numpy.random.Generator, got {type(rng).__name__}")
    opts = options or CableSceneOptions()
    w, h = opts.image_size
    lighting = opts.lighting if opts.lighting != "random" else str(rng.choice(LIGHTING))
    for _attempt in range(200):
        width = rng.uniform(*opts.width_px)
        length = rng.uniform(*opts.length_px)
        leave = rng.random() < opts.p_leave
        plug = np.array([rng.random() < opts.p_connector for _ in range(2)])
        if leave:
            plug[0] = False
        plug_len = np.where(plug, rng.uniform(*opts.connector_length_px, 2), 0.0)
        plug_wf = rng.uniform(*opts.connector_width_factor, 2)
        pts = _curve(rng, opts, length, plug_len)
        margin = width * max(plug_wf) + 4.0
        placed = _place(rng, pts, w, h, margin, leave)
        if placed is not None:
            pts, cut = placed
            break
    else:  # pragma: no cover - the limits above make this practically unreachable
        raise RuntimeError("could not place a cable in the image")
    gain = {"low": rng.uniform(0.2, 0.35), "high": rng.uniform(1.5, 2.2)}.get(lighting, 1.0)
    img, table = _table(rng, w, h)
    mask = np.zeros((h, w), np.uint8)
    cable_colour = _contrasting(rng, _CABLE_COLOURS, table, 70, gain=gain)
    _draw_tube(img, mask, pts, width, cable_colour)
    connector = np.full((2, 2), np.nan)
    for end in (0, 1):
        if plug[end]:
            tip = pts[0] if end == 0 else pts[-1]
            ref = pts[int(plug_len[end])] if end == 0 else pts[-1 - int(plug_len[end])]
            inward = (ref - tip) / np.linalg.norm(ref - tip)
            colour = _contrasting(rng, _PLUG_COLOURS, table, 60, cable_colour, gain=gain)
            connector[end] = _plug(img, mask, tip, inward, plug_len[end],
                                   plug_wf[end] * width, colour)
    lo, hi = opts.distractors
    count = int(rng.integers(lo, hi + 1)) if hi > 0 else 0
    n_placed = _distractors(rng, img, count, pts, table, 2 * width + 10) if count else 0
    image = _photograph(rng, img, lighting, opts, gain)
    ends = np.array([pts[0], pts[-1]], dtype=np.float64)
    ends_s = np.array([0.0, float(len(pts) - 1)])
    truncated = np.array([False, False])
    if cut > 0:
        ends[0] = _exit_point(pts[cut - 1], pts[cut], w, h)
        ends_s[0] = cut - 1 + float(np.hypot(*(ends[0] - pts[cut - 1])))
        truncated[0] = True
    return CableScene(image=image, centerline=pts, ends_uv=ends, ends_s=ends_s,
                      truncated=truncated, connector_uv=connector,
                      connector_length_px=plug_len.astype(np.float64), width_px=float(width),
                      mask=mask > 0, lighting=lighting, n_distractors=n_placed)


def true_grasps(scene: CableScene, grasp_distance_px: float) -> TrueGrasps:
    """The true grasp points and directions, ``grasp_distance_px`` behind each end.

    The distance is measured along the true centerline from the connector's centre (or
    from the visible end where there is no connector), exactly as
    :func:`sensorimotor.cable.estimate_grasps` defines its grasp points.

    Parameters
    ----------
    scene : CableScene
    grasp_distance_px : float

    Returns
    -------
    TrueGrasps
    """
    pts = scene.centerline
    n = len(pts)
    s_all = np.arange(n, dtype=np.float64)
    grasp = np.zeros((2, 2))
    direction = np.zeros((2, 2))
    angle = np.zeros(2)
    for end in (0, 1):
        ref = scene.connector_length_px[end] / 2.0
        if end == 0:
            s = scene.ends_s[0] + ref + grasp_distance_px
        else:
            s = scene.ends_s[1] - ref - grasp_distance_px
        s = float(np.clip(s, 0, n - 1))
        grasp[end] = [np.interp(s, s_all, pts[:, 0]), np.interp(s, s_all, pts[:, 1])]
        a, b = max(0.0, s - 1.0), min(n - 1.0, s + 1.0)
        t = np.array([np.interp(b, s_all, pts[:, 0]) - np.interp(a, s_all, pts[:, 0]),
                      np.interp(b, s_all, pts[:, 1]) - np.interp(a, s_all, pts[:, 1])])
        t = t / np.linalg.norm(t)
        direction[end] = -t if end == 0 else t
        deg = math.degrees(math.atan2(t[1], t[0]))
        angle[end] = (deg + 90.0) % 180.0 - 90.0 if (deg + 90.0) % 180.0 != 0 else 90.0
    return TrueGrasps(grasp_uv=grasp, direction=direction, angle_deg=angle)


def write_cable_scenes(out_dir: Path, count: int, *, seed: int = 0, lighting: str = "random",
                       distractors: int = 0, force: bool = False) -> list[Path]:
    """Write ``count`` scenes as ``cable_NNNN.png`` with ``cable_NNNN.json`` truth.

    Parameters
    ----------
    out_dir : Path
    count : int
    seed : int
    lighting : str
        One of :data:`LIGHTING` or ``"random"``.
    distractors : int
        Most distractor objects per scene.
    force : bool
        Overwrite existing files (otherwise an existing file is an error).

    Returns
    -------
    list of Path
        The images written.
    """
    import json

    from sensorimotor.errors import InputError

    out_dir = Path(out_dir)
    names = [out_dir / f"cable_{i:04d}" for i in range(count)]
    if not force:
        for n in names:
            for ext in (".png", ".json"):
                if n.with_suffix(ext).exists():
                    raise InputError(f"{n.with_suffix(ext)}: exists (use --force)")
    opts = CableSceneOptions(lighting=lighting, distractors=(0, distractors))
    out_dir.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    written = []
    for n in names:
        scene = simulate_cable_scene(rng, opts)
        if not cv2.imwrite(str(n.with_suffix(".png")), scene.image):
            raise OSError(f"could not write {n.with_suffix('.png')}")
        truth = {
            "centerline_uv": np.round(scene.centerline, 3).tolist(),
            "ends_uv": scene.ends_uv.tolist(), "ends_s": scene.ends_s.tolist(),
            "truncated": scene.truncated.tolist(),
            "connector_uv": [None if np.isnan(c[0]) else c.tolist()
                             for c in scene.connector_uv],
            "connector_length_px": scene.connector_length_px.tolist(),
            "width_px": scene.width_px, "lighting": scene.lighting,
            "n_distractors": scene.n_distractors,
        }
        n.with_suffix(".json").write_text(json.dumps(truth) + "\n")
        written.append(n.with_suffix(".png"))
    return written
