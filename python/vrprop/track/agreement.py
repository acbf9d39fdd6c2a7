"""How well a fitted prop agrees with the region it was fitted to: what the region choice picks
candidates by, and the published confidence.

agreement = overlap x labels x fit quality, each 0..1:
- overlap: the segmented pixels S∩R shared by the fitted pose's silhouette S and the region R, over
  S together with the region's pixels within `near_px` of S. The prop's own region is covered by
  its silhouette and little else near it; another object of the same colours is not (a wrong shape,
  a wrong size at its depth). Region pixels further away (clutter the region merged with) do not
  count against it, nor do pixels of S outside R whose depth lies OCCLUDER_MARGIN_M or more in front
  of the posed mesh there (hidden: fingers over the prop hide it, they do not contradict the pose).
  Pixels of S outside R whose depth lies OCCLUDER_MARGIN_M or more behind the posed mesh (seen
  through: the camera sees past where the pose puts the prop) count SEEN_THROUGH_WEIGHT times: an
  unsegmented pixel at the prop's depth may be a shadowed face, one seen through is not the prop.
- labels: of the shared pixels, the share whose segmented section is the section the fitted pose
  shows there (the faces drawn far to near). Colour alone matches a block painted one of the prop's
  colours, or the pizza wearing all the box's: the layout of the colours does not.
- fit quality 1 - residual / fit_cap: the refinement's capped RMS depth residual (1 at a perfect
  fit, 0 at the cap, where a fit is no better than none). Without a refinement it is
  UNREFINED_FIT_QUALITY: neither trusted nor rejected.

Read it as: 0.85-0.9, the prop's whole silhouette segmented in its own colours' places, fitting the
depth within a millimetre (its rim, where the depth reads what lies behind, is seen through); 0.6, a
typical good track (a shadowed section unsegmented, 2-3 mm residual); 0.3, half the silhouette
unsegmented with nothing nearer over it (in shadow, say) or a loose fit (a hand in front hides what
it covers, which then counts neither way); below 0.15, the pose does not explain the region (the
wrong target).
"""
from __future__ import annotations

import cv2
import numpy as np

from .region import BACKGROUND

UNREFINED_FIT_QUALITY = 0.5  # a pose placed by depth but not fitted to it
NEAR_PX = 8                  # region pixels this near the silhouette and outside it count against it
OCCLUDER_MARGIN_M = 0.01     # a silhouette pixel whose depth lies this far in front of the posed mesh is
                             # hidden (fingers over a box: 1-3 cm; depth noise and a face's mean depth: < 1 cm)
SEEN_THROUGH_WEIGHT = 4      # a silhouette pixel seen through counts this many times against the pose: a wrong
                             # turn that draws a handle over the table shows the table behind it (1 counted it as a shadow)


def rendered_faces(cam_verts: np.ndarray, faces: np.ndarray, k, shape) -> tuple[np.ndarray, np.ndarray]:
    """The mesh drawn once: (H, W) int32, the index of the face each pixel shows (faces filled one by
    one at quarter-pixel precision, far to near by mean depth: the nearest drawn last shows), -1
    elsewhere; and (F,) each face's mean depth. Nothing is drawn when a vertex is within 1 mm of the
    camera plane or behind it."""
    shown = np.full(shape[:2], -1, np.int32)
    mean_z = cam_verts[faces][:, :, 2].mean(1)
    if np.any(cam_verts[:, 2] <= 1e-3):
        return shown, mean_z
    triangles = np.round(k.project(cam_verts)[faces] * 4).astype(np.int32)
    for f in np.argsort(-mean_z, kind="stable"):
        cv2.fillPoly(shown, [triangles[f]], int(f), shift=2)
    return shown, mean_z


def sections_shown(drawn_faces: tuple[np.ndarray, np.ndarray], face_sections: np.ndarray) -> np.ndarray:
    """(H, W) uint8: the section of the face each pixel shows (rendered_faces), BACKGROUND elsewhere."""
    shown, _ = drawn_faces
    return np.where(shown >= 0, face_sections[np.maximum(shown, 0)], BACKGROUND).astype(np.uint8)


