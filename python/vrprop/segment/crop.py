"""The network's input crop (paper §3.2): a square of `side` pixels centred on the 2D centroid of
the segmented pixels, resized to the network's input. This is the reference the native plugin is
held to: the square's corner is rounded to whole pixels, pixels outside the frame are black, and the
resize is OpenCV's INTER_AREA (INTER_NEAREST for label images)."""
from __future__ import annotations

import cv2
import numpy as np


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


def crop_intrinsics(fx: float, fy: float, cx: float, cy: float, box: tuple[int, int, int], out_size: int):
    """(fx, fy, cx, cy) under which an out_size image is exactly the crop `box` of the frame,
    resized: frame pixel centre x lands on crop pixel centre (x - u0 + 0.5) * out / side - 0.5."""
    u0, v0, side = box
    s = out_size / side
    return fx * s, fy * s, (cx - u0 + 0.5) * s - 0.5, (cy - v0 + 0.5) * s - 0.5
