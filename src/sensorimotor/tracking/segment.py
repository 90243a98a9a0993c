"""Dart segmentation: HSV pixel classes, the Bayer-artefact filter and the integral-image search.

The stages follow Linderoth et al., "Vision Based Tracker for Dart-Catching Robot" (Sec. 3):

1. :func:`classify_hsv` - a pixel is a dart pixel when its hue lies in a band, its
   saturation above a floor and its value in a range.
2. :func:`filter_bayer_artefacts` - keep only dart pixels at the centre of a 3x3 box with
   at least 7 of 9 dart pixels (isolated colour fringes from demosaicing disappear).
3. :func:`integral_image` and :func:`recursive_search` - a rectangle holding fewer dart
   pixels than a dart needs is discarded, otherwise it is split in half and each half
   examined.
4. :func:`select_darts` - the dart position is the centre of the 5x5 box holding the most
   dart pixels; tied boxes are averaged (centre of gravity of the tied centres). This
   toolkit keeps going after the first dart (several darts per frame) by suppressing a
   disc around each found dart.

:func:`detect_darts` chains them for one colour or raw Bayer frame, on the full frame or
inside a region of interest (ROI mode, the paper's proposal for speed).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import cv2
import numpy as np
from numpy.typing import NDArray

__all__ = [
    "BAYER_PATTERNS",
    "Detections",
    "SegmentOptions",
    "box_counts",
    "classify_hsv",
    "demosaic",
    "detect_darts",
    "exhaustive_candidates",
    "filter_bayer_artefacts",
    "integral_image",
    "rect_sums",
    "recursive_candidates",
    "recursive_search",
    "scan_candidates",
    "segment_mask",
    "segment_window",
    "select_darts",
]

# OpenCV's demosaicing codes by the colour order of the top-left 2x2 block, row by row
# (``"BGGR"``: blue at (0, 0), green at (0, 1) and (1, 0), red at (1, 1)).
BAYER_PATTERNS = {
    "BGGR": cv2.COLOR_BayerRG2BGR,
    "RGGB": cv2.COLOR_BayerBG2BGR,
    "GBRG": cv2.COLOR_BayerGR2BGR,
    "GRBG": cv2.COLOR_BayerGB2BGR,
}


@dataclass(frozen=True)
class SegmentOptions:
    """Thresholds of the segmentation (Linderoth et al., Sec. 3)."""

    hue_deg: tuple[float, float] = (2.0, 40.0)  # hue band of the dart [deg, 0..360]; lo > hi wraps
    saturation_min: float = 0.55  # lowest saturation of a dart pixel, fraction of full scale
    value_range: tuple[float, float] = (0.30, 1.0)  # value (brightness) band, fractions
    min_neighbours: int = 7  # Bayer filter: dart pixels needed in the 3x3 box (of 9)
    box_px: int = 5  # side of the box whose dart-pixel count locates a dart [px]
    min_box_count: int = 8  # fewest dart pixels in the best box for a dart [pixels]
    search: str = "scan"  # "scan": every box counted by one SIMD box filter pass;
    # "recursive": the paper's subdivision of the integral image (same darts; measured
    # slower here, where the HSV conversion already touches every pixel: bench tracking)
    leaf_px: int = 64  # the subdivision stops at rectangles this small [px]
    tile_px: int = 128  # the subdivision starts from tiles this large (0: the whole image) [px]
    max_darts: int = 24  # most darts reported per frame
    separation_px: float = 16.0  # darts closer than this are one dart [px]
    valley_ratio: float = 0.5  # ... unless the box counts between them fall below this
    # fraction of the smaller of their counts (two blobs, e.g. overlapping darts)
    bayer_pattern: str | None = None  # raw frames: colour order of the top-left 2x2 block

    def __post_init__(self) -> None:
        lo, hi = self.hue_deg
        if not (0 <= lo <= 360 and 0 <= hi <= 360):
            raise ValueError(f"hue_deg: expected angles in [0, 360], got {self.hue_deg}")
        if not 0 <= self.saturation_min <= 1:
            raise ValueError(f"saturation_min: expected a fraction, got {self.saturation_min}")
        vlo, vhi = self.value_range
        if not 0 <= vlo <= vhi <= 1:
            raise ValueError(f"value_range: expected 0 <= lo <= hi <= 1, got {self.value_range}")
        if not 1 <= self.min_neighbours <= 9:
            raise ValueError(f"min_neighbours: expected 1..9, got {self.min_neighbours}")
        if self.box_px < 1 or self.box_px % 2 == 0:
            raise ValueError(f"box_px: expected an odd size >= 1, got {self.box_px}")
        if not 1 <= self.min_box_count <= self.box_px ** 2:
            raise ValueError(f"min_box_count: expected 1..{self.box_px ** 2}, "
                             f"got {self.min_box_count}")
        if self.search not in ("recursive", "scan"):
            raise ValueError(f"search: expected 'recursive' or 'scan', got {self.search!r}")
        if self.leaf_px < 2 * self.box_px:
            raise ValueError(f"leaf_px: expected >= 2 * box_px = {2 * self.box_px}, "
                             f"got {self.leaf_px}")
        if self.tile_px and self.tile_px < self.leaf_px:
            raise ValueError(f"tile_px: expected 0 or >= leaf_px, got {self.tile_px}")
        if self.max_darts < 1:
            raise ValueError(f"max_darts: expected >= 1, got {self.max_darts}")
        if self.separation_px < 0:
            raise ValueError(f"separation_px: expected >= 0, got {self.separation_px}")
        if not 0 <= self.valley_ratio <= 1:
            raise ValueError(f"valley_ratio: expected in [0, 1], got {self.valley_ratio}")
        if self.bayer_pattern is not None and self.bayer_pattern not in BAYER_PATTERNS:
            raise ValueError(f"bayer_pattern: expected one of {sorted(BAYER_PATTERNS)}, "
                             f"got {self.bayer_pattern!r}")

    @cached_property
    def hsv_bounds(self) -> tuple[tuple[int, int, int], tuple[int, int, int], bool]:
        """OpenCV HSV bounds (hue in 0..179): ``(low, high, wraps)`` (computed once)."""
        lo, hi = self.hue_deg
        s = int(np.ceil(self.saturation_min * 255))
        v0 = int(np.ceil(self.value_range[0] * 255))
        v1 = int(np.floor(self.value_range[1] * 255))
        return (int(np.ceil(lo / 2)), s, v0), (int(np.floor(hi / 2)), 255, v1), lo > hi


@dataclass(frozen=True)
class Detections:
    """The darts found in one frame.

    Attributes
    ----------
    uv : ndarray of shape (K, 2)
        Dart positions (column, row) in full-frame pixels; K may be 0.
    count : ndarray of shape (K,)
        Dart pixels in each dart's best box.
    mask : ndarray of shape (h, w), uint8
        The filtered dart-pixel mask (0/1) of the analysed region.
    offset : tuple of int
        (column, row) of the analysed region's top-left pixel in the full frame.
    """

    uv: NDArray[np.float64]
    count: NDArray[np.int64]
    mask: NDArray[np.uint8]
    offset: tuple[int, int] = (0, 0)

    def __post_init__(self) -> None:
        uv = np.asarray(self.uv, dtype=np.float64).reshape(-1, 2)
        count = np.asarray(self.count, dtype=np.int64).ravel()
        if count.shape[0] != uv.shape[0]:
            raise ValueError(f"count: expected {uv.shape[0]} values, got {count.shape[0]}")
        object.__setattr__(self, "uv", uv)
        object.__setattr__(self, "count", count)

    def __len__(self) -> int:
        return self.uv.shape[0]


def demosaic(raw: NDArray[np.uint8], pattern: str) -> NDArray[np.uint8]:
    """Colour (H, W, 3) BGR from a raw Bayer frame (H, W) with OpenCV's bilinear demosaicing."""
    if pattern not in BAYER_PATTERNS:
        raise ValueError(f"pattern: expected one of {sorted(BAYER_PATTERNS)}, got {pattern!r}")
    raw = np.asarray(raw)
    if raw.ndim != 2:
        raise ValueError(f"raw: expected a single-channel (H, W) frame, got shape {raw.shape}")
    return cv2.cvtColor(raw, BAYER_PATTERNS[pattern])


