"""The network's input crop (paper §3.2): a square centred on the 2D centroid of the segmented
pixels, resized to the network's input. This is the reference the native plugin is held to: the
square's corner is rounded to whole pixels, pixels outside the frame are black, and the resize is
OpenCV's INTER_AREA (INTER_NEAREST for label images).

The square's side follows a CropRule: `fixed` (the paper's 384 frame pixels) or `silhouette`,
a multiple of the segmented pixels' RMS distance from their centroid, so that a prop fills the
input at any distance (a fixed 384 px crop leaves a prop 1.2 m away ~13 px wide at 128x128).
The RMS distance is a sum, so stray pixels move it much less than they would a bounding box."""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

CROP_MODES = ("fixed", "silhouette")


@dataclass(frozen=True)
class CropRule:
    mode: str = "silhouette"
    side: int = 384         # fixed: side in frame pixels
    scale: float = 5.0      # silhouette: side = scale x RMS distance of segmented pixels from the centroid
    min_side: int = 32      # silhouette: never smaller (a far prop is a few pixels wide)

    def side_for(self, spread: float) -> int:
        """The square's side in frame pixels for a silhouette of RMS radius `spread` pixels."""
        if self.mode == "fixed":
            return self.side
        return max(self.min_side, int(np.floor(self.scale * spread + 0.5)))

    def to_json(self) -> dict:
        return {"mode": "fixed", "side": self.side} if self.mode == "fixed" else \
            {"mode": "silhouette", "scale": self.scale, "min_side": self.min_side}

    @staticmethod
    def from_json(d: dict) -> "CropRule":
        """Raises ValueError naming the bad field."""
        mode = d.get("mode")
        if mode == "fixed":
            side = d.get("side")
            if not isinstance(side, int) or not 16 <= side <= 2048:
                raise ValueError("side: a whole number of pixels, 16-2048")
            return CropRule("fixed", side=side)
        if mode == "silhouette":
            scale, min_side = d.get("scale"), d.get("min_side", 32)
            if not isinstance(scale, (int, float)) or isinstance(scale, bool) or not 1 <= scale <= 20:
                raise ValueError("scale: a number, 1-20")
            if not isinstance(min_side, int) or not 8 <= min_side <= 2048:
                raise ValueError("min_side: a whole number of pixels, 8-2048")
            return CropRule("silhouette", scale=float(scale), min_side=min_side)
        raise ValueError(f"mode: one of {', '.join(CROP_MODES)}, got {mode!r}")


def silhouette_spread(uu: np.ndarray, vv: np.ndarray, centroid) -> float:
    """RMS distance in pixels of the pixels (uu, vv) from `centroid`."""
    return float(np.sqrt(((uu - centroid[0]) ** 2 + (vv - centroid[1]) ** 2).mean()))


def crop_box(centroid_uv, side: int) -> tuple[int, int, int]:
    """(u0, v0, side): the top-left pixel of the square around the centroid."""
    return int(np.floor(centroid_uv[0] - side / 2 + 0.5)), int(np.floor(centroid_uv[1] - side / 2 + 0.5)), int(side)


def crop_square(image: np.ndarray, box: tuple[int, int, int], out_size: int, labels: bool = False) -> np.ndarray:
    """The `box` region of `image` (zero outside the frame), resized to out_size x out_size."""
    u0, v0, side = box
    h, w = image.shape[:2]
    region = np.zeros((side, side) + image.shape[2:], image.dtype)
    su0, sv0, su1, sv1 = max(u0, 0), max(v0, 0), min(u0 + side, w), min(v0 + side, h)
    if su1 > su0 and sv1 > sv0:
        region[sv0 - v0:sv1 - v0, su0 - u0:su1 - u0] = image[sv0:sv1, su0:su1]
    if side == out_size:
        return region
    return cv2.resize(region, (out_size, out_size), interpolation=cv2.INTER_NEAREST if labels else cv2.INTER_AREA)


def network_input(rgb: np.ndarray, box: tuple[int, int, int], size: int, lut: np.ndarray,
                  palette: np.ndarray) -> np.ndarray:
    """The network's input (size, size, 3) uint8: the colour crop around the centroid, resized
    (INTER_AREA), then classified and flattened. Resizing before classifying is what the training
    data does (its crops are rendered at the input size), so the network sees what it learnt on."""
    from .segment import classify, flatten
    return flatten(classify(crop_square(rgb, box, size), lut), palette)


def crop_intrinsics(fx: float, fy: float, cx: float, cy: float, box: tuple[int, int, int], out_size: int):
    """(fx, fy, cx, cy) under which an out_size image is exactly the crop `box` of the frame,
    resized: frame pixel centre x lands on crop pixel centre (x - u0 + 0.5) * out / side - 0.5."""
    u0, v0, side = box
    s = out_size / side
    return fx * s, fy * s, (cx - u0 + 0.5) * s - 0.5, (cy - v0 + 0.5) * s - 0.5
