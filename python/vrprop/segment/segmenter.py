"""The segmentation reference (paper §3.2) that the native plugin is held to.

Full-frame segmentation finds the prop (its centroid) and follows it (ROIs); the network's input
is then made from the colour crop (see Segmenter.network_input).

A pixel joins section s when its Mahalanobis distance sqrt((x - mu)^T Sigma^-1 (x - mu)) to one of
the section's GMM components is below the threshold (default 2); when several sections accept it,
the nearest wins. Everything else is background. Classification depends on the RGB value alone, so
it is a 256^3 lookup table (the native plugin builds the same table from prop.json).

Each section's search is limited to a region of interest: the bounding box of that section's
pixels in the previous frame, enlarged (a lost section searches the whole frame again). Of what
the sections find, only one connected region is the prop (`prop_region`: the one showing most of
its sections, then the largest): same-coloured clutter elsewhere neither moves the centroid nor
widens the ROIs, and a lost section searching the whole frame does not lock onto it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import cv2
import numpy as np

from .crop import crop_box, crop_square, silhouette_spread

if TYPE_CHECKING:  # the bundle module itself imports this package
    from ..props.bundle import Bundle
    from .gmm import SectionGMM

BACKGROUND = 255  # the LUT's value for "no section"


def mahalanobis_lut(gmms: list[SectionGMM], threshold: float, bits: int = 8) -> np.ndarray:
    """(2^bits)^3 uint8 table: index (r << 2b) | (g << b) | b  ->  section index or BACKGROUND.
    With bits = 8 it is exact: one entry per RGB value."""
    levels = 2 ** bits
    step = 256 / levels
    axis = (np.arange(levels, dtype=np.float32) + 0.5) * step - 0.5 if bits < 8 else np.arange(256, dtype=np.float32)
    best = np.full(levels ** 3, np.inf, np.float32)
    out = np.full(levels ** 3, BACKGROUND, np.uint8)
    r = axis[:, None, None]
    g = axis[None, :, None]
    b = axis[None, None, :]
    for s, gmm in enumerate(gmms):
        for mean, cov in zip(gmm.means, gmm.covariances):
            P = np.linalg.inv(cov).astype(np.float32)
            dr, dg, db = r - np.float32(mean[0]), g - np.float32(mean[1]), b - np.float32(mean[2])
            d2 = (P[0, 0] * dr * dr + P[1, 1] * dg * dg + P[2, 2] * db * db
                  + 2 * P[0, 1] * dr * dg + 2 * P[0, 2] * dr * db + 2 * P[1, 2] * dg * db).reshape(-1)
            take = (d2 < best) & (d2 < threshold * threshold)
            best = np.where(d2 < best, d2, best)
            out[take] = s
    # The nearest component overall accepts exactly when any does, so tracking the nearest is enough.
    return out


def prop_radius(model) -> float:
    """The largest distance of any vertex from the model's origin, in any blend-shape extreme (metres)."""
    corners = np.array(np.meshgrid(*[[0.0, 1.0]] * model.n_weights)).reshape(model.n_weights, -1).T \
        if model.n_weights else np.zeros((1, 0))
    return float(max(np.linalg.norm(model.deformed(w), axis=1).max() for w in corners))


def depth_edges(depth: np.ndarray, jump: float) -> np.ndarray:
    """Pixels whose 3x3 neighbourhood spans more than `jump` metres of depth, and pixels without
    depth (0): stereo cameras lose depth along the very edges that separate a prop from the wall."""
    near = np.where(depth > 0, depth, np.inf).astype(np.float32)
    square = np.ones((3, 3), np.uint8)
    return (cv2.dilate(depth.astype(np.float32), square) - cv2.erode(near, square) > jump) | (depth <= 0)


def classify(rgb: np.ndarray, lut: np.ndarray) -> np.ndarray:
    """(..., 3) uint8 RGB -> (...) section index or BACKGROUND."""
    x = rgb.astype(np.uint32)
    return lut[(x[..., 0] << 16) | (x[..., 1] << 8) | x[..., 2]]