def classify_hsv(image_bgr: NDArray[np.uint8], options: SegmentOptions = SegmentOptions()
                 ) -> NDArray[np.uint8]:
    """Dart pixels (0/1 mask of shape (H, W)) of a BGR image (H, W, 3) by HSV thresholds."""
    image = np.asarray(image_bgr)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ValueError(f"image_bgr: expected uint8 (H, W, 3), got {image.dtype} {image.shape}")
    h, w = image.shape[:2]
    # OpenCV converts the end of every row outside its SIMD loop, at ~0.3 us a row: on
    # ROI windows that is most of the time (17 against 5 us at 49x49), so the pixels go
    # through as one row. Both steps are per pixel: the result is the same.
    flat = np.ascontiguousarray(image).reshape(1, h * w, 3)
    return hsv_mask(cv2.cvtColor(flat, cv2.COLOR_BGR2HSV), options).reshape(h, w)


def hsv_mask(hsv: NDArray[np.uint8], options: SegmentOptions) -> NDArray[np.uint8]:
    """The 0/1 dart mask of an OpenCV HSV image (hue in 0..179)."""
    (h0, s, v0), (h1, _, v1), wraps = options.hsv_bounds
    if wraps:  # the band wraps through red
        mask = cv2.inRange(hsv, (h0, s, v0), (180, 255, v1))
        mask |= cv2.inRange(hsv, (0, s, v0), (h1, 255, v1))
    elif hsv.shape[0] * hsv.shape[1] >= 16384:
        # On large frames three single-channel tests beat OpenCV's 3-channel inRange
        # (about 0.16 against 0.19 ms at 640x480); on small ones the extra calls cost more.
        hue, sat, val = cv2.split(hsv)
        mask = cv2.inRange(hue, h0, h1)
        mask &= cv2.inRange(sat, s, 255)
        mask &= cv2.inRange(val, v0, v1)
    else:
        mask = cv2.inRange(hsv, (h0, s, v0), (h1, 255, v1))
    return cv2.threshold(mask, 0, 1, cv2.THRESH_BINARY)[1]


