"""Stage 1: from a colour image to the cable's mask and contour.

Grayscale, Otsu binarisation (Otsu 1979) with a background-model fallback where the
histogram is not bimodal (uneven light, shadows, a cable as grey as the table), opening
and closing sized from the image, connected components and the choice of the cable among
the blobs by elongation and length.

The paper ("Estimation of Grasping Position and Orientation Based on Sliding Window and
Ellipse Fitting", section II-A) uses grayscale, morphology, binarisation and contour
detection; the bimodality test and the background fallback are what make it survive low
light, high light and gradients.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import cv2
import numpy as np
from numba import njit

from sensorimotor.cable.trace import median

__all__ = [
    "NoCable",
    "SegmentOptions",
    "Segmentation",
    "as_bgr_uint8",
    "background_score",
    "binarize",
    "blob_contrast",
    "colour_score",
    "otsu_bimodality",
    "score_image",
    "segment_cable",
    "select_cable",
    "table_gaps",
]

#: The methods :func:`binarize` knows.
BINARIZE_METHODS = ("colour", "background", "otsu")

_LEVELS = np.arange(256, dtype=np.float64)  # the grey levels, for histogram moments
_LEVELS.setflags(write=False)


@dataclass(frozen=True)
class NoCable:
    """No cable found: a falsy value that carries the reason (and the stage that gave up)."""

    reason: str  # why, in words
    stage: str = "segment"  # the pipeline stage that gave up
    timings: dict[str, float] = field(default_factory=dict)  # seconds per stage so far

    def __bool__(self) -> bool:
        return False

    def __str__(self) -> str:
        return f"no cable found: {self.reason}"


@dataclass(frozen=True)
class SegmentOptions:
    """Options of :func:`segment_cable`."""

    methods: tuple[str, ...] = ("background", "colour", "otsu")  # binarisations to try,
    # in order, until one yields a cable (see :func:`binarize`)
    min_eta: float = 0.55  # least Otsu bimodality sigma_B^2/sigma_T^2 (0..1) to trust Otsu
    hysteresis: float = 0.8  # weak threshold as a share of Otsu's (colour scores only)
    noise_sigmas: float = 5.0  # ... but at least this many std above the table's mean
    min_contrast: float = 6.0  # least grey-level gap between Otsu's class means (0..255)
    max_foreground: float = 0.35  # largest share of the image the cable may cover (0..1)
    morph_per_px: float = 1.0 / 240.0  # morphology kernel side per pixel of min(H, W)
    background_scale: int = 4  # down-sampling factor of the background model
    background_kernel_per_px: float = 1 / 68  # its element side (down-sampled px) per
    # pixel of min(H, W): wider than any cable or plug
    max_shade_gain: float = 3.0  # the background residue divided by the light falling
    # there (relative to the picture's well-lit table), by at most this factor; 1: off
    shade_knee: float = 0.6  # ... where the table is darker than this share (0..1) of
    # its well-lit part (90th percentile of grey) only
    min_elongation: float = 5.0  # least length/width (P^2 / 4A) of a blob to be a cable
    min_length_px: float = 30.0  # least cable length (half the total perimeter), pixels
    several_ratio: float = 0.3  # another blob at least this share of the best's length
    # counts as a second cable
    max_width_per_px: float = 1.0 / 15.0  # widest cable per pixel of min(H, W)
    max_candidates: int = 8  # largest blobs examined for elongation
    recheck_length_per_px: float = 0.5  # a background-model cable shorter than this
    # times min(H, W) is compared with the best blob of the other polarity (a dark
    # distractor can outvote a thin bright cable); one 1.5 times longer is taken
    gap_share: float = 0.5  # a background-model mask pixel is table seen between
    # strands where its residue against the model freed of the other polarity's narrow
    # structures too is below this share (0..1) of its plain residue (0: off; see
    # :func:`table_gaps`)
    gap_element_factor: float = 1.5  # that second model's element side, times the
    # first's: a gap and the two strands beside it are wider than the first element
    min_contrast_to_texture: float = 4.0  # least :func:`blob_contrast` of the blob kept:
    # a blob of the table's own grain or clouding stands out by 0.5-3.5 times its
    # spread, a cable by 5 (low light) to 300 (0: off)
    min_edge_sharpness: float = 0.2  # least :func:`edge_sharpness` of its outline at
    # 640x480 (less in larger pictures): a step blurred by sigma 2 px reads 0.19, the
    # bench's cables 0.23 and more, soft outlines of clouding and shadows 0.05-0.31 (0: off)
    thin_cable_eta: float = 0.47  # where every binarisation failed and the background
    # residue's eta lies in [this, min_eta): that split once more, for a cable at least
    thin_cable_length_per_px: float = 0.5  # ... this times min(H, W) long (a thin cable
    # on a strongly clouded table, see :func:`segment_cable`; thin_cable_eta >= min_eta: off)

    def __post_init__(self) -> None:
        for name in ("min_eta", "max_foreground", "several_ratio", "gap_share",
                     "thin_cable_eta"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name}: must lie in [0, 1], got {value}")
        for name in ("min_contrast", "morph_per_px", "min_elongation", "min_length_px",
                     "recheck_length_per_px", "min_contrast_to_texture",
                     "min_edge_sharpness", "thin_cable_length_per_px"):
            if not getattr(self, name) >= 0:  # (NaN too)
                raise ValueError(f"{name}: must be non-negative, got {getattr(self, name)}")
        if not 1.0 <= self.max_shade_gain <= 7.9:
            raise ValueError(f"max_shade_gain: must lie in [1, 7.9], got {self.max_shade_gain}")
        if not 0.0 < self.shade_knee <= 1.0:
            raise ValueError(f"shade_knee: must lie in (0, 1], got {self.shade_knee}")
        if self.background_scale < 1 or not self.background_kernel_per_px > 0:
            raise ValueError("background_scale must be >= 1, background_kernel_per_px > 0")
        if not self.methods or any(m not in BINARIZE_METHODS for m in self.methods):
            raise ValueError(f"methods: must be a non-empty tuple of {BINARIZE_METHODS}, "
                             f"got {self.methods!r}")
        if not self.gap_element_factor >= 1.0:
            raise ValueError(f"gap_element_factor: must be >= 1, got {self.gap_element_factor}")
        if self.max_candidates < 1:
            raise ValueError(f"max_candidates: must be >= 1, got {self.max_candidates}")


@dataclass(frozen=True)
class Segmentation:
    """The cable's pixels.

    Attributes
    ----------
    mask : ndarray of bool, shape (H, W)
        The chosen cable's pixels (only that connected component).
    contour : ndarray of int32, shape (N, 2)
        Its outer contour, ``uv`` order.
    width_px : float
        Its mean width, ``2 * area / perimeter`` over all its contours (holes included).
    length_px : float
        Its length, half its total perimeter.
    method : str
        The binarisation that gave it: ``"otsu"`` or ``"background"``.
    n_cables : int
        How many cable-like blobs (elongated, long) were seen; the longest is returned.
    bbox : tuple of int
        ``(u0, v0, width, height)`` of the chosen component.
    score : ndarray of uint8, shape (H, W), or None
        The cable's contrast image that was thresholded (high on the cable).
    """

    mask: np.ndarray
    contour: np.ndarray
    width_px: float
    length_px: float
    method: str
    n_cables: int
    bbox: tuple[int, int, int, int]
    score: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.mask.ndim != 2 or self.mask.dtype != np.bool_:
            raise ValueError("mask: must be a 2-D bool array")
        if self.contour.ndim != 2 or self.contour.shape[1] != 2:
            raise ValueError(f"contour: must have shape (N, 2), got {self.contour.shape}")


def as_bgr_uint8(image: np.ndarray) -> np.ndarray:
    """Check ``image`` and return it as a contiguous 8-bit BGR image.

    Parameters
    ----------
    image : ndarray of shape (H, W), (H, W, 1), (H, W, 3) or (H, W, 4)
        Grey, BGR or BGRA (the alpha channel is dropped); ``uint8``, ``uint16`` (scaled
        by 1/257) or floating point in [0, 1].

    Returns
    -------
    ndarray of uint8, shape (H, W, 3)

    Raises
    ------
    ValueError
        Naming ``image``, for anything else: not an array, empty, wrong shape, wrong
        dtype, non-finite or out-of-range values.
    """
    if not isinstance(image, np.ndarray):
        raise ValueError(f"image: expected a NumPy array, got {type(image).__name__}")
    if image.size == 0:
        raise ValueError(f"image: is empty (shape {image.shape})")
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] not in (3, 4)):
        raise ValueError(f"image: expected shape (H, W), (H, W, 3) or (H, W, 4), "
                         f"got {image.shape}")
    if image.dtype == np.uint8:
        out = image
    elif image.dtype == np.uint16:
        out = (image // 257).astype(np.uint8)
    elif image.dtype in (np.float32, np.float64):
        if not np.all(np.isfinite(image)):
            raise ValueError("image: holds NaN or infinite values")
        if image.min() < 0.0 or image.max() > 1.0:
            raise ValueError("image: a floating-point image must lie in [0, 1]")
        out = np.round(image * 255.0).astype(np.uint8)
    else:
        raise ValueError(f"image: dtype must be uint8, uint16, float32 or float64, "
                         f"got {image.dtype}")
    if out.ndim == 2:
        out = cv2.cvtColor(np.ascontiguousarray(out), cv2.COLOR_GRAY2BGR)
    elif out.shape[2] == 4:
        out = cv2.cvtColor(np.ascontiguousarray(out), cv2.COLOR_BGRA2BGR)
    return np.ascontiguousarray(out)


def otsu_bimodality(values: np.ndarray) -> tuple[float, float, float]:
    """Otsu's threshold of 8-bit ``values`` and how bimodal their histogram is.

    Parameters
    ----------
    values : ndarray of uint8, shape (H, W) or (N,)
        (Large images are read every second row and column.)

    Returns
    -------
    threshold : float
        Otsu's threshold (pixels ``> threshold`` are the upper class).
    eta : float
        Otsu's separability ``sigma_B^2 / sigma_T^2`` at that threshold, in [0, 1]
        (Otsu 1979, eq. 12): 1 for two clean modes, small for one broad mode.
    gap : float
        The distance between the two class means, grey levels.
    """
    step = 2 if values.size > 40000 else 1  # a quarter of the pixels is plenty
    return _otsu_of(_histogram(values, step))


def _otsu_of(hist: np.ndarray) -> tuple[float, float, float]:
    """:func:`otsu_bimodality` from the float64 histogram (256,) of the values."""
    # (the element-wise passes and cumulative sums by Numba, in NumPy's order of
    # operations; the dot product stays NumPy's, whose summation order is BLAS')
    p, omega, mu, sigma_b = (np.empty(256) for _ in range(4))
    k = _otsu_terms(hist, p, omega, mu, sigma_b)
    mu_t = mu[-1]
    sigma_t = float(np.dot(p, (_LEVELS - mu_t) ** 2))
    if sigma_t <= 1e-12:
        return float(k), 0.0, 0.0
    w0 = omega[k]
    mean0 = mu[k] / w0 if w0 > 0 else 0.0
    mean1 = (mu_t - mu[k]) / (1.0 - w0) if w0 < 1 else 0.0
    return float(k), float(sigma_b[k] / sigma_t), float(mean1 - mean0)


@njit(cache=True, nogil=True, error_model="numpy")  # (0 / 0 is NaN, as NumPy's)
def _otsu_terms(hist: np.ndarray, p: np.ndarray, omega: np.ndarray, mu: np.ndarray,
                sigma_b: np.ndarray) -> int:
    """Otsu's class probabilities and between-class variance as NumPy computed them:
    ``p = hist / hist.sum()``, ``omega = cumsum(p)``, ``mu = cumsum(p * levels)``,
    ``sigma_b = (mu_t omega - mu)^2 / (omega (1 - omega))`` (0 where the denominator is
    not above 1e-12); returns the first level of its maximum (``np.argmax``).

    A sum of counts is exact in any order; the cumulative sums run in order, as NumPy's;
    every product, difference and quotient is rounded on its own (no fastmath: no
    fused multiply-add).
    """
    total = 0.0
    for i in range(256):
        total += hist[i]
    w = m = 0.0
    for i in range(256):
        p[i] = hist[i] / total
        w += p[i]
        omega[i] = w
        m += p[i] * float(i)
        mu[i] = m
    k = 0
    for i in range(256):
        denom = omega[i] * (1.0 - omega[i])
        d = m * omega[i] - mu[i]  # (m: mu_t, the last of mu)
        sigma_b[i] = d * d / denom if denom > 1e-12 else 0.0
        if sigma_b[i] > sigma_b[k]:
            k = i
    return k


def _histograms_2_4(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``_histogram(values, 2)`` and ``_histogram(values, 4)`` of a non-empty 8-bit
    image in one pass (:func:`_count_levels_2_4`)."""
    every2, every4 = np.zeros(256, np.int64), np.zeros(256, np.int64)
    _count_levels_2_4(values, every2, every4)
    return every2.astype(np.float64), every4.astype(np.float64)