def depth_shown(drawn_faces: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """(H, W) float32: the mean depth of the face each pixel shows (rendered_faces), 0 elsewhere."""
    shown, mean_z = drawn_faces
    return np.where(shown >= 0, mean_z[np.maximum(shown, 0)], 0.0).astype(np.float32)


def rendered_sections(cam_verts: np.ndarray, faces: np.ndarray, face_sections: np.ndarray, k, shape) -> np.ndarray:
    """(H, W) uint8: the section each pixel of the mesh shows, BACKGROUND elsewhere."""
    return sections_shown(rendered_faces(cam_verts, faces, k, shape), face_sections)


def hidden(sections: np.ndarray, drawn: np.ndarray, drawn_depth: np.ndarray, depth: np.ndarray,
           margin_m: float = OCCLUDER_MARGIN_M) -> np.ndarray:
    """(H, W) bool: the silhouette's pixels outside the region whose measured depth lies over
    margin_m in front of the posed mesh there (`drawn_depth`): something nearer hides the prop."""
    return ((drawn != BACKGROUND) & (sections == BACKGROUND) & (depth > 0)
            & (depth < drawn_depth - np.float32(margin_m)))


def seen_through(sections: np.ndarray, drawn: np.ndarray, drawn_depth: np.ndarray, depth: np.ndarray,
                 margin_m: float = OCCLUDER_MARGIN_M) -> np.ndarray:
    """(H, W) bool: the silhouette's pixels outside the region whose measured depth lies over
    margin_m behind the posed mesh there (`drawn_depth`): the camera sees past where the prop would be."""
    return ((drawn != BACKGROUND) & (sections == BACKGROUND) & (depth > 0)
            & (depth > drawn_depth + np.float32(margin_m)))


def filled_silhouette(cam_verts: np.ndarray, faces: np.ndarray, k, shape) -> np.ndarray:
    """The mesh's silhouette (uint8 0/1): the union of its triangles. (position.draw_silhouette
    fills all faces in one call, whose even-odd rule cancels where front and back faces overlap:
    the position stage's centroid, not a silhouette.)"""
    return (rendered_sections(cam_verts, faces, np.zeros(len(faces), np.uint8), k, shape) != BACKGROUND).astype(np.uint8)


def fit_quality(residual_m: float | None, fit_cap_m: float) -> float:
    if residual_m is None or not np.isfinite(residual_m):
        return UNREFINED_FIT_QUALITY
    return float(np.clip(1.0 - residual_m / fit_cap_m, 0.0, 1.0))


def near_silhouette(drawn: np.ndarray, near_px: int = NEAR_PX) -> np.ndarray:
    """(H, W) bool: the pixels within near_px (a square) of the sections a pose shows: what the
    agreement judges; region pixels further away do not count for or against it."""
    side = 2 * near_px + 1
    return cv2.dilate((drawn != BACKGROUND).astype(np.uint8), np.ones((side, side), np.uint8)).astype(bool)


def overlap_and_labels(sections: np.ndarray, drawn: np.ndarray, near_px: int = NEAR_PX,
                       hidden_px: np.ndarray | None = None,
                       seen_through_px: np.ndarray | None = None) -> tuple[float, float]:
    """(overlap, labels) of a segmentation and the sections a pose shows (see above); `hidden_px`:
    the silhouette's pixels hidden by something nearer (hidden), which do not count;
    `seen_through_px`: those the camera sees past (seen_through), which count SEEN_THROUGH_WEIGHT times."""
    region, silhouette = sections != BACKGROUND, drawn != BACKGROUND
    both = region & silhouette
    shared = int(both.sum())
    if shared == 0:
        return 0.0, 0.0
    near = near_silhouette(drawn, near_px)
    seen = silhouette if hidden_px is None else silhouette & ~hidden_px
    counted = int((seen | (region & near)).sum())
    if seen_through_px is not None:   # already counted once among the seen pixels
        counted += (SEEN_THROUGH_WEIGHT - 1) * int(seen_through_px.sum())
    overlap = shared / counted
    labels = int((sections[both] == drawn[both]).sum()) / shared
    return overlap, labels


def agreement(sections: np.ndarray, drawn: np.ndarray, residual_m: float | None, fit_cap_m: float,
              hidden_px: np.ndarray | None = None, seen_through_px: np.ndarray | None = None) -> float:
    """0..1: how well the fitted prop, showing `drawn` (rendered_sections), explains its region."""
    overlap, labels = overlap_and_labels(sections, drawn, hidden_px=hidden_px, seen_through_px=seen_through_px)
    return overlap * labels * fit_quality(residual_m, fit_cap_m)