def filter_bayer_artefacts(mask: NDArray[np.uint8], min_neighbours: int = 7
                           ) -> NDArray[np.uint8]:
    """Keep dart pixels at the centre of a 3x3 box with ``min_neighbours`` dart pixels.

    Parameters
    ----------
    mask : ndarray of shape (H, W), uint8 0/1
    min_neighbours : int
        Dart pixels needed among the 9 of the box (the centre included); outside the
        image counts as background.
    """
    mask = np.ascontiguousarray(mask, dtype=np.uint8)
    counts = cv2.boxFilter(mask, cv2.CV_8U, (3, 3), normalize=False,
                           borderType=cv2.BORDER_CONSTANT)
    keep = cv2.threshold(counts, min_neighbours - 1, 1, cv2.THRESH_BINARY)[1]
    return cv2.bitwise_and(keep, mask)


def segment_mask(image: NDArray[np.uint8], options: SegmentOptions = SegmentOptions()
                 ) -> NDArray[np.uint8]:
    """Stages 1-2: the filtered 0/1 dart mask of a BGR (H, W, 3) or raw Bayer (H, W) frame."""
    return _segment(image, options)[0]


def _segment(image: NDArray[np.uint8], options: SegmentOptions
             ) -> tuple[NDArray[np.uint8], tuple[int, int, int, int]]:
    """:func:`segment_mask` and the bounding box (x, y, w, h) of its dart pixels (w = 0:
    none).

    The Bayer filter runs on the box of the classified pixels only (on a whole 640x480
    frame its 3x3 box filter and the 5x5 box scan after it took about half as long as the
    HSV classification, where a dart covers a few hundred pixels): outside that box every
    pixel is background, which is what the filter's constant border assumes, so the mask
    is the one of the whole region."""
    image = np.asarray(image)
    if image.ndim == 2:
        if options.bayer_pattern is None:
            raise ValueError("image: a single-channel frame needs options.bayer_pattern")
        image = demosaic(image, options.bayer_pattern)
    mask = classify_hsv(image, options)
    x0, y0, w, h = cv2.boundingRect(mask)
    if not w:
        return mask, (0, 0, 0, 0)
    kept = filter_bayer_artefacts(mask[y0:y0 + h, x0:x0 + w], options.min_neighbours)
    out = np.zeros_like(mask)
    out[y0:y0 + h, x0:x0 + w] = kept
    x, y, w, h = cv2.boundingRect(kept)
    return out, ((x + x0, y + y0, w, h) if w else (0, 0, 0, 0))


