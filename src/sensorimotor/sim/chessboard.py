"""A chessboard seen by a camera of known intrinsics, distortion and pose, with exact truth.

The renderer traces one ray per sub-pixel sample: the sample's pixel is undistorted to a
normalised ray (:meth:`CameraModel.normalize`, Newton's method, so it inverts the forward
distortion that :meth:`CameraModel.project` applies to the truth to machine precision), the
ray is intersected with the board plane ``z = 0`` of the board frame, and the sample takes
the colour of the square it hits. Averaging ``supersample x supersample`` samples per pixel
is the anti-aliasing (area coverage), then a Gaussian blur stands for the lens and a
Gaussian noise for the sensor. The truth corners are the projections of
:meth:`BoardSpec.object_points`, so a detector's error is measured against exact values.

Board layout (the board frame of :class:`~sensorimotor.camera.calibration.BoardSpec`):
``cols + 1`` by ``rows + 1`` squares, inner corner ``(c, r)`` at ``(c s, r s, 0)``, the
square with its top-left at ``(-s, -s)`` black, and a white border around the outer
squares. The board's z axis points away from the camera when it faces it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sensorimotor.camera.calibration import BoardSpec
from sensorimotor.camera.model import CameraModel
from sensorimotor.camera.rig import CameraRig, invert_transform

__all__ = [
    "ChessboardRenderOptions",
    "ChessboardView",
    "PixelRays",
    "StereoChessboardViews",
    "board_outline",
    "default_stereo_rig",
    "pixel_rays",
    "random_board_poses",
    "render_chessboard",
    "render_stereo_views",
    "write_stereo_views",
]


@dataclass(frozen=True)
class ChessboardRenderOptions:
    """How a chessboard image is drawn."""

    supersample: int = 3  # samples per pixel along each axis (anti-aliasing), count
    blur_sigma_px: float = 0.7  # Gaussian blur of the optics, pixels (0: none)
    noise_sigma: float = 2.0  # Gaussian sensor noise, gray levels of 0..255 (0: none)
    black: float = 25.0  # gray level of the black squares, 0..255
    white: float = 225.0  # gray level of the white squares and the border, 0..255
    background: float = 110.0  # gray level where the ray misses the board, 0..255
    border_squares: float = 0.6  # white border around the outer squares, in squares

    def __post_init__(self) -> None:
        if int(self.supersample) != self.supersample or self.supersample < 1:
            raise ValueError(f"supersample: expected an integer >= 1, got {self.supersample}")
        if self.blur_sigma_px < 0 or self.noise_sigma < 0 or self.border_squares < 0:
            raise ValueError("blur_sigma_px, noise_sigma, border_squares: expected >= 0")
        for name in ("black", "white", "background"):
            if not 0 <= getattr(self, name) <= 255:
                raise ValueError(f"{name}: expected a gray level in 0..255")


@dataclass(frozen=True)
class PixelRays:
    """Undistorted rays of every sub-pixel sample of a camera (reusable across views).

    Attributes
    ----------
    directions : ndarray of shape (H * n, W * n, 3)
        Ray directions ``(x, y, 1)`` in the camera frame (not unit length).
    supersample : int
        ``n``.
    image_size : tuple of int
        (width, height) of the camera.
    """

    directions: NDArray[np.float64]
    supersample: int
    image_size: tuple[int, int]


def pixel_rays(camera: CameraModel, supersample: int = 3) -> PixelRays:
    """The rays through ``supersample**2`` samples of every pixel of ``camera``.

    Sample ``(i, j)`` of pixel ``(u, v)`` sits at ``(u + (i + 0.5) / n - 0.5,
    v + (j + 0.5) / n - 0.5)``, the centres of an ``n x n`` grid over the pixel's square.
    """
    if not isinstance(camera, CameraModel):
        raise ValueError(f"camera: expected a CameraModel, got {type(camera).__name__}")
    n = int(supersample)
    if n < 1:
        raise ValueError(f"supersample: expected >= 1, got {supersample}")
    w, h = camera.image_size
    offsets = (np.arange(n) + 0.5) / n - 0.5
    us = (np.arange(w)[:, None] + offsets[None, :]).ravel()
    vs = (np.arange(h)[:, None] + offsets[None, :]).ravel()
    uu, vv = np.meshgrid(us, vs)
    xy = camera.normalize(np.stack([uu.ravel(), vv.ravel()], axis=1))
    d = np.concatenate([xy, np.ones((xy.shape[0], 1))], axis=1).reshape(h * n, w * n, 3)
    return PixelRays(directions=d, supersample=n, image_size=(w, h))


@dataclass(frozen=True)
class ChessboardView:
    """A rendered view and its truth.

    Attributes
    ----------
    image : ndarray of shape (H, W) of uint8
    corners : ndarray of shape (cols * rows, 2)
        True ``uv`` of the inner corners (with distortion), board order.
    visible : ndarray of shape (cols * rows,) of bool
        Whether each corner lies inside the image.
    board2cam : ndarray of shape (4, 4)
    """

    image: NDArray[np.uint8]
    corners: NDArray[np.float64]
    visible: NDArray[np.bool_]
    board2cam: NDArray[np.float64]

    def __post_init__(self) -> None:
        if self.image.ndim != 2:
            raise ValueError("image: expected shape (H, W)")
        if self.corners.ndim != 2 or self.corners.shape[1] != 2:
            raise ValueError("corners: expected shape (N, 2)")
        if self.visible.shape != (self.corners.shape[0],):
            raise ValueError("visible: expected shape (N,)")
        if self.board2cam.shape != (4, 4):
            raise ValueError("board2cam: expected shape (4, 4)")


def _check_pose(T: ArrayLike, name: str) -> NDArray[np.float64]:
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError(f"{name}: expected a finite 4x4 transform, got shape {T.shape}")
    R = T[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise ValueError(f"{name}: the rotation part is not a rotation")
    return T


def board_outline(board: BoardSpec, border_squares: float = 0.0) -> NDArray[np.float64]:
    """The four outer corners (4, 3) of the board (its squares plus a border), board frame."""
    s = board.square
    lo = -s * (1.0 + border_squares)
    hx = s * (board.cols + border_squares)
    hy = s * (board.rows + border_squares)
    return np.array([[lo, lo, 0.0], [hx, lo, 0.0], [hx, hy, 0.0], [lo, hy, 0.0]])


def render_chessboard(camera: CameraModel, board: BoardSpec, board2cam: ArrayLike,
                      rng: np.random.Generator, options: ChessboardRenderOptions | None = None,
                      *, rays: PixelRays | None = None) -> ChessboardView:
    """Draw ``board`` at pose ``board2cam`` as ``camera`` sees it.

    Parameters
    ----------
    camera : CameraModel
    board : BoardSpec
    board2cam : array_like of shape (4, 4)
        Maps board coordinates into the camera frame.
    rng : numpy.random.Generator
        Source of the sensor noise.
    options : ChessboardRenderOptions, optional
    rays : PixelRays, optional
        Precomputed :func:`pixel_rays` of this camera (saves the undistortion when many
        views are drawn); must match the camera's size and ``options.supersample``.

    Returns
    -------
    ChessboardView
    """
    import cv2

    options = options or ChessboardRenderOptions()
    T = _check_pose(board2cam, "board2cam")
    n = int(options.supersample)
    if rays is None:
        rays = pixel_rays(camera, n)
    if rays.supersample != n or tuple(rays.image_size) != tuple(camera.image_size):
        raise ValueError("rays: computed for another camera size or supersample")
    R, t = T[:3, :3], T[:3, 3]
    origin = -R.T @ t  # camera centre in the board frame
    d = rays.directions @ R  # rows are R^T d: directions in the board frame
    with np.errstate(divide="ignore", invalid="ignore"):
        s = -origin[2] / d[..., 2]
        bx = origin[0] + s * d[..., 0]
        by = origin[1] + s * d[..., 1]
    hit = np.isfinite(s) & (s > 0)
    sq = board.square
    border = options.border_squares * sq
    on_board = (hit & (bx >= -sq - border) & (bx <= board.cols * sq + border)
                & (by >= -sq - border) & (by <= board.rows * sq + border))
    in_squares = (on_board & (bx >= -sq) & (bx < board.cols * sq)
                  & (by >= -sq) & (by < board.rows * sq))
    with np.errstate(invalid="ignore"):
        parity = (np.floor(np.where(in_squares, bx, 0) / sq)
                  + np.floor(np.where(in_squares, by, 0) / sq)).astype(np.int64) % 2
    fine = np.full(d.shape[:2], options.background, dtype=np.float64)
    fine[on_board] = options.white
    fine[in_squares & (parity == 0)] = options.black
    w, h = camera.image_size
    img = fine.reshape(h, n, w, n).mean(axis=(1, 3))
    if options.blur_sigma_px > 0:
        img = cv2.GaussianBlur(img, (0, 0), options.blur_sigma_px,
                               borderType=cv2.BORDER_REFLECT)
    if options.noise_sigma > 0:
        img = img + rng.normal(0.0, options.noise_sigma, img.shape)
    image = np.clip(np.round(img), 0, 255).astype(np.uint8)
    pts = board.object_points() @ R.T + t
    corners = camera.project(pts)
    visible = camera.in_image(np.nan_to_num(corners, nan=-1e9))
    return ChessboardView(image=image, corners=corners, visible=visible, board2cam=T)


def _rotation(axis: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    axis = axis / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * (K @ K)


def _sample_pose(camera: CameraModel, board: BoardSpec, rng: np.random.Generator,
                 fill: tuple[float, float], tilt: tuple[float, float], max_yaw: float
                 ) -> NDArray[np.float64]:
    tilt_axis = np.array([np.cos(a := rng.uniform(0, 2 * np.pi)), np.sin(a), 0.0])
    R = (_rotation(tilt_axis, rng.uniform(*tilt))
         @ _rotation(np.array([0.0, 0.0, 1.0]), rng.uniform(-max_yaw, max_yaw)))
    width = (board.cols + 1) * board.square
    z = camera.fx * width / (rng.uniform(*fill) * camera.width)
    w, h = camera.image_size
    target = np.array([[rng.uniform(0.3, 0.7) * w, rng.uniform(0.3, 0.7) * h]])
    xy = camera.normalize(target)[0]
    centre_cam = np.array([xy[0] * z, xy[1] * z, z])
    centre_board = np.array([(board.cols - 1) * board.square / 2,
                             (board.rows - 1) * board.square / 2, 0.0])
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = centre_cam - R @ centre_board
    return T


def _fits(camera: CameraModel, board: BoardSpec, T: NDArray[np.float64],
          border_squares: float, margin_px: float) -> bool:
    # The outline's edges are sampled (distortion bends them) and must all be in view.
    outline = board_outline(board, border_squares)
    edges = np.concatenate([outline[i] + np.linspace(0, 1, 16)[:, None]
                            * (outline[(i + 1) % 4] - outline[i]) for i in range(4)])
    pts = edges @ T[:3, :3].T + T[:3, 3]
    if np.any(pts[:, 2] <= 0):
        return False
    uv = camera.project(pts)
    return bool(np.all(np.isfinite(uv)) and np.all(camera.in_image(uv, margin=margin_px)))


def random_board_poses(camera: CameraModel, board: BoardSpec, n: int,
                       rng: np.random.Generator, *, fill: tuple[float, float] = (0.4, 0.75),
                       min_tilt_deg: float = 15.0, max_tilt_deg: float = 50.0,
                       max_yaw_deg: float = 20.0,
                       border_squares: float = 0.6, margin_px: float = 4.0,
                       also_in: Sequence[tuple[CameraModel, NDArray[np.float64]]] = (),
                       max_tries: int = 2000) -> NDArray[np.float64]:
    """Random board poses (n, 4, 4) ``board2cam`` whose whole board is in view.

    Each pose tilts the board by ``min_tilt_deg`` to ``max_tilt_deg`` (uniform) about a
    random in-plane axis (tilted views are what pins the focal length down), turns it
    up to ``max_yaw_deg`` about its normal, places it so that its width fills a fraction
    ``fill`` of the image, centred on a random pixel of the middle of the image, and keeps
    it only if the board with its border projects inside the image (and inside every
    ``(camera, cam2this)`` of ``also_in``, for a rig).

    Raises
    ------
    ValueError
        When ``max_tries`` samples find fewer than ``n`` poses that fit.
    """
    if int(n) != n or n < 1:
        raise ValueError(f"n: expected a positive number of views, got {n}")
    lo, hi = fill
    if not 0 < lo <= hi <= 1.5:
        raise ValueError(f"fill: expected 0 < low <= high <= 1.5, got {fill}")
    if not 0 <= min_tilt_deg <= max_tilt_deg < 90:
        raise ValueError(f"min_tilt_deg, max_tilt_deg: expected 0 <= min <= max < 90, got "
                         f"{min_tilt_deg}, {max_tilt_deg}")
    poses = []
    tries = 0
    while len(poses) < n:
        tries += 1
        if tries > max_tries:
            raise ValueError(f"fill: found only {len(poses)} of {n} board poses in view after "
                             f"{max_tries} tries (make the board smaller in the image)")
        T = _sample_pose(camera, board, rng, fill,
                         (np.radians(min_tilt_deg), np.radians(max_tilt_deg)),
                         np.radians(max_yaw_deg))
        if not _fits(camera, board, T, border_squares, margin_px):
            continue
        if not all(_fits(cam, board, X @ T, border_squares, margin_px) for cam, X in also_in):
            continue
        poses.append(T)
    return np.stack(poses)


@dataclass(frozen=True)
class StereoChessboardViews:
    """Views of one board by both cameras of a rig, with the truth."""

    rig: CameraRig
    left: tuple[ChessboardView, ...]
    right: tuple[ChessboardView, ...]

    @property
    def board2world(self) -> NDArray[np.float64]:
        """(V, 4, 4) board poses in the rig's world frame."""
        return np.stack([self.rig.cam2world[0] @ v.board2cam for v in self.left])


