"""Segmentation (paper §3.2): each pixel's colour classified by the prop's section GMMs, inside
per-section regions of interest that follow the prop from frame to frame.

A pixel joins section s when its Mahalanobis distance sqrt((x - mu)^T Sigma^-1 (x - mu)) to one of
the section's GMM components is below the bundle's threshold; when several sections accept it, the
nearest wins. Everything else is background. Classification depends on the RGB value alone, so
it is a 256^3 lookup table (the native plugin builds the same table from prop.json).

Each section's search is limited to the bounding box of that section's pixels in the previous
frame, enlarged; a section not seen there is sought in the box of all the prop's pixels, enlarged
(a face turning into view appears beside the others), and the whole frame is searched only when
the prop is lost (or at the tracker's periodic search). Of what the sections find, the
region stage (region.py) keeps the one region that is the prop, and the ROIs come from it.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .crop import silhouette_spread
from .region import BACKGROUND, RegionChooser, RegionOptions

if TYPE_CHECKING:  # the bundle module itself imports this package
    from ..props.bundle import Bundle
    from ..segment.gmm import SectionGMM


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


def flatten(sections: np.ndarray, palette: np.ndarray) -> np.ndarray:
    """Section map -> the image the network sees: each section in its one colour, background black."""
    table = np.zeros((256, 3), np.uint8)
    table[: len(palette)] = palette
    return table[sections]


@dataclass(frozen=True)
class SegmentOptions:
    roi_margin: float = 0.5     # an ROI is its section's last bounding box grown by this share of its size...
    roi_pad: int = 8            # ...plus these pixels (a small section moves more than its own size)
    min_pixels: int = 30        # fewer segmented pixels than this: the prop (or a section) is not there
    region: RegionOptions = field(default_factory=RegionOptions)


@dataclass
class Segmentation:
    sections: np.ndarray   # (H, W) uint8 section index or BACKGROUND
    centroid: np.ndarray | None  # (2,) mean (u, v) of segmented pixels, None if none
    count: int
    spread: float | None = None  # RMS distance of segmented pixels from the centroid, pixels
    wider: bool = False    # a candidate only a wider search ranks (RegionChooser.ranked)


class Segmenter:
    """Segments frames of one prop, following it with per-section regions of interest."""

    def __init__(self, bundle: Bundle, options: SegmentOptions = SegmentOptions(), focal_px: float | None = None,
                 centre: tuple[float, float] | None = None):
        self.lut = mahalanobis_lut(bundle.require_gmms(), bundle.threshold)
        self.palette = bundle.palette
        self.n_sections = len(self.palette)
        self.options = options
        # With depth and focal_px: no part of the prop lies further than its radius from its centre.
        self.region = RegionChooser(self.n_sections, options.region, bundle.model.radius(), focal_px, centre)
        self.rois: list[tuple[int, int, int, int] | None] = [None] * self.n_sections

    def reset(self) -> None:
        self.rois = [None] * self.n_sections

    def __call__(self, rgb: np.ndarray, depth: np.ndarray | None = None) -> Segmentation:
        """Segments a frame (H, W, 3) uint8 RGB; with `depth` (H, W) metres (0 = none) and a focal
        length, depth helps tell the prop from clutter too (see region.py). Takes the region the
        colours and depth rank first and follows it."""
        found = self.candidates(rgb, depth)
        seg = found[0] if found else Segmentation(np.full(rgb.shape[:2], BACKGROUND, np.uint8), None, 0)
        self.follow(seg)
        return seg

    def candidates(self, rgb: np.ndarray, depth: np.ndarray | None = None,
                   search_all: bool = False, keep: tuple[int, int, int, int] | None = None,
                   wider: int = 0) -> list[Segmentation]:
        """The regions that may be the prop (region.py), best ranked first, each as a Segmentation of
        its own pixels. search_all: classify the whole frame, not only the ROIs (a periodic check
        that the track is on the right region); keep: the box of the region followed last frame;
        wider: then the regions next in rank, up to this many per depth step, marked `wider`
        (RegionChooser.ranked)."""
        h, w = rgb.shape[:2]
        classified = classify(rgb, self.lut)
        sections = np.full((h, w), BACKGROUND, np.uint8)
        for s in range(self.n_sections):
            u0, v0, u1, v1 = (None if search_all else self.rois[s]) or (0, 0, w, h)
            window = classified[v0:v1, u0:u1]
            sections[v0:v1, u0:u1][window == s] = s
        found, further = self.region.ranked(sections, depth, keep=keep, wider=wider)
        return [self.segmentation(np.where(mask, sections, BACKGROUND).astype(np.uint8), wider=i >= len(found))
                for i, mask in enumerate(found + further)]

    def follow(self, seg: Segmentation | None) -> None:
        """Next frame's ROIs around this segmentation's sections, and around all of them for a
        section it lacks (None: search the whole frame)."""
        if seg is None:
            self.reset()
            return
        h, w = seg.sections.shape
        prop = self._roi(seg.sections != BACKGROUND, w, h)
        self.rois = [self._roi(seg.sections == s, w, h) or prop for s in range(self.n_sections)]

    def segmentation(self, sections: np.ndarray, wider: bool = False) -> Segmentation:
        """A section map as a Segmentation: its centroid, pixel count and spread."""
        fg = sections != BACKGROUND
        count = int(fg.sum())
        if count < self.options.min_pixels:
            return Segmentation(sections, None, count, wider=wider)
        vv, uu = np.nonzero(fg)
        centroid = np.array([uu.mean(), vv.mean()])
        return Segmentation(sections, centroid, count, silhouette_spread(uu, vv, centroid), wider)

    def _roi(self, mask: np.ndarray, w: int, h: int) -> tuple[int, int, int, int] | None:
        """(u0, v0, u1, v1) where the pixels of `mask` are sought next frame; None (the whole frame)
        when there are too few of them."""
        o = self.options
        vv, uu = np.nonzero(mask)
        if len(vv) < o.min_pixels:
            return None
        bu0, bu1, bv0, bv1 = uu.min(), uu.max() + 1, vv.min(), vv.max() + 1
        mu, mv = int((bu1 - bu0) * o.roi_margin) + o.roi_pad, int((bv1 - bv0) * o.roi_margin) + o.roi_pad
        return max(0, bu0 - mu), max(0, bv0 - mv), min(w, bu1 + mu), min(h, bv1 + mv)
