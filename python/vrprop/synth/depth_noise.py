"""A RealSense-like depth error model: noise growing with the square of the distance, 1 mm
quantisation, holes along depth edges (stereo occlusion) and a few random dropouts."""
from __future__ import annotations

import cv2
import numpy as np


def apply_depth_noise(depth: np.ndarray, rng: np.random.Generator, sigma_at_1m: float = 0.0015,
                      edge_holes: float = 0.5, dropout: float = 0.005) -> np.ndarray:
    """Returns noisy depth (m, float32); 0 marks a missing measurement."""
    d = depth.astype(np.float32).copy()
    valid = d > 0
    d[valid] += rng.standard_normal(int(valid.sum()), dtype=np.float32) * sigma_at_1m * d[valid] ** 2
    d = np.round(d * 1000) / 1000
    # Stereo cameras lose depth next to large jumps; widen the edge band a little at random.
    gx = cv2.Sobel(depth, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(depth, cv2.CV_32F, 0, 1, ksize=3)
    edges = (np.hypot(gx, gy) > 0.2).astype(np.uint8)
    edges = cv2.dilate(edges, np.ones((3, 3), np.uint8)) > 0
    u = rng.random(d.shape, dtype=np.float32)
    holes = (edges & (u < edge_holes)) | (u > 1 - dropout)
    d[holes] = 0
    return d
