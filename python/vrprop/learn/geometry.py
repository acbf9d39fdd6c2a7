"""Coarse meshes for the differentiable silhouette loss (the rotations relative to the viewing ray
that training and tracking share are in vrprop.track.geometry)."""
from __future__ import annotations

import numpy as np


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
