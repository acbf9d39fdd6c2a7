"""A differentiable soft silhouette rasteriser in torch, in the spirit of SoftRas (Liu et al. 2019):
every triangle covers a pixel with probability sigmoid(+/- d^2 / sigma), d being the pixel's
distance to the triangle's edges (+ inside, - outside), and the silhouette is
1 - prod_f (1 - D_f). Gradients reach vertices from pixels near every edge, not only those whose
coverage flips, which is what lets a silhouette loss steer pose and shape."""
from __future__ import annotations

import torch


def _point_segment_d2(p: torch.Tensor, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Squared distance of points p (..., P, 1, 2) to segments a-b (..., 1, F, 2)."""
    ab = b - a
    t = ((p - a) * ab).sum(-1) / (ab * ab).sum(-1).clamp_min(1e-12)
    q = a + t.clamp(0, 1)[..., None] * ab
    return ((p - q) ** 2).sum(-1)


def soft_silhouette(uv: torch.Tensor, faces: torch.Tensor, size: int, sigma: float = 1.0,
                    chunk: int = 256) -> torch.Tensor:
    """Soft silhouettes (B, size, size) in 0-1 of meshes with projected vertices uv (B, V, 2) in pixels
    of a size x size image (pixel centres at integer coordinates) and faces (F, 3)."""
    B = uv.shape[0]
    ys, xs = torch.meshgrid(torch.arange(size, dtype=uv.dtype), torch.arange(size, dtype=uv.dtype), indexing="ij")
    pix = torch.stack([xs, ys], -1).reshape(1, -1, 1, 2)                   # (1, P, 1, 2)
    tri = uv[:, faces]                                                       # (B, F, 3, 2)
    a, b, c = (tri[:, None, :, k] for k in range(3))                         # (B, 1, F, 2)
    log_empty = torch.zeros(B, pix.shape[1], dtype=uv.dtype)
    for start in range(0, faces.shape[0], chunk):
        sl = slice(start, start + chunk)
        aa, bb, cc = a[:, :, sl], b[:, :, sl], c[:, :, sl]
        d2 = torch.minimum(torch.minimum(_point_segment_d2(pix, aa, bb), _point_segment_d2(pix, bb, cc)),
                           _point_segment_d2(pix, cc, aa))                   # (B, P, f)
        # Inside test by edge functions (either winding: the projection may mirror the triangle).
        def edge(p, q):
            return (q[..., 0] - p[..., 0]) * (pix[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (pix[..., 0] - p[..., 0])
        e0, e1, e2 = edge(aa, bb), edge(bb, cc), edge(cc, aa)
        inside = ((e0 >= 0) & (e1 >= 0) & (e2 >= 0)) | ((e0 <= 0) & (e1 <= 0) & (e2 <= 0))
        sign = torch.where(inside, 1.0, -1.0).to(uv.dtype)
        coverage = torch.sigmoid(sign * d2 / sigma)
        log_empty = log_empty + torch.log1p(-coverage.clamp(max=1 - 1e-6)).sum(-1)
    return (1 - torch.exp(log_empty)).reshape(B, size, size)
