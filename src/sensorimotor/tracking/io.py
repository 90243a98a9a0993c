"""Files of the dart tracker: board YAML, timestamps, image folders and videos, sequences.

A sequence folder (written by ``sensorimotor sim throw``) holds::

    rig.yaml          the camera rig (sensorimotor.camera format)
    board.yaml        point, normal, up, radius_m [, gravity]
    timestamps.csv    one row per frame: index, then one time per camera (nan: dropped)
    sequence.yaml     fps, Bayer pattern, camera folder names
    truth.json        exact ground truth of every dart
    cam0/000000.png   raw Bayer frames (a dropped frame has no file)
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from sensorimotor.errors import InputError
from sensorimotor.tracking.impact import Board
from sensorimotor.tracking.pipeline import FrameSet

__all__ = ["FolderSource", "load_board", "load_timestamps", "save_board", "write_sequence"]

_IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm"}


def _read_mapping(path: Path) -> dict:
    import yaml

    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror or exc})") from exc
    try:
        data = json.loads(text) if Path(path).suffix == ".json" else yaml.safe_load(text)
    except (yaml.YAMLError, json.JSONDecodeError) as exc:
        raise InputError(f"{path}: not valid YAML/JSON ({str(exc).splitlines()[0]})") from exc
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a mapping at the top level")
    return data


def load_board(path: str | Path) -> tuple[Board, NDArray[np.float64] | None]:
    """The board and the optional gravity vector (3,) from a YAML or JSON file.

    Keys: ``point`` (3), ``normal`` (3, towards the thrower), ``up`` (3), optional
    ``radius_m`` and ``gravity`` (3, m/s^2; default ``-9.80665 * up``).
    """
    path = Path(path)
    data = _read_mapping(path)
    missing = [k for k in ("point", "normal", "up") if k not in data]
    if missing:
        raise InputError(f"{path}: missing {', '.join(missing)}")
    try:
        board = Board(point=np.asarray(data["point"], dtype=float),
                      normal=np.asarray(data["normal"], dtype=float),
                      up=np.asarray(data["up"], dtype=float),
                      radius_m=float(data.get("radius_m", 0.225)))
        g = data.get("gravity")
        gravity = None if g is None else np.asarray(g, dtype=float).reshape(3)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{path}: {exc}") from exc
    if gravity is not None and not np.all(np.isfinite(gravity)):
        raise InputError(f"{path}: gravity must be finite")
    return board, gravity


def save_board(board: Board, path: str | Path,
               gravity: NDArray[np.float64] | None = None) -> None:
    """Write the board (and gravity) as YAML."""
    import yaml

    d = board.to_dict()
    if gravity is not None:
        d["gravity"] = np.asarray(gravity, dtype=float).tolist()
    Path(path).write_text(yaml.safe_dump(d, sort_keys=False))


def load_timestamps(path: str | Path, n_cameras: int) -> NDArray[np.float64]:
    """Frame times (F, C) from a text/CSV file.

    Rows hold one time shared by all cameras, one time per camera, or a frame index
    followed by one time per camera; ``nan`` marks a dropped frame; ``#`` lines and a
    non-numeric header are skipped. Each camera's times must increase strictly.
    """
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except OSError as exc:
        raise InputError(f"{path}: cannot read ({exc.strerror or exc})") from exc
    rows = []
    for k, line in enumerate(lines):
        line = line.split("#")[0].strip()
        if not line:
            continue
        parts = [p for p in re.split(r"[,\s;]+", line) if p]
        try:
            rows.append([float(p) for p in parts])
        except ValueError:
            if rows:
                raise InputError(f"{path}: line {k + 1}: not numbers: {line!r}") from None
            continue  # a header
    if not rows:
        raise InputError(f"{path}: no timestamps")
    widths = {len(r) for r in rows}
    if len(widths) != 1:
        raise InputError(f"{path}: rows have different numbers of columns {sorted(widths)}")
    arr = np.array(rows)
    w = arr.shape[1]
    if w == n_cameras + 1:
        arr = arr[:, 1:]
    elif w == 1:
        arr = np.repeat(arr, n_cameras, axis=1)
    elif w != n_cameras:
        raise InputError(f"{path}: expected 1, {n_cameras} or {n_cameras + 1} columns "
                         f"for {n_cameras} cameras, got {w}")
    if np.isinf(arr).any():
        raise InputError(f"{path}: infinite timestamps")
    for c in range(n_cameras):
        t = arr[:, c][np.isfinite(arr[:, c])]
        d = np.diff(t)
        if np.any(d == 0):
            raise InputError(f"{path}: camera {c} has duplicate timestamps")
        if np.any(d < 0):
            raise InputError(f"{path}: camera {c} timestamps are out of order")
    return arr


def _frame_files(folder: Path) -> dict[int, Path]:
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in _IMAGE_SUFFIXES)
    if not files:
        raise InputError(f"{folder}: no image files")
    if all(p.stem.isdigit() for p in files):
        return {int(p.stem): p for p in files}
    return dict(enumerate(files))


class FolderSource:
    """Frame sets from one image folder or video per camera (a :class:`FrameSource`).

    Parameters
    ----------
    cameras : sequence of path
        One folder of images (numbered file names give the frame index) or one video
        file per camera, in rig order.
    times : ndarray of shape (F, C), optional
        Frame times; without it a folder's ``timestamps.csv`` / ``timestamps.txt`` or the
        video's frame rate is used.
    """

    def __init__(self, cameras: Sequence[str | Path], times: NDArray[np.float64] | None = None
                 ) -> None:
        self.paths = [Path(p) for p in cameras]
        if not self.paths:
            raise InputError("--cam: give one folder or video per camera")
        for p in self.paths:
            if not p.exists():
                raise InputError(f"{p}: no such folder or video")
        self.files: list[dict[int, Path] | None] = []
        self.video_fps: list[float] = []
        for p in self.paths:
            if p.is_dir():
                self.files.append(_frame_files(p))
                self.video_fps.append(float("nan"))
            else:
                import cv2

                cap = cv2.VideoCapture(str(p))
                if not cap.isOpened():
                    raise InputError(f"{p}: cannot open as a video")
                self.video_fps.append(float(cap.get(cv2.CAP_PROP_FPS) or "nan"))
                cap.release()
                self.files.append(None)
        C = len(self.paths)
        if times is None:
            times = self._default_times()
        times = np.asarray(times, dtype=float)
        if times.ndim != 2 or times.shape[1] != C:
            raise InputError(f"timestamps: expected one column per camera ({C}), "
                             f"got shape {times.shape}")
        self.times = times

    def _default_times(self) -> NDArray[np.float64]:
        C = len(self.paths)
        for p in self.paths:
            for name in ("timestamps.csv", "timestamps.txt"):
                for cand in (p / name if p.is_dir() else None, p.parent / name):
                    if cand is not None and cand.is_file():
                        return load_timestamps(cand, C)
        fps = [f for f in self.video_fps if np.isfinite(f) and f > 0]
        if len(fps) == C:
            n = max(self._video_length(p) for p in self.paths)
            return np.repeat((np.arange(n) / fps[0])[:, None], C, axis=1)
        raise InputError("--timestamps: no timestamps file given or found beside the frames")

    @staticmethod
    def _video_length(path: Path) -> int:
        import cv2

        cap = cv2.VideoCapture(str(path))
        n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
        cap.release()
        return max(n, 0)

    def __len__(self) -> int:
        return self.times.shape[0]

    def __iter__(self) -> Iterator[FrameSet]:
        import cv2

        from sensorimotor.camera import read_image

        caps = [None if f is not None else cv2.VideoCapture(str(p))
                for p, f in zip(self.paths, self.files, strict=True)]
        try:
            for k in range(self.times.shape[0]):
                images = []
                for c, files in enumerate(self.files):
                    if files is not None:
                        path = files.get(k)
                        img = None if path is None else read_image(path, mode="unchanged")
                        if img is not None and img.ndim == 3 and img.shape[2] == 4:
                            img = img[..., :3]
                        if img is not None and img.dtype != np.uint8:
                            raise InputError(f"{path}: expected 8-bit images, got {img.dtype}")
                    else:
                        ok, img = caps[c].read()
                        img = img if ok else None
                    images.append(img)
                yield FrameSet(self.times[k], tuple(images))
        finally:
            for cap in caps:
                if cap is not None:
                    cap.release()


def write_sequence(seq, out_dir: str | Path, *, force: bool = False) -> Path:
    """Write a simulated :class:`~sensorimotor.sim.darts.DartSequence` to a folder."""
    import cv2
    import yaml

    out = Path(out_dir)
    if out.exists() and any(out.iterdir()) and not force:
        raise InputError(f"{out}: exists and is not empty (use --force to overwrite)")
    out.mkdir(parents=True, exist_ok=True)
    rig = seq.scene.rig
    rig.save(out / "rig.yaml")
    from sensorimotor.sim.darts import GRAVITY

    save_board(seq.scene.board, out / "board.yaml", GRAVITY)
    names = [f"cam{c}" for c in range(len(rig))]
    with open(out / "timestamps.csv", "w") as fh:
        fh.write("frame," + ",".join(f"t_{n}" for n in names) + "\n")
        for k, row in enumerate(seq.times):
            fh.write(f"{k}," + ",".join("nan" if not np.isfinite(v) else f"{v:.7f}"
                                        for v in row) + "\n")
    for c, n in enumerate(names):
        d = out / n
        d.mkdir(exist_ok=True)
        for k, row in enumerate(seq.frames):
            if row[c] is not None:
                cv2.imwrite(str(d / f"{k:06d}.png"), row[c])
    (out / "sequence.yaml").write_text(yaml.safe_dump(
        {"fps": float(seq.options.fps), "bayer_pattern": seq.options.bayer_pattern,
         "cameras": names, "frames": len(seq.frames)}, sort_keys=False))
    (out / "truth.json").write_text(json.dumps(
        {"darts": [d.to_dict() for d in seq.darts],
         "frame_times": [float(np.nanmax(r)) if np.isfinite(r).any() else None
                         for r in seq.times]}, indent=1))
    return out