def render_stereo_views(rig: CameraRig, board: BoardSpec, n: int, rng: np.random.Generator,
                        options: ChessboardRenderOptions | None = None,
                        **pose_kwargs: float) -> StereoChessboardViews:
    """``n`` synchronised views of ``board`` by the two cameras of ``rig``.

    Poses come from :func:`random_board_poses` in camera 0 (keeping only those the board
    fits in camera 1 too); ``pose_kwargs`` go to it.
    """
    if len(rig) != 2:
        raise ValueError(f"rig: expected two cameras, got {len(rig)}")
    options = options or ChessboardRenderOptions()
    cam0, cam1 = rig.cameras
    left2right = invert_transform(rig.cam2world[1]) @ rig.cam2world[0]
    poses = random_board_poses(cam0, board, n, rng, border_squares=options.border_squares,
                               also_in=((cam1, left2right),), **pose_kwargs)
    rays0 = pixel_rays(cam0, options.supersample)
    rays1 = pixel_rays(cam1, options.supersample)
    left = tuple(render_chessboard(cam0, board, T, rng, options, rays=rays0) for T in poses)
    right = tuple(render_chessboard(cam1, board, left2right @ T, rng, options, rays=rays1)
                  for T in poses)
    return StereoChessboardViews(rig=rig, left=left, right=right)


