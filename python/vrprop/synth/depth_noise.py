"""A RealSense-like depth error model: noise growing with the square of the distance, 1 mm
quantisation, holes along depth edges (stereo occlusion) and a few random dropouts.

The default is per-pixel noise, 1.5 mm at 1 m. A stereo camera's error is also spatially
correlated (block matching shares pixels between neighbours), and Intel's RMS formula for the
D435, z^2 * subpixel / (focal * baseline) with subpixel 0.08, focal 447 px (848 px, 87 deg) and a
50 mm baseline, gives 3.6 mm at 1 m: D435_STRESS is that much noise, most of it correlated over
about 6 px, for checking what depends on depth (vrprop eval reports the refinement under both)."""
from __future__ import annotations

import cv2
import numpy as np

D435_STRESS = {"sigma_at_1m": 0.0018, "correlated_at_1m": 0.003, "correlation_px": 6.0}


def apply_depth_noise(depth: np.ndarray, rng: np.random.Generator, sigma_at_1m: float = 0.0015,
                      edge_holes: float = 0.5, dropout: float = 0.005, correlated_at_1m: float = 0.0,
                      correlation_px: float = 6.0) -> np.ndarray:
    """Returns noisy depth (m, float32); 0 marks a missing measurement. With correlated_at_1m > 0 a
    smooth noise field (white noise blurred over correlation_px, that standard deviation at 1 m)
    is added too; without it the random draws are the same as they always were."""
    d = depth.astype(np.float32).copy()
    valid = d > 0
    d[valid] += rng.standard_normal(int(valid.sum()), dtype=np.float32) * sigma_at_1m * d[valid] ** 2
    if correlated_at_1m > 0:
        field = cv2.GaussianBlur(rng.standard_normal(d.shape, dtype=np.float32), (0, 0), correlation_px)
        field /= max(float(field.std()), 1e-12)
        d[valid] += field[valid] * correlated_at_1m * d[valid] ** 2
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
