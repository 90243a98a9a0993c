"""Automatic chessboard calibration: detection, one camera, and stereo extrinsics three ways.

The pipeline is the one every OpenCV user runs, without a single click:

1. :func:`detect_chessboard` finds the inner corners of a chessboard in an image with
   ``cv2.findChessboardCornersSB`` and its accuracy flag (the sector-based detector of
   Duda & Frese, BMVC 2018), falling back to the classic ``cv2.findChessboardCorners`` plus
   ``cv2.cornerSubPix``. The SB corners are refined by ``cornerSubPix`` too (on tilted,
   blurred boards this removes a bias that shifted focal lengths by 0.3-0.7 % in
   simulation, and on the real set it lowers the RMS from 0.25 to 0.18 px). A grid that is
   only part of a larger board, or that skips corners (what detectors return for a wrong
   ``--board``), is refused. An image without a board gives a :class:`Detection` whose
   ``reason`` says why, not an exception. :func:`detect_all` does a whole image set and
   keeps the per-image report.
2. :func:`calibrate_mono` runs ``cv2.calibrateCamera`` (Zhang, PAMI 2000) on the views
   where the board was found and returns a :class:`~sensorimotor.camera.CameraModel`,
   the RMS and per-view reprojection errors and every board pose.
3. :func:`calibrate_stereo` calibrates both cameras and then the left-to-right transform
   in three ways, reported side by side (:class:`ExtrinsicsEstimate`):

   - ``nelder-mead``: the method of the dart-tracking paper behind
     ``sensorimotor.tracking`` (which clicked the corners by hand): every board corner is
     placed in 3D by each camera's board pose, and the rigid transform minimising the
     RMS distance between the two point sets is found with the Nelder-Mead simplex,
     started from the identity;
   - ``kabsch``: the same least-squares problem solved in closed form (Kabsch 1976,
     Umeyama PAMI 1991, without scale);
   - ``stereo-calibrate``: ``cv2.stereoCalibrate`` with the intrinsics fixed, which
     minimises the reprojection error in pixels.

   The rig is built from the ``stereo-calibrate`` estimate unless asked otherwise.

Board frame: corner ``k = r * cols + c`` of a board with ``cols x rows`` inner corners is
at ``(c * square, r * square, 0)``; all lengths come out in the unit of ``square``.
Because a ``9x6`` board looks the same turned by 180 degrees, the detectors may number the
corners from either end; :func:`detect_chessboard` puts corner 0 on the end nearer the
image's top-left so that both cameras of a rig number them alike, and
:func:`calibrate_stereo` checks each pair against the others and renumbers a view that
disagrees.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sensorimotor.camera.model import CameraModel
from sensorimotor.camera.rig import CameraRig, invert_transform

__all__ = [
    "EXTRINSICS_METHODS",
    "BoardSpec",
    "CalibrationOptions",
    "Detection",
    "DetectionOptions",
    "DetectionReport",
    "ExtrinsicsEstimate",
    "MonoCalibration",
    "StereoCalibration",
    "adjacent_corner_distances",
    "calibrate_mono",
    "calibrate_stereo",
    "detect_all",
    "detect_chessboard",
    "extrinsics_kabsch",
    "extrinsics_nelder_mead",
    "extrinsics_stereo_calibrate",
    "rms_point_distance",
]

EXTRINSICS_METHODS = ("nelder-mead", "kabsch", "stereo-calibrate")


# -- the board ---------------------------------------------------------------------------
@dataclass(frozen=True)
class BoardSpec:
    """A chessboard target, counted in inner corners (where four squares meet).

    Attributes
    ----------
    cols : int
        Inner corners along the board's x axis (one row of corners), >= 2.
    rows : int
        Inner corners along the board's y axis, >= 2.
    square : float
        Side of one square, in the length unit the calibration should come out in
        (metres, or 1.0 to work in squares).
    """

    cols: int  # inner corners per row (board x axis), count
    rows: int  # inner corners per column (board y axis), count
    square: float = 1.0  # side of one square, length unit of the results

    def __post_init__(self) -> None:
        for name in ("cols", "rows"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 2:
                raise ValueError(f"{name}: expected an integer >= 2 inner corners, got {value!r}")
            object.__setattr__(self, name, int(value))
        square = float(self.square)
        if not np.isfinite(square) or square <= 0:
            raise ValueError(f"square: expected a positive finite length, got {self.square!r}")
        object.__setattr__(self, "square", square)

    @classmethod
    def parse(cls, text: str, square: float = 1.0) -> BoardSpec:
        """A board from ``"COLSxROWS"`` inner corners, e.g. ``"9x6"``."""
        parts = str(text).lower().replace("×", "x").split("x")
        if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
            raise ValueError(f"board: expected COLSxROWS inner corners such as 9x6, got {text!r}")
        return cls(int(parts[0]), int(parts[1]), square)

    @property
    def pattern_size(self) -> tuple[int, int]:
        """(cols, rows), the ``patternSize`` OpenCV expects."""
        return (self.cols, self.rows)

    @property
    def n_corners(self) -> int:
        return self.cols * self.rows

    def object_points(self) -> NDArray[np.float64]:
        """Board-frame corners, shape (cols * rows, 3): corner ``r * cols + c`` is at
        ``(c * square, r * square, 0)``."""
        c, r = np.meshgrid(np.arange(self.cols), np.arange(self.rows))
        pts = np.zeros((self.n_corners, 3))
        pts[:, 0] = c.ravel() * self.square
        pts[:, 1] = r.ravel() * self.square
        return pts

    def flip_transform(self) -> NDArray[np.float64]:
        """The board's 180-degree symmetry as a transform (4, 4) in the board frame: it
        maps corner ``k`` onto corner ``n_corners - 1 - k``."""
        T = np.diag([-1.0, -1.0, 1.0, 1.0])
        T[0, 3] = (self.cols - 1) * self.square
        T[1, 3] = (self.rows - 1) * self.square
        return T

    def __str__(self) -> str:
        return f"{self.cols}x{self.rows}"


# -- detection ---------------------------------------------------------------------------
@dataclass(frozen=True)
class DetectionOptions:
    """How :func:`detect_chessboard` looks for the board."""

    # Flag sets for findChessboardCornersSB, tried in order until one finds the board.
    sb_flags: tuple[str, ...] = ("ACCURACY|NORMALIZE_IMAGE", "ACCURACY", "ACCURACY|EXHAUSTIVE")
    # Refine the SB corners with cornerSubPix too: on tilted, blurred boards SB's own
    # estimate is biased by a tenth of a pixel, enough to bias the focal length by ~0.5 %.
    refine_subpix: bool = True
    # Fall back to the classic findChessboardCorners + cornerSubPix when SB fails.
    classic_fallback: bool = True
    # Largest cornerSubPix half-window, pixels (it is also kept below a third of a square).
    subpix_half_window_px: int = 11
    # Smallest area of the corner grid's hull as a fraction of the image; below it the
    # view is "degenerate" (board too small or seen edge-on to constrain anything).
    min_area_fraction: float = 0.002

    def __post_init__(self) -> None:
        if not self.sb_flags and not self.classic_fallback:
            raise ValueError("sb_flags: at least one detector must be enabled")
        for spec in self.sb_flags:
            _sb_flag_value(spec)
        if self.subpix_half_window_px < 1:
            raise ValueError("subpix_half_window_px: expected >= 1")
        if not 0 <= self.min_area_fraction < 1:
            raise ValueError("min_area_fraction: expected a fraction in [0, 1)")


def _sb_flag_value(spec: str) -> int:
    import cv2

    value = 0
    for name in spec.split("|"):
        name = name.strip()
        if not name:
            continue
        attr = f"CALIB_CB_{name}"
        if not hasattr(cv2, attr):
            raise ValueError(f"sb_flags: unknown findChessboardCornersSB flag {name!r}")
        value |= int(getattr(cv2, attr))
    return value


@dataclass(frozen=True)
class Detection:
    """The result of looking for a board in one image; falsy when not found.

    Attributes
    ----------
    corners : ndarray of shape (cols * rows, 2) or None
        ``uv`` of the inner corners in :meth:`BoardSpec.object_points` order, or None.
    image_size : tuple of int
        (width, height) of the image, pixels.
    method : str
        Which detector found it (``"sb ACCURACY|NORMALIZE_IMAGE"``, ``"classic+subpix"``),
        or ``""``.
    reason : str
        Why no board was found, or ``""``.
    name : str
        The image's name (file name) for reports.
    """

    corners: NDArray[np.float64] | None
    image_size: tuple[int, int]
    method: str = ""
    reason: str = ""
    name: str = ""

    def __post_init__(self) -> None:
        if self.corners is not None:
            c = np.asarray(self.corners, dtype=np.float64)
            if c.ndim != 2 or c.shape[1] != 2:
                raise ValueError(f"corners: expected shape (N, 2), got {c.shape}")
            c.setflags(write=False)
            object.__setattr__(self, "corners", c)
        elif not self.reason:
            raise ValueError("reason: a detection without corners must say why")
        object.__setattr__(self, "image_size", tuple(int(s) for s in self.image_size))

    @property
    def found(self) -> bool:
        return self.corners is not None

    def __bool__(self) -> bool:
        return self.found

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "found": self.found, "method": self.method,
                "reason": self.reason, "image_size": list(self.image_size)}


def _to_gray(image: ArrayLike, name: str = "image") -> NDArray[np.uint8]:
    import cv2

    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    if img.ndim == 3 and img.shape[2] in (3, 4):
        img = cv2.cvtColor(np.ascontiguousarray(img),
                           cv2.COLOR_BGR2GRAY if img.shape[2] == 3 else cv2.COLOR_BGRA2GRAY)
    if img.ndim != 2 or min(img.shape) < 8:
        raise ValueError(f"{name}: expected a gray (H, W) or color (H, W, 3) image of at "
                         f"least 8x8 pixels, got shape {np.shape(image)}")
    if img.dtype != np.uint8:
        f = img.astype(np.float64)
        if not np.all(np.isfinite(f)):
            raise ValueError(f"{name}: the image holds NaN or infinite values")
        lo, hi = float(f.min()), float(f.max())
        img = np.zeros(f.shape, np.uint8) if hi <= lo else ((f - lo) * (255.0 / (hi - lo)))
        img = np.clip(np.round(img), 0, 255).astype(np.uint8)
    return np.ascontiguousarray(img)


def _canonical_order(corners: NDArray[np.float64], board: BoardSpec) -> NDArray[np.float64]:
    """Number the corners from the end nearer the image's top-left (see module doc)."""
    span = corners[-1] - corners[0]
    if span[0] + span[1] < 0:
        return corners[::-1].copy()
    return corners