@njit(cache=True, nogil=True)
def _count_levels_2_4(values: np.ndarray, every2: np.ndarray, every4: np.ndarray) -> None:
    """Add the levels of every second row and column of an 8-bit image to ``every2``
    and those of every fourth to ``every4``: the second grid holds the first's every
    other point, so each pixel is read and counted once (a fifth fewer increments than
    two :func:`_count_levels`), in partial histograms that take turns (see there)."""
    h, w = values.shape
    part4 = np.zeros((2, 256), np.int64)
    part2 = np.zeros((4, 256), np.int64)  # the points of every second row and column
    # that are not on the every-fourth grid
    for y in range(0, h, 2):
        row = values[y]
        x = 0
        if y % 4 == 0:
            while x + 6 < w:
                part4[0, row[x]] += 1
                part2[0, row[x + 2]] += 1
                part4[1, row[x + 4]] += 1
                part2[1, row[x + 6]] += 1
                x += 8
            while x < w:
                if x % 4 == 0:
                    part4[0, row[x]] += 1
                else:
                    part2[0, row[x]] += 1
                x += 2
        else:
            while x + 6 < w:
                part2[0, row[x]] += 1
                part2[1, row[x + 2]] += 1
                part2[2, row[x + 4]] += 1
                part2[3, row[x + 6]] += 1
                x += 8
            while x < w:
                part2[0, row[x]] += 1
                x += 2
    for level in range(256):
        fourth = part4[0, level] + part4[1, level]
        every4[level] += fourth
        every2[level] += fourth + part2[0, level] + part2[1, level] + part2[2, level] \
            + part2[3, level]


def _histogram(values: np.ndarray, step: int = 1) -> np.ndarray:
    """The 256-bin histogram of 8-bit values, every ``step``-th row and column (every
    ``step``-th value of a 1-D array), float64 (:func:`_count_levels` for an 8-bit
    image: twice as fast as ``cv2.calcHist``; bincount casts to int64)."""
    if values.ndim != 2:
        return np.bincount(values[::step], minlength=256).astype(np.float64)
    if values.dtype == np.uint8 and values.size:
        counts = np.zeros(256, np.int64)
        _count_levels(values, step, counts)
        return counts.astype(np.float64)
    return np.bincount(values[::step, ::step].ravel(), minlength=256).astype(np.float64)


@njit(cache=True, nogil=True)
def _count_levels(values: np.ndarray, step: int, counts: np.ndarray) -> None:
    """Add the levels of every ``step``-th row and column of an 8-bit image to ``counts``.

    Four histograms take turns along a row: most of a score image is one level (the
    table's 0), and consecutive increments of one bin wait on each other's stores.
    """
    h, w = values.shape
    part = np.zeros((4, 256), np.int64)
    for y in range(0, h, step):
        row = values[y]
        x = 0
        while x + 3 * step < w:
            part[0, row[x]] += 1
            part[1, row[x + step]] += 1
            part[2, row[x + 2 * step]] += 1
            part[3, row[x + 3 * step]] += 1
            x += 4 * step
        while x < w:
            part[0, row[x]] += 1
            x += step
    for level in range(256):
        counts[level] += part[0, level] + part[1, level] + part[2, level] + part[3, level]


def colour_score(image: np.ndarray) -> np.ndarray:
    """How far each pixel's colour lies from the image's median colour (a global
    background model: the table covers most of the picture).

    Parameters
    ----------
    image : ndarray of uint8, shape (H, W, 3)

    Returns
    -------
    ndarray of uint8, shape (H, W)
        The largest per-channel absolute difference.
    """
    step = max(1, int(np.sqrt(image.shape[0] * image.shape[1] / 4096)))
    sample = image[::step, ::step].reshape(-1, 3)
    median = np.median(sample, axis=0)
    diff = cv2.absdiff(image, (*(float(x) for x in median), 0.0))
    b, g, r = cv2.split(diff)
    return cv2.max(cv2.max(b, g), r)


def background_score(image: np.ndarray, scale: int = 4, kernel_per_px: float = 1 / 68,
                     flip: bool = False, max_shade_gain: float = 1.0,
                     shade_knee: float = 0.6) -> np.ndarray:
    """How far each pixel stands out from a model of the background without the cable.

    Per colour channel, a morphological opening (for a cable brighter than the table in
    that channel) or closing (darker) of the image down-sampled by ``scale``, with a
    square element wider than any cable, removes the cable but keeps every structure
    larger than the element, step edges included: uneven light, gradients and
    hard-edged shadows go into the model (the white and black top-hat transforms,
    Meyer 1979). A channel's polarity is the one whose residue has the larger 99.5th
    percentile (taking both would also mark every table gap narrower than the element,
    between two stretches of cable or next to the border). The score is the largest
    residue over the channels.

    Parameters
    ----------
    image : ndarray of uint8, shape (H, W, 3)
    scale : int
        Down-sampling factor of the model.
    kernel_per_px : float
        Element side, in down-sampled pixels, per pixel of ``min(H, W)``.
    flip : bool
        Take every channel's other polarity.
    max_shade_gain : float
        Where above 1, the residue is divided by the light falling there: where the
        model (the table without the cable) is darker than ``shade_knee`` times its
        well-lit part (its 90th percentile of grey), the residue is multiplied by that
        ratio, by at most ``max_shade_gain``. Light multiplies what the camera sees, so
        a cable's residue in a shadow or the dark end of a gradient is a fraction of the
        same cable's in full light, and one threshold for the whole picture cut the
        shaded stretch off.
    shade_knee : float
        Share (0..1) of the well-lit table's brightness below which the residue is
        lifted: the table's own clouding in even light stays below it, unchanged.

    Returns
    -------
    ndarray of uint8, shape (H, W)
    """
    parts = _background_model(image, scale, kernel_per_px, flip)
    return _background_residue(image, parts, max_shade_gain, shade_knee)


class _BackgroundModel(NamedTuple):
    """The down-sampled parts of :func:`background_score`."""

    small: np.ndarray  # the image down-sampled, (h, w, 3) uint8
    model: np.ndarray  # the table without the cable, down-sampled, (h, w, 3) uint8
    is_bright: np.ndarray  # (3,) bool: the channel's cable is brighter than the table
    side: int  # the element's side, down-sampled pixels


