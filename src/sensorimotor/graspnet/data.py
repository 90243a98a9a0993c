"""Grasp data: Cornell and Jacquard loaders, the network input, augmentation.

Cornell (Jiang, Moseson and Saxena, ICRA 2011): per sample ``pcdNNNNr.png`` (RGB),
``pcdNNNNd.tiff`` (float depth) and ``pcdNNNNcpos.txt`` (positive rectangles, 4 lines of
``x y`` per rectangle, x = column). Jacquard (Depierre, Dellandréa and Chen, IROS 2018):
``*_RGB.png``, ``*_perfect_depth.tiff`` and ``*_grasps.txt`` with ``x;y;θ;w;h`` lines
(θ in degrees, image angle from +u towards +v as in GR-ConvNet's loader; w = opening,
h = jaw size, pixels).

**Crop.** The network sees a square of ``crop_px`` source pixels, centred on the image
centre (never on the labels: the public GR-ConvNet and GG-CNN loaders centre the test
crop on the ground-truth grasps, which tells the network where the object is), resized
to ``size_px`` (224). Images of any size are handled this way; a crop reaching past the
border is padded by edge replication. Training adds a random rotation (any angle),
zoom and translation to this crop, and photometric changes, applied to images and
labels together.

**Depth.** Missing depth (NaN, inf, <= 0) is filled from the nearest valid pixel; an
image with more than half missing is refused. The depth channel is the height above the
table plane (a robust least-squares plane fit of the crop) divided by
:data:`HEIGHT_SCALE_M` and clipped to [-1, 1], so a tilted camera does not matter.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from scipy import ndimage

from sensorimotor.errors import InputError
from sensorimotor.graspnet.config import INPUT_CHANNELS
from sensorimotor.graspnet.rectangles import GraspRectangle, corners_to_rectangle

__all__ = [
    "HEIGHT_SCALE_M",
    "AugmentOptions",
    "CropOptions",
    "GraspSample",
    "clean_depth",
    "crop_transform",
    "find_cornell",
    "find_jacquard",
    "height_above_table",
    "load_cornell",
    "load_jacquard",
    "network_input",
    "prepare_sample",
    "random_transform",
    "read_cornell_rectangles",
    "read_depth",
    "read_jacquard_rectangles",
    "read_rgb",
    "transform_rectangles",
    "warp_sample",
]

HEIGHT_SCALE_M = 0.1  # height above the table (m) that the depth channel shows as 1.0
_PLANE_TOLERANCE_M = 0.005  # smallest inlier band of the table-plane fit, m


@dataclass(frozen=True)
class GraspSample:
    """An RGB-D image with its grasp rectangles.

    Attributes
    ----------
    rgb : ndarray of shape (H, W, 3), uint8, RGB order
    depth : ndarray of shape (H, W), float32, metres along the optical axis (finite)
    rects : tuple of GraspRectangle, in the image's pixels
    name : str, identifier (file stem)
    """

    rgb: np.ndarray
    depth: np.ndarray
    rects: tuple[GraspRectangle, ...] = field(default_factory=tuple)
    name: str = ""

    def __post_init__(self) -> None:
        if self.rgb.ndim != 3 or self.rgb.shape[2] != 3 or self.rgb.dtype != np.uint8:
            raise ValueError(f"rgb must be uint8 of shape (H, W, 3), got {self.rgb.dtype} "
                             f"{self.rgb.shape}")
        if self.depth.shape != self.rgb.shape[:2]:
            raise ValueError(f"depth must have shape {self.rgb.shape[:2]}, "
                             f"got {self.depth.shape}")
        object.__setattr__(self, "rects", tuple(self.rects))


# ----------------------------------------------------------------------------- files

def read_rgb(path: Path) -> np.ndarray:
    """An RGB image (H, W, 3) uint8; InputError naming the file if unreadable."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: image file not found")
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise InputError(f"{path}: not a readable image")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def read_depth(path: Path) -> np.ndarray:
    """A depth image (H, W) float32 in metres from a TIFF/PNG/NPY file.

    16-bit integer images are taken as millimetres. Missing pixels are filled (see
    :func:`clean_depth`); InputError names the file when it is absent, unreadable or
    mostly missing.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: depth file not found")
    if path.suffix.lower() == ".npy":
        try:
            depth = np.load(path, allow_pickle=False)
        except ValueError as exc:
            raise InputError(f"{path}: not a numeric .npy array ({exc})") from None
    else:
        depth = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if depth is None:
            raise InputError(f"{path}: not a readable depth image")
    if depth.ndim == 3:
        depth = depth[..., 0]
    if depth.ndim != 2:
        raise InputError(f"{path}: depth must be a single-channel image, got {depth.shape}")
    if depth.dtype == np.uint16:
        depth = depth.astype(np.float32) / 1000.0
    return clean_depth(depth.astype(np.float32), name=str(path))


def clean_depth(depth: np.ndarray, *, name: str = "depth",
                max_missing: float = 0.5) -> np.ndarray:
    """Fill missing depth (NaN, inf, <= 0) from the nearest valid pixel.

    Raises InputError naming ``name`` when more than ``max_missing`` of it is missing.
    """
    depth = np.asarray(depth, dtype=np.float32)
    if depth.ndim != 2:
        raise ValueError(f"{name}: depth must have shape (H, W), got {depth.shape}")
    bad = ~np.isfinite(depth) | (depth <= 0)
    if bad.mean() > max_missing:
        raise InputError(f"{name}: {100 * bad.mean():.0f}% of the depth image is missing "
                         f"(NaN, inf or <= 0); at most {100 * max_missing:.0f}% is filled in")
    if bad.any():
        idx = ndimage.distance_transform_edt(bad, return_distances=False, return_indices=True)
        depth = depth[tuple(idx)]
    return depth


_NUMBER = r"[-+]?(?:\d+\.?\d*(?:[eE][-+]?\d+)?|\.\d+(?:[eE][-+]?\d+)?|nan|NaN|inf)"


def read_cornell_rectangles(path: Path) -> list[GraspRectangle]:
    """Grasp rectangles of a Cornell ``cpos.txt`` file.

    Each rectangle is 4 lines ``x y`` (x = column); p0-p1 is the opening. Rectangles with
    NaN coordinates are skipped with a warning; a malformed line or a count of lines not
    divisible by 4 raises InputError naming ``file:line``.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: label file not found")
    try:
        text = path.read_text()
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text file") from None
    points, lines = [], []
    pattern = re.compile(rf"^\s*({_NUMBER})\s+({_NUMBER})\s*$")
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        match = pattern.match(line)
        if match is None:
            raise InputError(f"{path}:{number}: expected two numbers 'x y', got {line!r}")
        points.append((float(match.group(1)), float(match.group(2))))
        lines.append(number)
    if len(points) % 4:
        raise InputError(f"{path}:{lines[-1] if lines else 0}: {len(points)} corner lines, "
                         "not a multiple of 4 (4 lines per rectangle)")
    rects, skipped = [], []
    for i in range(0, len(points), 4):
        corners = np.array(points[i:i + 4])
        if not np.all(np.isfinite(corners)):
            skipped.append(lines[i])
            continue
        try:
            rects.append(corners_to_rectangle(corners))
        except ValueError as exc:
            raise InputError(f"{path}:{lines[i]}: {exc}") from None
    if skipped:
        warnings.warn(f"{path}: skipped {len(skipped)} rectangle(s) with NaN coordinates "
                      f"(starting at line(s) {', '.join(map(str, skipped))})", stacklevel=2)
    return rects