def _subpix(gray: NDArray[np.uint8], corners: NDArray[np.float64], board: BoardSpec,
            options: DetectionOptions) -> NDArray[np.float64]:
    """``cv2.cornerSubPix`` with a window kept under a third of the smallest corner spacing
    (so that it never reaches a neighbouring corner)."""
    import cv2

    grid = corners.reshape(board.rows, board.cols, 2)
    spacing = min(np.linalg.norm(np.diff(grid, axis=1), axis=2).min(),
                  np.linalg.norm(np.diff(grid, axis=0), axis=2).min())
    half = int(max(1, min(options.subpix_half_window_px, spacing / 3.0)))
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-4)
    refined = cv2.cornerSubPix(gray, corners.astype(np.float32).reshape(-1, 1, 2),
                               (half, half), (-1, -1), criteria)
    return refined.reshape(-1, 2).astype(np.float64)


def _extrapolate(line: NDArray[np.float64], t: float) -> NDArray[np.float64]:
    """Point at index ``t`` on a row of corners (n, 2), from a quadratic through the four
    corners nearest to ``t`` (perspective and lens distortion bend and shrink the row)."""
    n = line.shape[0]
    idx = np.arange(n, dtype=float)
    near = np.argsort(np.abs(idx - t))[: min(4, n)]
    deg = min(2, len(near) - 1)
    return np.array([np.polyval(np.polyfit(idx[near], line[near, k], deg), t) for k in (0, 1)])


