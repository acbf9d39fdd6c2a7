"""Training samples as in the paper §3.1: one prop, camera fixed at the origin, rotation from Euler
angles each U(0, 2 pi), position uniform in the viewport at 0.3-1.2 m, weights U(0, 1), over a
cluttered background with random lighting, optionally with RealSense-like depth noise."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..props.model import PropModel
from .backgrounds import BackgroundPool, background, background_depth
from ..track.crop import CropRule, crop_box, crop_intrinsics, silhouette_spread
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


def random_pose(rng: np.random.Generator, k: Intrinsics, depth_range: tuple[float, float], radius: float):
    """Paper §3.1: rotation from Euler angles each U(0, 2 pi); position uniform in the viewport at a
    depth uniform in depth_range, keeping most of a prop of `radius` in view."""
    R = euler_xyz(*rng.uniform(0, 2 * np.pi, 3))
    z = rng.uniform(*depth_range)
    margin = min(0.45 * k.height, radius * k.fx / z)
    return R, k.backproject(rng.uniform(margin, k.width - margin), rng.uniform(margin, k.height - margin), z)


class SampleGenerator:
    def __init__(self, model: PropModel, intrinsics: Intrinsics = Intrinsics(), config: SampleConfig = SampleConfig()):
        self.model, self.intrinsics, self.config = model, intrinsics, config
        self.renderer = Renderer(intrinsics)
        self.radius = float(np.linalg.norm(model.dimensions()) / 2)

    def close(self) -> None:
        self.renderer.close()

    def _pose(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        return random_pose(rng, self.intrinsics, self.config.depth_range, self.radius)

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


@dataclass
class CropSample:
    """A training sample as the network sees it: the square crop around the silhouette's centroid."""

    rgb: np.ndarray       # (S, S, 3) uint8
    labels: np.ndarray    # (S, S) uint8, 0 = background, 1 + section
    depth: np.ndarray     # (S, S) float32 metres
    R: np.ndarray
    t: np.ndarray
    weights: np.ndarray
    centroid: np.ndarray  # (2,) in frame pixels
    box: tuple[int, int, int]  # (u0, v0, side) in frame pixels


class CropSampler:
    """Renders the crop directly instead of rendering 848x480 and cropping: the square that `crop`
    (a CropRule) gives around the centroid is drawn at `out_size` with correspondingly scaled
    intrinsics (the same image, up to resampling); the centroid and the silhouette's spread come
    from a quarter-resolution label pass. About 10x fewer pixels per sample, for datasets."""

    QUARTER = 4

    def __init__(self, model: PropModel, crop: CropRule, out_size: int, intrinsics: Intrinsics = Intrinsics(),
                 config: SampleConfig = SampleConfig()):
        self.model, self.intrinsics, self.config = model, intrinsics, config
        self.radius = float(np.linalg.norm(model.dimensions()) / 2)
        self.crop, self.out_size = crop, out_size
        q = self.QUARTER
        self.quarter = Intrinsics(intrinsics.fx / q, intrinsics.fy / q, (intrinsics.cx + 0.5) / q - 0.5,
                                  (intrinsics.cy + 0.5) / q - 0.5, intrinsics.width // q, intrinsics.height // q)
        self._quarter = Renderer(self.quarter)
        self._crop = Renderer(Intrinsics(1, 1, 0, 0, out_size, out_size))

    def close(self) -> None:
        self._quarter.close()
        self._crop.close()

    def crop_intrinsics(self, box) -> Intrinsics:
        """Intrinsics under which the out_size image is exactly the crop `box` of the frame, resized."""
        k = self.intrinsics
        return Intrinsics(*crop_intrinsics(k.fx, k.fy, k.cx, k.cy, box, self.out_size), self.out_size, self.out_size)

    def sample(self, rng: np.random.Generator, backgrounds: BackgroundPool) -> CropSample:
        q = self.QUARTER
        while True:
            R, t = random_pose(rng, self.intrinsics, self.config.depth_range, self.radius)
            w = rng.uniform(0, 1, self.model.n_weights).astype(np.float32)
            inst = PropInstance(self.model, pose_matrix(R, t), w)
            low = self._quarter.render([inst], labels_only=True).labels > 0
            if low.sum() * q * q >= self.config.min_pixels:
                break
        vv, uu = np.nonzero(low)
        uu, vv = (uu + 0.5) * q - 0.5, (vv + 0.5) * q - 0.5  # frame pixel coordinates
        centroid = np.array([uu.mean(), vv.mean()])
        box = crop_box(centroid, self.crop.side_for(silhouette_spread(uu, vv, centroid)))
        ck = self.crop_intrinsics(box)
        r = self._crop.render([inst], lighting=Lighting.random(rng), camera=self._crop.camera(ck))
        mask = r.labels > 0
        bg = backgrounds.draw_crop(rng, box, self.out_size)
        noise = rng.standard_normal(mask.shape + (1,), dtype=np.float32) * np.float32(rng.uniform(1, 5))
        rgb = np.where(mask[..., None], r.color, bg).astype(np.float32) + noise
        rgb = np.clip(rgb * rng.uniform(0.9, 1.1, 3).astype(np.float32), 0, 255).astype(np.uint8)
        depth = np.where(mask, r.depth, background_depth(rng, self.out_size, self.out_size, ck))
        if self.config.depth_noise:
            depth = apply_depth_noise(depth, rng)
        return CropSample(rgb, r.labels, depth.astype(np.float32), R, t, w, centroid, box)
