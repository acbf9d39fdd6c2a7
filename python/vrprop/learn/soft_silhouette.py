"""A differentiable soft silhouette rasteriser in torch, in the spirit of SoftRas (Liu et al. 2019):
every triangle covers a pixel with probability sigmoid(+/- d^2 / sigma), d being the pixel's
distance to the triangle's edges (+ inside, - outside), and the silhouette is
1 - prod_f (1 - D_f). Gradients reach vertices from pixels near every edge, not only those whose
coverage flips, which is what lets a silhouette loss steer pose and shape.

Only the pixel-triangle pairs within a triangle's bounding box, grown by the distance where the
coverage falls below 1e-13, are computed: with a sharp edge (sigma 0.1) that is ~20x fewer pairs
than every pixel with every triangle, and the same silhouette to float precision."""
from __future__ import annotations

import math

import torch

NEGLIGIBLE_LOGIT = 30.0  # sigmoid(-30) ~ 1e-13: a pixel this far outside a triangle is not covered by it


def _point_segment_d2(p: torch.Tensor, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Squared distance of points p (N, 2) to segments a-b (N, 2)."""
    ab = b - a
    t = ((p - a) * ab).sum(-1) / (ab * ab).sum(-1).clamp_min(1e-12)
    q = a + t.clamp(0, 1)[..., None] * ab
    return ((p - q) ** 2).sum(-1)


def _edge(p: torch.Tensor, q: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
    return (q[:, 0] - p[:, 0]) * (x[:, 1] - p[:, 1]) - (q[:, 1] - p[:, 1]) * (x[:, 0] - p[:, 0])


def near_pairs(tri: torch.Tensor, size: int, margin: float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(sample, face, pixel) indices of every pixel centre within `margin` of a triangle's bounding
    box; tri (B, F, 3, 2) in pixels. Indices only: no gradient flows through the choice."""
    with torch.no_grad():
        lo, hi = tri.amin(2) - margin, tri.amax(2) + margin                          # (B, F, 2)
        coord = torch.arange(size, dtype=tri.dtype)
        in_x = (coord >= lo[..., 0, None]) & (coord <= hi[..., 0, None])             # (B, F, size)
        in_y = (coord >= lo[..., 1, None]) & (coord <= hi[..., 1, None])
        near = in_y[..., :, None] & in_x[..., None, :]                               # (B, F, size, size)
        b, f, y, x = near.nonzero(as_tuple=True)
    return b, f, y * size + x


def soft_silhouette(uv: torch.Tensor, faces: torch.Tensor, size: int, sigma: float = 1.0) -> torch.Tensor:
    """Soft silhouettes (B, size, size) in 0-1 of meshes with projected vertices uv (B, V, 2) in pixels
    of a size x size image (pixel centres at integer coordinates) and faces (F, 3)."""
    B = uv.shape[0]
    tri = uv[:, faces]                                                               # (B, F, 3, 2)
    b, f, p = near_pairs(tri, size, math.sqrt(NEGLIGIBLE_LOGIT * sigma))
    a, bb, c = tri[b, f, 0], tri[b, f, 1], tri[b, f, 2]                              # (N, 2) each
    pix = torch.stack([p % size, p // size], -1).to(uv.dtype)
    d2 = torch.minimum(torch.minimum(_point_segment_d2(pix, a, bb), _point_segment_d2(pix, bb, c)),
                       _point_segment_d2(pix, c, a))
    # Inside test by edge functions (either winding: the projection may mirror the triangle).
    e0, e1, e2 = _edge(a, bb, pix), _edge(bb, c, pix), _edge(c, a, pix)
    inside = ((e0 >= 0) & (e1 >= 0) & (e2 >= 0)) | ((e0 <= 0) & (e1 <= 0) & (e2 <= 0))
    coverage = torch.sigmoid(torch.where(inside, d2, -d2) / sigma)
    log_empty = torch.zeros(B * size * size, dtype=uv.dtype).index_add(0, b * size * size + p,
                                                                        torch.log1p(-coverage.clamp(max=1 - 1e-6)))
    return (1 - torch.exp(log_empty)).reshape(B, size, size)
