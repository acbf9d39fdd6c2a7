"""Rotations relative to the viewing ray (allocentric), and coarse meshes for the silhouette loss.

A crop hides where the prop sits in the frame, so the network predicts its rotation relative to the
ray through the crop's centre (DESIGN.md, lesson 1): R_camera = R_ray @ R_allocentric, where R_ray
turns the camera's z axis onto that ray. The tracker applies the same conversion at run time.
"""
from __future__ import annotations

import numpy as np


def ray_rotation(u: np.ndarray, v: np.ndarray, fx: float, fy: float, cx: float, cy: float) -> np.ndarray:
    """(N,) pixel coordinates -> (N, 3, 3) rotations taking (0, 0, 1) to the unit ray through (u, v)."""
    d = np.stack([(np.asarray(u) - cx) / fx, (np.asarray(v) - cy) / fy, np.ones_like(u, dtype=np.float64)], -1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    axis = np.stack([-d[..., 1], d[..., 0], np.zeros_like(d[..., 0])], -1)  # z x d
    s = np.linalg.norm(axis, axis=-1)
    c = d[..., 2]
    k = np.where(s[..., None] > 1e-12, axis / np.maximum(s, 1e-12)[..., None], np.array([1.0, 0, 0]))
    K = np.zeros(k.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -k[..., 2], k[..., 1], -k[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = k[..., 2], -k[..., 1], k[..., 0]
    eye = np.broadcast_to(np.eye(3), K.shape)
    return eye + s[..., None, None] * K + (1 - c)[..., None, None] * (K @ K)


def rotation_deg(a: np.ndarray, b: np.ndarray) -> float:
    """The angle (degrees) of the rotation taking rotation matrix `b` to `a`."""
    cos = (np.trace(a.T @ b) - 1) / 2
    return float(np.degrees(np.arccos(np.clip(cos, -1, 1))))


def crop_centre(box: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Frame pixel coordinates of the centre of crop boxes (N, 3) = (u0, v0, side)."""
    box = np.asarray(box, np.float64)
    return box[:, 0] + box[:, 2] / 2 - 0.5, box[:, 1] + box[:, 2] / 2 - 0.5


def coarse_mesh(model, target_faces: int = 160):
    """A decimated copy of a prop (vertices, faces, blend shapes) for the differentiable silhouette:
    quadric decimation of the neutral mesh, blend-shape offsets taken from the nearest full-resolution vertex."""
    import fast_simplification
    import trimesh
    merged = trimesh.Trimesh(model.vertices, model.faces, process=True)
    reduction = max(0.0, 1 - target_faces / len(merged.faces))
    v, f = fast_simplification.simplify(np.asarray(merged.vertices, np.float32), np.asarray(merged.faces, np.int32),
                                        target_reduction=reduction) if reduction > 0 else (merged.vertices, merged.faces)
    v = np.asarray(v, np.float32)
    nearest = np.argmin(((v[:, None, :] - model.vertices[None]) ** 2).sum(-1), axis=1)
    return v, np.asarray(f, np.int64), model.blend_shapes[:, nearest]
