"""Training samples as in the paper §3.1: one prop, camera fixed at the origin, rotation from Euler
angles each U(0, 2 pi), position uniform in the viewport at 0.3-1.2 m, weights U(0, 1), over a
cluttered background with random lighting, optionally with RealSense-like depth noise."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..props.model import PropModel
from .backgrounds import BackgroundPool, background, background_depth
from .camera import Intrinsics, euler_xyz, pose_matrix
from .depth_noise import apply_depth_noise
from .renderer import Lighting, PropInstance, Renderer


@dataclass
class Sample:
    rgb: np.ndarray          # (H, W, 3) uint8, prop over clutter
    depth: np.ndarray        # (H, W) float32 metres (0 = no measurement)
    mask: np.ndarray         # (H, W) bool, the prop's silhouette
    labels: np.ndarray       # (H, W) uint8, 0 = background, 1 + section index on the prop
    R: np.ndarray            # (3, 3) object -> camera rotation
    t: np.ndarray            # (3,) object origin in the camera frame, metres
    weights: np.ndarray      # (n,) blend-shape weights
    centroid: np.ndarray     # (2,) mean pixel (u, v) of the silhouette
    vertices: np.ndarray | None = None  # (V, 3) deformed vertices in the camera frame, on request


@dataclass
class SampleConfig:
    depth_range: tuple[float, float] = (0.3, 1.2)
    depth_noise: bool = True
    min_pixels: int = 80  # a sample whose prop is (nearly) out of view is drawn again


class SampleGenerator:
    def __init__(self, model: PropModel, intrinsics: Intrinsics = Intrinsics(), config: SampleConfig = SampleConfig()):
        self.model, self.intrinsics, self.config = model, intrinsics, config
        self.renderer = Renderer(intrinsics)
        self.radius = float(np.linalg.norm(model.dimensions()) / 2)

    def close(self) -> None:
        self.renderer.close()

    def _pose(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        R = euler_xyz(*rng.uniform(0, 2 * np.pi, 3))
        k = self.intrinsics
        z = rng.uniform(*self.config.depth_range)
        margin = min(0.45 * k.height, self.radius * k.fx / z)  # keep most of the prop in view
        u = rng.uniform(margin, k.width - margin)
        v = rng.uniform(margin, k.height - margin)
        return R, k.backproject(u, v, z)

    def sample(self, rng: np.random.Generator, with_vertices: bool = False, backgrounds: BackgroundPool | None = None) -> Sample:
        """One sample drawn from `rng` (a fresh background each time, or one from `backgrounds`)."""
        k = self.intrinsics
        while True:
            R, t = self._pose(rng)
            w = rng.uniform(0, 1, self.model.n_weights).astype(np.float32)
            r = self.renderer.render([PropInstance(self.model, pose_matrix(R, t), w)], lighting=Lighting.random(rng))
            mask = r.labels > 0
            if mask.sum() >= self.config.min_pixels:
                break
        # Sensor noise, one value per pixel for all three channels (a third of the draws).
        sensor_noise = rng.standard_normal(mask.shape + (1,), dtype=np.float32) * np.float32(rng.uniform(1, 5))
        bg = backgrounds.draw(rng) if backgrounds else background(rng, k.height, k.width)
        rgb = np.where(mask[..., None], r.color, bg).astype(np.float32) + sensor_noise
        rgb = np.clip(rgb * rng.uniform(0.9, 1.1, 3).astype(np.float32), 0, 255).astype(np.uint8)  # white balance
        depth = np.where(mask, r.depth, background_depth(rng, k.height, k.width, k))
        if self.config.depth_noise:
            depth = apply_depth_noise(depth, rng)
        vv, uu = np.nonzero(mask)
        verts = None
        if with_vertices:
            verts = (self.model.deformed(w) if self.model.n_weights else self.model.vertices) @ R.T + t
        return Sample(rgb, depth.astype(np.float32), mask, r.labels, R, t, w, np.array([uu.mean(), vv.mean()]), verts)
