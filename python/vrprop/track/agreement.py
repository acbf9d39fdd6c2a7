"""How well a fitted prop agrees with the region it was fitted to: what the region choice picks
candidates by, and the published confidence.

agreement = silhouette IoU x fit quality, both 0..1:
- IoU between the region's segmented pixels and the fitted pose's silhouette: the prop's own
  region is covered by its silhouette and little else; another object of the same colours is not
  (a wrong shape, a wrong size at its depth);
- fit quality 1 - residual / fit_cap: the refinement's capped RMS depth residual (1 at a perfect
  fit, 0 at the cap, where a fit is no better than none). Without a refinement it is
  UNREFINED_FIT_QUALITY: neither trusted nor rejected.

Read it as: 0.9, the prop's whole silhouette is segmented and fits the depth within a millimetre;
0.6, a typical good track (a shadowed section unsegmented, 2-3 mm residual); 0.3, half the prop
hidden (a hand) or a loose fit; below 0.15, the pose does not explain the region (the wrong target).
"""
from __future__ import annotations

import cv2
import numpy as np

from .region import BACKGROUND

UNREFINED_FIT_QUALITY = 0.5  # a pose placed by depth but not fitted to it


def filled_silhouette(cam_verts: np.ndarray, faces: np.ndarray, k, shape) -> np.ndarray:
    """The mesh's silhouette (uint8 0/1) in a frame of `shape`: the union of its triangles, each
    filled on its own at quarter-pixel precision. (position.draw_silhouette fills all faces in one
    call, whose even-odd rule cancels where front and back faces overlap: the position stage's
    centroid, not a silhouette.)"""
    drawn = np.zeros(shape[:2], np.uint8)
    for triangle in np.round(k.project(cam_verts)[faces] * 4).astype(np.int32):
        cv2.fillPoly(drawn, [triangle], 1, shift=2)
    return drawn


def silhouette_iou(sections: np.ndarray, cam_verts: np.ndarray, faces: np.ndarray, k) -> float:
    """IoU of the segmented pixels (sections != BACKGROUND) and the mesh's silhouette."""
    if np.any(cam_verts[:, 2] <= 1e-3):  # partly behind the camera: it explains nothing in view
        return 0.0
    region = sections != BACKGROUND
    drawn = filled_silhouette(cam_verts, faces, k, sections.shape).astype(bool)
    union = int((region | drawn).sum())
    return int((region & drawn).sum()) / union if union else 0.0


def fit_quality(residual_m: float | None, fit_cap_m: float) -> float:
    if residual_m is None or not np.isfinite(residual_m):
        return UNREFINED_FIT_QUALITY
    return float(np.clip(1.0 - residual_m / fit_cap_m, 0.0, 1.0))


def agreement(sections: np.ndarray, cam_verts: np.ndarray, faces: np.ndarray, k,
              residual_m: float | None, fit_cap_m: float) -> float:
    """0..1: how well the fitted prop (vertices in the camera frame) explains its region."""
    return silhouette_iou(sections, cam_verts, faces, k) * fit_quality(residual_m, fit_cap_m)