def _board_continues(gray: NDArray[np.uint8], corners: NDArray[np.float64],
                     board: BoardSpec) -> str:
    """Which side the checker pattern goes on past the found grid ("" if none, "grid"
    if the grid's own cells are not a checker).

    Detectors happily return an ``8x6`` part of a ``9x6`` board. The squares just past the
    outer squares of a whole board are its plain border; those of a part are still a
    checker. Each row (column) of corners is extrapolated a quarter square into that next
    ring (outer squares are often cut narrower, so not to its centre); if their gray levels
    alternate with the checker's parity at more than half
    the contrast of the board's own inner squares, the board is larger than ``board``.
    """
    import cv2

    smooth = cv2.GaussianBlur(gray.astype(np.float32), (0, 0), 1.0)
    h, w = gray.shape
    grid = corners.reshape(board.rows, board.cols, 2)

    def contrast(uv: NDArray[np.float64], black: NDArray[np.bool_]) -> float:
        ok = ((uv[:, 0] >= 1) & (uv[:, 0] <= w - 2) & (uv[:, 1] >= 1) & (uv[:, 1] <= h - 2))
        if (black & ok).sum() < 2 or (~black & ok).sum() < 2:
            return 0.0
        vals = cv2.remap(smooth, uv[:, 0:1].astype(np.float32), uv[:, 1:2].astype(np.float32),
                         cv2.INTER_LINEAR).ravel()
        return float(vals[~black & ok].mean() - vals[black & ok].mean())

    # Inner squares (a, b), a in 0..cols-2, b in 0..rows-2: centre = mean of 4 corners.
    centres = (grid[:-1, :-1] + grid[1:, :-1] + grid[:-1, 1:] + grid[1:, 1:]) / 4
    bb, aa = np.mgrid[0:board.rows - 1, 0:board.cols - 1]
    reference = contrast(centres.reshape(-1, 2), ((aa + bb) % 2 == 0).ravel())
    mask = np.zeros(gray.shape, np.uint8)
    cv2.fillConvexPoly(mask, cv2.convexHull(corners.astype(np.int32)), 1)
    inside = smooth[mask > 0]
    spread = float(np.percentile(inside, 95) - np.percentile(inside, 5)) if inside.size else 0.0
    if abs(reference) < 0.5 * spread or abs(reference) < 1.0:
        return "grid"
    # Each cell must be one square: one gray level at its four quarter points (a grid that
    # skips every other corner, as SB returns for some wrong sizes, fails here).
    p00, p01 = grid[:-1, :-1].reshape(-1, 2), grid[:-1, 1:].reshape(-1, 2)
    p10, p11 = grid[1:, :-1].reshape(-1, 2), grid[1:, 1:].reshape(-1, 2)
    quarters = []
    for fx, fy in ((0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)):
        uv = ((1 - fx) * (1 - fy) * p00 + fx * (1 - fy) * p01 + (1 - fx) * fy * p10
              + fx * fy * p11)
        quarters.append(cv2.remap(smooth, uv[:, 0:1].astype(np.float32),
                                  uv[:, 1:2].astype(np.float32), cv2.INTER_LINEAR).ravel())
    q = np.stack(quarters, axis=1)
    white = (q.mean(axis=1) > q.mean()) == ((aa + bb) % 2 == (1 if reference > 0 else 0)).ravel()
    if (float(np.percentile(q.max(axis=1) - q.min(axis=1), 90)) > 0.5 * abs(reference)
            or white.mean() < 0.9):
        return "grid"
    r = np.arange(board.rows - 1)
    c = np.arange(board.cols - 1)
    strips = {}
    for side, t, a_index in (("x+", board.cols + 0.25, board.cols), ("x-", -1.25, -2)):
        uv = np.array([(_extrapolate(grid[i], t) + _extrapolate(grid[i + 1], t)) / 2 for i in r])
        strips[side] = (uv, (a_index + r) % 2 == 0)
    for side, t, b_index in (("y+", board.rows + 0.25, board.rows), ("y-", -1.25, -2)):
        uv = np.array([(_extrapolate(grid[:, j], t) + _extrapolate(grid[:, j + 1], t)) / 2
                       for j in c])
        strips[side] = (uv, (c + b_index) % 2 == 0)
    for side, (uv, black) in strips.items():
        if contrast(uv, black) * np.sign(reference) > 0.5 * abs(reference):
            return side
    return ""


def _hull_area(uv: NDArray[np.float64]) -> float:
    import cv2

    hull = cv2.convexHull(uv.astype(np.float32))
    return float(cv2.contourArea(hull))


def _candidates(gray: NDArray[np.uint8], board: BoardSpec, options: DetectionOptions):
    """Yield ``(method, corners (N, 2))`` from each detector that finds a grid, in order."""
    import cv2

    for spec in options.sb_flags:
        try:
            ok, found = cv2.findChessboardCornersSB(gray, board.pattern_size,
                                                    flags=_sb_flag_value(spec))
        except cv2.error:  # OpenCV asserts on some tiny or flat images: no board there
            continue
        if ok and found is not None and found.shape[0] == board.n_corners:
            corners = found.reshape(-1, 2).astype(np.float64)
            if options.refine_subpix:
                yield f"sb {spec}+subpix", _subpix(gray, corners, board, options)
            else:
                yield f"sb {spec}", corners
    if options.classic_fallback:
        flags = (cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
                 | cv2.CALIB_CB_FILTER_QUADS)
        try:
            ok, found = cv2.findChessboardCorners(gray, board.pattern_size, flags=flags)
        except cv2.error:
            ok, found = False, None
        if ok and found is not None and found.shape[0] == board.n_corners:
            yield "classic+subpix", _subpix(gray, found.reshape(-1, 2).astype(np.float64),
                                            board, options)


def detect_chessboard(image: ArrayLike, board: BoardSpec,
                      options: DetectionOptions | None = None, *, name: str = "") -> Detection:
    """Find the inner corners of ``board`` in ``image``.

    Parameters
    ----------
    image : array_like of shape (H, W) or (H, W, 3)
        Gray or BGR image; any dtype (non-uint8 is rescaled to 0..255).
    board : BoardSpec
    options : DetectionOptions, optional
    name : str
        The image's name, carried into the result for reports.

    Returns
    -------
    Detection
        Truthy with ``corners`` (cols * rows, 2) in ``uv`` pixels when found; otherwise
        falsy with ``reason`` (no board of that size, degenerate view).
    """

    if not isinstance(board, BoardSpec):
        raise ValueError(f"board: expected a BoardSpec, got {type(board).__name__}")
    options = options or DetectionOptions()
    gray = _to_gray(image, name or "image")
    size = (gray.shape[1], gray.shape[0])
    rejected = ""  # why the last grid a detector returned was refused
    for method, corners in _candidates(gray, board, options):
        side = _board_continues(gray, corners, board)
        if side == "grid":
            rejected = (f"the {board} grid found does not follow the squares (its cells are "
                        f"not alternately black and white); check the board size")
            continue
        if side:
            axis = "columns" if side[0] == "x" else "rows"
            rejected = (f"wrong board size: the checker pattern goes on past the {board} grid "
                        f"found (more {axis} of squares than {board} inner corners)")
            continue
        area = _hull_area(corners)
        if area < options.min_area_fraction * size[0] * size[1]:
            return Detection(None, size, method=method, name=name,
                             reason=f"degenerate view: the board covers {area:.0f} px^2, "
                                    f"under {options.min_area_fraction:.2%} of the image")
        return Detection(_canonical_order(corners, board), size, method=method, name=name)
    if rejected:
        return Detection(None, size, name=name, reason=rejected)
    tried = "findChessboardCornersSB" + (" and findChessboardCorners"
                                         if options.classic_fallback else "")
    return Detection(None, size, name=name,
                     reason=f"no {board} chessboard (inner corners) found by {tried}")