def default_stereo_rig(baseline: float = 3.6) -> CameraRig:
    """The simulated rig of the demo and tests: two 640x480 cameras with different,
    realistic intrinsics and barrel distortion, the right one ``baseline`` to the right
    (length unit of the board's square), turned by about 3 degrees."""
    if not np.isfinite(baseline) or baseline <= 0:
        raise ValueError(f"baseline: expected a positive length, got {baseline}")
    left = CameraModel.from_intrinsics(610.0, 606.0, 322.0, 238.0, (640, 480),
                                       dist=[-0.28, 0.11, 0.0005, -0.0003, -0.02])
    right = CameraModel.from_intrinsics(600.0, 598.0, 316.0, 244.0, (640, 480),
                                        dist=[-0.25, 0.08, -0.0004, 0.0002, -0.01])
    R = _rotation(np.array([0.2, -1.0, 0.1]), np.radians(3.0))
    T = np.array([-baseline, 0.02 * baseline, 0.01 * baseline])
    return CameraRig.stereo(left, right, R, T)


def write_stereo_views(out_dir: str | Path, rig: CameraRig, board: BoardSpec, n: int,
                       rng: np.random.Generator,
                       options: ChessboardRenderOptions | None = None) -> dict[str, Any]:
    """Render ``n`` stereo views into ``out_dir`` as ``left_NN.png`` / ``right_NN.png``
    with the true rig (``rig_true.yaml``) and the true corners and board poses
    (``truth.json``); return the truth as a JSON-ready mapping."""
    import json

    import cv2

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    views = render_stereo_views(rig, board, n, rng, options)
    files = []
    for i, (a, b) in enumerate(zip(views.left, views.right, strict=True)):
        names = (f"left_{i + 1:02d}.png", f"right_{i + 1:02d}.png")
        for name, view in zip(names, (a, b), strict=True):
            if not cv2.imwrite(str(out / name), view.image):
                raise OSError(f"{out / name}: could not write the image")
        files.append(names)
    rig.save(out / "rig_true.yaml")
    truth = {"board": str(board), "square": board.square, "rig": rig.to_dict(),
             "baseline": rig.baseline(0, 1), "files": files,
             "corners_left": [v.corners.tolist() for v in views.left],
             "corners_right": [v.corners.tolist() for v in views.right],
             "board2left": [v.board2cam.tolist() for v in views.left]}
    (out / "truth.json").write_text(json.dumps(truth))
    return {k: v for k, v in truth.items() if not k.startswith("corners")}
