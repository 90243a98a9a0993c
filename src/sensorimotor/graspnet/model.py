"""The grasp network: a residual U-Net with instance normalization and FPN fusion.

Wang et al., "Robot grasp detection based on a stable lightweight network", Chinese
Journal of Lasers 2023: an encoder of three convolutions (9x9 stride 1, 4x4 stride 2,
4x4 stride 2), residual blocks at 1/4 resolution, a decoder of two transposed
convolutions and a 9x9 convolution, with instance normalization in every block and
FPN-style lateral 1x1 convolutions adding the high-resolution encoder features to the
decoder's. Four heads give, at input resolution, the grasp quality, cos 2θ, sin 2θ and
the opening width (divided by :data:`~sensorimotor.graspnet.config.WIDTH_SCALE_PX`).

With ``norm="batch", fpn=False`` the same code is GR-ConvNet (Kumra et al., IROS 2020)
at 16 channels. This module only defines the network.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from sensorimotor.graspnet.config import PAPER, GraspNetConfig

__all__ = ["GraspNet", "ResidualBlock", "count_parameters"]


def _norm(kind: str, channels: int) -> nn.Module:
    if kind == "instance":
        return nn.InstanceNorm2d(channels, affine=False, track_running_stats=False)
    if kind == "batch":
        return nn.BatchNorm2d(channels)
    return nn.Identity()


class ResidualBlock(nn.Module):
    """Two 3x3 convolutions with normalization and an identity shortcut (He et al. 2016)."""

    def __init__(self, channels: int, norm: str) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(channels, channels, 3, padding=1)
        self.norm1 = _norm(norm, channels)
        self.conv2 = nn.Conv2d(channels, channels, 3, padding=1)
        self.norm2 = _norm(norm, channels)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = F.relu(self.norm1(self.conv1(x)))
        return x + self.norm2(self.conv2(y))


class GraspNet(nn.Module):
    """Pixel-wise grasp network.

    Parameters
    ----------
    config : GraspNetConfig
        Architecture (see :mod:`sensorimotor.graspnet.config`).

    Notes
    -----
    ``forward(x)`` takes ``x`` of shape (B, C, H, W) with C = ``config.in_channels`` and
    returns a tensor of shape (B, 4, H, W): quality, cos 2θ, sin 2θ, width. Any H, W works:
    the input is padded (replicate) to a multiple of 4 and the output cropped back.
    """

    def __init__(self, config: GraspNetConfig = PAPER) -> None:
        super().__init__()
        c, k, norm = config.channels, config.first_kernel, config.norm
        self.config = config
        self.conv1 = nn.Conv2d(config.in_channels, c, k, padding=k // 2)
        self.norm1 = _norm(norm, c)
        self.conv2 = nn.Conv2d(c, 2 * c, 4, stride=2, padding=1)
        self.norm2 = _norm(norm, 2 * c)
        self.conv3 = nn.Conv2d(2 * c, 4 * c, 4, stride=2, padding=1)
        self.norm3 = _norm(norm, 4 * c)
        self.res = nn.Sequential(*[ResidualBlock(4 * c, norm)
                                   for _ in range(config.residual_blocks)])
        self.up1 = nn.ConvTranspose2d(4 * c, 2 * c, 4, stride=2, padding=1)
        self.norm4 = _norm(norm, 2 * c)
        self.up2 = nn.ConvTranspose2d(2 * c, c, 4, stride=2, padding=1)
        self.norm5 = _norm(norm, c)
        self.conv6 = nn.Conv2d(c, c, k, padding=k // 2)
        if config.fpn:
            self.lateral2 = nn.Conv2d(2 * c, 2 * c, 1)
            self.lateral1 = nn.Conv2d(c, c, 1)
        # quality, cos 2θ, sin 2θ, width: one 2x2 convolution (as GR-ConvNet's four heads)
        self.head = nn.Conv2d(c, 4, 2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        height, width = x.shape[-2], x.shape[-1]
        pad_h, pad_w = (-height) % 4, (-width) % 4
        if pad_h or pad_w:
            x = F.pad(x, (0, pad_w, 0, pad_h), mode="replicate")
        x1 = F.relu(self.norm1(self.conv1(x)))
        x2 = F.relu(self.norm2(self.conv2(x1)))
        x3 = F.relu(self.norm3(self.conv3(x2)))
        y = self.up1(self.res(x3))
        if self.config.fpn:
            y = y + self.lateral2(x2)
        y = F.relu(self.norm4(y))
        y = self.up2(y)
        if self.config.fpn:
            y = y + self.lateral1(x1)
        y = F.relu(self.norm5(y))
        y = self.conv6(y)
        out = self.head(F.pad(y, (0, 1, 0, 1), mode="replicate"))
        if pad_h or pad_w:
            out = out[..., :height, :width]
        return out


def count_parameters(model: nn.Module) -> int:
    """Number of trainable parameters."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)
