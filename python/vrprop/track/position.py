"""The prop's position from depth (the tracker's last step): the segmented pixels' depths near the
centroid against the depths the predicted mesh (rotation, weights) would show there.

A first guess puts the mesh's origin on the centroid's ray, its nearest fifth at the median depth.
Then, twice: the mesh is moved sideways until its drawn silhouette's centroid is the segmented
pixels' (a cup's handle pulls the centroid off its origin's ray), and rays through up to 64 of the
sampled pixels are cast at it and it is moved along its ray by the median difference between
measured and cast depths (the first guess is off by centimetres where the camera sees into the
prop: a cup from above shows its inside, not its nearest rim)."""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class PositionOptions:
    window: int = 12          # half-side (pixels) of the square around the centroid whose depths are sampled
    min_samples: int = 5      # fewer depth samples (or ray hits) than this: no answer
    max_rays: int = 64        # rays cast at the mesh per step: a median of 64 is steady, and cheap
    min_depth: float = 0.01   # metres: a prop origin nearer than this is no answer


def ray_mesh_depths(directions: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Depth (camera z) of the first hit of rays from the camera centre along `directions` (N, 3)
    with `triangles` (F, 3, 3) in camera coordinates; NaN where a ray misses (Moller-Trumbore)."""
    a, e1, e2 = triangles[:, 0], triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]
    p = np.cross(directions[:, None, :], e2[None])                          # (N, F, 3)
    det = (e1[None] * p).sum(-1)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = -a                                                                  # ray origin (0) minus a
    u = (s[None] * p).sum(-1) * inv
    q = np.cross(s, e1)                                                     # (F, 3)
    v = (directions @ q.T) * inv
    dist = (e2 * q).sum(-1)[None] * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (dist > 0)
    nearest = np.where(hit, dist, np.inf).min(1)
    return np.where(np.isfinite(nearest), nearest * directions[:, 2], np.nan)


def position_from_depth(verts: np.ndarray, faces: np.ndarray, k, mask: np.ndarray, centroid, depth: np.ndarray,
                        options: PositionOptions = PositionOptions()) -> np.ndarray | None:
    """Position (3,) in metres of a mesh whose vertices `verts` (V, 3) are already turned into the
    camera's orientation, from its segmented pixels `mask` and `depth` (metres, 0 = none); None
    without enough depth. `k`: the camera's Intrinsics."""
    window = options.window
    cu, cv_ = int(round(centroid[0])), int(round(centroid[1]))
    v0, u0 = max(0, cv_ - window), max(0, cu - window)
    win_m = mask[v0:cv_ + window + 1, u0:cu + window + 1]
    win_d = depth[v0:cv_ + window + 1, u0:cu + window + 1]
    ys, xs = np.nonzero(win_m & (win_d > 0))
    ys, xs = ys + v0, xs + u0
    if len(ys) < options.min_samples:
        ys, xs = np.nonzero(mask & (depth > 0))
    if len(ys) < options.min_samples:
        return None
    z = depth[ys, xs]
    front = np.sort(verts[:, 2])[: max(1, len(verts) // 5)].mean()         # nearest fifth of the mesh
    t = np.array([(centroid[0] - k.cx) / k.fx, (centroid[1] - k.cy) / k.fy, 1.0]) * (float(np.median(z)) - front)
    pick = np.linspace(0, len(ys) - 1, min(options.max_rays, len(ys))).round().astype(int)
    dirs = np.stack([(xs[pick] - k.cx) / k.fx, (ys[pick] - k.cy) / k.fy, np.ones(len(pick))], -1)
    for _ in range(2):
        drawn = silhouette_centroid(verts + t, faces, k, mask.shape)
        if drawn is not None:
            t = t + np.array([(centroid[0] - drawn[0]) / k.fx, (centroid[1] - drawn[1]) / k.fy, 0.0]) * t[2]
        cast = ray_mesh_depths(dirs, verts[faces] + t)
        hits = np.isfinite(cast)
        if hits.sum() >= options.min_samples:
            t = t * (1 + float(np.median(z[pick][hits] - cast[hits])) / t[2])  # along its ray, depth by that much
        if t[2] <= options.min_depth:
            return None  # cast depths far behind the measured ones: no consistent place for it
    return t


def draw_silhouette(cam_verts: np.ndarray, faces: np.ndarray, k, shape) -> np.ndarray:
    """The mesh's silhouette (uint8 0/1) in a frame of `shape`, vertices in camera coordinates, drawn
    at quarter-pixel precision."""
    drawn = np.zeros(shape[:2], np.uint8)
    cv2.fillPoly(drawn, list(np.round(k.project(cam_verts)[faces] * 4).astype(np.int32)), 1, shift=2)
    return drawn


def silhouette_centroid(cam_verts: np.ndarray, faces: np.ndarray, k, shape) -> tuple[float, float] | None:
    """Centroid (u, v) of the mesh's silhouette drawn into a frame of `shape`; None if it misses the frame."""
    if np.any(cam_verts[:, 2] <= 1e-3):  # partly behind the camera: no silhouette to compare
        return None
    m = cv2.moments(draw_silhouette(cam_verts, faces, k, shape), binaryImage=True)
    return (m["m10"] / m["m00"], m["m01"] / m["m00"]) if m["m00"] > 0 else None
