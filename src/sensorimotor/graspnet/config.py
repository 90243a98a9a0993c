"""Configuration of the grasp network: architecture variants are values, never copied files.

:data:`PAPER` is the network of Wang et al., "Robot grasp detection based on a stable
lightweight network", Chinese Journal of Lasers 2023 (residual U-Net, instance
normalization in every block, FPN lateral fusion, 478,900 parameters).
:data:`GRCONVNET16` is GR-ConvNet at 16 channels (Kumra et al., IROS 2020: batch norm,
no lateral connections, 479,156 parameters) built by the same code.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from typing import Any

__all__ = [
    "ABLATIONS",
    "GRCONVNET16",
    "INPUT_CHANNELS",
    "PAPER",
    "PRESETS",
    "WIDTH_SCALE_PX",
    "GraspNetConfig",
]

# Gripper opening, in network-input pixels, that the width map's value 1.0 stands for.
# The one constant used both when drawing targets and when decoding them.
WIDTH_SCALE_PX = 150.0

INPUT_CHANNELS = {"rgbd": 4, "rgb": 3, "depth": 1}
_NORMS = ("instance", "batch", "none")


@dataclass(frozen=True)
class GraspNetConfig:
    """Architecture of :class:`~sensorimotor.graspnet.model.GraspNet`."""

    inputs: str = "rgbd"  # which input channels: "rgbd" (4), "rgb" (3) or "depth" (1)
    channels: int = 16  # channels of the first block; doubled twice by the encoder
    norm: str = "instance"  # normalization in every block: "instance", "batch" or "none"
    fpn: bool = True  # FPN lateral 1x1 fusion of encoder features into the decoder
    residual_blocks: int = 5  # residual blocks at 1/4 resolution
    first_kernel: int = 9  # kernel size (px) of the first and the last full-resolution conv
    input_size: int = 224  # side (px) of the square network input used for training/export

    def __post_init__(self) -> None:
        if self.inputs not in INPUT_CHANNELS:
            raise ValueError(f"inputs must be one of {sorted(INPUT_CHANNELS)}, "
                             f"got {self.inputs!r}")
        if self.norm not in _NORMS:
            raise ValueError(f"norm must be one of {_NORMS}, got {self.norm!r}")
        if self.channels < 1 or self.residual_blocks < 0:
            raise ValueError("channels must be >= 1 and residual_blocks >= 0, got "
                             f"{self.channels}, {self.residual_blocks}")
        if self.first_kernel < 1 or self.first_kernel % 2 == 0:
            raise ValueError(f"first_kernel must be odd and positive, got {self.first_kernel}")
        if self.input_size < 4 or self.input_size % 4:
            raise ValueError(f"input_size must be a positive multiple of 4, "
                             f"got {self.input_size}")
        if not isinstance(self.fpn, bool):
            raise ValueError(f"fpn must be a bool, got {self.fpn!r}")

    @property
    def in_channels(self) -> int:
        """Number of input channels."""
        return INPUT_CHANNELS[self.inputs]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (inverse of :meth:`from_dict`)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> GraspNetConfig:
        """Build from a dictionary; unknown keys raise ValueError naming them."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"config: unknown keys {unknown} (known: {sorted(known)})")
        return cls(**data)


PAPER = GraspNetConfig()
GRCONVNET16 = replace(PAPER, norm="batch", fpn=False)
ABLATIONS = {
    "instance-nofpn": replace(PAPER, fpn=False),
    "batch-fpn": replace(PAPER, norm="batch"),
}
PRESETS = {"paper": PAPER, "grconvnet16": GRCONVNET16, **ABLATIONS}