@dataclass(frozen=True)
class DetectionReport:
    """Per-image detections of one image set (one camera)."""

    detections: tuple[Detection, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "detections", tuple(self.detections))

    def __len__(self) -> int:
        return len(self.detections)

    def __getitem__(self, i: int) -> Detection:
        return self.detections[i]

    def __iter__(self):
        return iter(self.detections)

    @property
    def n_found(self) -> int:
        return sum(d.found for d in self.detections)

    @property
    def found(self) -> NDArray[np.bool_]:
        return np.array([d.found for d in self.detections], dtype=bool)

    def to_dict(self) -> dict[str, Any]:
        return {"n_images": len(self), "n_found": self.n_found,
                "images": [d.to_dict() for d in self.detections]}

    def summary(self) -> str:
        """One line per image: ``name: found (method)`` or ``name: NOT FOUND (reason)``."""
        lines = []
        for d in self.detections:
            lines.append(f"  {d.name}: found ({d.method})" if d.found
                         else f"  {d.name}: NOT FOUND ({d.reason})")
        return f"board found in {self.n_found} of {len(self)} images\n" + "\n".join(lines)


def detect_all(images: Sequence[ArrayLike | str | Path], board: BoardSpec,
               options: DetectionOptions | None = None, *,
               names: Sequence[str] | None = None) -> DetectionReport:
    """Run :func:`detect_chessboard` on every image (arrays or file paths).

    A file that cannot be read raises :class:`~sensorimotor.errors.InputError` naming it;
    an image without the board becomes a not-found :class:`Detection` in the report.
    """
    from sensorimotor.camera.io import read_image

    images = list(images)
    if names is not None and len(names) != len(images):
        raise ValueError(f"names: expected {len(images)} names, got {len(names)}")
    out = []
    for i, item in enumerate(images):
        if isinstance(item, (str, Path)):
            name = names[i] if names is not None else Path(item).name
            image = read_image(item, mode="gray")
        else:
            name = names[i] if names is not None else f"image {i}"
            image = item
        out.append(detect_chessboard(image, board, options, name=name))
    return DetectionReport(tuple(out))


# -- single camera -----------------------------------------------------------------------
@dataclass(frozen=True)
class CalibrationOptions:
    """What :func:`calibrate_mono` fits."""

    # Distortion coefficients to fit: 4 (k1 k2 p1 p2), 5 (+k3) or 8 (rational model).
    n_dist: int = 5
    # Fewest views with a board that a calibration accepts.
    min_views: int = 3
    # Keep fx == fy (square pixels) in the fit.
    fix_aspect_ratio: bool = False
    # Keep the tangential coefficients p1, p2 at zero.
    zero_tangent: bool = False

    def __post_init__(self) -> None:
        if self.n_dist not in (4, 5, 8):
            raise ValueError(f"n_dist: expected 4, 5 or 8 coefficients, got {self.n_dist}")
        if self.min_views < 2:
            raise ValueError(f"min_views: expected >= 2, got {self.min_views}")

    def cv_flags(self) -> int:
        import cv2

        flags = 0
        if self.n_dist == 4:
            flags |= cv2.CALIB_FIX_K3
        if self.n_dist == 8:
            flags |= cv2.CALIB_RATIONAL_MODEL
        if self.fix_aspect_ratio:
            flags |= cv2.CALIB_FIX_ASPECT_RATIO
        if self.zero_tangent:
            flags |= cv2.CALIB_ZERO_TANGENT_DIST
        return flags


@dataclass(frozen=True)
class MonoCalibration:
    """One camera's calibration.

    Attributes
    ----------
    camera : CameraModel
    rms_px : float
        RMS reprojection error over all corners of all used views, pixels.
    per_view_rms_px : ndarray of shape (V,)
        RMS reprojection error of each used view, pixels.
    board2cam : ndarray of shape (V, 4, 4)
        Pose of the board in each used view.
    image_points : ndarray of shape (V, N, 2)
        The detected corners of each used view.
    used : ndarray of shape (V,) of int
        Index of each used view in ``detections``.
    detections : DetectionReport
        Every image, found or not.
    """

    camera: CameraModel
    rms_px: float
    per_view_rms_px: NDArray[np.float64]
    board2cam: NDArray[np.float64]
    image_points: NDArray[np.float64]
    used: NDArray[np.int_]
    detections: DetectionReport
    seconds: float = 0.0

    def __post_init__(self) -> None:
        v = len(self.used)
        if self.per_view_rms_px.shape != (v,) or self.board2cam.shape != (v, 4, 4):
            raise ValueError("MonoCalibration: per_view_rms_px (V,) and board2cam (V, 4, 4) "
                             "must match used (V,)")
        if self.image_points.ndim != 3 or self.image_points.shape[0] != v:
            raise ValueError("image_points: expected shape (V, N, 2)")

    @property
    def view_names(self) -> list[str]:
        return [self.detections[int(i)].name for i in self.used]

    def to_dict(self) -> dict[str, Any]:
        cam = self.camera
        return {"rms_px": self.rms_px, "n_views": len(self.used),
                "fx": cam.fx, "fy": cam.fy, "cx": cam.cx, "cy": cam.cy,
                "dist": cam.dist.tolist(), "image_size": list(cam.image_size),
                "per_view_rms_px": dict(zip(self.view_names,
                                            self.per_view_rms_px.tolist(), strict=True)),
                "detections": self.detections.to_dict(), "seconds": self.seconds}


def _pose_matrix(rvec: ArrayLike, tvec: ArrayLike) -> NDArray[np.float64]:
    import cv2

    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(np.asarray(rvec, dtype=np.float64).reshape(3))[0]
    T[:3, 3] = np.asarray(tvec, dtype=np.float64).ravel()
    return T


def _as_detections(views: Any, board: BoardSpec, options: DetectionOptions | None,
                   arg: str) -> DetectionReport:
    if isinstance(views, DetectionReport):
        return views
    views = list(views)
    if views and all(isinstance(v, Detection) for v in views):
        return DetectionReport(tuple(views))
    if any(isinstance(v, Detection) for v in views):
        raise ValueError(f"{arg}: expected all Detections or all images, not a mixture")
    return detect_all(views, board, options)


def _check_sizes(report: DetectionReport, arg: str) -> tuple[int, int]:
    sizes = sorted({d.image_size for d in report})
    if not sizes:
        raise ValueError(f"{arg}: no images given")
    if len(sizes) > 1:
        first = report[0].image_size
        odd = next(d for d in report if d.image_size != first)
        raise ValueError(f"{arg}: images of different sizes ({odd.name} is "
                         f"{odd.image_size[0]}x{odd.image_size[1]}, {report[0].name} is "
                         f"{first[0]}x{first[1]}); one camera calibration needs one size")
    return sizes[0]


