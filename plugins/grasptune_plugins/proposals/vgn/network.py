"""VGN's fully convolutional 3-D network (Breyer et al., CoRL 2020) in plain PyTorch.

Layer names match ``vgn_conv.pth`` (ethz-asl/vgn ``assets/models`` @6875cfc), so the state dict loads
with ``strict=True``. Input: a (B, 1, 40, 40, 40) TSDF grid indexed (x, y, z) = voxel (i, j, k) of the
task frame. Outputs per voxel: grasp quality in [0, 1], a unit quaternion in scipy (x, y, z, w) order,
and the opening width in **voxel units** (spec section 1.2).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from grasptune_sdk.config import model_file
from grasptune_sdk.errors import CheckpointError

from ..common import check_array

GRID_SIZE = 40
WEIGHTS_RELATIVE = "vgn/vgn_conv.pth"


def _conv(in_ch: int, out_ch: int, kernel: int, stride: int = 1) -> nn.Conv3d:
    return nn.Conv3d(in_ch, out_ch, kernel, stride=stride, padding=kernel // 2)


class _Encoder(nn.Module):
    def __init__(self) -> None:
        super().__init__()
        self.conv1 = _conv(1, 16, 5, 2)
        self.conv2 = _conv(16, 32, 3, 2)
        self.conv3 = _conv(32, 64, 3, 2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu(self.conv3(F.relu(self.conv2(F.relu(self.conv1(x))))))


class _Decoder(nn.Module):
    def __init__(self) -> None:
        super().__init__()
        self.conv1 = _conv(64, 64, 3)
        self.conv2 = _conv(64, 32, 3)
        self.conv3 = _conv(32, 16, 5)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        # Nearest-neighbour upsampling to absolute sizes, as the original (no skip connections).
        x = F.interpolate(F.relu(self.conv1(x)), size=10)
        x = F.interpolate(F.relu(self.conv2(x)), size=20)
        return F.interpolate(F.relu(self.conv3(x)), size=GRID_SIZE)


class VGNNet(nn.Module):
    """Encoder-decoder with three heads: quality (sigmoid), rotation (L2-normalised), width (linear)."""

    def __init__(self) -> None:
        super().__init__()
        self.encoder = _Encoder()
        self.decoder = _Decoder()
        self.conv_qual = _conv(16, 1, 5)
        self.conv_rot = _conv(16, 4, 5)
        self.conv_width = _conv(16, 1, 5)

    def forward(self, tsdf: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(B,1,40,40,40) -> quality (B,1,40^3), quaternion xyzw (B,4,40^3), width in voxels (B,1,40^3)."""
        x = self.decoder(self.encoder(tsdf))
        quality = torch.sigmoid(self.conv_qual(x))
        rotation = F.normalize(self.conv_rot(x), dim=1)
        return quality, rotation, self.conv_width(x)


@dataclass(frozen=True)
class VGNOutput:
    """Per-voxel predictions for one grid: ``quality`` (40,40,40), ``quat_xyzw`` (40,40,40,4), ``width_vox``."""

    quality: np.ndarray
    quat_xyzw: np.ndarray
    width_vox: np.ndarray


def load_vgn(weights: str | os.PathLike[str] | None = None) -> VGNNet:
    """VGN with ``vgn/vgn_conv.pth`` from the models folder (or ``weights``), strictly loaded, eval mode, CPU."""
    path = model_file(WEIGHTS_RELATIVE, weights)
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # unpicklable or truncated file: say which file
        raise CheckpointError(f"cannot read VGN weights {path}: {exc}") from exc
    net = VGNNet()
    try:
        net.load_state_dict(state, strict=True)
    except (RuntimeError, TypeError, AttributeError) as exc:
        raise CheckpointError(f"{path} is not a VGN (vgn_conv) state dict: {exc}") from exc
    return net.eval()


def predict(net: VGNNet, tsdf: np.ndarray) -> VGNOutput:
    """Run ``net`` on one (40, 40, 40) TSDF grid (values in [0, 1], 0 = unobserved)."""
    grid = check_array(tsdf, "tsdf", (GRID_SIZE, GRID_SIZE, GRID_SIZE))
    with torch.inference_mode():
        q, r, w = net(torch.from_numpy(grid.astype(np.float32))[None, None])
    return VGNOutput(
        quality=q[0, 0].numpy().astype(np.float64),
        quat_xyzw=np.moveaxis(r[0].numpy(), 0, -1).astype(np.float64),
        width_vox=w[0, 0].numpy().astype(np.float64),
    )