def integral_image(mask: NDArray[np.uint8]) -> NDArray[np.int32]:
    """Summed-area table (H + 1, W + 1): ``ii[r, c]`` = dart pixels above and left of (r, c)."""
    return cv2.integral(np.ascontiguousarray(mask, dtype=np.uint8), sdepth=cv2.CV_32S)


def rect_sums(ii: NDArray[np.int32], rects: NDArray[np.int64]) -> NDArray[np.int64]:
    """Dart pixels in rectangles ``(x0, y0, x1, y1)`` (N, 4), end exclusive, from ``ii``."""
    x0, y0, x1, y1 = rects.T
    return (ii[y1, x1].astype(np.int64) - ii[y0, x1] - ii[y1, x0] + ii[y0, x0])


def box_counts(ii: NDArray[np.int32], box_px: int = 5) -> NDArray[np.int32]:
    """Dart pixels of every ``box_px`` box, indexed by its top-left pixel: (H-b+1, W-b+1)."""
    b = box_px
    return ii[b:, b:] - ii[:-b, b:] - ii[b:, :-b] + ii[:-b, :-b]


@lru_cache(maxsize=64)
def _tiles(w: int, h: int, tile: int, overlap: int) -> NDArray[np.int64]:
    """Rectangles of about ``tile`` pixels covering (w, h), overlapping by ``overlap``
    (cached and read-only)."""
    def cuts(n):
        k = max(1, int(np.ceil(n / tile)))
        starts = (np.arange(k) * n) // k
        ends = np.minimum(np.append(starts[1:] + overlap, n), n)
        return starts, ends

    xs, xe = cuts(w)
    ys, ye = cuts(h)
    gx0, gy0 = np.meshgrid(xs, ys)
    gx1, gy1 = np.meshgrid(xe, ye)
    out = np.stack([gx0.ravel(), gy0.ravel(), gx1.ravel(), gy1.ravel()], axis=1).astype(
        np.int64)
    out.setflags(write=False)
    return out