def _calibrate_points(image_points: Sequence[NDArray[np.float64]], board: BoardSpec,
                      image_size: tuple[int, int], options: CalibrationOptions
                      ) -> tuple[CameraModel, float, NDArray[np.float64], NDArray[np.float64]]:
    import cv2

    obj = board.object_points().astype(np.float32)
    objs = [obj] * len(image_points)
    imgs = [np.asarray(p, dtype=np.float32).reshape(-1, 1, 2) for p in image_points]
    criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    try:
        rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(
            objs, imgs, image_size, None, None, flags=options.cv_flags(), criteria=criteria)
    except cv2.error as exc:
        raise ValueError(f"views: cv2.calibrateCamera failed on these views (degenerate set "
                         f"of board poses?): {str(exc).strip().splitlines()[-1]}") from exc
    dist = np.asarray(dist, dtype=np.float64).ravel()[: options.n_dist]
    if options.n_dist == 4:
        dist = dist[:4]
    if not (np.all(np.isfinite(K)) and np.all(np.isfinite(dist)) and np.isfinite(rms)
            and K[0, 0] > 0 and K[1, 1] > 0):
        raise ValueError("views: the calibration diverged (degenerate set of board poses: "
                         "tilt the board differently between views)")
    camera = CameraModel(K=K, image_size=image_size, dist=dist)
    poses = np.stack([_pose_matrix(r, t) for r, t in zip(rvecs, tvecs, strict=True)])
    per_view = np.empty(len(imgs))
    for i, T in enumerate(poses):
        cam_pts = board.object_points() @ T[:3, :3].T + T[:3, 3]
        err = camera.project(cam_pts) - np.asarray(image_points[i], dtype=np.float64)
        per_view[i] = np.sqrt(np.mean(np.sum(err**2, axis=1)))
    return camera, float(rms), per_view, poses


def _check_view_spread(image_points: Sequence[NDArray[np.float64]], arg: str) -> None:
    """Refuse a set of views that shows the board only one way (nothing to fit)."""
    stack = np.stack([np.asarray(p) for p in image_points])
    spread = np.max(np.abs(stack - stack[0]), axis=(1, 2))
    if np.all(spread < 0.5):
        raise ValueError(f"{arg}: degenerate views: every view shows the board in the same "
                         f"place (corners within 0.5 px); move and tilt it between views")


def calibrate_mono(views: Any, board: BoardSpec, options: CalibrationOptions | None = None,
                   *, detection: DetectionOptions | None = None) -> MonoCalibration:
    """Calibrate one camera from chessboard views (``cv2.calibrateCamera``, Zhang 2000).

    Parameters
    ----------
    views : DetectionReport, sequence of Detection, or sequence of images / paths
        Images (or their detections); those without a board are skipped and reported.
    board : BoardSpec
    options : CalibrationOptions, optional
    detection : DetectionOptions, optional
        Used only when ``views`` are images.

    Returns
    -------
    MonoCalibration

    Raises
    ------
    ValueError
        Images of different sizes, fewer views with a board than ``options.min_views``
        (the message lists why each image was skipped), or a degenerate set of views.
    """
    start = time.perf_counter()
    options = options or CalibrationOptions()
    report = _as_detections(views, board, detection, "views")
    size = _check_sizes(report, "views")
    used = np.flatnonzero(report.found)
    if len(used) < options.min_views:
        groups: dict[str, list[str]] = {}
        for d in report:
            if not d.found:
                groups.setdefault(d.reason, []).append(d.name)
        missing = "; ".join(f"{names[0]}" + (f" and {len(names) - 1} more" if len(names) > 1
                                              else "") + f": {reason}"
                            for reason, names in groups.items())
        raise ValueError(f"views: the board ({board}) was found in {len(used)} of {len(report)} "
                         f"images, calibration needs at least {options.min_views}"
                         + (f" ({missing})" if missing else ""))
    for i in used:
        if report[int(i)].corners.shape[0] != board.n_corners:
            raise ValueError(f"views: {report[int(i)].name} has "
                             f"{report[int(i)].corners.shape[0]} corners, the {board} board "
                             f"has {board.n_corners}")
    points = [report[int(i)].corners for i in used]
    _check_view_spread(points, "views")
    camera, rms, per_view, poses = _calibrate_points(points, board, size, options)
    return MonoCalibration(camera=camera, rms_px=rms, per_view_rms_px=per_view,
                           board2cam=poses, image_points=np.stack(points), used=used,
                           detections=report, seconds=time.perf_counter() - start)


# -- stereo extrinsics -------------------------------------------------------------------
def _points_in_cameras(board: BoardSpec, board2cam: NDArray[np.float64]
                       ) -> NDArray[np.float64]:
    obj = board.object_points()
    return np.concatenate([obj @ T[:3, :3].T + T[:3, 3] for T in board2cam])


def rms_point_distance(a2b: ArrayLike, points_a: ArrayLike, points_b: ArrayLike) -> float:
    """RMS distance ``sqrt(mean |a2b(p_a) - p_b|^2)`` between corresponding points.

    Parameters
    ----------
    a2b : array_like of shape (4, 4)
    points_a, points_b : array_like of shape (N, 3)
    """
    T = np.asarray(a2b, dtype=np.float64)
    pa = np.asarray(points_a, dtype=np.float64)
    pb = np.asarray(points_b, dtype=np.float64)
    d = pa @ T[:3, :3].T + T[:3, 3] - pb
    return float(np.sqrt(np.mean(np.sum(d * d, axis=1))))


