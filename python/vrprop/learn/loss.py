"""VRProp-Net+'s loss (paper §3.3): L = Ls + Lp + c * Lrp.

Ls: MSE of the standardised weights; Lp: MSE of the 9 rotation entries; Lrp: L1 between the
ground-truth silhouette and the soft silhouette of the mesh deformed by the predicted weights and
turned by the predicted rotation (at the true position), c = 0.5."""
from __future__ import annotations

import torch
import torch.nn.functional as F

from .soft_silhouette import soft_silhouette


def orthonormalise(m: torch.Tensor) -> torch.Tensor:
    """(B, 9) -> (B, 3, 3) rotations by Gram-Schmidt on the first two columns (smooth gradients,
    unlike SVD while the prediction is still far from a rotation)."""
    m = m.reshape(-1, 3, 3)
    a = F.normalize(m[:, :, 0], dim=1)
    b = F.normalize(m[:, :, 1] - (a * m[:, :, 1]).sum(1, keepdim=True) * a, dim=1)
    return torch.stack([a, b, torch.cross(a, b, dim=1)], dim=2)


class VRPropLoss:
    def __init__(self, coarse, weight_mean, weight_std, c: float = 0.5, sil_size: int = 32, sil_samples: int = 32,
                 sigma: float = 0.1):
        v, f, blend = coarse
        self.v = torch.as_tensor(v, dtype=torch.float32)
        self.f = torch.as_tensor(f, dtype=torch.long)
        self.blend = torch.as_tensor(blend, dtype=torch.float32)
        self.mean = torch.as_tensor(weight_mean, dtype=torch.float32)
        self.std = torch.as_tensor(weight_std, dtype=torch.float32)
        # sigma in squared pixels: 0.1 keeps the soft edge within about half a pixel (a GT-pose mesh
        # then covers ~1.2x the true silhouette at 32 px; sigma 1 would cover 1.6x).
        self.c, self.sil_size, self.sil_samples, self.sigma = c, sil_size, sil_samples, sigma

    def vertices(self, R: torch.Tensor, weights: torch.Tensor) -> torch.Tensor:
        """The coarse mesh deformed by standardised `weights` (B, n) and turned by R (B, 3, 3)."""
        verts = self.v.expand(len(R), -1, -1)
        if self.blend.shape[0]:
            verts = verts + torch.einsum("bn,nvk->bvk", self.mean + self.std * weights, self.blend)
        return verts @ R.transpose(1, 2)

    def silhouette(self, pred: torch.Tensor, batch) -> torch.Tensor:
        cam = self.vertices(batch.ray @ orthonormalise(pred[:, :9]), pred[:, 9:]) + batch.t[:, None, :]
        k = batch.intrinsics
        z = cam[..., 2].clamp_min(1e-3)
        uv = torch.stack([k[:, None, 0] * cam[..., 0] / z + k[:, None, 2], k[:, None, 1] * cam[..., 1] / z + k[:, None, 3]], -1)
        return soft_silhouette(uv, self.f, self.sil_size, self.sigma)

    def __call__(self, pred: torch.Tensor, batch) -> tuple[torch.Tensor, dict[str, float]]:
        lp = F.mse_loss(pred[:, :9], batch.rotation)
        ls = F.mse_loss(pred[:, 9:], batch.weights) if batch.weights.shape[1] else pred.new_zeros(())
        parts = {"Lp": lp.item(), "Ls": ls.item()}
        total = lp + ls
        if self.c > 0 and self.sil_samples > 0:
            k = min(self.sil_samples, len(pred))
            sub = batch.subset(slice(0, k))
            lrp = (self.silhouette(pred[:k], sub) - sub.silhouette).abs().mean()
            parts["Lrp"] = lrp.item()
            total = total + self.c * lrp
        return total, parts
