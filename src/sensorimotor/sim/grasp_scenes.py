"""Top-down RGB-D table scenes with grasp rectangles computed from the objects' geometry.

A camera looks down at a (slightly tilted) table holding a few objects: boxes, lying
cylinders, domes and ellipses, L- and T-shaped parts. The renderer gives what an RGB-D
sensor gives: a shaded colour image and a depth image in metres with sensor noise, edge
blur and quantization. The ground truth is the object mask (ids) and parallel-jaw grasp
rectangles found from the geometry: for candidate centres and directions on each object,
the chord through the object is traced to its two contacts; a grasp is kept when both
contact normals lie within the friction cone of the closing direction (antipodal,
Nguyen 1988), the chord fits the gripper, and the fingers land on free table. The
opening is the local chord plus a clearance, as in the Cornell labels (Jiang et al. 2011).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

from sensorimotor.graspnet.rectangles import GraspRectangle, angle_difference, wrap_angle

__all__ = ["GraspScene", "GraspSceneOptions", "render_grasp_scene", "scene_grasps"]

_SHAPES = ("box", "ellipse", "dome", "cylinder", "ell", "tee")


@dataclass(frozen=True)
class GraspSceneOptions:
    """Scene generator settings."""

    size_px: tuple[int, int] = (320, 320)  # image (width, height), pixels
    n_objects: tuple[int, int] = (1, 3)  # inclusive range of the number of objects
    table_depth_m: tuple[float, float] = (0.9, 1.2)  # camera-to-table depth at the centre, m
    table_slope_m_per_px: float = 0.002  # largest table depth gradient (tilt), m per pixel
    object_length_px: tuple[float, float] = (30.0, 150.0)  # long side of an object, pixels
    object_aspect: tuple[float, float] = (0.2, 1.0)  # short side / long side
    object_height_m: tuple[float, float] = (0.01, 0.08)  # object height above the table, m
    depth_noise_m: float = 0.002  # standard deviation of the depth noise, m
    depth_step_m: float = 0.001  # depth quantization step, m
    max_opening_px: float = 110.0  # widest gripper opening, pixels
    friction_deg: float = 15.0  # half angle of the friction cone at each contact, degrees
    grasps_per_object: int = 12  # most grasp rectangles kept per object
    center_margin_px: float = 40.0  # objects' centres stay this far from the image border

    def __post_init__(self) -> None:
        w, h = self.size_px
        if w < 32 or h < 32:
            raise ValueError(f"size_px must be at least 32x32, got {self.size_px}")
        lo, hi = self.n_objects
        if lo < 1 or hi < lo:
            raise ValueError(f"n_objects must be a range (lo >= 1, hi >= lo), "
                             f"got {self.n_objects}")
        if not 0 < self.friction_deg < 90:
            raise ValueError(f"friction_deg must be in (0, 90), got {self.friction_deg}")
        if self.max_opening_px <= 0 or self.grasps_per_object < 1:
            raise ValueError("max_opening_px and grasps_per_object must be positive")


@dataclass(frozen=True)
class GraspScene:
    """One rendered scene and its ground truth.

    Attributes
    ----------
    rgb : ndarray of shape (H, W, 3), uint8
        Colour image (RGB order).
    depth : ndarray of shape (H, W), float32
        Depth along the optical axis, metres, with sensor noise.
    labels : ndarray of shape (H, W), int32
        Object id per pixel (0 = table, 1..n = objects).
    rects : tuple of GraspRectangle
        Antipodal grasp rectangles of all objects.
    name : str
        Identifier of the scene.
    """

    rgb: np.ndarray
    depth: np.ndarray
    labels: np.ndarray
    rects: tuple[GraspRectangle, ...]
    name: str = "scene"

    def __post_init__(self) -> None:
        if self.rgb.ndim != 3 or self.rgb.shape[2] != 3:
            raise ValueError(f"rgb must have shape (H, W, 3), got {self.rgb.shape}")
        if self.depth.shape != self.rgb.shape[:2] or self.labels.shape != self.rgb.shape[:2]:
            raise ValueError("depth and labels must have the rgb image's (H, W)")


def _local(u: np.ndarray, v: np.ndarray, center: np.ndarray, phi: float):
    du, dv = u - center[0], v - center[1]
    c, s = np.cos(phi), np.sin(phi)
    return du * c + dv * s, -du * s + dv * c


def _shape_height(kind: str, x: np.ndarray, y: np.ndarray, length: float, width: float,
                  height: float) -> np.ndarray:
    """Height (m) of an object over its local (x along length, y across) pixel grid."""
    a, b = length / 2, width / 2
    if kind == "box":
        inside = (np.abs(x) <= a) & (np.abs(y) <= b)
        return np.where(inside, height, 0.0)
    if kind in ("ellipse", "dome"):
        r2 = (x / a) ** 2 + (y / b) ** 2
        if kind == "ellipse":
            return np.where(r2 <= 1, height, 0.0)
        return np.where(r2 <= 1, height * np.sqrt(np.clip(1 - r2, 0, 1)), 0.0)
    if kind == "cylinder":  # lying cylinder with rounded ends (capsule)
        half = max(a - b, 0.0)
        d = np.hypot(np.clip(np.abs(x) - half, 0, None), y)
        return np.where(d <= b, height * np.sqrt(np.clip(1 - (d / b) ** 2, 0, 1)), 0.0)
    arm = max(width * 0.45, 6.0)
    if kind == "ell":
        bar1 = (np.abs(x) <= a) & (np.abs(y - (b - arm / 2)) <= arm / 2)
        bar2 = (np.abs(x - (a - arm / 2)) <= arm / 2) & (np.abs(y) <= b)
    else:  # tee
        bar1 = (np.abs(x) <= a) & (np.abs(y - (b - arm / 2)) <= arm / 2)
        bar2 = (np.abs(x) <= arm / 2) & (np.abs(y) <= b)
    return np.where(bar1 | bar2, height, 0.0)


def scene_grasps(labels: np.ndarray, object_id: int, rng: np.random.Generator,
                 options: GraspSceneOptions = GraspSceneOptions()) -> list[GraspRectangle]:
    """Antipodal grasp rectangles of one object from the label image.

    Parameters
    ----------
    labels : ndarray of shape (H, W), int
        Object ids (0 = table).
    object_id : int
        The object to grasp.
    rng : numpy.random.Generator
        Chooses the candidate centres.
    options : GraspSceneOptions
        Gripper and friction settings.

    Returns
    -------
    list of GraspRectangle
        Up to ``options.grasps_per_object`` rectangles, diverse in centre and angle.
    """
    mask = labels == object_id
    if not mask.any():
        return []
    h, w = mask.shape
    smooth = ndimage.gaussian_filter(mask.astype(np.float32), 1.5)
    gv, gu = np.gradient(smooth)  # d/drow, d/dcol
    eroded = ndimage.binary_erosion(mask, iterations=2)
    if not eroded.any():
        eroded = mask
    rows, cols = np.nonzero(eroded)
    pick = rng.choice(rows.size, size=min(rows.size, 80), replace=False)
    centers = np.stack([cols[pick], rows[pick]], axis=1).astype(float)  # (N, 2) uv
    angles = np.arange(12) * np.pi / 12
    cu = np.repeat(centers[:, 0], angles.size)
    cv = np.repeat(centers[:, 1], angles.size)
    th = np.tile(angles, centers.shape[0])
    d = np.stack([np.cos(th), np.sin(th)], axis=1)  # (K, 2)
    t_max = options.max_opening_px / 2 + 2
    ts = np.arange(0.5, t_max, 0.5)

    def exit_distance(sign: float) -> np.ndarray:
        pu = cu[:, None] + sign * ts[None, :] * d[:, 0:1]
        pv = cv[:, None] + sign * ts[None, :] * d[:, 1:2]
        iu, iv = np.round(pu).astype(int), np.round(pv).astype(int)
        ok = (iu >= 0) & (iu < w) & (iv >= 0) & (iv < h)
        inside = np.zeros(pu.shape, bool)
        inside[ok] = mask[iv[ok], iu[ok]]
        outside = ~inside
        first = np.argmax(outside, axis=1)
        found = outside[np.arange(len(first)), first]
        return np.where(found, ts[first], np.nan)

    t_plus, t_minus = exit_distance(1.0), exit_distance(-1.0)
    valid = np.isfinite(t_plus) & np.isfinite(t_minus)
    cos_cone = np.cos(np.radians(options.friction_deg))
    rects: list[tuple[float, GraspRectangle]] = []
    for k in np.nonzero(valid)[0]:
        c = np.array([cu[k], cv[k]])
        e_plus = c + (t_plus[k] - 0.5) * d[k]
        e_minus = c - (t_minus[k] - 0.5) * d[k]
        scores = []
        for e, direction in ((e_plus, d[k]), (e_minus, -d[k])):
            iu = int(np.clip(round(e[0]), 0, w - 1))
            iv = int(np.clip(round(e[1]), 0, h - 1))
            normal = -np.array([gu[iv, iu], gv[iv, iu]])
            norm = np.hypot(*normal)
            scores.append(normal @ direction / norm if norm > 1e-6 else -1.0)
        if min(scores) < cos_cone:
            continue
        chord = float(np.hypot(*(e_plus - e_minus)))
        opening = chord + 2 * max(3.0, 0.15 * chord)
        if opening > options.max_opening_px:
            continue
        center = 0.5 * (e_plus + e_minus)
        jaw = float(np.clip(0.5 * opening, 10.0, 30.0))
        # both fingers must land on free table, the jaw's whole length
        n = np.array([-d[k][1], d[k][0]])
        offsets = np.linspace(-jaw / 2, jaw / 2, 5)
        free = True
        for side in (-1.0, 1.0):
            finger = center + side * (opening / 2) * d[k] + offsets[:, None] * n
            iu = np.round(finger[:, 0]).astype(int)
            iv = np.round(finger[:, 1]).astype(int)
            if np.any((iu < 0) | (iu >= w) | (iv < 0) | (iv >= h)) or \
                    np.any(labels[iv, iu] != 0):
                free = False
                break
        if not free:
            continue
        rects.append((min(scores), GraspRectangle(center, float(wrap_angle(th[k])),
                                                  opening, jaw)))
    rects.sort(key=lambda item: -item[0])
    chosen: list[GraspRectangle] = []
    for _, rect in rects:
        if all(np.hypot(*(rect.center_uv - r.center_uv)) > 8.0 or
               angle_difference(rect.angle, r.angle) > np.radians(20) for r in chosen):
            chosen.append(rect)
        if len(chosen) == options.grasps_per_object:
            break
    return chosen


def render_grasp_scene(rng: np.random.Generator,
                       options: GraspSceneOptions = GraspSceneOptions(),
                       name: str = "scene") -> GraspScene:
    """Render one random table scene with its antipodal grasp rectangles.

    Parameters
    ----------
    rng : numpy.random.Generator
        All randomness comes from here.
    options : GraspSceneOptions
        Scene settings.
    name : str
        Identifier stored in the scene.

    Returns
    -------
    GraspScene
        Images, object ids and grasps; at least one object has a grasp unless the
        random objects are all ungraspable (rare; the scene then has no rectangles).
    """
    w, h = options.size_px
    v, u = np.mgrid[0:h, 0:w].astype(np.float32)
    heights = np.zeros((h, w), np.float32)
    labels = np.zeros((h, w), np.int32)
    colors = []
    n_objects = int(rng.integers(options.n_objects[0], options.n_objects[1] + 1))
    m = options.center_margin_px
    for _ in range(n_objects):
        for _attempt in range(20):
            kind = _SHAPES[int(rng.integers(len(_SHAPES)))]
            length = float(rng.uniform(*options.object_length_px))
            width = length * float(rng.uniform(*options.object_aspect))
            width = max(width, 12.0)
            height = float(rng.uniform(*options.object_height_m))
            center = np.array([rng.uniform(m, w - m), rng.uniform(m, h - m)])
            phi = float(rng.uniform(-np.pi, np.pi))
            x, y = _local(u, v, center, phi)
            hmap = _shape_height(kind, x, y, length, width, height).astype(np.float32)
            obj = hmap > 0
            if obj.sum() < 50:
                continue
            grown = ndimage.binary_dilation(obj, iterations=12)
            if np.any(labels[grown] != 0):
                continue
            heights = np.where(obj, np.maximum(hmap, 1e-3), heights)
            labels[obj] = len(colors) + 1
            hsv = np.array([[[rng.uniform(0, 180), rng.uniform(40, 255),
                              rng.uniform(60, 255)]]], np.float32)
            colors.append(cv2.cvtColor(hsv.astype(np.uint8), cv2.COLOR_HSV2RGB)[0, 0] / 255.0)
            break
    rects: list[GraspRectangle] = []
    for i in range(1, len(colors) + 1):
        rects.extend(scene_grasps(labels, i, rng, options))

    # depth: a tilted table plane minus the object heights, with sensor effects
    d0 = rng.uniform(*options.table_depth_m)
    slope = rng.uniform(-1, 1, 2) * options.table_slope_m_per_px
    table = d0 + slope[0] * (u - w / 2) + slope[1] * (v - h / 2)
    depth = table - ndimage.gaussian_filter(heights, 0.8)
    depth = depth + rng.normal(0, options.depth_noise_m, depth.shape)
    if options.depth_step_m > 0:
        depth = np.round(depth / options.depth_step_m) * options.depth_step_m

    # colour: bright table with slow shading; Lambertian objects with texture
    base = rng.uniform(0.65, 0.95) * np.ones(3) + rng.uniform(-0.05, 0.05, 3)
    shade = 1 + 0.08 * ndimage.gaussian_filter(rng.normal(0, 1, (h // 8 + 1, w // 8 + 1)), 2)
    shade = cv2.resize(shade.astype(np.float32), (w, h))
    rgb = base[None, None, :] * shade[..., None]
    hv, hu = np.gradient(ndimage.gaussian_filter(heights, 1.0) * 1000.0)  # mm per px
    normal = np.stack([-hu, -hv, np.full_like(hu, 1.0)], axis=-1)
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    light = np.array([rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4), 1.0])
    light /= np.linalg.norm(light)
    lambert = np.clip(normal @ light, 0, 1)
    # soft shadow of the objects on the table
    shadow_shift = (round(-light[0] * 8), round(-light[1] * 8))
    occluder = np.roll(labels > 0, shadow_shift, axis=(1, 0)).astype(np.float32)
    rgb *= (1 - 0.25 * ndimage.gaussian_filter(occluder, 3))[..., None]
    for i, color in enumerate(colors, start=1):
        obj = labels == i
        tex = 1 + 0.1 * rng.normal(0, 1, obj.sum())[:, None]
        if rng.uniform() < 0.3:  # stripes
            period = rng.uniform(4, 15)
            stripes = 0.75 + 0.25 * np.sign(np.sin((u[obj] + v[obj]) / period))
            tex = tex * stripes[:, None]
        rgb[obj] = color[None, :] * (0.55 + 0.45 * lambert[obj])[:, None] * tex
    rgb = cv2.GaussianBlur(rgb.astype(np.float32), (0, 0), 0.7)
    rgb = rgb + rng.normal(0, 0.015, rgb.shape)
    rgb8 = np.clip(rgb * 255, 0, 255).astype(np.uint8)
    return GraspScene(rgb8, depth.astype(np.float32), labels, tuple(rects), name)
