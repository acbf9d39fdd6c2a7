"""VRProp-Net+ (paper §3.3): a convolutional encoder of basic blocks, BatchNorm on the feature
vector, then two branches of ReLU + Linear: pose (the 9 entries of a rotation matrix) and shape
(the standardised blend-shape weights; absent for a rigid prop)."""
from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn


class BasicBlock(nn.Module):
    """Two 3x3 convolutions with a residual connection (ResNet's basic block)."""

    def __init__(self, cin: int, cout: int, stride: int):
        super().__init__()
        self.conv1 = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(cout)
        self.conv2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(cout)
        self.skip = (nn.Sequential(nn.Conv2d(cin, cout, 1, stride, bias=False), nn.BatchNorm2d(cout))
                     if stride != 1 or cin != cout else nn.Identity())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = torch.relu(self.bn1(self.conv1(x)))
        return torch.relu(self.bn2(self.conv2(y)) + self.skip(x))


class Encoder(nn.Module):
    def __init__(self, widths=(32, 64, 128, 256)):
        super().__init__()
        self.stem = nn.Sequential(nn.Conv2d(3, widths[0], 5, 2, 2, bias=False), nn.BatchNorm2d(widths[0]), nn.ReLU())
        stages, cin = [], widths[0]
        for w in widths:
            stages.append(BasicBlock(cin, w, 2))
            cin = w
        self.stages = nn.Sequential(*stages)
        self.features = widths[-1]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.stages(self.stem(x)).mean(dim=(2, 3))


@dataclass
class NetConfig:
    n_weights: int
    input_size: int = 96
    widths: tuple[int, ...] = (32, 64, 128, 256)


class VRPropNet(nn.Module):
    """Input: (B, 3, S, S) float, the flattened segmentation crop scaled to 0-1.
    Output: (B, 9 + n): rotation entries (row-major, allocentric) then standardised weights."""

    def __init__(self, config: NetConfig):
        super().__init__()
        self.config = config
        self.encoder = Encoder(config.widths)
        self.norm = nn.BatchNorm1d(self.encoder.features)
        self.pose = nn.Sequential(nn.ReLU(), nn.Linear(self.encoder.features, 9))
        self.shape = nn.Sequential(nn.ReLU(), nn.Linear(self.encoder.features, config.n_weights)) if config.n_weights else None

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        f = self.norm(self.encoder(x))
        out = self.pose(f)
        return torch.cat([out, self.shape(f)], dim=1) if self.shape is not None else out


def project_to_so3(m: torch.Tensor) -> torch.Tensor:
    """(B, 9) -> (B, 3, 3) nearest rotation matrices (SVD), as the tracker does at run time."""
    u, _, vt = torch.linalg.svd(m.reshape(-1, 3, 3))
    d = torch.sign(torch.linalg.det(u @ vt))
    u = torch.cat([u[:, :, :2], u[:, :, 2:] * d[:, None, None]], dim=2)
    return u @ vt