def read_jacquard_rectangles(path: Path) -> list[GraspRectangle]:
    """Grasp rectangles of a Jacquard ``_grasps.txt`` file (``x;y;θ;w;h`` per line)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: label file not found")
    rects = []
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        parts = line.split(";")
        try:
            x, y, theta, w, h = (float(p) for p in parts)
        except ValueError:
            raise InputError(f"{path}:{number}: expected 'x;y;theta;w;h', got {line!r}") \
                from None
        if not all(np.isfinite([x, y, theta, w, h])) or w <= 0 or h <= 0:
            raise InputError(f"{path}:{number}: values must be finite with w, h > 0, "
                             f"got {line!r}")
        rects.append(GraspRectangle([x, y], np.radians(theta), w, h))
    return rects


def find_cornell(root: Path) -> list[Path]:
    """The ``pcdNNNNcpos.txt`` label files under ``root`` (any depth), sorted."""
    root = Path(root)
    if not root.is_dir():
        raise InputError(f"{root}: Cornell folder not found")
    files = sorted(root.rglob("pcd*cpos.txt"))
    if not files:
        raise InputError(f"{root}: no pcd*cpos.txt label files found")
    return files


def load_cornell(label_path: Path) -> GraspSample:
    """One Cornell sample from its ``cpos.txt`` path (RGB and depth beside it)."""
    label_path = Path(label_path)
    stem = label_path.name[: -len("cpos.txt")]
    rgb = read_rgb(label_path.with_name(f"{stem}r.png"))
    depth = read_depth(label_path.with_name(f"{stem}d.tiff"))
    if depth.shape != rgb.shape[:2]:
        raise InputError(f"{label_path.with_name(stem + 'd.tiff')}: depth size "
                         f"{depth.shape} differs from the RGB image's {rgb.shape[:2]}")
    return GraspSample(rgb, depth, tuple(read_cornell_rectangles(label_path)), stem)


def find_jacquard(root: Path) -> list[Path]:
    """The ``*_grasps.txt`` label files under ``root`` (any depth), sorted."""
    root = Path(root)
    if not root.is_dir():
        raise InputError(f"{root}: Jacquard folder not found")
    files = sorted(root.rglob("*_grasps.txt"))
    if not files:
        raise InputError(f"{root}: no *_grasps.txt label files found")
    return files


def load_jacquard(label_path: Path) -> GraspSample:
    """One Jacquard sample from its ``_grasps.txt`` path."""
    label_path = Path(label_path)
    stem = label_path.name[: -len("_grasps.txt")]
    rgb = read_rgb(label_path.with_name(f"{stem}_RGB.png"))
    depth_path = label_path.with_name(f"{stem}_perfect_depth.tiff")
    if not depth_path.is_file():
        depth_path = label_path.with_name(f"{stem}_stereo_depth.tiff")
    depth = read_depth(depth_path)
    return GraspSample(rgb, depth, tuple(read_jacquard_rectangles(label_path)), stem)


# ------------------------------------------------------------------ crop and augment

@dataclass(frozen=True)
class CropOptions:
    """Which part of an image the network sees."""

    crop_px: float = 320.0  # side of the square taken from the source image, source px
    size_px: int = 224  # side of the network input, px
    center_uv: tuple[float, float] | None = None  # crop centre (u, v); None = image centre

    def __post_init__(self) -> None:
        if self.crop_px <= 0 or self.size_px < 4:
            raise ValueError(f"crop_px must be > 0 and size_px >= 4, got {self.crop_px}, "
                             f"{self.size_px}")


@dataclass(frozen=True)
class AugmentOptions:
    """Random changes applied consistently to images and labels during training."""

    max_rotation: float = np.pi  # largest rotation either way, radians (π = any angle)
    zoom: tuple[float, float] = (0.8, 1.25)  # range of the zoom factor
    max_shift_px: float = 40.0  # largest translation of the crop centre, source px
    brightness: float = 0.15  # largest additive brightness change (fraction of 255)
    contrast: tuple[float, float] = (0.75, 1.25)  # range of the contrast factor
    color: float = 0.08  # largest per-channel gain change (fraction)
    depth_noise_m: float = 0.002  # standard deviation of added depth noise, m
    flip: bool = True  # random mirror image


def crop_transform(image_size: tuple[int, int], crop: CropOptions = CropOptions(), *,
                   rotation: float = 0.0, zoom: float = 1.0,
                   shift_px: tuple[float, float] = (0.0, 0.0),
                   flip: bool = False) -> np.ndarray:
    """The 2x3 affine map from source pixels (u, v) to network-input pixels.

    ``image_size`` is (width, height). The crop centre (image centre unless
    ``crop.center_uv``) plus ``shift_px`` maps to the input centre, rotated by
    ``rotation`` (radians), scaled by ``zoom * size_px / crop_px``, optionally mirrored.
    """
    w, h = image_size
    center = np.array(crop.center_uv if crop.center_uv is not None
                      else ((w - 1) / 2, (h - 1) / 2), float) + np.asarray(shift_px, float)
    s = zoom * crop.size_px / crop.crop_px
    c, sn = np.cos(rotation) * s, np.sin(rotation) * s
    a = np.array([[c, -sn], [sn, c]])
    if flip:
        a = np.diag([-1.0, 1.0]) @ a
    out_center = np.array([(crop.size_px - 1) / 2, (crop.size_px - 1) / 2])
    return np.hstack([a, (out_center - a @ center)[:, None]])


def random_transform(image_size: tuple[int, int], rng: np.random.Generator,
                     crop: CropOptions = CropOptions(),
                     options: AugmentOptions = AugmentOptions()) -> np.ndarray:
    """A random :func:`crop_transform` drawn from ``options``."""
    return crop_transform(
        image_size, crop,
        rotation=float(rng.uniform(-options.max_rotation, options.max_rotation)),
        zoom=float(np.exp(rng.uniform(*np.log(options.zoom)))),
        shift_px=tuple(rng.uniform(-options.max_shift_px, options.max_shift_px, 2)),
        flip=bool(options.flip and rng.uniform() < 0.5))


def transform_rectangles(rects: Sequence[GraspRectangle], affine: np.ndarray,
                         size_px: int | None = None) -> list[GraspRectangle]:
    """Rectangles mapped by a similarity ``affine`` (2x3); with ``size_px``, only those
    whose centre lands inside the ``size_px`` square are kept."""
    out = []
    for rect in rects:
        corners = rect.corners() @ affine[:, :2].T + affine[:, 2]
        new = corners_to_rectangle(corners)
        if size_px is not None:
            u, v = new.center_uv
            if not (0 <= u <= size_px - 1 and 0 <= v <= size_px - 1):
                continue
        out.append(new)
    return out


def warp_sample(sample: GraspSample, affine: np.ndarray, size_px: int) -> GraspSample:
    """The sample resampled by ``affine`` into a ``size_px`` square (labels follow)."""
    dsize = (size_px, size_px)
    rgb = cv2.warpAffine(sample.rgb, affine, dsize, flags=cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REFLECT_101)
    depth = cv2.warpAffine(sample.depth, affine, dsize, flags=cv2.INTER_LINEAR,
                           borderMode=cv2.BORDER_REFLECT_101)
    rects = transform_rectangles(sample.rects, affine, size_px)
    return GraspSample(rgb, depth, tuple(rects), sample.name)


def photometric(rgb: np.ndarray, depth: np.ndarray, rng: np.random.Generator,
                options: AugmentOptions = AugmentOptions()) -> tuple[np.ndarray, np.ndarray]:
    """Random brightness, contrast, colour gain and depth noise."""
    x = rgb.astype(np.float32)
    mean = x.mean()
    gain = 1 + rng.uniform(-options.color, options.color, 3)
    x = (x - mean) * rng.uniform(*options.contrast) + mean
    x = x * gain + rng.uniform(-options.brightness, options.brightness) * 255
    d = depth + rng.normal(0, options.depth_noise_m, depth.shape).astype(np.float32)
    return np.clip(x, 0, 255).astype(np.uint8), d.astype(np.float32)


# ---------------------------------------------------------------------- network input

def height_above_table(depth: np.ndarray, *, iterations: int = 5) -> np.ndarray:
    """Height (m) of every pixel above the table: a plane fitted robustly to the depth.

    Least squares on a pixel grid, refitted on the points within 2.5 robust standard
    deviations (objects are a minority of the crop). Positive = closer than the table.
    """
    depth = np.asarray(depth, dtype=np.float64)
    h, w = depth.shape
    step = max(1, min(h, w) // 48)
    v, u = np.mgrid[0:h:step, 0:w:step]
    z = depth[::step, ::step].ravel()
    a = np.stack([u.ravel(), v.ravel(), np.ones(u.size)], axis=1)
    keep = np.isfinite(z)
    coef = np.zeros(3)
    for _ in range(iterations + 1):
        coef, *_ = np.linalg.lstsq(a[keep], z[keep], rcond=None)
        r = z - a @ coef
        mad = np.median(np.abs(r[keep] - np.median(r[keep]))) * 1.4826
        keep = np.abs(r - np.median(r)) < max(2.5 * mad, _PLANE_TOLERANCE_M)
        if keep.sum() < 3:
            break
    vv, uu = np.mgrid[0:h, 0:w]
    plane = coef[0] * uu + coef[1] * vv + coef[2]
    return (plane - depth).astype(np.float32)


def network_input(rgb: np.ndarray, depth: np.ndarray, inputs: str = "rgbd") -> np.ndarray:
    """The network's input (C, H, W) float32 from a cropped RGB (H, W, 3) and depth (H, W).

    RGB: values / 255 minus the image mean; depth: :func:`height_above_table` /
    :data:`HEIGHT_SCALE_M` clipped to [-1, 1]. ``inputs`` is "rgbd", "rgb" or "depth".
    """
    if inputs not in INPUT_CHANNELS:
        raise ValueError(f"inputs must be one of {sorted(INPUT_CHANNELS)}, got {inputs!r}")
    channels = []
    if inputs in ("rgbd", "depth"):
        if depth is None:
            raise ValueError("depth is required for inputs='rgbd' or 'depth'")
        height = height_above_table(clean_depth(depth))
        channels.append(np.clip(height / HEIGHT_SCALE_M, -1, 1)[None])
    if inputs in ("rgbd", "rgb"):
        x = rgb.astype(np.float32) / 255.0
        channels.insert(0, (x - x.mean()).transpose(2, 0, 1))
    return np.concatenate(channels, axis=0).astype(np.float32)


def prepare_sample(sample: GraspSample, crop: CropOptions = CropOptions(), *,
                   rng: np.random.Generator | None = None,
                   augment: AugmentOptions | None = None,
                   inputs: str = "rgbd") -> tuple[np.ndarray, GraspSample]:
    """Crop (and, with ``rng`` and ``augment``, randomly augment) a sample.

    Returns the network input (C, S, S) and the cropped sample (labels in input pixels).
    """
    size = (sample.rgb.shape[1], sample.rgb.shape[0])
    if augment is not None and rng is not None:
        affine = random_transform(size, rng, crop, augment)
    else:
        affine = crop_transform(size, crop)
    warped = warp_sample(sample, affine, crop.size_px)
    rgb, depth = warped.rgb, warped.depth
    if augment is not None and rng is not None:
        rgb, depth = photometric(rgb, depth, rng, augment)
        warped = GraspSample(rgb, depth, warped.rects, warped.name)
    return network_input(rgb, depth, inputs), warped