def recursive_search(ii: NDArray[np.int32], min_count: int, box_px: int = 5,
                     leaf_px: int = 24, tile_px: int = 0) -> NDArray[np.int64]:
    """The recursive binary subdivision of the image (Linderoth et al., Sec. 3.3).

    A rectangle holding fewer than ``min_count`` dart pixels cannot hold a box of
    ``min_count`` and is discarded; otherwise it is halved along its longer side, the
    halves overlapping by ``box_px - 1`` pixels so that every box lies whole in one half.
    The recursion runs breadth-first on arrays of rectangles and stops at rectangles no
    longer than ``leaf_px``. With ``tile_px`` > 0 it starts from a grid of overlapping tiles
    of that size instead of the whole image (the first levels, done at once).

    Returns
    -------
    ndarray of shape (N, 4)
        The surviving leaf rectangles ``(x0, y0, x1, y1)``, end exclusive.
    """
    h, w = ii.shape[0] - 1, ii.shape[1] - 1
    if h < box_px or w < box_px:
        return np.zeros((0, 4), dtype=np.int64)
    overlap = box_px - 1
    if tile_px > 0:
        rects = _tiles(w, h, tile_px, overlap)
    else:
        rects = np.array([[0, 0, w, h]], dtype=np.int64)
    leaves = []
    while rects.shape[0]:
        rects = rects[rect_sums(ii, rects) >= min_count]
        width = rects[:, 2] - rects[:, 0]
        height = rects[:, 3] - rects[:, 1]
        small = np.maximum(width, height) <= leaf_px
        leaves.append(rects[small])
        rects, width, height = rects[~small], width[~small], height[~small]
        if not rects.shape[0]:
            break
        split_x = width >= height
        mid = np.where(split_x, rects[:, 0] + width // 2, rects[:, 1] + height // 2)
        first = rects.copy()
        second = rects.copy()
        first[split_x, 2] = np.minimum(mid[split_x] + overlap, rects[split_x, 2])
        second[split_x, 0] = mid[split_x]
        sy = ~split_x
        first[sy, 3] = np.minimum(mid[sy] + overlap, rects[sy, 3])
        second[sy, 1] = mid[sy]
        rects = np.concatenate([first, second])
    return np.concatenate(leaves) if leaves else np.zeros((0, 4), dtype=np.int64)


def recursive_candidates(ii: NDArray[np.int32], options: SegmentOptions
                         ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Every box inside a surviving leaf: (top-left (K, 2) as (col, row), counts (K,)),
    sorted by raster order, restricted to counts >= ``options.min_box_count``.

    Leaves overlap by ``box_px - 1`` pixels, so the top-left positions of the boxes they
    hold are disjoint: each box is counted once, from four slices of the integral image.
    """
    b = options.box_px
    leaves = recursive_search(ii, options.min_box_count, b, options.leaf_px, options.tile_px)
    width_b = ii.shape[1] - b  # boxes per row
    xs_all, ys_all, cs_all = [], [], []
    for x0, y0, x1, y1 in leaves.tolist():
        blk = ii[y0:y1 + 1, x0:x1 + 1]
        counts = blk[b:, b:] - blk[:-b, b:] - blk[b:, :-b] + blk[:-b, :-b]
        ys, xs = np.nonzero(counts >= options.min_box_count)
        if xs.size:
            xs_all.append(xs + x0)
            ys_all.append(ys + y0)
            cs_all.append(counts[ys, xs])
    if not xs_all:
        return np.zeros((0, 2), dtype=np.int64), np.zeros(0, dtype=np.int64)
    xs = np.concatenate(xs_all)
    ys = np.concatenate(ys_all)
    cs = np.concatenate(cs_all).astype(np.int64)
    order = np.argsort(ys * width_b + xs, kind="stable")
    return np.stack([xs[order], ys[order]], axis=1).astype(np.int64), cs[order]


def box_counts_at(ii: NDArray[np.int32], xs: NDArray[np.int64], ys: NDArray[np.int64],
                  box_px: int) -> NDArray[np.int64]:
    """Counts of the boxes with top-left pixels (xs, ys)."""
    b = box_px
    return (ii[ys + b, xs + b].astype(np.int64) - ii[ys, xs + b] - ii[ys + b, xs]
            + ii[ys, xs])


def exhaustive_candidates(ii: NDArray[np.int32], options: SegmentOptions
                          ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The same as :func:`recursive_candidates` by scanning every box (the reference)."""
    counts = box_counts(ii, options.box_px)
    ys, xs = np.nonzero(counts >= options.min_box_count)
    return np.stack([xs, ys], axis=1).astype(np.int64), counts[ys, xs].astype(np.int64)


def scan_candidates(mask: NDArray[np.uint8], options: SegmentOptions
                    ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.uint8]]:
    """Every box counted by one box filter over the mask (the ``"scan"`` search).

    The same boxes and counts as :func:`exhaustive_candidates`, from one SIMD pass of
    OpenCV's box filter instead of four slices of the integral image (about 12 times
    faster at 640x480; with NumPy it also beats the recursive search, whose bookkeeping
    costs more than the pixels it skips).

    Returns
    -------
    top_left : ndarray of shape (K, 2)
        (column, row) of each box with at least ``options.min_box_count`` dart pixels,
        raster order.
    counts : ndarray of shape (K,)
    grid : ndarray of shape (H - b + 1, W - b + 1)
        The count of every box by its top-left pixel, 0 below ``options.min_box_count``
        (what :func:`select_darts` takes as ``grid``).
    """
    b = options.box_px
    h, w = mask.shape[:2]
    if h < b or w < b:
        return (np.zeros((0, 2), dtype=np.int64), np.zeros(0, dtype=np.int64),
                np.zeros((max(0, h - b + 1), max(0, w - b + 1)), dtype=np.uint8))
    r = b // 2
    depth = cv2.CV_8U if b * b <= 255 else cv2.CV_16U
    full = cv2.boxFilter(np.ascontiguousarray(mask, dtype=np.uint8), depth, (b, b),
                         normalize=False, borderType=cv2.BORDER_CONSTANT)
    # the box with top-left (row, col) is centred on (row + r, col + r)
    grid = cv2.threshold(full[r:h - r, r:w - r], options.min_box_count - 1, 0,
                         cv2.THRESH_TOZERO)[1]
    points = cv2.findNonZero(grid)
    if points is None or not len(points):
        return np.zeros((0, 2), dtype=np.int64), np.zeros(0, dtype=np.int64), grid
    tl = points.reshape(-1, 2).astype(np.int64)
    return tl, grid[tl[:, 1], tl[:, 0]].astype(np.int64), grid


_KERNEL3 = np.ones((3, 3), np.uint8)


@lru_cache(maxsize=8)
def _valley_steps(n: int) -> NDArray[np.float64]:
    """The interior sample fractions of a line cut into ``n - 1`` pieces (read-only)."""
    steps = np.linspace(0.0, 1.0, n)[1:-1]
    steps.setflags(write=False)
    return steps


def select_darts(top_left: NDArray[np.int64], counts: NDArray[np.int64],
                 options: SegmentOptions, grid: NDArray | None = None,
                 grid_origin: tuple[int, int] = (0, 0)
                 ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The darts among candidate boxes (raster order), best first.

    The best box (most dart pixels; the first in raster order among equals) gives a dart
    at the centre of gravity of the centres of all boxes with the same count within
    ``separation_px`` of it; boxes within ``separation_px`` are then suppressed and the
    next dart sought, up to ``max_darts``. A box within ``separation_px`` stays a candidate
    when the box counts on the straight line to the dart fall below ``valley_ratio`` of the
    smaller of the two counts: it belongs to another blob (two darts overlapping in the
    image, whose flights would otherwise merge into one detection).

    Parameters
    ----------
    top_left, counts : ndarray of shape (K, 2) and (K,)
        Candidate boxes, as returned by :func:`recursive_candidates`.
    options : SegmentOptions
    grid : ndarray of shape (H', W'), optional
        Every box's count by its top-left pixel (0 below ``options.min_box_count``), as
        :func:`scan_candidates` returns it; built from the candidates when not given.
    grid_origin : tuple of int
        (column, row) of the box whose count is ``grid[0, 0]``, in the coordinates of
        ``top_left``.

    Returns
    -------
    uv : ndarray of shape (K, 2)
        Box centres (column, row).
    count : ndarray of shape (K,)
    """
    if not counts.size:
        return np.zeros((0, 2)), np.zeros(0, dtype=np.int64)
    half = (options.box_px - 1) / 2.0
    # The loop below runs once per dart on small arrays, so its cost is the number of NumPy
    # calls: coordinates live in separate 1-D arrays and sums replace means.
    tx = np.ascontiguousarray(top_left[:, 0], dtype=np.int64)
    ty = np.ascontiguousarray(top_left[:, 1], dtype=np.int64)
    orig = counts.astype(np.int64)
    counts = orig.copy()
    r2 = options.separation_px ** 2
    out_uv, out_n = [], []
    dense = None
    if options.valley_ratio > 0 and counts.size > 1:  # box counts on a grid, 0 elsewhere
        if grid is None:
            x_lo, y_lo = int(tx.min()), int(ty.min())
            gx, gy = tx - x_lo, ty - y_lo
            dense = np.zeros((int(gy.max()) + 1, int(gx.max()) + 1), dtype=np.float32)
            dense[gy, gx] = counts
        else:
            dense, gx, gy = grid, tx, ty
            if grid_origin != (0, 0):
                gx, gy = tx - grid_origin[0], ty - grid_origin[1]
        # Only a local maximum of the box counts can be the best box of another blob, so
        # only those are tested for a valley (a plateau's boxes are all local maxima):
        # this keeps the test to a handful of boxes instead of every box near the dart.
        # ``alive``: such a peak, not yet taken by a dart
        alive = (dense >= cv2.dilate(dense, _KERNEL3))[gy, gx]
        alive &= orig >= options.min_box_count
        steps = _valley_steps(max(2, int(np.ceil(options.separation_px)) + 1))[:, None]
    while len(out_uv) < options.max_darts:
        k = int(counts.argmax())
        best = counts[k]
        if best < options.min_box_count:
            break
        dx = tx - tx[k]
        dy = ty - ty[k]
        near = dx * dx + dy * dy <= r2
        if dense is not None and steps.size:
            test = near & alive
            test[k] = False  # the best box is no valley to itself
            cand = test.nonzero()[0]
            if cand.size:
                # the line from the best box to each candidate, sampled at ``steps``
                # (offsets rounded alone, so that the samples do not depend on the origin)
                px = np.rint(steps * dx[cand]).astype(np.intp) + gx[k]
                py = np.rint(steps * dy[cand]).astype(np.intp) + gy[k]
                low = dense[py, px].min(axis=0)
                near[cand[low < options.valley_ratio * np.minimum(orig[cand], best)]] = False
        tied = (near & (counts == best)).nonzero()[0]
        out_uv.append((tx[tied].sum() / tied.size + half, ty[tied].sum() / tied.size + half))
        out_n.append(best)
        counts[near] = -1
        if dense is not None:
            alive[near] = False
    if not out_uv:
        return np.zeros((0, 2)), np.zeros(0, dtype=np.int64)
    return np.array(out_uv, dtype=np.float64), np.array(out_n, dtype=np.int64)


def _roi_slices(roi: tuple[int, int, int, int], shape: tuple[int, ...], even: bool
                ) -> tuple[int, int, int, int]:
    x0, y0, x1, y1 = (round(float(v)) for v in roi)
    h, w = shape[0], shape[1]
    x0, y0 = max(0, x0), max(0, y0)
    if even:  # keep the Bayer phase
        x0 -= x0 % 2
        y0 -= y0 % 2
    x1, y1 = min(w, x1), min(h, y1)
    return x0, y0, x1, y1


def _window(image: NDArray[np.uint8], options: SegmentOptions,
            roi: tuple[int, int, int, int] | None
            ) -> tuple[tuple[int, int], NDArray[np.uint8] | None]:
    """The top-left pixel and the pixels of ``roi`` clipped to the frame (None: too small
    to hold a box)."""
    if roi is None:
        return (0, 0), image
    x0, y0, x1, y1 = _roi_slices(roi, image.shape, image.ndim == 2)
    if x1 - x0 < options.box_px + 2 or y1 - y0 < options.box_px + 2:
        return (x0, y0), None
    return (x0, y0), image[y0:y1, x0:x1]


def segment_window(image: NDArray[np.uint8], options: SegmentOptions = SegmentOptions(),
                   roi: tuple[int, int, int, int] | None = None
                   ) -> tuple[NDArray[np.uint8], tuple[int, int]]:
    """Stages 1-2 on a window: the filtered 0/1 mask of ``roi`` (as in :func:`detect_darts`,
    the same mask it returns) and the window's top-left pixel (column, row)."""
    image = np.asarray(image)
    if image.dtype != np.uint8 or image.ndim not in (2, 3):
        raise ValueError(f"image: expected a uint8 frame, got {image.dtype} {image.shape}")
    offset, window = _window(image, options, roi)
    if window is None:
        return np.zeros((0, 0), dtype=np.uint8), offset
    return _segment(window, options)[0], offset


def detect_darts(image: NDArray[np.uint8], options: SegmentOptions = SegmentOptions(),
                 roi: tuple[int, int, int, int] | None = None, *,
                 exhaustive: bool = False) -> Detections:
    """Find darts in a BGR (H, W, 3) or raw Bayer (H, W) frame.

    Parameters
    ----------
    image : ndarray of shape (H, W, 3) or (H, W), uint8
        A colour frame (BGR) or, with ``options.bayer_pattern``, a raw Bayer frame.
    options : SegmentOptions
    roi : tuple of int, optional
        ``(x0, y0, x1, y1)`` (end exclusive, full-frame pixels): analyse only this window
        (clipped to the image; a Bayer window starts on an even pixel).
    exhaustive : bool
        Scan every box whatever ``options.search`` says. With ``search="recursive"``,
        regions no larger than ``2 * leaf_px`` on either side are scanned all the same:
        there the subdivision's bookkeeping costs more than it saves.

    Returns
    -------
    Detections
        Positions in full-frame pixels; empty when no dart is in view.
    """
    image = np.asarray(image)
    if image.dtype != np.uint8 or image.ndim not in (2, 3):
        raise ValueError(f"image: expected a uint8 frame, got {image.dtype} {image.shape}")
    (x0, y0), window = _window(image, options, roi)
    if window is None:
        return Detections(np.zeros((0, 2)), np.zeros(0, dtype=np.int64),
                          np.zeros((0, 0), dtype=np.uint8), (x0, y0))
    mask, (bx, by, bw, bh) = _segment(window, options)
    b = options.box_px
    if not bw:
        uv, n = np.zeros((0, 2)), np.zeros(0, dtype=np.int64)
    elif (exhaustive or options.search == "scan"
            or max(mask.shape) <= 2 * options.leaf_px + options.box_px):
        # every box holding a dart pixel lies in the pixels' bounding box grown by a box
        # less one (boxes are counted whole, so the grown box is clipped to the region)
        sx, sy = max(bx - b + 1, 0), max(by - b + 1, 0)
        sub = mask[sy:min(by + bh + b - 1, mask.shape[0]),
                   sx:min(bx + bw + b - 1, mask.shape[1])]
        tl, counts, grid = scan_candidates(sub, options)
        # the boxes in the region's coordinates: the centroids then sum the same numbers as
        # a scan of the whole region would (bit for bit)
        tl += np.array([sx, sy], dtype=np.int64)
        uv, n = select_darts(tl, counts, options, grid, (sx, sy))
    else:
        tl, counts = recursive_candidates(integral_image(mask), options)
        uv, n = select_darts(tl, counts, options)
    if uv.shape[0]:
        uv = uv + np.array([x0, y0], dtype=np.float64)
    return Detections(uv, n, mask, (x0, y0))
