"""The segmentation reference (paper §3.2) that the native plugin is held to.

Full-frame segmentation finds the prop (its centroid) and follows it (ROIs); the network's input
is then made from the colour crop (see Segmenter.network_input).

A pixel joins section s when its Mahalanobis distance sqrt((x - mu)^T Sigma^-1 (x - mu)) to one of
the section's GMM components is below the threshold (default 2); when several sections accept it,
the nearest wins. Everything else is background. Classification depends on the RGB value alone, so
it is a 256^3 lookup table (the native plugin builds the same table from prop.json).

Each section's search is limited to a region of interest: the bounding box of that section's
pixels in the previous frame, enlarged (a lost section searches the whole frame again).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..props.bundle import Bundle, SectionGMM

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


class Segmenter:
    """Segments frames of one prop, following it with per-section regions of interest."""

    def __init__(self, bundle: Bundle, roi_margin: float = 0.5, min_pixels: int = 30):
        if bundle.gmms is None:
            raise ValueError(f"{bundle.path}: segmentation.gmm is not fitted yet (vrprop train fits it)")
        self.lut = mahalanobis_lut(bundle.gmms, bundle.threshold)
        self.colors = np.array([[round(c * 255) for c in s.color] for s in bundle.model.sections], np.uint8)
        self.n_sections = len(self.colors)
        self.roi_margin, self.min_pixels = roi_margin, min_pixels
        self.rois: list[tuple[int, int, int, int] | None] = [None] * self.n_sections

    def network_input(self, rgb: np.ndarray, box: tuple[int, int, int], size: int) -> np.ndarray:
        """The network's input: the colour crop around the centroid, resized (INTER_AREA), then
        classified and flattened. Resizing before classifying is what the training data does (its
        crops are rendered at the input size), so the network sees at run time what it learnt on."""
        from .crop import crop_square
        return flatten(classify(crop_square(rgb, box, size), self.lut), self.colors)

    def reset(self) -> None:
        self.rois = [None] * self.n_sections

    def __call__(self, rgb: np.ndarray) -> Segmentation:
        h, w = rgb.shape[:2]
        classified = classify(rgb, self.lut)
        sections = np.full((h, w), BACKGROUND, np.uint8)
        for s in range(self.n_sections):
            roi = self.rois[s]
            u0, v0, u1, v1 = roi if roi else (0, 0, w, h)
            window = classified[v0:v1, u0:u1]
            hit = window == s
            sections[v0:v1, u0:u1][hit] = s
            vv, uu = np.nonzero(hit)
            if len(vv) >= self.min_pixels:
                bu0, bu1, bv0, bv1 = uu.min() + u0, uu.max() + u0 + 1, vv.min() + v0, vv.max() + v0 + 1
                mu, mv = int((bu1 - bu0) * self.roi_margin) + 8, int((bv1 - bv0) * self.roi_margin) + 8
                self.rois[s] = (max(0, bu0 - mu), max(0, bv0 - mv), min(w, bu1 + mu), min(h, bv1 + mv))
            else:
                self.rois[s] = None
        fg = sections != BACKGROUND
        count = int(fg.sum())
        vv, uu = np.nonzero(fg)
        centroid = np.array([uu.mean(), vv.mean()]) if count >= self.min_pixels else None
        return Segmentation(sections, centroid, count)
