"""The reference tracking pipeline, a frame at a time: what the native tracker implements.

segment (LUT in ROIs, region) -> crop -> network -> position from depth -> refine. The segmenter's
ROIs and the last accepted refinement carry over between frames (both cleared when the prop is lost).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..props.bundle import Bundle
from .crop import crop_box, network_input
from .network import Network
from .position import PositionOptions, position_from_depth
from .refine import DepthRefiner, RefineOptions, Refinement
from .region import BACKGROUND
from .segment import Segmenter


@dataclass
class Prediction:
    R: np.ndarray                       # the network's rotation (camera frame)
    weights: np.ndarray                 # the network's weights
    t_depth: np.ndarray | None          # position from depth, None without enough depth
    box: tuple[int, int, int]           # the network's crop (u0, v0, side)
    sections: np.ndarray                # (H, W) the segmentation: section index or BACKGROUND
    refined: Refinement | None = None   # None without a position from depth or with refinement off
    network_input: np.ndarray | None = None  # (S, S, 3) uint8 flattened crop
    raw: np.ndarray | None = None            # the network's raw outputs


class Tracker:
    """Tracks one prop. `refine`: True for the default RefineOptions, False for none (the network's
    pose as it is), or RefineOptions."""

    def __init__(self, bundle: Bundle, intrinsics, refine: bool | RefineOptions = True,
                 position: PositionOptions = PositionOptions()):
        self.bundle, self.k, self.position_options = bundle, intrinsics, position
        self.network = Network(bundle, intrinsics)
        self.segmenter = Segmenter(bundle, focal_px=float(intrinsics.fx))
        options = refine if isinstance(refine, RefineOptions) else None
        self.refiner = DepthRefiner(bundle.model, intrinsics, options) if refine is not False else None
        self.stage_ms: dict[str, float] = {}
        self.previous = None   # the last frame's refined (R, t, w): a start and the tie-breaker

    def __call__(self, rgb: np.ndarray, depth: np.ndarray) -> Prediction | None:
        """One frame (RGB uint8, depth metres with 0 = none); `self.stage_ms` then holds what each
        stage took (segment, network, position, refine). None when the prop is not seen."""
        clock = time.perf_counter()
        self.stage_ms = {}

        def lap(stage):
            nonlocal clock
            now = time.perf_counter()
            self.stage_ms[stage] = 1000 * (now - clock)
            clock = now

        b = self.bundle
        seg = self.segmenter(rgb, depth)
        lap("segment")
        if seg.centroid is None:
            self.previous = None
            return None
        box = crop_box(seg.centroid, b.crop.side_for(seg.spread))
        flat = network_input(rgb, box, b.input_size, self.segmenter.lut, self.segmenter.palette)
        net = self.network(flat, box)
        lap("network")
        verts = b.model.deformed(net.weights) @ net.R.T
        t = position_from_depth(verts, b.model.faces, self.k, seg.sections != BACKGROUND, seg.centroid, depth,
                                self.position_options)
        lap("position")
        refined = self.refiner(seg.sections, depth, net.R, t, net.weights, self.previous) \
            if self.refiner is not None and t is not None else None
        self.previous = (refined.R, refined.t, refined.weights) if refined is not None and refined.accepted else None
        lap("refine")
        return Prediction(net.R, net.weights, t, box, seg.sections, refined, flat, net.raw)
