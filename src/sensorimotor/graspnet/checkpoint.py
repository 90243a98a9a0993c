"""Weights files: plain state dicts in safetensors (or torch files loaded weights-only).

Nothing here unpickles arbitrary objects: a ``.safetensors`` file holds tensors only and
its metadata carries the network configuration as JSON; a ``.pt``/``.pth`` file is read
with ``torch.load(weights_only=True)``, which refuses anything but tensors and plain
containers. Weights that do not match the configuration are refused with the names and
shapes that differ.
"""

from __future__ import annotations

import json
import pickle
import warnings
from pathlib import Path

import torch

from sensorimotor.errors import InputError
from sensorimotor.graspnet.config import GraspNetConfig
from sensorimotor.graspnet.model import GraspNet

__all__ = ["load_model", "load_state_dict", "save_weights"]


def save_weights(model: GraspNet, path: Path, extra: dict | None = None) -> Path:
    """Write the model's state dict and config to ``path`` (.safetensors)."""
    from safetensors.torch import save_file

    path = Path(path)
    state = {k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
    meta = {"config": json.dumps(model.config.to_dict())}
    if extra:
        meta["extra"] = json.dumps(extra)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    save_file(state, str(tmp), metadata=meta)
    tmp.replace(path)
    return path


def load_state_dict(path: Path) -> tuple[dict[str, torch.Tensor], GraspNetConfig | None]:
    """The state dict in ``path`` and the config stored with it (None if absent)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: weights file not found")
    if path.suffix == ".safetensors":
        from safetensors import SafetensorError, safe_open

        try:
            with safe_open(str(path), framework="pt") as f:
                meta = f.metadata() or {}
                state = {k: f.get_tensor(k) for k in f.keys()}  # noqa: SIM118
        except (SafetensorError, OSError, ValueError) as exc:
            raise InputError(f"{path}: not a valid safetensors file ({exc})") from None
        config = None
        if "config" in meta:
            try:
                config = GraspNetConfig.from_dict(json.loads(meta["config"]))
            except (ValueError, TypeError) as exc:
                raise InputError(f"{path}: bad config in metadata ({exc})") from None
        return state, config
    try:
        with warnings.catch_warnings():  # torch's notes on unusual pickle protocols
            warnings.simplefilter("ignore")
            obj = torch.load(path, map_location="cpu", weights_only=True)
    except (pickle.UnpicklingError, RuntimeError, EOFError, AttributeError,
            ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"{path}: refused: not a plain weights-only state dict "
                         f"({first})") from None
    if isinstance(obj, dict) and "model" in obj and isinstance(obj["model"], dict):
        obj = obj["model"]
    if not isinstance(obj, dict) or not all(isinstance(v, torch.Tensor) for v in obj.values()):
        raise InputError(f"{path}: not a state dict of tensors")
    return obj, None


def load_model(path: Path, config: GraspNetConfig | None = None) -> GraspNet:
    """A :class:`GraspNet` with the weights in ``path``, in eval mode.

    ``config`` defaults to the one stored in the file. Weights that do not fit the
    configuration raise InputError listing the differences.
    """
    state, stored = load_state_dict(path)
    config = config or stored
    if config is None:
        raise InputError(f"{path}: the file stores no config; pass one")
    model = GraspNet(config)
    own = model.state_dict()
    missing = sorted(set(own) - set(state))
    unexpected = sorted(set(state) - set(own))
    wrong = sorted(k for k in set(own) & set(state) if own[k].shape != state[k].shape)
    if missing or unexpected or wrong:
        parts = []
        if missing:
            parts.append(f"missing {missing[:4]}{'...' if len(missing) > 4 else ''}")
        if unexpected:
            parts.append(f"unexpected {unexpected[:4]}{'...' if len(unexpected) > 4 else ''}")
        if wrong:
            parts.append("shape mismatch " + ", ".join(
                f"{k} {tuple(state[k].shape)} vs {tuple(own[k].shape)}" for k in wrong[:3]))
        raise InputError(f"{path}: weights do not match the configuration {config}: "
                         + "; ".join(parts))
    model.load_state_dict(state)
    model.eval()
    return model