def _check_pairs(points_a: ArrayLike, points_b: ArrayLike
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    pa = np.asarray(points_a, dtype=np.float64)
    pb = np.asarray(points_b, dtype=np.float64)
    if pa.ndim != 2 or pa.shape[1] != 3 or pa.shape != pb.shape:
        raise ValueError(f"points_a, points_b: expected two arrays of shape (N, 3), got "
                         f"{pa.shape} and {pb.shape}")
    if pa.shape[0] < 3:
        raise ValueError("points_a: need at least 3 corresponding points")
    if not (np.all(np.isfinite(pa)) and np.all(np.isfinite(pb))):
        raise ValueError("points_a, points_b: all coordinates must be finite")
    return pa, pb


def extrinsics_kabsch(points_a: ArrayLike, points_b: ArrayLike) -> NDArray[np.float64]:
    """The rigid transform ``a2b`` (4, 4) minimising ``sum |R p_a + t - p_b|^2``.

    Closed form of Kabsch (Acta Cryst. A32, 1976) / Umeyama (PAMI 13(4), 1991, eq. 39-42
    with the scale fixed at 1): centre both sets, take the SVD of the cross-covariance
    ``H = sum (p_a - mean_a)(p_b - mean_b)^T = U S V^T`` and ``R = V diag(1, 1, d) U^T``
    with ``d = sign det(V U^T)``, ``t = mean_b - R mean_a``.

    Parameters
    ----------
    points_a, points_b : array_like of shape (N, 3), N >= 3, not all collinear
    """
    pa, pb = _check_pairs(points_a, points_b)
    ma, mb = pa.mean(axis=0), pb.mean(axis=0)
    H = (pa - ma).T @ (pb - mb)
    U, S, Vt = np.linalg.svd(H)
    if S[1] <= 1e-12 * max(S[0], 1e-300):
        raise ValueError("points_a: the points are collinear; the rotation is undetermined")
    d = np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0
    R = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = mb - R @ ma
    return T


@dataclass(frozen=True)
class NelderMeadOptions:
    """The simplex search of :func:`extrinsics_nelder_mead`."""

    # Initial simplex step of the rotation vector, radians.
    rotation_step: float = 0.2
    # Initial simplex step of the translation, in units of the points' RMS spread.
    translation_step: float = 0.5
    # Stop when the simplex spans less than this in every parameter (radians / units).
    xatol: float = 1e-10
    # ... and the RMS distance varies by less than this across the simplex (length units).
    fatol: float = 1e-13
    # Most function evaluations per simplex run.
    maxfev: int = 20000
    # Restarts from the best point with a fresh simplex (Nelder-Mead can stall).
    restarts: int = 6


def _rotvec_to_matrix(w: NDArray[np.float64]) -> NDArray[np.float64]:
    theta = float(np.linalg.norm(w))
    if theta < 1e-300:
        return np.eye(3)
    k = w / theta
    Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(theta) * Kx + (1 - np.cos(theta)) * (Kx @ Kx)


def extrinsics_nelder_mead(points_a: ArrayLike, points_b: ArrayLike,
                           options: NelderMeadOptions | None = None,
                           start: ArrayLike | None = None
                           ) -> tuple[NDArray[np.float64], int]:
    """The dart paper's extrinsics: minimise the RMS distance between corresponding 3D
    points with the Nelder-Mead simplex (scipy), over a rotation vector and a translation.

    Parameters
    ----------
    points_a, points_b : array_like of shape (N, 3)
        The same board corners in camera a's and camera b's frame.
    options : NelderMeadOptions, optional
    start : array_like of shape (4, 4), optional
        Starting transform; default the identity (deliberately not the closed form, so that
        the comparison with :func:`extrinsics_kabsch` tests the search).

    Returns
    -------
    a2b : ndarray of shape (4, 4)
    evaluations : int
        Objective evaluations used, over all restarts.
    """
    from scipy.optimize import minimize

    pa, pb = _check_pairs(points_a, points_b)
    options = options or NelderMeadOptions()
    # Work about the centroid of a, so rotation and translation are not coupled by a
    # lever arm (the optimum is the same transform).
    ca = pa.mean(axis=0)
    qa = pa - ca
    scale = float(np.sqrt(np.mean(np.sum(qa**2, axis=1)))) or 1.0

    def transform(x: NDArray[np.float64]) -> NDArray[np.float64]:
        T = np.eye(4)
        T[:3, :3] = _rotvec_to_matrix(x[:3])
        T[:3, 3] = x[3:] * scale - T[:3, :3] @ ca
        return T

    def cost(x: NDArray[np.float64]) -> float:
        R = _rotvec_to_matrix(x[:3])
        d = qa @ R.T + x[3:] * scale - pb
        return float(np.sqrt(np.mean(np.sum(d * d, axis=1))))

    T0 = np.eye(4) if start is None else np.asarray(start, dtype=np.float64)
    import cv2

    w0 = cv2.Rodrigues(T0[:3, :3])[0].ravel()
    x = np.concatenate([w0, (T0[:3, :3] @ ca + T0[:3, 3]) / scale])
    evaluations = 0
    best = cost(x)
    for _ in range(options.restarts + 1):
        steps = np.array([options.rotation_step] * 3 + [options.translation_step] * 3)
        simplex = np.vstack([x, x + np.diag(steps)])
        res = minimize(cost, x, method="Nelder-Mead",
                       options={"initial_simplex": simplex, "xatol": options.xatol,
                                "fatol": options.fatol, "maxfev": options.maxfev,
                                "adaptive": True})
        evaluations += int(res.nfev)
        improved = best - float(res.fun)
        if float(res.fun) <= best:
            x, best = np.asarray(res.x, dtype=np.float64), float(res.fun)
        if improved < options.fatol:
            break
        options = NelderMeadOptions(rotation_step=options.rotation_step * 0.1,
                                    translation_step=options.translation_step * 0.1,
                                    xatol=options.xatol, fatol=options.fatol,
                                    maxfev=options.maxfev, restarts=options.restarts)
    return transform(x), evaluations


def extrinsics_stereo_calibrate(left: MonoCalibration, right: MonoCalibration,
                                points_left: NDArray[np.float64],
                                points_right: NDArray[np.float64], board: BoardSpec
                                ) -> tuple[NDArray[np.float64], float]:
    """``cv2.stereoCalibrate`` with ``CALIB_FIX_INTRINSIC``: the left-to-right transform
    (4, 4) minimising the reprojection error in both images, and its RMS (pixels).

    ``points_left``, ``points_right``: (V, N, 2) corners of the V pairs.
    """
    import cv2

    obj = board.object_points().astype(np.float32)
    objs = [obj] * len(points_left)
    il = [np.asarray(p, np.float32).reshape(-1, 1, 2) for p in points_left]
    ir = [np.asarray(p, np.float32).reshape(-1, 1, 2) for p in points_right]
    cl, cr = left.camera, right.camera
    criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 200, 1e-12)
    out = cv2.stereoCalibrate(objs, il, ir, cl.K.copy(), cl.dist.copy(), cr.K.copy(),
                              cr.dist.copy(), cl.image_size, flags=cv2.CALIB_FIX_INTRINSIC,
                              criteria=criteria)
    rms, R, t = out[0], out[5], out[6]
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.asarray(t).ravel()
    return T, float(rms)


