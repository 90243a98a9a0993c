"""Reading and writing images, cameras and rigs, with errors that name the file."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sensorimotor.errors import InputError

__all__ = ["read_camera", "read_image", "read_mapping", "read_rig", "write_mapping"]

_IMREAD_MODES = {"color": 1, "gray": 0, "unchanged": -1}  # cv2.IMREAD_* values


def read_image(path: str | Path, mode: str = "color") -> NDArray[Any]:
    """Read an image file.

    Parameters
    ----------
    path : str or Path
    mode : {"color", "gray", "unchanged"}
        ``color`` gives (H, W, 3) BGR uint8 (OpenCV's channel order), ``gray`` (H, W)
        uint8, ``unchanged`` whatever the file holds (e.g. float32 depth TIFFs).

    Raises
    ------
    InputError
        When the file is missing, empty or not a readable image.
    """
    import cv2

    if mode not in _IMREAD_MODES:
        raise ValueError(f"mode: expected one of {sorted(_IMREAD_MODES)}, got {mode!r}")
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such image file")
    data = np.fromfile(path, dtype=np.uint8)
    if data.size == 0:
        raise InputError(f"{path}: the file is empty")
    image = cv2.imdecode(data, _IMREAD_MODES[mode])
    if image is None or image.size == 0:
        raise InputError(f"{path}: not a readable image")
    return image


def read_mapping(path: Path) -> Any:
    """Parse a YAML (``.yaml``/``.yml``) or JSON file."""
    import yaml

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    text = path.read_text(encoding="utf-8", errors="replace")
    try:
        if path.suffix.lower() == ".json":
            return json.loads(text)
        return yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as exc:
        first = str(exc).strip().splitlines()[0]
        raise InputError(f"{path}: malformed {path.suffix.lstrip('.').upper()}: {first}") from exc


def write_mapping(path: Path, data: Any) -> None:
    """Write ``data`` as JSON (``.json``) or YAML (anything else)."""
    import yaml

    path = Path(path)
    if path.suffix.lower() == ".json":
        path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    else:
        path.write_text(yaml.safe_dump(data, sort_keys=False, default_flow_style=None),
                        encoding="utf-8")


def _is_opencv_storage(path: Path) -> bool:
    if path.suffix.lower() == ".xml":
        return True
    with path.open("rb") as f:
        head = f.read(4096)
    # OpenCV writes "%YAML:1.0" (3.x/4.x) or "%YAML 1.2" (5.x) and tags its matrices
    return head.startswith(b"%YAML") and b"!!opencv-" in head



def _read_storage(path: Path) -> dict[str, Any]:
    """All top-level matrices and numbers of an OpenCV FileStorage file."""
    import cv2

    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except cv2.error as exc:
        raise InputError(f"{path}: not a readable OpenCV FileStorage file") from exc
    if not fs.isOpened():
        raise InputError(f"{path}: not a readable OpenCV FileStorage file")
    try:
        root = fs.root()
        out: dict[str, Any] = {}
        for key in root.keys():  # noqa: SIM118 (a cv2.FileNode, not a dict)
            node = fs.getNode(key)
            if node.isMap():
                mat = node.mat()
                if mat is not None:
                    out[key] = np.asarray(mat, dtype=np.float64)
            elif node.isReal() or node.isInt():
                out[key] = node.real()
            elif node.isSeq():
                out[key] = np.array([node.at(i).real() for i in range(node.size())])
        return out
    finally:
        fs.release()


def _pick(values: dict[str, Any], names: tuple[str, ...]) -> Any:
    for n in names:
        if n in values:
            return values[n]
    return None


def _storage_image_size(values: dict[str, Any], path: Path,
                        image_size: tuple[int, int] | None) -> tuple[int, int]:
    size = _pick(values, ("image_size", "imageSize", "image_Size"))
    if size is not None:
        size = np.asarray(size).ravel()
        return int(size[0]), int(size[1])
    if "image_width" in values and "image_height" in values:
        return int(values["image_width"]), int(values["image_height"])
    if image_size is not None:
        return int(image_size[0]), int(image_size[1])
    raise InputError(f"{path}: the file gives no image size (imageSize or "
                     "image_width/image_height): pass image_size=(width, height)")


def read_camera(path: Path):
    """A :class:`CameraModel` from YAML/JSON (this package's format) or OpenCV storage."""
    from sensorimotor.camera.model import CameraModel

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such camera file")
    if _is_opencv_storage(path):
        values = _read_storage(path)
        K = _pick(values, ("K", "camera_matrix", "cameraMatrix", "K1"))
        D = _pick(values, ("D", "dist", "distortion_coefficients", "distCoeffs", "D1"))
        if K is None:
            raise InputError(f"{path}: no camera matrix (K, camera_matrix or cameraMatrix)")
        data = {"K": np.asarray(K).reshape(3, 3),
                "dist": [] if D is None else np.asarray(D).ravel(),
                "image_size": _storage_image_size(values, path, None)}
        return CameraModel.from_dict(data, str(path))
    data = read_mapping(path)
    if isinstance(data, dict) and "camera" in data:
        data = data["camera"]
    return CameraModel.from_dict(data, str(path))


def read_rig(path: Path, image_size: tuple[int, int] | None = None):
    """A :class:`CameraRig` from YAML/JSON (this package's format) or an OpenCV stereo
    FileStorage file with K1, D1, K2, D2, R, T."""
    import cv2

    from sensorimotor.camera.model import CameraModel
    from sensorimotor.camera.rig import CameraRig

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such rig file")
    if _is_opencv_storage(path):
        values = _read_storage(path)
        missing = [k for k in ("K1", "D1", "K2", "D2", "R", "T") if k not in values]
        if missing:
            raise InputError(f"{path}: OpenCV stereo file lacks {', '.join(missing)}")
        size = _storage_image_size(values, path, image_size)
        try:
            cams = [CameraModel(K=values[f"K{i}"].reshape(3, 3), image_size=size,
                                dist=values[f"D{i}"].ravel()) for i in (1, 2)]
            R = np.asarray(values["R"], dtype=np.float64)
            if R.size == 3:  # a rotation vector (Rodrigues), as some scripts save it
                R = cv2.Rodrigues(R.reshape(3, 1))[0]
            return CameraRig.stereo(cams[0], cams[1], R.reshape(3, 3), values["T"].ravel())
        except ValueError as exc:
            raise InputError(f"{path}: {exc}") from exc
    return CameraRig.from_dict(read_mapping(path), str(path))