def flatten(sections: np.ndarray, colors: np.ndarray) -> np.ndarray:
    """Section map -> the image the network sees: each section in its one colour, background black."""
    palette = np.zeros((256, 3), np.uint8)
    palette[: len(colors)] = colors
    return palette[sections]


@dataclass
class Segmentation:
    sections: np.ndarray   # (H, W) uint8 section index or BACKGROUND
    centroid: np.ndarray | None  # (2,) mean (u, v) of segmented pixels, None if none
    count: int
    spread: float | None = None  # RMS distance of segmented pixels from the centroid, pixels


class Segmenter:
    """Segments frames of one prop, following it with per-section regions of interest."""

    def __init__(self, bundle: Bundle, roi_margin: float = 0.5, min_pixels: int = 30, join: int = 2,
                 section_pixels: int = 10, focal_px: float | None = None):
        self.lut = mahalanobis_lut(bundle.require_gmms(), bundle.threshold)
        self.colors = np.array([[round(c * 255) for c in s.color] for s in bundle.model.sections], np.uint8)
        self.n_sections = len(self.colors)
        self.roi_margin, self.min_pixels, self.join, self.section_pixels = roi_margin, min_pixels, join, section_pixels
        self.rois: list[tuple[int, int, int, int] | None] = [None] * self.n_sections
        # With depth: no part of the prop lies further than `radius` from its centre, in any shape,
        # so neither can its silhouette's RMS spread (scaled to metres at its depth).
        self.focal_px, self.radius = focal_px, prop_radius(bundle.model)
        self.depth_jump = 0.1  # metres: more than a prop's own steps (a handle), less than prop to wall

    def network_input(self, rgb: np.ndarray, box: tuple[int, int, int], size: int) -> np.ndarray:
        """The network's input: the colour crop around the centroid, resized (INTER_AREA), then
        classified and flattened. Resizing before classifying is what the training data does (its
        crops are rendered at the input size), so the network sees at run time what it learnt on."""
        return flatten(classify(crop_square(rgb, box, size), self.lut), self.colors)

    def reset(self) -> None:
        self.rois = [None] * self.n_sections

    def __call__(self, rgb: np.ndarray, depth: np.ndarray | None = None) -> Segmentation:
        """Segments a frame (H, W, 3) uint8 RGB; with `depth` (H, W) metres (0 = none) and `focal_px`,
        depth helps tell the prop from clutter too (see prop_region)."""
        h, w = rgb.shape[:2]
        classified = classify(rgb, self.lut)
        sections = np.full((h, w), BACKGROUND, np.uint8)
        for s in range(self.n_sections):
            roi = self.rois[s]
            u0, v0, u1, v1 = roi if roi else (0, 0, w, h)
            window = classified[v0:v1, u0:u1]
            sections[v0:v1, u0:u1][window == s] = s
        sections[~self.prop_region(sections, depth if self.focal_px else None)] = BACKGROUND
        for s in range(self.n_sections):
            vv, uu = np.nonzero(sections == s)
            if len(vv) >= self.min_pixels:
                bu0, bu1, bv0, bv1 = uu.min(), uu.max() + 1, vv.min(), vv.max() + 1
                mu, mv = int((bu1 - bu0) * self.roi_margin) + 8, int((bv1 - bv0) * self.roi_margin) + 8
                self.rois[s] = (max(0, bu0 - mu), max(0, bv0 - mv), min(w, bu1 + mu), min(h, bv1 + mv))
            else:
                self.rois[s] = None
        fg = sections != BACKGROUND
        count = int(fg.sum())
        vv, uu = np.nonzero(fg)
        if count < self.min_pixels:
            return Segmentation(sections, None, count)
        centroid = np.array([uu.mean(), vv.mean()])
        return Segmentation(sections, centroid, count, silhouette_spread(uu, vv, centroid))

    def prop_region(self, sections: np.ndarray, depth: np.ndarray | None = None) -> np.ndarray:
        """The prop among the segmented pixels: of the 8-connected regions (after closing gaps of up to
        `join` pixels: a section lost to shadow, sensor speckle), the one showing the most of the prop's
        sections (at least `section_pixels` each), then the one holding the most pixels. With depth,
        regions do not reach across depth edges, and those that cannot be the prop are passed over
        (see `_impossible`). Clutter in the prop's colours would otherwise take the centroid and the
        ROIs away."""
        fg = sections != BACKGROUND
        if not fg.any():
            return fg
        k = 2 * self.join + 1
        grown = cv2.dilate(fg.astype(np.uint8), np.ones((k, k), np.uint8))
        if depth is not None:  # a prop held in front of same-coloured clutter touches it only in the image
            grown[depth_edges(depth, self.depth_jump)] = 0
        n, labels, stats, _ = cv2.connectedComponentsWithStats(grown, connectivity=8)
        region = labels[fg]
        per_section = np.bincount(region * self.n_sections + sections[fg], minlength=n * self.n_sections)
        per_section = per_section.reshape(n, self.n_sections)
        shown = (per_section >= self.section_pixels).sum(1)
        score = shown.astype(np.int64) * (1 << 40) + per_section.sum(1)
        score[0] = -1  # label 0 is the background
        if depth is not None:
            impossible = self._impossible(labels, stats, fg, np.bincount(region, minlength=n), depth)
            if not impossible[1:].all():
                score[impossible] = -1
        best = (labels == int(np.argmax(score))).astype(np.uint8)  # ties: the lowest label, as np.argmax
        if depth is not None:  # its own pixels on the depth edge, cut off above, join it again
            best = cv2.dilate(best, np.ones((3, 3), np.uint8))
        return fg & best.astype(bool)

    def _impossible(self, labels: np.ndarray, stats: np.ndarray, fg: np.ndarray, counts: np.ndarray,
                    depth: np.ndarray) -> np.ndarray:
        """(n,) bool, for regions of at least min_pixels: too large (RMS spread, in metres at the
        region's median depth, over 1.25 x the prop's radius: a quarter for depth noise and
        perspective), or flat: paint on a wall, a poster, a screen. A prop occludes what lies behind
        it, so of the unsegmented pixels within 6 px of it at least min_pixels lie more than
        depth_jump behind its median depth, and more of them than lie that far in front (a slanted
        wall has both). Most of that ring may be the prop itself (a shadowed side, a section the
        colours missed, at the prop's own depth): those count neither way."""
        out = np.zeros(len(counts), bool)
        h, w = labels.shape
        ring_kernel = np.ones((13, 13), np.uint8)
        for c in np.nonzero(counts >= self.min_pixels)[0]:
            if c == 0:
                continue
            # Its segmented pixels, sought in its bounding box (from connectedComponentsWithStats) only.
            x, y, bw, bh = stats[c, :4]
            vv, uu = np.nonzero((labels[y:y + bh, x:x + bw] == c) & fg[y:y + bh, x:x + bw])
            vv, uu = vv + y, uu + x
            v0, v1, u0, u1 = max(0, vv.min() - 6), min(h, vv.max() + 7), max(0, uu.min() - 6), min(w, uu.max() + 7)
            local, d = labels[v0:v1, u0:u1], depth[v0:v1, u0:u1]
            inside = (local == c) & fg[v0:v1, u0:u1] & (d > 0)
            if inside.sum() < self.min_pixels:
                continue
            z = float(np.median(d[inside]))
            spread = np.sqrt(uu.var() + vv.var())
            ring = cv2.dilate((local == c).astype(np.uint8), ring_kernel).astype(bool) & (local == 0) \
                & ~fg[v0:v1, u0:u1] & (d > 0)
            around = d[ring]
            behind, in_front = int((around > z + self.depth_jump).sum()), int((around < z - self.depth_jump).sum())
            flat = len(around) >= self.min_pixels and not (behind >= self.min_pixels and behind > in_front)
            out[c] = flat or spread * z / self.focal_px > 1.25 * self.radius
        return out

    def crop_box(self, seg: Segmentation, rule) -> tuple[int, int, int]:
        """The network's crop for a segmentation with a centroid, by the bundle's CropRule."""
        return crop_box(seg.centroid, rule.side_for(seg.spread))
