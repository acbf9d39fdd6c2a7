"""Roll augmentation: each training crop seen as if the camera had turned about the ray through the
crop's centre.

Turning the camera by Q about any ray through its centre is a homography of the image, K Q^T K^-1
from new pixels to old ones, exact off the optical axis too (a plain image rotation is exact only
at the principal point). The crop's centre stays on its ray, so the crop box, R_ray and the
silhouette crop rule's side (an RMS radius) stay put, and the targets turn with the view:
allocentric R' = Rz(theta) R, camera R' = Q R, t' = Q t. Every pose then comes in every roll: pizza
and sponge over-fitted 20k samples without it (samples/docs/training.md)."""
from __future__ import annotations

import math

import torch
import torch.nn.functional as F

from .data import Tensors


def rz(theta: torch.Tensor) -> torch.Tensor:
    """(B,) angles -> (B, 3, 3) rotations about z."""
    c, s, zero, one = torch.cos(theta), torch.sin(theta), torch.zeros_like(theta), torch.ones_like(theta)
    return torch.stack([c, -s, zero, s, c, zero, zero, zero, one], -1).reshape(-1, 3, 3)


def _camera_matrix(k: torch.Tensor) -> torch.Tensor:
    K = torch.zeros(len(k), 3, 3, dtype=k.dtype)
    K[:, 0, 0], K[:, 1, 1], K[:, 0, 2], K[:, 1, 2], K[:, 2, 2] = k[:, 0], k[:, 1], k[:, 2], k[:, 3], 1
    return K


def _warp(images: torch.Tensor, k: torch.Tensor, Q: torch.Tensor, mode: str) -> torch.Tensor:
    """Images (B, C, S, S) under intrinsics k (B, 4) as a camera turned by Q (B, 3, 3) sees them;
    black where the old crop has no pixels."""
    S = images.shape[-1]
    K = _camera_matrix(k)
    H = K @ Q.transpose(1, 2) @ torch.linalg.inv(K)                # new pixel -> old pixel
    ys, xs = torch.meshgrid(torch.arange(S, dtype=k.dtype), torch.arange(S, dtype=k.dtype), indexing="ij")
    p = torch.stack([xs, ys, torch.ones_like(xs)], -1).reshape(1, -1, 3)
    old = p @ H.transpose(1, 2)
    old = old[..., :2] / old[..., 2:]
    grid = ((2 * old + 1) / S - 1).reshape(len(images), S, S, 2)   # pixel centres, align_corners=False
    return F.grid_sample(images, grid, mode=mode, padding_mode="zeros", align_corners=False)


def scale_intrinsics(k: torch.Tensor, size: int, to: int) -> torch.Tensor:
    """Crop intrinsics (B, 4) of a size x size image -> those of the same crop at to x to."""
    s = to / size
    return torch.stack([k[:, 0] * s, k[:, 1] * s, (k[:, 2] + 0.5) * s - 0.5, (k[:, 3] + 0.5) * s - 0.5], -1)


def roll_about_ray(batch: Tensors, theta: torch.Tensor) -> Tensors:
    """The batch as seen by a camera turned by theta (B,) radians about each crop centre's ray."""
    Q = batch.ray @ rz(theta) @ batch.ray.transpose(1, 2)
    sil_size, input_size = batch.silhouette.shape[-1], batch.inputs.shape[-1]
    k_input = scale_intrinsics(batch.intrinsics, sil_size, input_size)
    # Nearest keeps the flattened input's few exact colours, as the tracker's classified crop has.
    inputs = _warp(batch.inputs.float(), k_input, Q, "nearest").to(torch.uint8)
    sil = _warp(batch.silhouette[:, None], batch.intrinsics, Q, "bilinear")[:, 0]
    allo = rz(theta) @ batch.rotation.reshape(-1, 3, 3)
    return Tensors(inputs, allo.reshape(-1, 9), batch.weights, sil, batch.intrinsics,
                   (Q @ batch.t[:, :, None])[..., 0], Q @ batch.R, batch.ray)


def random_roll(batch: Tensors, generator: torch.Generator) -> Tensors:
    """Every sample turned by its own angle, uniform in [-pi, pi)."""
    theta = (torch.rand(len(batch), generator=generator) * 2 - 1) * math.pi
    return roll_about_ray(batch, theta)