@dataclass(frozen=True)
class ExtrinsicsEstimate:
    """One method's left-to-right transform and how well it fits.

    Attributes
    ----------
    method : str
        One of :data:`EXTRINSICS_METHODS`.
    left2right : ndarray of shape (4, 4)
        Maps left-camera coordinates into the right camera's (OpenCV's R, T).
    rms_3d : float
        RMS distance between the board corners placed by the right camera's board poses
        and those of the left camera mapped through ``left2right`` (length unit of the
        board's square).
    rms_px : float
        RMS reprojection error in both images when each view's board pose is the left
        camera's and the right camera sees it through ``left2right``, pixels. (The
        ``stereo-calibrate`` row also re-fits the board poses; its own RMS is
        :attr:`StereoCalibration.rms_px`.)
    seconds : float
    evaluations : int
        Objective evaluations (Nelder-Mead), 0 for the others.
    """

    method: str
    left2right: NDArray[np.float64]
    rms_3d: float
    rms_px: float
    seconds: float
    evaluations: int = 0

    def __post_init__(self) -> None:
        if self.method not in EXTRINSICS_METHODS:
            raise ValueError(f"method: expected one of {EXTRINSICS_METHODS}, got {self.method!r}")
        if np.asarray(self.left2right).shape != (4, 4):
            raise ValueError("left2right: expected shape (4, 4)")

    @property
    def baseline(self) -> float:
        return float(np.linalg.norm(self.left2right[:3, 3]))

    @property
    def rotation_deg(self) -> float:
        c = (np.trace(self.left2right[:3, :3]) - 1) / 2
        return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))

    def to_dict(self) -> dict[str, Any]:
        return {"method": self.method, "R": self.left2right[:3, :3].tolist(),
                "T": self.left2right[:3, 3].tolist(), "baseline": self.baseline,
                "rotation_deg": self.rotation_deg, "rms_3d": self.rms_3d,
                "rms_px": self.rms_px, "seconds": self.seconds,
                "evaluations": self.evaluations}


@dataclass(frozen=True)
class StereoCalibration:
    """A stereo rig's calibration with everything measured on the way.

    Attributes
    ----------
    rig : CameraRig
        Left camera at the world origin, right camera at ``inv(left2right)`` of the
        chosen method.
    left, right : MonoCalibration
    estimates : tuple of ExtrinsicsEstimate
        The three methods, in :data:`EXTRINSICS_METHODS` order.
    method : str
        Which estimate the rig uses.
    rms_px : float
        ``cv2.stereoCalibrate``'s RMS reprojection error (intrinsics fixed), pixels.
    pairs : ndarray of shape (P, 2) of int
        Indices (into the left and right image lists) of the pairs used.
    skipped : tuple of str
        Pairs left out and why.
    renumbered : tuple of str
        Right views whose corner numbering was turned by 180 degrees to match the left.
    nm_vs_kabsch : float
        Largest distance between a board corner mapped by the Nelder-Mead and by the
        closed-form transform (length unit).
    adjacent_distance : float
        Mean distance between triangulated adjacent corners (length unit; ideally the
        square).
    """

    rig: CameraRig
    left: MonoCalibration
    right: MonoCalibration
    estimates: tuple[ExtrinsicsEstimate, ...]
    method: str
    rms_px: float
    pairs: NDArray[np.int_]
    skipped: tuple[str, ...] = ()
    renumbered: tuple[str, ...] = ()
    nm_vs_kabsch: float = float("nan")
    adjacent_distance: float = float("nan")
    board: BoardSpec = field(default_factory=lambda: BoardSpec(9, 6))
    seconds: float = 0.0

    def estimate(self, method: str) -> ExtrinsicsEstimate:
        for e in self.estimates:
            if e.method == method:
                return e
        raise ValueError(f"method: expected one of {EXTRINSICS_METHODS}, got {method!r}")

    @property
    def baseline(self) -> float:
        return self.rig.baseline(0, 1)

    @property
    def adjacent_error(self) -> float:
        """Relative error of :attr:`adjacent_distance` against the square."""
        return abs(self.adjacent_distance - self.board.square) / self.board.square

    def to_dict(self) -> dict[str, Any]:
        return {"board": str(self.board), "square": self.board.square,
                "n_pairs": len(self.pairs), "method": self.method, "rms_px": self.rms_px,
                "baseline": self.baseline, "nm_vs_kabsch": self.nm_vs_kabsch,
                "adjacent_distance": self.adjacent_distance,
                "adjacent_error": self.adjacent_error,
                "left": self.left.to_dict(), "right": self.right.to_dict(),
                "estimates": [e.to_dict() for e in self.estimates],
                "skipped": list(self.skipped), "renumbered": list(self.renumbered),
                "seconds": self.seconds}


def _relative_rotation_angle(Ra: NDArray[np.float64], Rb: NDArray[np.float64]) -> float:
    c = (np.trace(Ra.T @ Rb) - 1) / 2
    return float(np.arccos(np.clip(c, -1.0, 1.0)))


def _consistent_numbering(left_poses: NDArray[np.float64], right_poses: NDArray[np.float64],
                          board: BoardSpec) -> NDArray[np.bool_]:
    """Which right views to renumber (turn by 180 degrees) so that every pair gives the
    same left-to-right rotation as the majority."""
    flip = board.flip_transform()
    rel = [Tr[:3, :3] @ Tl[:3, :3].T for Tl, Tr in zip(left_poses, right_poses, strict=True)]
    rel_flipped = [(Tr @ flip)[:3, :3] @ Tl[:3, :3].T
                   for Tl, Tr in zip(left_poses, right_poses, strict=True)]
    tol = np.radians(20.0)
    votes = [sum(_relative_rotation_angle(a, b) < tol for b in rel) for a in rel]
    ref = rel[int(np.argmax(votes))]
    return np.array([_relative_rotation_angle(f, ref) < _relative_rotation_angle(r, ref)
                     for r, f in zip(rel, rel_flipped, strict=True)], dtype=bool)


def _stereo_reprojection_rms(left2right: NDArray[np.float64], left: CameraModel,
                             right: CameraModel, board2left: NDArray[np.float64],
                             uv_left: NDArray[np.float64], uv_right: NDArray[np.float64],
                             board: BoardSpec) -> float:
    obj = board.object_points()
    sq = []
    for T, ul, ur in zip(board2left, uv_left, uv_right, strict=True):
        pl = obj @ T[:3, :3].T + T[:3, 3]
        pr = pl @ left2right[:3, :3].T + left2right[:3, 3]
        sq.append(np.sum((left.project(pl) - ul) ** 2, axis=1))
        sq.append(np.sum((right.project(pr) - ur) ** 2, axis=1))
    return float(np.sqrt(np.mean(np.concatenate(sq))))


