"""Cluttered, textured backgrounds, so that segmentation is exercised as in real rooms: noise
blotches, stripes and random coloured shapes (some of them as bright as the props), with a
random overall brightness. Deterministic given the generator."""
from __future__ import annotations

import cv2
import numpy as np


def _value_noise(rng: np.random.Generator, h: int, w: int, cells: int) -> np.ndarray:
    coarse = rng.random((cells, max(2, cells * w // h)), dtype=np.float32)
    return cv2.resize(coarse, (w, h), interpolation=cv2.INTER_CUBIC)


def background(rng: np.random.Generator, height: int, width: int) -> np.ndarray:
    """An (H, W, 3) uint8 RGB image of clutter."""
    base = rng.uniform(0.15, 0.85, 3).astype(np.float32)
    tint = rng.uniform(0.15, 0.85, 3).astype(np.float32)
    mix = sum(_value_noise(rng, height, width, c) * a for c, a in ((3, 0.5), (12, 0.3), (48, 0.2)))
    img = base[None, None] * (1 - mix[..., None]) + tint[None, None] * mix[..., None]
    if rng.random() < 0.5:  # stripes or a grid, like shelves, tiles or a keyboard
        period = rng.uniform(8, 60)
        angle = rng.uniform(0, np.pi)
        yy, xx = np.mgrid[0:height, 0:width].astype(np.float32)
        stripes = (np.sin((xx * np.cos(angle) + yy * np.sin(angle)) * 2 * np.pi / period) > 0).astype(np.float32)
        img = img * (1 - 0.25 * stripes[..., None])
    img = np.clip(img * 255, 0, 255).astype(np.uint8)
    for _ in range(rng.integers(6, 25)):  # objects in the room, some with saturated colours
        color = tuple(int(c) for c in (rng.integers(0, 256, 3) if rng.random() < 0.7 else rng.permutation([255, rng.integers(0, 80), 0])))
        cx, cy = int(rng.integers(0, width)), int(rng.integers(0, height))
        a, b = int(rng.integers(5, width // 5)), int(rng.integers(5, height // 4))
        if rng.random() < 0.5:
            cv2.rectangle(img, (cx - a, cy - b), (cx + a, cy + b), color, -1)
        else:
            cv2.ellipse(img, (cx, cy), (a, b), float(rng.uniform(0, 180)), 0, 360, color, -1)
    img = cv2.GaussianBlur(img, (0, 0), float(rng.uniform(0.3, 1.5)))
    return np.clip(img.astype(np.float32) * rng.uniform(0.5, 1.2), 0, 255).astype(np.uint8)


def background_depth(rng: np.random.Generator, height: int, width: int, intrinsics) -> np.ndarray:
    """Depth (m) of a tilted wall 1.5-4 m away behind the object."""
    z0 = rng.uniform(1.5, 4.0)
    gx, gy = rng.uniform(-0.6, 0.6, 2)
    xx = np.arange(width, dtype=np.float32)[None, :]
    yy = np.arange(height, dtype=np.float32)[:, None]
    # A plane z = z0 + gx * X + gy * Y, with X = (u - cx) / fx * z: solved for z per pixel.
    denom = 1 - gx * (xx - intrinsics.cx) / intrinsics.fx - gy * (yy - intrinsics.cy) / intrinsics.fy
    return np.clip(z0 / np.maximum(denom, 0.2), 0.5, 8.0).astype(np.float32)


class BackgroundPool:
    """A pool of backgrounds reused with random flips, shifts and colour gains: drawing a fresh
    background costs ~25 ms, a pooled one ~1 ms. Deterministic given the generator it draws from."""

    def __init__(self, rng: np.random.Generator, height: int, width: int, size: int = 32):
        self.images = [background(rng, height, width) for _ in range(size)]

    def draw_crop(self, rng: np.random.Generator, box: tuple[int, int, int], out_size: int) -> np.ndarray:
        """What draw() then crop_square(box, out_size) would give, at a fraction of the cost."""
        from ..track.crop import crop_square
        img = self.images[rng.integers(len(self.images))]
        if rng.random() < 0.5:
            img = img[:, ::-1]
        if rng.random() < 0.5:
            img = img[::-1]
        u0, v0, side = box
        h, w = img.shape[:2]
        shifted = (int(rng.integers(-w // 2, w // 2)) + u0, int(rng.integers(-h // 2, h // 2)) + v0, side)
        gain = rng.uniform(0.7, 1.3, 3).astype(np.float32)
        return np.clip(crop_square(img, shifted, out_size) * gain, 0, 255).astype(np.uint8)

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        img = self.images[rng.integers(len(self.images))]
        if rng.random() < 0.5:
            img = img[:, ::-1]
        if rng.random() < 0.5:
            img = img[::-1]
        img = np.roll(img, (int(rng.integers(img.shape[0])), int(rng.integers(img.shape[1]))), axis=(0, 1))
        gain = rng.uniform(0.7, 1.3, 3).astype(np.float32)
        return np.clip(img * gain, 0, 255).astype(np.uint8)