def _background_model(image: np.ndarray, scale: int, kernel_per_px: float,
                      flip: bool) -> _BackgroundModel:
    """The down-sampled image, background model and channel polarities of
    :func:`background_score`."""
    h, w = image.shape[:2]
    small = _downsample_area(image, scale)
    side = max(3, round(min(h, w) * kernel_per_px) | 1)
    element = cv2.getStructuringElement(cv2.MORPH_RECT, (side, side))
    opened = cv2.morphologyEx(small, cv2.MORPH_OPEN, element, borderType=cv2.BORDER_REFLECT)
    closed = cv2.morphologyEx(small, cv2.MORPH_CLOSE, element, borderType=cv2.BORDER_REFLECT)
    # the 99.5th percentile of every second row and column, by histogram (the k-th
    # smallest value is the first level whose cumulative count exceeds k)
    sh, sw = small.shape[:2]
    k = max(0, int(0.995 * ((sh + 1) // 2) * ((sw + 1) // 2)) - 1)
    kth = np.zeros(6, np.int64)
    _residue_levels(small, opened, closed, k, kth)
    is_bright = (kth[:3] >= kth[3:]) != flip
    if is_bright.all() or not is_bright.any():  # (no caller writes into the model)
        model = opened if is_bright[0] else closed
    else:  # each channel from its own (a merge of channel views copied each first)
        keep = tuple(255.0 if b else 0.0 for b in is_bright)
        model = cv2.bitwise_or(cv2.bitwise_and(opened, (*keep, 0.0)),
                               cv2.bitwise_and(closed, (*(255.0 - x for x in keep), 0.0)))
    return _BackgroundModel(small, model, is_bright, side)


@njit(cache=True, nogil=True)
def _residue_levels(small: np.ndarray, opened: np.ndarray, closed: np.ndarray, k: int,
                    kth: np.ndarray) -> None:
    """The k-th smallest bright residue (``small - opened``, saturated) of every channel
    and then the k-th smallest dark one (``closed - small``) over every second row and
    column of the down-sampled image, into ``kth`` (6,): one pass, no residue images."""
    sh, sw = small.shape[:2]
    counts = np.zeros((6, 256), np.int64)
    for y in range(0, sh, 2):
        for x in range(0, sw, 2):
            for c in range(3):
                v = np.int64(small[y, x, c])
                counts[c, max(v - np.int64(opened[y, x, c]), 0)] += 1
                counts[3 + c, max(np.int64(closed[y, x, c]) - v, 0)] += 1
    for channel in range(6):
        total = 0
        for level in range(256):
            total += counts[channel, level]
            if total > k:
                kth[channel] = level
                break


def _background_residue(image: np.ndarray, parts: _BackgroundModel, max_shade_gain: float,
                        shade_knee: float, smooth: bool = False) -> np.ndarray:
    """:func:`background_score` from its down-sampled parts; with ``smooth``, blurred as
    :func:`score_image` blurs it (``cv2.GaussianBlur(residue, (3, 3), 0)``)."""
    h, w = image.shape[:2]
    model, is_bright = parts.model, parts.is_bright
    gain = _shade_gain(model, max_shade_gain, shade_knee) if max_shade_gain > 1.0 else None
    sh, sw = model.shape[:2]
    scale = h // sh
    if scale in (2, 4) and (h, w) == (scale * sh, scale * sw) and min(sh, sw) >= 2 \
            and image.flags.c_contiguous:
        return _fused_residue(image, model, is_bright, gain, smooth)
    model = cv2.resize(model, (w, h), interpolation=cv2.INTER_LINEAR)
    # one saturating subtraction where every channel has the same polarity (about half
    # the pictures); otherwise the dark channels flipped (x -> 255 - x) so that one
    # serves all, in place where possible (fewer full-size buffers to allocate and fill)
    if is_bright.all():
        residue = cv2.subtract(image, model)
    elif not is_bright.any():
        residue = cv2.subtract(model, image)
    else:
        flip = (*tuple(0.0 if b else 255.0 for b in is_bright), 0.0)
        residue = cv2.bitwise_xor(image, flip)
        cv2.bitwise_xor(model, flip, dst=model)
        cv2.subtract(residue, model, dst=residue)
    # the largest residue over the channels; split into three buffers of their own (into
    # the model's, planes a multiple of 4096 bytes apart, it ran four times as slow)
    planes = [np.empty((h, w), np.uint8) for _ in range(3)]
    cv2.split(residue, planes)
    cv2.max(planes[0], planes[1], dst=planes[0])
    cv2.max(planes[0], planes[2], dst=planes[0])
    if gain is not None:
        _lift(planes[0], gain)
    if smooth:
        cv2.GaussianBlur(planes[0], (3, 3), 0, dst=planes[0])
    return planes[0]


def _fused_residue(image: np.ndarray, model: np.ndarray, is_bright: np.ndarray,
                   gain: np.ndarray | None, smooth: bool) -> np.ndarray:
    """The residue of :func:`_background_residue` in one pass over the picture, where its
    sides are 2 or 4 times the model's (:func:`_residue_rows`).

    The model's up-sampling is OpenCV's ``INTER_LINEAR`` for 8-bit images, bit for bit:
    a horizontal pass with 11-bit weights ``c``, ``S = (c0 m0 + c1 m1) >> 4``, then a
    vertical one with weights ``b`` in fixed point,
    ``(((b0 * S0) >> 16) + ((b1 * S1) >> 16) + 2) >> 2`` (its SIMD arithmetic; the same
    for every row width, tails included). For a factor ``s`` of 2 or 4 the weights are
    multiples of ``1024 / s``, so ``S = (64 / s) T`` with ``T = 2 s (m0 (1 - f) + m1 f)``
    (at most 2040) and ``(b S) >> 16 = (k T) >> 4`` with ``k = b / (64 s)`` (at most 16):
    all of it fits in 16 bits, twice the SIMD lanes of 32. ``T`` is OpenCV's own
    horizontal pass of the model times ``2 s`` in 16 bits (exact: ``2 s f`` is an
    integer). The residue, the largest channel, the shade gain and the blur follow row
    by row, in buffers that stay in the cache: no full-size colour model, residue or
    planes.
    """
    h, w = image.shape[:2]
    sh = model.shape[0]

    def across(low: np.ndarray) -> np.ndarray:  # T, the horizontal pass
        if h != 4 * sh:  # (OpenCV's, for a factor of 2)
            return cv2.resize(np.left_shift(low, 2, dtype=np.uint16), (w, sh),
                              interpolation=cv2.INTER_LINEAR)
        channels = low.size // (sh * low.shape[1])
        out = np.empty((sh, w * channels), np.uint16)
        _across(np.ascontiguousarray(low).reshape(sh, -1), channels, out)
        return out.reshape(low.shape[0], w, channels) if channels > 1 else out

    if gain is None:
        gain_rows, lit = np.zeros((0, 0), np.uint16), np.zeros(sh, np.bool_)
    else:
        gain_rows = across(gain)
        lit = (gain > 32).any(axis=1)  # (a gain of 32, 1, interpolates to 32 exactly)
    out = np.empty((h, w), np.uint8)
    _residue_rows(image.reshape(h, 3 * w), across(model).reshape(sh, 3 * w),
                  _channel_polarity(w, *is_bright.tolist()), gain_rows, lit,
                  *_vertical_taps(h, sh), smooth, out)
    return out


@njit(cache=True, nogil=True)
def _across(low: np.ndarray, channels: int, out: np.ndarray) -> None:
    """``T`` of :func:`_fused_residue` for a factor of 4: ``cv2.resize(low << 3,
    (4 w, h), interpolation=cv2.INTER_LINEAR)`` of an 8-bit image of 1 or 3
    ``channels`` (``low`` (h, channels w), ``out`` (h, 4 channels w) uint16), bit for
    bit (about half of OpenCV's time, whose 16-bit linear resize runs its generic loop).

    Output pixel ``x`` lies at ``f = (x + 1/2) / 4 - 1/2`` in the row, between pixels
    ``floor(f)`` and the next, at weights ``8 (1 - frac f)`` and ``8 frac f`` (odd
    integers); outside the row both are its end pixel (OpenCV's clamped columns). With
    ``P`` the row with every pixel repeated 4 times, that is
    ``k P[x - 2] + (8 - k) P[x + 2]``, ``k`` periodic in ``x``, and at the ends (``P``
    continued by its end pixels) both terms are the end pixel: so the row is repeated
    once into a padded buffer (the one strided step), then combined in wide lanes.
    (Writing a colour pixel's four copies as three 4-byte words took a sixth less time
    but half a second more to compile.)
    """
    sh, n = low.shape
    width = out.shape[1]
    near = np.empty(width, _U16)  # k, the weight of the pixel before
    far = np.empty(width, _U16)
    for e in range(width):
        k = (3 - 2 * ((e // channels) % 4)) % 8
        near[e] = k
        far[e] = 8 - k
    padded = np.empty(width + 4 * channels, _U8)  # P, two pixels more at each end
    body = padded[2 * channels:]
    ahead = padded[4 * channels:]
    for r in range(sh):
        m = low[r]
        for c in range(channels):
            for q in range(2):
                padded[q * channels + c] = m[c]
                body[width + q * channels + c] = m[n - channels + c]
        if channels == 3:  # (unrolled: three times as fast as loops over s and c)
            for j in range(n // 3):
                a, b, d = m[3 * j], m[3 * j + 1], m[3 * j + 2]
                for i in range(4):
                    body[12 * j + 3 * i] = a
                    body[12 * j + 3 * i + 1] = b
                    body[12 * j + 3 * i + 2] = d
        else:
            for j in range(n):
                v = m[j]
                for i in range(4):
                    body[4 * j + i] = v
        o = out[r]
        for e in range(width):
            o[e] = _U16(near[e] * _U16(padded[e]) + far[e] * _U16(ahead[e]))


@functools.lru_cache(maxsize=8)
def _vertical_taps(h: int, sh: int) -> tuple[np.ndarray, ...]:
    """OpenCV's ``INTER_LINEAR`` rows and weights from ``sh`` rows to ``h = s sh`` (s 2 or
    4): per output row its two source rows (clamped at the sides, where both weights
    stay as they are: unlike the columns' they are not reset to 1 and 0) and their
    11-bit weights over ``64 s`` (see :func:`_fused_residue`), uint16 (read-only: shared
    between calls)."""
    f = (np.arange(h) + 0.5) * (sh / h) - 0.5
    first = np.floor(f)
    frac = (f - first).astype(np.float32)
    b0 = np.rint((np.float32(1.0) - frac) * np.float32(2048.0)).astype(np.int64)
    b1 = np.rint(frac * np.float32(2048.0)).astype(np.int64)
    unit = 64 * (h // sh)
    if (b0 % unit).any() or (b1 % unit).any():
        raise ValueError(f"h: must be 2 or 4 times sh, got {h} and {sh}")
    first = first.astype(np.int64)
    taps = (np.clip(first, 0, sh - 1).astype(np.int32),
            np.clip(first + 1, 0, sh - 1).astype(np.int32),
            (b0 // unit).astype(np.uint16), (b1 // unit).astype(np.uint16))
    for a in taps:
        a.setflags(write=False)
    return taps


@functools.lru_cache(maxsize=16)
def _channel_polarity(w: int, *is_bright: bool) -> np.ndarray:
    """Whether the channel is bright, for every element of a BGR row of ``w`` pixels
    (read-only: shared between calls)."""
    bright = np.tile(np.array(is_bright, np.bool_), w)
    bright.setflags(write=False)
    return bright


_I32 = np.int32  # (typed constants keep Numba's integer arithmetic in narrow SIMD lanes:
_U16 = np.uint16  # it widens it to 64 bits otherwise)
_U8 = np.uint8


@njit(cache=True, nogil=True)
def _residue_rows(image: np.ndarray, rows: np.ndarray, bright: np.ndarray, gain: np.ndarray,
                  lit: np.ndarray, y0: np.ndarray, y1: np.ndarray, b0: np.ndarray,
                  b1: np.ndarray, smooth: bool, out: np.ndarray) -> None:
    """The background residue (see :func:`_fused_residue`) row by row into ``out``.

    ``image`` is (h, 3 w) uint8; ``rows`` the model's horizontal pass ``T`` (sh, 3 w) and
    ``gain`` the shade gain's (sh, w) (an empty ``gain``: no lift); ``bright`` (3 w,)
    whether each element's channel is bright; ``lit`` (sh,) where a gain row is above
    1; ``y0, y1, b0, b1`` the vertical taps (:func:`_vertical_taps`). Per row: the
    model's row, the saturated residue of every channel in its polarity, their largest,
    times the gain (``cv2.multiply``'s rounding: half to even), then with ``smooth`` the
    3x3 binomial blur of OpenCV's ``GaussianBlur`` (``(sum + 8) >> 4``, exact; the sides
    reflected, ``BORDER_REFLECT_101``) one row behind.
    """
    h, n = image.shape
    w = out.shape[1]
    residue = np.empty(n, _U8)  # every channel's
    gain_up = np.empty(w, _U16)
    largest = np.empty(w, _U8)
    across = np.empty((3, w), _U16)  # the last three rows of that, blurred along the row
    lifted = gain.shape[0] > 0
    for y in range(h + 1):
        if y < h:
            a, b, wa, wb = y0[y], y1[y], b0[y], b1[y]
            t0, t1 = rows[a], rows[b]
            pixels = image[y]
            for i in range(n):  # the model (OpenCV's vertical pass of 8-bit images from
                # two rows T and their weights, in 16 bits; the shifts by constants: by a
                # variable, they kept the loop from vectorising), then the
                # residue, saturated: the larger of the two less the smaller (in one
                # loop: the model's row not stored and loaded again)
                p = _U16(_U16(wa * t0[i]) >> _U16(4))
                q = _U16(_U16(wb * t1[i]) >> _U16(4))
                m = _U8(_U16(p + q + _U16(2)) >> _U16(2))
                v = pixels[i]
                residue[i] = _U8((v if bright[i] else m) - min(v, m))
            for x in range(w):
                largest[x] = max(max(residue[3 * x], residue[3 * x + 1]), residue[3 * x + 2])
            if lifted and (lit[a] or lit[b]):
                g0, g1 = gain[a], gain[b]
                for x in range(w):  # (the model's vertical pass, inlined: a kernel of
                    # its own cost a sixth of a second to compile)
                    p = _U16(_U16(wa * g0[x]) >> _U16(4))
                    q = _U16(_U16(wb * g1[x]) >> _U16(4))
                    gain_up[x] = _U16(p + q + _U16(2)) >> _U16(2)
                for x in range(w):  # residue * gain / 32, rounded half to even
                    v = _I32(_I32(largest[x]) * _I32(gain_up[x]))
                    v = _I32(_I32(v + _I32(15) + (_I32(v >> _I32(5)) & _I32(1))) >> _I32(5))
                    largest[x] = min(v, _I32(255))
            if not smooth:
                o = out[y]
                for x in range(w):
                    o[x] = largest[x]
                continue
            t = across[y % 3]
            t[0] = _U16(_U16(2) * _U16(_U16(largest[1]) + _U16(largest[0])))
            for x in range(1, w - 1):
                t[x] = _U16(_U16(largest[x - 1]) + _U16(2) * _U16(largest[x])
                            + _U16(largest[x + 1]))
            t[w - 1] = _U16(_U16(2) * _U16(_U16(largest[w - 2]) + _U16(largest[w - 1])))
        elif not smooth:
            break
        if y == 0:
            continue
        c = y - 1  # rows c - 1, c and c + 1 are in: blur row c
        above = across[(c - 1) % 3] if c > 0 else across[(c + 1) % 3]
        below = across[(c + 1) % 3] if c < h - 1 else across[(c - 1) % 3]
        middle = across[c % 3]
        o = out[c]
        for x in range(w):
            o[x] = _U8(_U16(above[x] + _U16(2) * middle[x] + below[x] + _U16(8)) >> _U16(4))


def table_gaps(image: np.ndarray, mask: np.ndarray, parts: _BackgroundModel,
               share: float = 0.5, element_factor: float = 1.5, min_side: int = 5,
               box: tuple[int, int, int, int] | None = None
               ) -> tuple[tuple[int, int, int, int], np.ndarray] | None:
    """The pixels of a background-model mask that are table seen between strands.

    A channel takes one polarity (:func:`background_score`), but a cable can be the
    other one in it: a dark cable where a bright plug or distractor won the channel.
    Where two such strands (or a strand and its plug) lie closer than the element, no
    element fits between them, the opening takes their level there, and the table
    between them stands out as bright as the cable: loops, the bend of a hairpin and
    the corner beside a plug fill in. Closing the model with a larger element (an
    alternating sequential filter, Serra 1988, section 10.3) lifts it back to the
    table there and leaves it as it was elsewhere. A mask pixel is table where its
    colour lies within ``share`` of its residue (against the first model) of that
    lifted model in every channel, both ways: a plug of the other polarity in some
    channel, seen only because its cable pulled the model down beside it, differs from
    the table in another and stays. Only regions that an elliptic element of
    ``min_side`` px fits in are returned: the strands' own rims, where the two models
    differ a little, stay. The down-sampled picture is tested first; the full one only
    in the box around what that finds (most pictures have no such gap).

    Parameters
    ----------
    image : ndarray of uint8, shape (H, W, 3)
    mask : ndarray of uint8, shape (H, W)
        Non-zero on the thresholded background residue of ``parts``.
    parts : _BackgroundModel
        From :func:`_background_model` of ``image``.
    share, element_factor, min_side
        As ``SegmentOptions.gap_share``, ``gap_element_factor``; the opening's side, px.
    box : (u0, v0, width, height), optional
        ``cv2.boundingRect(mask)``, where known. Only the down-sampled pixels whose
        centres fall in it are tested, and the models are closed and flipped only
        within reach of those: the rest of the picture cannot hold a gap.

    Returns
    -------
    ((u0, v0, width, height), ndarray of bool of shape (height, width)) or None
        A box and the gap pixels in it; None where there are none.
    """
    if share <= 0.0:
        return None
    h, w = mask.shape
    sh, sw = parts.small.shape[:2]
    scale_v, scale_u = h / sh, w / sw
    step_v, step_u = round(scale_v), round(scale_u)
    # the down-sampled pixels [r0, r1) x [c0, c1) whose centres (row r step_v +
    # step_v // 2) fall in the mask's box: no other can be covered
    bu, bv, bw, bh = cv2.boundingRect(mask) if box is None else box
    if bw <= 0 or bh <= 0:
        return None
    r0 = max(0, -((step_v // 2 - bv) // step_v))
    r1 = min(sh, (bv + bh - 1 - step_v // 2) // step_v + 1)
    c0 = max(0, -((step_u // 2 - bu) // step_u))
    c1 = min(sw, (bu + bw - 1 - step_u // 2) // step_u + 1)
    if r0 >= r1 or c0 >= c1:
        return None
    bright = parts.is_bright.tolist()
    flip, flips = _flips(*bright)
    side = round(parts.side * element_factor) | 1
    # every channel as a bright one: the second pass is a closing
    model = parts.model if all(bright) else cv2.bitwise_xor(parts.model, flip)
    # the lifted model is read within 4 pixels of that box (the full-resolution test's
    # box lies within it); the closing there depends on the model within the element's
    # side of it, and where the window meets the picture's side its reflection is the
    # picture's own. Outside the window it stays unwritten, unread.
    reach = 4 + side - 1
    window = (slice(max(0, r0 - reach), min(sh, r1 + reach)),
              slice(max(0, c0 - reach), min(sw, c1 + reach)))
    lifted = np.empty_like(model)
    cv2.morphologyEx(model[window], cv2.MORPH_CLOSE, _rect_element(side), dst=lifted[window],
                     borderType=cv2.BORDER_REFLECT)

    def largest(planes: np.ndarray) -> np.ndarray:  # over the channels (NumPy's max
        # along the last axis is slow; cv2.split into fresh buffers of its own is faster
        # than into those it allocates)
        b, g, r = cv2.split(planes, [np.empty(planes.shape[:2], np.uint8) for _ in range(3)])
        return cv2.max(cv2.max(b, g, dst=b), r, dst=b)

    times = _times_table(share)

    def is_table(img: np.ndarray, mod: np.ndarray, lift: np.ndarray) -> np.ndarray:
        # the colour is the lifted model's in every channel, both ways, within
        # ``share`` of the residue against the first model (255 there, else 0)
        plain = cv2.LUT(largest(cv2.subtract(img, mod)), times)
        return cv2.compare(largest(cv2.absdiff(img, lift)), plain, cv2.CMP_LT)

    # first in the down-sampled picture, at the centres of its pixels
    if (sh * step_v, sw * step_u) == (h, w) and mask.flags.c_contiguous:
        # (read in place: the centre rows, their pixels as step_u channels)
        covered = cv2.extractChannel(
            mask.reshape(sh, step_v, sw, step_u)[r0:r1, step_v // 2, c0:c1], step_u // 2)
    else:
        covered = np.ascontiguousarray(
            mask[step_v // 2::step_v, step_u // 2::step_u][:sh, :sw][r0:r1, c0:c1])
    found = np.zeros((sh, sw), np.uint8)
    if not _table_samples(covered, r0, c0, parts.small, flips, model, lifted, times[0],
                          found):
        return None
    # then at full resolution, in the box around those pixels
    c0, r0, cw, ch = cv2.boundingRect(found.view(np.uint8))
    c0, r0 = max(0, c0 - 2), max(0, r0 - 2)
    c1, r1 = min(sw, c0 + cw + 4), min(sh, r0 + ch + 4)
    u0, v0 = round(c0 * scale_u), round(r0 * scale_v)
    size = (round((c1 - c0) * scale_u), round((r1 - r0) * scale_v))
    u1, v1 = min(w, u0 + size[0]), min(h, v0 + size[1])

    def up(low: np.ndarray) -> np.ndarray:
        return cv2.resize(low[r0:r1, c0:c1], size, interpolation=cv2.INTER_LINEAR)[
            : v1 - v0, : u1 - u0]

    img = cv2.bitwise_xor(image[v0:v1, u0:u1], flip)
    gaps = (mask[v0:v1, u0:u1] > 0) & (is_table(img, up(model), up(lifted)) > 0)
    gaps = cv2.morphologyEx(gaps.view(np.uint8), cv2.MORPH_OPEN,
                            _ellipse_element(max(3, min_side | 1))) > 0
    if not gaps.any():
        return None
    return (u0, v0, u1 - u0, v1 - v0), gaps


@njit(cache=True, nogil=True)
def _table_samples(covered: np.ndarray, r0: int, c0: int, small: np.ndarray,
                   flip: np.ndarray, model: np.ndarray, lifted: np.ndarray,
                   times: np.ndarray, found: np.ndarray) -> int:
    """:func:`table_gaps`' test in the down-sampled picture: 255 in ``found`` (all 0
    before) where ``covered`` (the mask at the centres of the pixels of the box from
    row ``r0``, column ``c0``) is not 0 and the pixel is table; returns how many are.

    The pixel, its channels flipped by ``flip`` (0 or 255 each), is table where its
    largest distance from ``lifted`` is below ``times`` (the share, as a table) of its
    largest saturated residue against ``model`` (both flipped): ``is_table`` of the
    down-sampled images, at the covered pixels only (a mask covers a few per cent of
    the picture), with no image of each intermediate.
    """
    n = 0
    for i in range(covered.shape[0]):
        r = r0 + i
        for j in range(covered.shape[1]):
            if covered[i, j] == 0:
                continue
            c = c0 + j
            plain = 0  # (max(0, ...): the largest of the saturated residues)
            near = 0
            for k in range(3):
                v = np.int64(small[r, c, k] ^ flip[k])
                plain = max(plain, v - np.int64(model[r, c, k]))
                near = max(near, abs(v - np.int64(lifted[r, c, k])))
            if near < np.int64(times[plain]):
                found[r, c] = 255
                n += 1
    return n


@functools.lru_cache(maxsize=8)
def _flips(*is_bright: bool) -> tuple[tuple[float, ...], np.ndarray]:
    """The scalar that flips every dark channel (x -> 255 - x by an exclusive or) and
    its three values as uint8 (read-only: shared between calls)."""
    flip = (*tuple(0.0 if b else 255.0 for b in is_bright), 0.0)
    flips = np.array(flip[:3], np.uint8)
    flips.setflags(write=False)
    return flip, flips


@functools.lru_cache(maxsize=8)
def _rect_element(side: int) -> np.ndarray:
    """The square structuring element of a side (read-only: shared between calls)."""
    element = cv2.getStructuringElement(cv2.MORPH_RECT, (side, side))
    element.setflags(write=False)
    return element


@functools.lru_cache(maxsize=8)
def _times_table(share: float) -> np.ndarray:
    """x -> ``cv2.multiply(x, share)`` for 8-bit x, as a (1, 256) table for ``cv2.LUT``
    (a multiplication by a float runs slowly; read-only: shared between calls)."""
    table = cv2.multiply(np.arange(256, dtype=np.uint8)[None], share)
    table.setflags(write=False)
    return table


def _shade_gain(model: np.ndarray, most: float, knee: float) -> np.ndarray | None:
    """How much to lift a background residue where the light is dim, from the
    down-sampled background model (h, w, 3): ``knee`` times the brightness (grey) of
    the model's well-lit table (its 90th percentile) over the brightness at each pixel,
    clipped to [1, ``most``], in 1/32 steps as uint8 (32 = 1), shape (h, w) (see
    :func:`_lift`); None where no pixel lies below the knee (even light: every residue
    as it is)."""
    sh, sw = model.shape[:2]
    if model.ndim == 3 and model.shape[2] == 3 and model.dtype == np.uint8 \
            and model.flags.c_contiguous and 0 < sh * sw < 1 << 24:
        gain = cv2.cvtColor(model, cv2.COLOR_BGR2GRAY)  # (its SIMD de-interleaving)
        counts = np.zeros(256, np.int64)
        _count_levels(gain, 1, counts)
        return gain if _shade_gain_levels(gain, counts, float(most), float(knee)) else None
    lum = cv2.cvtColor(model, cv2.COLOR_BGR2GRAY)
    cum = np.cumsum(cv2.calcHist([lum], [0], None, [256], [0, 256]).ravel())
    ref = float(np.searchsorted(cum, 0.9 * cum[-1]))
    level = knee * ref  # below this, the light is dimmer than the table's well-lit part
    if level < 1.0 or cum[math.ceil(level) - 1] == 0:
        return None
    ratio = level / np.maximum(np.arange(256, dtype=np.float64), 0.5)
    table = np.rint(32.0 * np.minimum(np.maximum(ratio, 1.0), most)).astype(np.uint8)
    return cv2.LUT(lum, table)


@njit(cache=True, nogil=True)
def _shade_gain_levels(lum: np.ndarray, counts: np.ndarray, most: float,
                       knee: float) -> bool:
    """:func:`_shade_gain` from the model's grey levels ``lum`` (h, w) and their
    histogram ``counts`` (256,), in place; False where it is None. The percentile, the
    table and a pass through it: on a picture this small the four OpenCV and NumPy
    calls after the histogram cost mostly their overhead.

    Bit for bit as those calls: the 90th percentile is the first level whose
    cumulative count reaches ``0.9 * count`` in float32, as ``calcHist``'s float32
    counts, their cumulative sum (exact below 2^24 pixels) and ``np.searchsorted``
    compare it; the table in float64, rounded half to even.
    """
    sh, sw = lum.shape
    goal = np.float32(0.9) * np.float32(sh * sw)
    ref, cum = 256, 0
    for level in range(256):
        cum += counts[level]
        if np.float32(cum) >= goal:
            ref = level
            break
    knee_level = knee * float(ref)  # below this, dimmer than the well-lit table
    if knee_level < 1.0:
        return False
    below = 0
    for level in range(math.ceil(knee_level)):
        below += counts[level]
    if below == 0:
        return False
    table = np.empty(256, _U8)
    for level in range(256):
        ratio = knee_level / max(float(level), 0.5)
        table[level] = _U8(np.rint(32.0 * min(max(ratio, 1.0), most)))
    for y in range(sh):
        row = lum[y]
        for x in range(sw):
            row[x] = table[row[x]]
    return True


def _lift(values: np.ndarray, gain: np.ndarray) -> None:
    """``cv2.multiply(values, up, dst=values, scale=1 / 32)``, ``up`` the down-sampled
    ``gain`` (uint8, 32 = 1) resized to the size of ``values`` (INTER_LINEAR), in the
    rows where ``up`` is not 1 only.

    The gain is above 1 in a fraction of the picture (dim corners, a shadow), and a
    product with 32/32 is the value itself. Where the sides are a power-of-two multiple
    ``s`` of the gain's, the rows of the gain from two above its first row above 1 to
    two below its last are resized alone: a full-size row interpolates two gain rows at
    the same weights in both (the same fractions, the same full-width horizontal pass),
    and those more than ``s / 2`` rows inside that band take both their rows from it; the
    full-size rows outside interpolate gain rows that are all 32, which gives 32.
    """
    h, w = values.shape
    sh, sw = gain.shape
    rows = np.flatnonzero((gain > 32).any(axis=1))
    if not rows.size:  # 1 everywhere
        return
    s = h // sh
    if s not in (2, 4, 8) or (h, w) != (s * sh, s * sw):
        cv2.multiply(values, cv2.resize(gain, (w, h), interpolation=cv2.INTER_LINEAR),
                     dst=values, scale=1.0 / 32.0)
        return
    a, b = max(0, int(rows[0]) - 2), min(sh, int(rows[-1]) + 3)
    # full-size rows whose two gain rows both lie in [a, b) (the band's own border
    # rows replicate, as the whole picture's do at its sides)
    v0 = 0 if a == 0 else s * a + s // 2
    v1 = h if b == sh else s * b - s // 2
    band = cv2.resize(gain[a:b], (w, s * (b - a)), interpolation=cv2.INTER_LINEAR)
    lifted = values[v0:v1]
    cv2.multiply(lifted, band[v0 - s * a:v1 - s * a], dst=lifted, scale=1.0 / 32.0)


def _downsample_area(image: np.ndarray, scale: int) -> np.ndarray:
    """``cv2.resize(image, (w // scale, h // scale), interpolation=cv2.INTER_AREA)``, bit
    for bit: by :func:`_block_mean_4x4` for a colour image and a factor of 4 that divides
    both sides, in two passes where ``scale`` is 8 (or the image grey) and divides them.

    OpenCV's area mean has a SIMD path for halving only; for a factor of 4 its generic
    loop takes about a third of a millisecond on a 640x480 colour image. In the two
    passes, the rows of each block are summed by NumPy in uint16 and converted to
    float32, the columns by the area mean of that (one row per block: its own fast
    path), and the result scaled by ``1 / scale`` and rounded by ``cv2.convertScaleAbs``:
    every intermediate value is an integer or a multiple of ``1 / scale`` below 2^24, so
    all of it is exact, and the one rounding (half to even, as OpenCV's
    ``saturate_cast``) is the same as in the direct call.
    """
    h, w = image.shape[:2]
    size = (max(1, w // scale), max(1, h // scale))
    if scale not in (4, 8) or h % scale or w % scale:  # (halving: OpenCV rounds half up)
        return cv2.resize(image, size, interpolation=cv2.INTER_AREA)
    if scale == 4 and image.ndim == 3 and image.shape[2] == 3 and image.flags.c_contiguous:
        small = np.empty((h // 4, w // 4, 3), np.uint8)
        _block_mean_4x4(image.reshape(h, w * 3), small.reshape(h // 4, -1))
        return small
    # (NumPy's sum over the middle axis, in uint16, then float32: faster than cv2.add's
    # mixed-type passes)
    rows = image.reshape(h // scale, scale, -1).sum(axis=1, dtype=np.uint16).reshape(
        h // scale, *image.shape[1:]).astype(np.float32)
    mean = cv2.resize(rows, size, interpolation=cv2.INTER_AREA)  # (sum of the block) / scale
    return cv2.convertScaleAbs(mean, alpha=1.0 / scale)


@njit(cache=True, nogil=True)
def _block_mean_4x4(image: np.ndarray, out: np.ndarray) -> None:
    """The mean of every 4x4 block of a colour image, rounded half to even (as OpenCV's
    area mean: the sum times 1/16, then ``cvRound``), into ``out``.

    ``image`` is (h, 3 w) uint8, ``out`` (h / 4, 3 w / 4). A block's sum (at most
    16 * 255) fits in 16 bits, and every operation is written in uint16 (Numba widens
    integer arithmetic to 64 bits otherwise), in wide SIMD lanes: the block row's four
    rows are added one after the other (the picture read in order, as the prefetcher
    streams it: a cold picture read four rows at a time took half as long again), then
    every element's sum with the next three pixels' and its rounded mean, of which
    every fourth pixel's is kept (the one strided step).
    """
    n = image.shape[1]
    rows = np.empty(n, _U16)  # the four rows of a block row, summed
    means = np.empty(n, _U8)  # the rounded mean of the block from each element on
    for y in range(out.shape[0]):
        first = image[4 * y]
        for i in range(n):
            rows[i] = _U16(first[i])
        for k in range(1, 4):
            row = image[4 * y + k]
            for i in range(n):
                rows[i] = _U16(rows[i] + _U16(row[i]))
        one, two, three = rows[3:], rows[6:], rows[9:]
        for i in range(n - 9):
            t = _U16(rows[i] + one[i] + two[i] + three[i])
            # t / 16 rounded half to even: + 8 where the remainder is past one half,
            # or one half and the quotient odd
            means[i] = _U8(_U16(t + _U16(7) + (_U16(t >> _U16(4)) & _U16(1))) >> _U16(4))
        o = out[y]
        j = 0
        for x in range(n // 12):
            o[j] = means[12 * x]
            o[j + 1] = means[12 * x + 1]
            o[j + 2] = means[12 * x + 2]
            j += 3


def score_image(image: np.ndarray, method: str,
                options: SegmentOptions | None = None) -> np.ndarray:
    """The 8-bit image :func:`binarize` thresholds for ``method`` (smoothed 3x3).

    ``"colour"``: :func:`colour_score`; ``"background"``: :func:`background_score`;
    ``"otsu"``: the grey image.
    """
    opts = options or SegmentOptions()
    if method == "otsu":
        values = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    elif method == "colour":
        values = colour_score(image)
    elif method == "background":
        values = background_score(image, opts.background_scale, opts.background_kernel_per_px,
                                  max_shade_gain=opts.max_shade_gain,
                                  shade_knee=opts.shade_knee)
    else:
        raise ValueError(f"method: must be one of {BINARIZE_METHODS}, got {method!r}")
    # against sensor noise in low light (in place: the scores are fresh arrays)
    return cv2.GaussianBlur(values, (3, 3), 0, dst=values)


def binarize(image: np.ndarray, method: str = "otsu",
             options: SegmentOptions | None = None,
             values: np.ndarray | None = None) -> tuple[np.ndarray, str | None]:
    """Binarise an 8-bit BGR image into cable (255) and background (0).

    Parameters
    ----------
    image : ndarray of uint8, shape (H, W, 3)
    method : {"colour", "background", "otsu"}
        ``"colour"``: Otsu's threshold of :func:`colour_score` (distance from the
        median colour); ``"background"``: of :func:`background_score` (distance from a
        smooth local model: uneven light, shadows); ``"otsu"``: of the grey image, the
        minority class being the cable (the paper's binarisation).
    options : SegmentOptions, optional
    values : ndarray of uint8, shape (H, W), optional
        :func:`score_image` of ``image``, where already computed.

    Returns
    -------
    mask : ndarray of uint8, shape (H, W)
        255 on the cable's side of the threshold, 128 where only the weak (hysteresis)
        threshold is passed (all 0 where it was refused).
    refusal : str or None
        Why the threshold is not trusted (histogram not bimodal, no contrast), or None.
    """
    mask, refusal, _ = _binarize(image, method, options, values)
    return mask, refusal


def _binarize(image: np.ndarray, method: str, options: SegmentOptions | None,
              values: np.ndarray | None
              ) -> tuple[np.ndarray, str | None, tuple[int, int, int, int] | None]:
    """:func:`binarize`, and the box ``(u0, v0, width, height)`` around the mask's
    non-zero pixels (``cv2.boundingRect`` of it) where the thresholding gave it on the
    way, else None."""
    opts = options or SegmentOptions()
    if values is None:
        values = score_image(image, method, opts)
    every4 = None
    if method != "otsu" and values.ndim == 2 and values.dtype == np.uint8 \
            and values.size > 40000:  # (otsu_bimodality's every second pixel)
        every2, every4 = _histograms_2_4(values)
        threshold, eta, gap = _otsu_of(every2)
    else:
        threshold, eta, gap = otsu_bimodality(values)
    if method != "otsu":  # hysteresis: a weaker threshold, above the table's noise
        # the table's class (values up to Otsu's threshold) in every fourth pixel, by
        # its histogram
        if every4 is None:
            every4 = _histogram(values, 4)
        hist = every4[: int(threshold) + 1]
        count = float(hist.sum())
        levels = _LEVELS[: hist.size]
        mean0 = float(hist @ levels) / count if count else 0.0
        std0 = math.sqrt(float(hist @ (levels - mean0) ** 2) / count) if count else 0.0
        # the cable's edge lies half way between the two classes' means; Otsu's split
        # of a small bright class from a large dark one sits lower, widening the mask
        threshold = max(threshold, mean0 + 0.5 * gap)
        floor = mean0 + opts.noise_sigmas * std0 if count else 0.0
        low = max(opts.hysteresis * threshold, floor)
        strong = threshold if low < threshold else None
        threshold = min(low, threshold)
    else:
        strong = None
    if gap < opts.min_contrast:
        return (np.zeros(values.shape, np.uint8),
                f"{method}: no contrast (class means {gap:.1f} grey levels apart)", None)
    if eta < opts.min_eta:
        return (np.zeros(values.shape, np.uint8),
                f"{method}: {_NOT_BIMODAL} (eta {eta:.2f} < {opts.min_eta})", None)
    # weak pixels 128, strong ones 128 + 127 (see select_cable; strong ones are weak too)
    box = None
    # (an 8-bit threshold is cv2.threshold's: value > floor(threshold), so value >= the
    # level after it)
    weak = math.floor(threshold) + 1
    top = weak if strong is None else math.floor(strong) + 1
    if values.ndim == 2 and values.dtype == np.uint8 and values.size and max(weak, top) < 256:
        # (one pass: both thresholds, the count and the box)
        mask = np.empty(values.shape, np.uint8)
        count, u0, v0, u1, v1 = _threshold(values, max(weak, 0), max(top, 0), mask)
        upper = count / mask.size
        box = (u0, v0, u1 - u0, v1 - v0) if count else (0, 0, 0, 0)
        strong = None  # (in the mask already)
    else:
        _, mask = cv2.threshold(values, threshold, 255 if strong is None else 128,
                                cv2.THRESH_BINARY)
        upper = cv2.countNonZero(mask) / mask.size
    if method == "otsu" and upper > 0.5:  # the cable is the minority class
        mask = cv2.bitwise_not(mask)
        upper = 1.0 - upper
        box = None
    if upper > opts.max_foreground:
        return (np.zeros(values.shape, np.uint8),
                f"{method}: foreground covers {upper:.0%} of the image", None)
    if strong is not None:
        cv2.add(mask, cv2.threshold(values, strong, 127, cv2.THRESH_BINARY)[1], dst=mask)
    return mask, None, box


@njit(cache=True, nogil=True)
def _threshold(values: np.ndarray, weak: int, strong: int,
               mask: np.ndarray) -> tuple[int, int, int, int, int]:
    """``mask`` 128 where ``values`` reach ``weak``, 255 where they reach ``strong`` too,
    else 0 (both levels in [0, 255]); returns the count of non-zero pixels and their box
    ``u0, v0, u1, v1`` (ends excluded; all 0 where there are none).

    The mask in 8-bit lanes first, then its count and its columns' union from it (in
    one loop, the count's wider sum kept the row from vectorising).
    """
    h, w = values.shape
    lo, hi = _U8(weak), _U8(strong)
    columns = np.zeros(w, _U8)  # non-zero where a column holds a non-zero pixel
    count, v0, v1 = 0, h, 0
    for y in range(h):
        row, out = values[y], mask[y]
        for x in range(w):
            v = row[x]
            out[x] = _U8((_U8(128) if v >= lo else _U8(0)) + (_U8(127) if v >= hi else _U8(0)))
        n = _I32(0)
        for x in range(w):
            n += _I32(out[x] >> _U8(7))
        for x in range(w):
            columns[x] = _U8(columns[x] | out[x])
        if n:
            count += n
            v0 = min(v0, y)
            v1 = y + 1
    if not count:
        return 0, 0, 0, 0, 0
    u0, u1 = 0, w
    while not columns[u0]:
        u0 += 1
    while not columns[u1 - 1]:
        u1 -= 1
    return count, u0, v0, u1, v1


def _kernel(shape: tuple[int, ...], per_px: float) -> np.ndarray:
    return _ellipse_element(max(3, round(min(shape[:2]) * per_px) | 1))


@functools.lru_cache(maxsize=8)
def _ellipse_element(side: int) -> np.ndarray:
    """The elliptic structuring element of a side (read-only: shared between calls)."""
    element = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (side, side))
    element.setflags(write=False)
    return element


def _clean(mask: np.ndarray, kernel: np.ndarray,
           box: tuple[int, int, int, int] | None = None) -> tuple[int, int, int, int]:
    """Open, then close ``mask`` in place; returns a box ``(u0, v0, width, height)``
    outside which it is all zero. ``box``, where given, is ``cv2.boundingRect(mask)``.

    Both run on the box around the mask's non-zero pixels widened by twice the
    element's side, not on the whole picture: outside that box the mask is zero and
    stays zero (an opening never adds pixels; a closing adds them only within the
    element's reach of the pixels left), and a pixel within the element's reach of the
    box's side is zero before and after, so the box's own border handling changes
    nothing. The blobs of a thresholded score usually cover a fraction of the picture.
    """
    x0, y0, bw, bh = cv2.boundingRect(mask) if box is None else box
    if bw == 0 or bh == 0:
        return 0, 0, 0, 0
    margin = 2 * max(kernel.shape)
    h, w = mask.shape
    u0, v0 = max(0, x0 - margin), max(0, y0 - margin)
    u1, v1 = min(w, x0 + bw + margin), min(h, y0 + bh + margin)
    roi = mask[v0:v1, u0:u1]
    cv2.morphologyEx(roi, cv2.MORPH_OPEN, kernel, dst=roi)
    cv2.morphologyEx(roi, cv2.MORPH_CLOSE, kernel, dst=roi)
    return u0, v0, u1 - u0, v1 - v0


def _is_outline(image: np.ndarray, blob: np.ndarray, holes: list, width: float) -> bool:
    """Whether a ring-shaped blob is the outline of a larger object, not a cable loop.

    A background model keeps objects larger than its element, whose edges then stand
    out as thin rings. Inside a cable's loop lies the table, like outside the blob;
    inside an outline lies the object (holes less than two widths across, a plug's
    two-tone mask, are left out). The blob is an outline when its holes' mean
    colour differs from the colour around the blob near them (within the holes' extent
    again: light and shadow vary over the picture) by more than half the blob's own.
    """
    holes = [c for c in holes if cv2.contourArea(c) >= 4.0 * width * width]
    if not holes:
        return False
    filled = blob.copy()
    cv2.drawContours(filled, holes, -1, 1, thickness=cv2.FILLED)
    hole = (filled > 0) & (blob == 0)
    if hole.sum() < 16:
        return False
    around = cv2.dilate(filled, np.ones((5, 5), np.uint8)) > filled
    u0, v0, bw, bh = cv2.boundingRect(np.vstack(holes))
    near = np.zeros_like(around)
    near[max(0, v0 - bh):v0 + 2 * bh + 1, max(0, u0 - bw):u0 + 2 * bw + 1] = True
    if (around & near).sum() >= 16:
        around &= near
    if around.sum() < 16:
        return False
    c_hole = np.array(cv2.mean(image, hole.view(np.uint8))[:3])
    c_out = np.array(cv2.mean(image, around.view(np.uint8))[:3])
    c_blob = np.array(cv2.mean(image, blob)[:3])
    return float(np.max(np.abs(c_hole - c_out))) > 0.5 * float(np.max(np.abs(c_blob - c_out)))


def _is_slit(blob: np.ndarray, hole: np.ndarray, offset: tuple[int, int]) -> bool:
    """Whether a hole of a blob is at most two pixels thick (a 3x3 erosion clears it)."""
    u0, v0, bw, bh = cv2.boundingRect(hole)
    u0, v0 = u0 + offset[0], v0 + offset[1]
    inside = np.zeros((bh + 2, bw + 2), np.uint8)
    cv2.drawContours(inside, [hole], -1, 1, cv2.FILLED, offset=(offset[0] - u0 + 1,
                                                                 offset[1] - v0 + 1))
    region = blob[max(0, v0 - 1):v0 + bh + 1, max(0, u0 - 1):u0 + bw + 1]
    pad = (max(0, 1 - v0), max(0, 1 - u0))
    around = np.zeros_like(inside)
    around[pad[0]:pad[0] + region.shape[0], pad[1]:pad[1] + region.shape[1]] = region
    hole_px = inside & (around == 0)
    return not cv2.erode(hole_px, np.ones((3, 3), np.uint8)).any()


def _component(crop: np.ndarray, outer: np.ndarray, offset: tuple[int, int]) -> np.ndarray:
    """The pixels (1, else 0) of the blob of ``crop`` whose outer contour is ``outer``
    (``cv2.findContours``' coordinates; ``offset`` added gives ``crop``'s), in a view of
    a buffer one pixel wider on every side.

    The filled outer contour, less its holes' insides (their contours filled with 0,
    then drawn with 1), less what is 0 in ``crop``: that is the blob's 8-connected
    component of non-zero pixels (findContours' foreground connectivity). The filled
    contour holds the component and whatever its holes enclose; every non-zero pixel
    in it outside the component lies in a hole (background that separates it from the
    component and that the component encloses), and a hole's filled contour holds only
    the hole, what it encloses and its own boundary, which are the component's pixels
    drawn back. ``cv2.floodFill`` from a pixel of the contour fills that component
    alone, in a fraction of the time of the three polygon fills and the minimum.
    """
    fill = np.zeros((crop.shape[0] + 2, crop.shape[1] + 2), np.uint8)
    u, v = int(outer[0, 0, 0]) + offset[0], int(outer[0, 0, 1]) + offset[1]
    seed = int(crop[v, u])  # (non-zero: a contour runs through foreground pixels)
    # every non-zero level, 8-connected, into the buffer as 1, the crop left as it is
    cv2.floodFill(crop, fill, (u, v), 0, seed - 1, 255 - seed,
                  8 | cv2.FLOODFILL_MASK_ONLY | cv2.FLOODFILL_FIXED_RANGE | (1 << 8))
    return fill[1:-1, 1:-1]


def select_cable(mask: np.ndarray, options: SegmentOptions | None = None,
                 method: str = "", image: np.ndarray | None = None,
                 roi: tuple[int, int, int, int] | None = None) -> Segmentation | NoCable:
    """Choose the cable among the blobs of a binary mask: the longest elongated one.

    Each of the largest blobs (outer contours with their holes, ``cv2.findContours``)
    is measured by its contours: the total perimeter ``P`` and area ``A`` give the
    width ``2A/P``, the length ``P/2`` and the elongation ``P^2/(4A)`` (pi for a disc,
    length/width for a strip).

    Parameters
    ----------
    mask : ndarray of uint8, shape (H, W)
        Non-zero = foreground; a blob counts only where it holds a 255 pixel (weak
        pixels, 128, join a blob through hysteresis but cannot make one).
    options : SegmentOptions, optional
    method : str
        Recorded in the result.
    image : ndarray of uint8, shape (H, W, 3), optional
        Where given, ring-shaped blobs that outline a larger object (their holes are
        not of the table's colour) are refused.
    roi : (u0, v0, width, height), optional
        A box outside which ``mask`` is all zero (the contours are traced in it only:
        the same contours, in the same order, as over the whole picture).

    Returns
    -------
    Segmentation or NoCable
    """
    opts = options or SegmentOptions()
    h, w = mask.shape
    ru, rv, rw, rh = (0, 0, w, h) if roi is None else roi
    contours: tuple = ()
    if rw > 0 and rh > 0:
        # (any non-zero pixel is foreground to findContours, which leaves its input be)
        contours, hierarchy = cv2.findContours(mask[rv:rv + rh, ru:ru + rw], cv2.RETR_CCOMP,
                                               cv2.CHAIN_APPROX_NONE, offset=(ru, rv))
    if not contours:
        return NoCable("no foreground blob after binarisation")
    children: dict[int, list[int]] = {}
    outers = []
    for i, p in enumerate(hierarchy[0, :, 3].tolist()):
        if p >= 0:
            children.setdefault(p, []).append(i)
        else:
            outers.append(i)
    # pixel area of a blob: the polygon through the boundary pixels' centres misses
    # about half a pixel along the boundary
    polygon = np.array([cv2.contourArea(contours[i]) for i in range(len(contours))])
    lengths = np.array([cv2.arcLength(contours[i], True) for i in range(len(contours))])
    areas = {i: polygon[i] + 0.5 * lengths[i] + 1.0
             - sum(max(0.0, polygon[j] - 0.5 * lengths[j]) for j in children.get(int(i), []))
             for i in outers}
    order = sorted(areas, key=lambda i: -areas[i])[: opts.max_candidates]
    found = []  # (length, width, outer index, bbox)
    for i in order:
        area = areas[i]
        if area < 4 * opts.min_length_px:
            continue
        holes = children.get(i, [])
        perimeter = float(lengths[i] + sum(lengths[j] for j in holes))
        if perimeter <= 0:
            continue
        elongation = perimeter ** 2 / (4.0 * area)
        length = perimeter / 2.0
        if elongation < opts.min_elongation or length < opts.min_length_px:
            continue
        if 2.0 * area / perimeter > opts.max_width_per_px * min(h, w):
            continue
        u0, v0, bw, bh = cv2.boundingRect(contours[i])
        pu, pv = min(u0, 4), min(v0, 4)  # a margin for the ring around the blob
        u1, v1 = min(w, u0 + bw + 4), min(h, v0 + bh + 4)
        offset = (pu - u0, pv - v0)
        crop = mask[v0 - pv:v1, u0 - pu:u1]
        blob = _component(crop, contours[i], offset)
        hole_list = [contours[j] for j in holes]
        # (one pass over the box, no boolean gather of the blob's pixels)
        if cv2.minMaxLoc(crop, blob)[1] < 255:
            continue  # weak pixels only
        # an outline is a closed ring: its outer contour runs along its largest hole's;
        # a cable's loop is a small part of a contour that also runs along its tails
        ring = bool(holes) and max(lengths[j] for j in holes) >= 0.6 * lengths[i]
        if image is not None and hole_list and ring:
            shifted = [c + np.array(offset) for c in hole_list]
            if _is_outline(image[v0 - pv:v1, u0 - pu:u1], blob, shifted,
                           2.0 * area / perimeter):
                continue
        found.append((length, 2.0 * area / perimeter, i, (u0, v0, bw, bh),
                      (blob, u0 - pu, v0 - pv)))
    if not found:
        return NoCable(f"{method + ': ' if method else ''}no elongated blob "
                       f"(elongation >= {opts.min_elongation}, length >= "
                       f"{opts.min_length_px} px) among {len(outers)} blobs")
    found.sort(key=lambda f: -f[0])
    best = found[0]
    n_cables = 1 + sum(1 for f in found[1:] if f[0] >= opts.several_ratio * best[0])
    blob, bu, bv = best[4]
    length_px, width_px = float(best[0]), float(best[1])
    # slits in the mask along the cable (a highlight as bright as the table, in high
    # light): holes no more than two pixels thick (one 3x3 erosion removes them; table
    # seen through a loop or between crossing strands is thicker) are filled, and the
    # cable measured again
    holes = children.get(best[2], [])
    slits = [j for j in holes if _is_slit(blob, contours[j], (-bu, -bv))]
    if slits:
        cv2.drawContours(blob, [contours[j] for j in slits], -1, 1, cv2.FILLED,
                         offset=(-bu, -bv))
        kept = [j for j in holes if j not in slits]
        area = areas[best[2]] + sum(max(0.0, polygon[j] - 0.5 * lengths[j]) for j in slits)
        perimeter = float(lengths[best[2]] + sum(lengths[j] for j in kept))
        length_px, width_px = perimeter / 2.0, 2.0 * area / perimeter
    full = np.zeros((h, w), dtype=bool)
    full[bv:bv + blob.shape[0], bu:bu + blob.shape[1]] = blob.view(np.bool_)  # (0 or 1)
    return Segmentation(mask=full, contour=contours[best[2]][:, 0, :].astype(np.int32),
                        width_px=width_px, length_px=length_px, method=method,
                        n_cables=n_cables, bbox=best[3])


def blob_contrast(values: np.ndarray, mask: np.ndarray, step: int = 8) -> float:
    """How far a blob stands out from the table around it, in the table's own spread:
    the median score on the blob less the table's median, over 1.4826 times the table's
    median absolute deviation (its standard deviation, were it Gaussian) plus half a
    grey level; the table is every pixel off the blob. Read on every ``step``-th row
    and column.

    Otsu splits any histogram in two, and a textured table's grain or clouding then
    gives elongated blobs that stand out by 0.5-3.5 times the table's spread; a cable
    stands out by 5 (low light) to 300 times it. (A contrast ratio, not a difference:
    dim light scales the cable's contrast and the table's texture alike.)

    Parameters
    ----------
    values : ndarray of uint8, shape (H, W)
        The score image the mask was thresholded from (high on the cable).
    mask : ndarray of bool, shape (H, W)
    step : int
        The reading's stride, pixels.

    Returns
    -------
    float
        ``inf`` where no table pixel is left.
    """
    blob, table, spread = _blob_levels(values, mask, step)
    return (blob - table) / spread if math.isfinite(table) else math.inf


def _blob_levels(values: np.ndarray, mask: np.ndarray, step: int
                 ) -> tuple[float, float, float]:
    """:func:`blob_contrast`'s parts: the blob's median score, the table's, and the
    table's spread (1.4826 MAD + 0.5); the table's two are ``inf`` where no table pixel is
    left."""
    if values.dtype != np.uint8:
        values = np.clip(np.nan_to_num(values), 0, 255).astype(np.uint8)
    mask = np.ascontiguousarray(mask, dtype=bool)
    return _levels_kernel(np.ascontiguousarray(values), mask.view(np.uint8), step)


@njit(cache=True, nogil=True)
def _levels_kernel(values: np.ndarray, mask: np.ndarray, step: int
                   ) -> tuple[float, float, float]:
    """:func:`_blob_levels` of an 8-bit score image and a 0/1 mask: medians from 256-bin
    histograms of every ``step``-th pixel (from ``step // 2``) on and off the mask (of
    every pixel on it where none of those is: a blob thinner than the stride), as
    ``np.median`` gives them, and the table's spread from the histogram of its
    deviations from its median.

    Compiled: one pass for both histograms, where three masked ``cv2.calcHist`` calls, a
    mask comparison and a sort of the 256 deviations took some 80 us.
    """
    on = np.zeros(256, np.int64)
    off = np.zeros(256, np.int64)
    h, w = values.shape
    for v in range(step // 2, h, step):
        for u in range(step // 2, w, step):
            if mask[v, u]:
                on[values[v, u]] += 1
            else:
                off[values[v, u]] += 1
    n_on = n_off = 0
    for level in range(256):  # (loops: array reductions compile for long)
        n_on += on[level]
        n_off += off[level]
    if n_on == 0:
        for v in range(h):
            for u in range(w):
                if mask[v, u]:
                    on[values[v, u]] += 1
    lo, hi = _middle_ranks(on)
    blob = 0.5 * (float(lo) + float(hi))
    if n_off == 0:
        return blob, math.inf, math.inf
    lo, hi = _middle_ranks(off)
    level = 0.5 * (float(lo) + float(hi))
    # the deviations |i - level| in increasing order (ties in any order: equal values),
    # walking out from the level both ways
    dev = np.empty(256)
    dev_counts = np.empty(256, np.int64)
    lo, hi = math.floor(level), math.floor(level) + 1
    for m in range(256):
        if hi > 255 or (lo >= 0 and level - lo <= hi - level):
            dev[m], dev_counts[m] = level - lo, off[lo]
            lo -= 1
        else:
            dev[m], dev_counts[m] = hi - level, off[hi]
            hi += 1
    return blob, level, 1.4826 * _weighted_median(dev, dev_counts) + 0.5


@njit(cache=True, nogil=True)
def _middle_ranks(counts: np.ndarray) -> tuple[int, int]:
    """The entries of a histogram where its running count first passes ranks
    ``(n - 1) // 2`` and ``n // 2``: the two middle values' (one twice for odd ``n``)."""
    n = 0
    for c in range(len(counts)):
        n += counts[c]
    lo = hi = -1
    total = 0
    for i in range(len(counts)):
        total += counts[i]
        if lo < 0 and total > (n - 1) // 2:
            lo = i
        if total > n // 2:
            hi = i
            break
    return lo, hi


@njit(cache=True, nogil=True)
def _weighted_median(values: np.ndarray, counts: np.ndarray) -> float:
    """The median of sorted ``values`` each repeated ``counts`` times, as np.median gives
    it: the mean of the two middle ones where their number is even."""
    lo, hi = _middle_ranks(counts)
    return 0.5 * (values[lo] + values[hi])


def edge_sharpness(values: np.ndarray, contour: np.ndarray, step: float,
                   stride: int = 4) -> float:
    """How sharp a blob's outline is: the median, over its outline, of the steepest
    slope of the score within 2 px (Sobel, per pixel), over the blob's step in score
    above the table (``step``). Read at every ``stride``-th point of ``contour``.

    An object's edge is a step blurred by the optics: a step blurred by a Gaussian of
    sigma 1, 1.5 and 2 px reads 0.32, 0.24 and 0.19 (0.5 for none). The bench's cables
    read 0.23-0.64, the real photos' 0.30-0.37; the outline of a table's clouding
    under strong light, or a shadow's soft rim, rises over many pixels: 0.05-0.31 on
    the bench's bare tables.

    Parameters
    ----------
    values : ndarray of uint8, shape (H, W)
        The score image (high on the cable).
    contour : ndarray of int, shape (N, 2)
        The blob's outline, ``uv``.
    step : float
        The blob's score above the table's.

    Returns
    -------
    float
        ``inf`` for an empty contour or a step of at most one grey level.
    """
    if len(contour) == 0 or not step > 1.0:
        return math.inf
    pts = np.ascontiguousarray(contour[::max(1, int(stride))], dtype=np.int64)
    return median(_outline_slopes(np.ascontiguousarray(values), pts)) / step


@njit(cache=True)
def _outline_slopes(values: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Per point ``(u, v)``, the largest Sobel gradient magnitude (divided by 8: grey
    levels per pixel) of ``values`` within 2 px (a 5x5 square, cut to the picture;
    the Sobel stencil's pixels clamped to it).

    Compiled: Sobel, magnitude and a 5x5 maximum over the blob's box took some 160 us
    on the bench's cables (OpenCV, one thread); this reads a few hundred points' squares.
    """
    h, w = values.shape
    out = np.zeros(len(pts))
    for k in range(len(pts)):
        u0, v0 = pts[k, 0], pts[k, 1]
        best = 0
        for v in range(max(v0 - 2, 0), min(v0 + 3, h)):
            vm, vp = max(v - 1, 0), min(v + 1, h - 1)
            for u in range(max(u0 - 2, 0), min(u0 + 3, w)):
                um, up = max(u - 1, 0), min(u + 1, w - 1)
                a, b = np.int32(values[vm, um]), np.int32(values[vm, up])
                c, d = np.int32(values[vp, um]), np.int32(values[vp, up])
                gx = b - a + d - c + 2 * (np.int32(values[v, up]) - np.int32(values[v, um]))
                gy = c - a + d - b + 2 * (np.int32(values[vp, u]) - np.int32(values[vm, u]))
                g = gx * gx + gy * gy
                if g > best:
                    best = g
        out[k] = math.sqrt(best) / 8.0
    return out


def _texture_refusal(values: np.ndarray, blob: Segmentation, opts: SegmentOptions,
                     shape: tuple[int, ...]) -> str | None:
    """Why the blob kept is the table itself, not a cable (``None``: it may be one):
    it stands out from the table by too little of the table's own spread
    (:func:`blob_contrast`), or its outline rises too softly for an object's edge
    (:func:`edge_sharpness`; the least sharpness scales down with pictures larger than
    640x480, whose blur spans more pixels)."""
    if opts.min_contrast_to_texture <= 0.0 and opts.min_edge_sharpness <= 0.0:
        return None
    level, table, spread = _blob_levels(values, blob.mask, 8)
    if not math.isfinite(table):
        return None
    contrast = (level - table) / spread
    if contrast < opts.min_contrast_to_texture:
        return (f"the blob kept stands out from the table by {contrast:.1f} times the "
                f"table's own spread (needs {opts.min_contrast_to_texture:g}): its grain "
                f"or clouding, not a cable")
    least = opts.min_edge_sharpness * min(1.0, math.sqrt(640 * 480 / (shape[0] * shape[1])))
    if least > 0.0:
        sharp = edge_sharpness(values, blob.contour, level - table)
        if sharp < least:
            return (f"the blob kept has an outline as soft as the table's clouding or a "
                    f"shadow's rim (edge sharpness {sharp:.2f}, needs {least:.2f}), not "
                    f"an object's edge")
    return None


def segment_cable(image: np.ndarray,
                  options: SegmentOptions | None = None) -> Segmentation | NoCable:
    """Stage 1 of the pipeline: the cable's mask and contour in a colour image.

    Tries the binarisations of ``options.methods`` in turn (:func:`binarize`), by default
    Otsu on the residue against a smooth background model, then on the colour distance
    from the median colour, then on the grey image, moving on where the histogram is not
    bimodal or no elongated blob comes out. (Grey alone, the paper's choice, loses a
    cable as grey as its table and a plug darker than the table under a cable lighter
    than it.) Then it cleans the mask with an opening and a closing whose size follows
    the image size, and keeps the longest elongated blob (:func:`select_cable`).
    Where every binarisation failed and the background residue was refused only for its
    Otsu eta, just under ``min_eta`` (down to ``thin_cable_eta``), its split is taken once
    more for a blob at least ``thin_cable_length_per_px`` times the shorter side long: a
    thin cable on a strongly clouded table.

    Parameters
    ----------
    image : ndarray of shape (H, W, 3), (H, W, 4) or (H, W)
        BGR, BGRA or grey (see :func:`as_bgr_uint8`).
    options : SegmentOptions, optional

    Returns
    -------
    Segmentation or NoCable
        ``NoCable`` carries every refusal in its reason.
    """
    opts = options or SegmentOptions()
    bgr = as_bgr_uint8(image)
    if min(bgr.shape[:2]) < 16:
        return NoCable(f"image too small ({bgr.shape[1]}x{bgr.shape[0]} px, "
                       "need at least 16 px a side)")
    kernel = _kernel(bgr.shape, opts.morph_per_px)
    reasons = []
    model = None  # the background model and its residue, once computed
    for method in opts.methods:
        if method == "background":
            model = _background_values(bgr, opts)
        found = _segment_by(bgr, method, opts, kernel, model)
        if isinstance(found, Segmentation):
            return found
        reasons.append(found)
    if model is not None and opts.thin_cable_eta < opts.min_eta and \
            reasons[opts.methods.index("background")].startswith(
                f"background: {_NOT_BIMODAL}"):
        # a thin cable covers too few pixels to make the residue's histogram bimodal on
        # a strongly clouded table (Otsu's eta 0.48-0.53 at 0.7-1 % of the picture), yet
        # its split is right: taken at a lower eta where every other binarisation failed,
        # for a blob as long as a cable across the picture (a shadow's rim or a patch of
        # clouding that passes there is short) that passes the checks against the table
        relaxed = replace(opts, min_eta=opts.thin_cable_eta)
        found = _segment_by(bgr, "background", relaxed, kernel, model)
        least = opts.thin_cable_length_per_px * min(bgr.shape[:2])
        if isinstance(found, Segmentation) and found.length_px >= least:
            return found
        reasons.append("thin-cable retry (eta >= "
                       f"{opts.thin_cable_eta:g}): " + (
                           f"the blob is {found.length_px:.0f} px long (needs {least:.0f})"
                           if isinstance(found, Segmentation) else found))
    return NoCable("; ".join(reasons))


# the refusal of a histogram whose Otsu eta is below the least (after the method's name)
_NOT_BIMODAL = "histogram not bimodal"


def _background_values(bgr: np.ndarray, opts: SegmentOptions
                       ) -> tuple[_BackgroundModel, np.ndarray]:
    """The background model of a picture and its residue, the "background" score."""
    parts = _background_model(bgr, opts.background_scale, opts.background_kernel_per_px,
                              False)
    return parts, _background_residue(bgr, parts, opts.max_shade_gain, opts.shade_knee,
                                      smooth=True)


def _segment_by(bgr: np.ndarray, method: str, opts: SegmentOptions, kernel: np.ndarray,
                model: tuple[_BackgroundModel, np.ndarray] | None) -> Segmentation | str:
    """One binarisation of :func:`segment_cable`: the cable it gives, or why none
    (``model``: :func:`_background_values`, for the "background" method)."""
    parts = None
    if method == "background":
        parts, values = model
    else:
        values = score_image(bgr, method, opts)
    mask, refusal, box = _binarize(bgr, method, opts, values)
    if refusal is not None:
        return refusal
    if parts is not None:
        # (gaps at least twice the cleaning element across: a thinner one closes)
        gaps = table_gaps(bgr, mask, parts, opts.gap_share, opts.gap_element_factor,
                          _kernel(bgr.shape, 2.0 * opts.morph_per_px).shape[0], box)
        if gaps is not None:
            (u0, v0, gw, gh), where = gaps
            mask[v0:v0 + gh, u0:u0 + gw][where] = 0
            box = None  # (the mask's box may have shrunk)
    roi = _clean(mask, kernel, box)
    result = select_cable(mask, opts, method, bgr, roi)
    if result and method == "background" and \
            result.length_px < opts.recheck_length_per_px * min(bgr.shape[:2]):
        other_values = cv2.GaussianBlur(background_score(
            bgr, opts.background_scale, opts.background_kernel_per_px, flip=True,
            max_shade_gain=opts.max_shade_gain, shade_knee=opts.shade_knee), (3, 3), 0)
        other, refused = binarize(bgr, method, opts, other_values)
        if refused is None:
            other_roi = _clean(other, kernel)
            alt = select_cable(other, opts, method, bgr, other_roi)
            # clearly longer, not merely a fatter outline of the same cable
            if alt and alt.length_px > 1.5 * result.length_px:
                result, values = alt, other_values
    if not result:
        return result.reason
    if method == "otsu":  # the cable's contrast, whatever its polarity
        level = float(np.median(values[::4, ::4]))
        values = cv2.absdiff(values, level)
    refusal = _texture_refusal(values, result, opts, bgr.shape)
    if refusal is not None:
        return f"{method}: {refusal}"
    # (the fields as they are, not through dataclasses.replace's introspection)
    return Segmentation(result.mask, result.contour, result.width_px, result.length_px,
                        result.method, result.n_cables, result.bbox, values)