def adjacent_corner_distances(rig: CameraRig, uv_left: ArrayLike, uv_right: ArrayLike,
                              board: BoardSpec) -> NDArray[np.float64]:
    """Distances between triangulated neighbouring corners of each stereo view.

    Each corner is triangulated as the midpoint of the shortest segment between the two
    viewlines; then the distance of every corner to its right and lower neighbour is
    measured. On a well calibrated rig they all equal ``board.square``.

    Parameters
    ----------
    rig : CameraRig with two cameras
    uv_left, uv_right : array_like of shape (V, cols * rows, 2)

    Returns
    -------
    ndarray of shape (V, M)
        ``M = (cols - 1) * rows + cols * (rows - 1)`` distances per view.
    """
    from sensorimotor.camera.triangulation import triangulate_midpoint

    ul = np.asarray(uv_left, dtype=np.float64)
    ur = np.asarray(uv_right, dtype=np.float64)
    if ul.ndim == 2:
        ul, ur = ul[None], ur[None]
    if ul.shape != ur.shape or ul.shape[1:] != (board.n_corners, 2):
        raise ValueError(f"uv_left, uv_right: expected two arrays of shape (V, "
                         f"{board.n_corners}, 2), got {ul.shape} and {ur.shape}")
    out = []
    for a, b in zip(ul, ur, strict=True):
        la, lb = rig.viewline(0, a), rig.viewline(1, b)
        p = triangulate_midpoint(la.origin, la.direction, lb.origin, lb.direction).point
        grid = p.reshape(board.rows, board.cols, 3)
        dx = np.linalg.norm(np.diff(grid, axis=1), axis=2).ravel()
        dy = np.linalg.norm(np.diff(grid, axis=0), axis=2).ravel()
        out.append(np.concatenate([dx, dy]))
    return np.stack(out)


def calibrate_stereo(left_views: Any, right_views: Any, board: BoardSpec,
                     options: CalibrationOptions | None = None, *, method: str = "stereo-calibrate",
                     detection: DetectionOptions | None = None,
                     nelder_mead: NelderMeadOptions | None = None,
                     names: Sequence[str] = ("left", "right")) -> StereoCalibration:
    """Calibrate a stereo rig from synchronised chessboard pairs.

    Each camera is calibrated on its own (:func:`calibrate_mono`, on every image where its
    board was found); the extrinsics use the pairs where both found it, three ways
    (:data:`EXTRINSICS_METHODS`, see the module doc).

    Parameters
    ----------
    left_views, right_views : sequences of images, paths or Detections, same length
        Pair ``i`` is ``(left_views[i], right_views[i])``.
    board : BoardSpec
    options : CalibrationOptions, optional
    method : str
        The estimate the rig is built from.
    detection, nelder_mead : optional options
    names : the two cameras' names in the rig.

    Returns
    -------
    StereoCalibration

    Raises
    ------
    ValueError
        Different numbers of left and right images, a camera with too few views, fewer
        than ``options.min_views`` pairs where both cameras see the board.
    """
    start = time.perf_counter()
    if method not in EXTRINSICS_METHODS:
        raise ValueError(f"method: expected one of {EXTRINSICS_METHODS}, got {method!r}")
    options = options or CalibrationOptions()
    left_report = _as_detections(left_views, board, detection, "left_views")
    right_report = _as_detections(right_views, board, detection, "right_views")
    if len(left_report) != len(right_report):
        raise ValueError(f"right_views: expected as many images as left_views "
                         f"({len(left_report)} pairs), got {len(right_report)}")
    left = calibrate_mono(left_report, board, options)
    right = calibrate_mono(right_report, board, options)
    both = np.flatnonzero(left_report.found & right_report.found)
    skipped = tuple(f"pair {i} ({left_report[i].name}, {right_report[i].name}): board not "
                    f"found in the {'left' if not left_report[i] else 'right'} image"
                    for i in range(len(left_report)) if i not in set(both.tolist()))
    if len(both) < options.min_views:
        raise ValueError(f"views: both cameras see the board in {len(both)} pairs, the "
                         f"extrinsics need at least {options.min_views}")
    li = {int(v): k for k, v in enumerate(left.used)}
    ri = {int(v): k for k, v in enumerate(right.used)}
    board2left = np.stack([left.board2cam[li[int(i)]] for i in both])
    board2right = np.stack([right.board2cam[ri[int(i)]] for i in both])
    uv_left = np.stack([left.image_points[li[int(i)]] for i in both])
    uv_right = np.stack([right.image_points[ri[int(i)]] for i in both])
    flip = _consistent_numbering(board2left, board2right, board)
    renumbered = tuple(right_report[int(i)].name for i in both[flip])
    if np.any(flip):
        board2right[flip] = board2right[flip] @ board.flip_transform()
        uv_right[flip] = uv_right[flip][:, ::-1]
    pl = _points_in_cameras(board, board2left)
    pr = _points_in_cameras(board, board2right)

    estimates = []
    t0 = time.perf_counter()
    T_nm, nfev = extrinsics_nelder_mead(pl, pr, nelder_mead)
    t_nm = time.perf_counter() - t0
    t0 = time.perf_counter()
    T_k = extrinsics_kabsch(pl, pr)
    t_k = time.perf_counter() - t0
    t0 = time.perf_counter()
    T_sc, rms = extrinsics_stereo_calibrate(left, right, uv_left, uv_right, board)
    t_sc = time.perf_counter() - t0
    for name, T, secs, n in (("nelder-mead", T_nm, t_nm, nfev), ("kabsch", T_k, t_k, 0),
                             ("stereo-calibrate", T_sc, t_sc, 0)):
        estimates.append(ExtrinsicsEstimate(
            method=name, left2right=T, rms_3d=rms_point_distance(T, pl, pr),
            rms_px=_stereo_reprojection_rms(T, left.camera, right.camera, board2left,
                                            uv_left, uv_right, board),
            seconds=secs, evaluations=n))
    chosen = next(e for e in estimates if e.method == method)
    rig = CameraRig(cameras=(left.camera, right.camera),
                    cam2world=np.stack([np.eye(4), invert_transform(chosen.left2right)]),
                    names=tuple(names))
    gap = np.max(np.linalg.norm((pl @ T_nm[:3, :3].T + T_nm[:3, 3])
                                - (pl @ T_k[:3, :3].T + T_k[:3, 3]), axis=1))
    adjacent = float(np.mean(adjacent_corner_distances(rig, uv_left, uv_right, board)))
    return StereoCalibration(rig=rig, left=left, right=right, estimates=tuple(estimates),
                             method=method, rms_px=rms, pairs=np.stack([both, both], axis=1),
                             skipped=skipped, renumbered=renumbered, nm_vs_kabsch=float(gap),
                             adjacent_distance=adjacent, board=board,
                             seconds=time.perf_counter() - start)
