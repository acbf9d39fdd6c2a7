"""Training data: dataset shards turned into network inputs and targets, once, in memory.

Input: the crop segmented with the prop's GMM lookup table and flattened (what the tracker feeds
the network). Targets: the allocentric rotation (9 entries), the standardised weights, and a low
resolution silhouette with the crop's intrinsics for the silhouette loss."""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import torch

from ..props.bundle import Bundle
from ..track.crop import crop_intrinsics
from ..track.geometry import crop_centre, ray_rotation
from ..track.segment import classify, flatten, mahalanobis_lut


@dataclass
class Tensors:
    inputs: torch.Tensor       # (N, 3, S, S) uint8 flattened crops
    rotation: torch.Tensor     # (N, 9) allocentric rotation entries
    weights: torch.Tensor      # (N, n) standardised weights
    silhouette: torch.Tensor   # (N, s, s) GT silhouette at the loss resolution, 0-1
    intrinsics: torch.Tensor   # (N, 4) fx fy cx cy of the crop at the loss resolution
    t: torch.Tensor            # (N, 3) GT translation (the silhouette is drawn at the true position)
    R: torch.Tensor            # (N, 3, 3) camera-frame rotation (for evaluation)
    ray: torch.Tensor          # (N, 3, 3) R_ray of the crop centre: R = ray @ allocentric

    def __len__(self) -> int:
        return len(self.inputs)

    def subset(self, idx) -> "Tensors":
        return Tensors(*(getattr(self, f)[idx] for f in self.__dataclass_fields__))


def build_tensors(arrays: dict[str, np.ndarray], bundle: Bundle, intrinsics: dict, threshold: float,
                  input_size: int | None = None, sil_size: int = 32) -> Tensors:
    """`input_size` smaller than the stored crops: each crop is resized (INTER_AREA) before it is
    classified, as the tracker resizes the frame's crop before classifying it."""
    lut = mahalanobis_lut(bundle.gmms, threshold)
    colors = bundle.palette
    rgb = arrays["rgb"]
    if input_size is not None and input_size != rgb.shape[1]:
        if input_size > rgb.shape[1]:
            raise ValueError(f"input size {input_size} is larger than the dataset's {rgb.shape[1]} px crops")
        rgb = np.stack([cv2.resize(c, (input_size, input_size), interpolation=cv2.INTER_AREA) for c in rgb])
    flat = flatten(classify(rgb, lut), colors)                                 # (N, S, S, 3)
    box = arrays["crop_box"]
    u, v = crop_centre(box)
    k = intrinsics
    R_ray = ray_rotation(u, v, k["fx"], k["fy"], k["cx"], k["cy"])
    R = arrays["R"].astype(np.float64)
    allo = np.transpose(R_ray, (0, 2, 1)) @ R
    w = (arrays["weights"] - bundle.weight_mean) / bundle.weight_std
    mask = (arrays["labels"] > 0).astype(np.float32)
    sil = np.stack([cv2.resize(m, (sil_size, sil_size), interpolation=cv2.INTER_AREA) for m in mask])
    intr = np.array([crop_intrinsics(k["fx"], k["fy"], k["cx"], k["cy"], tuple(b), sil_size) for b in box])
    return Tensors(torch.from_numpy(np.ascontiguousarray(flat.transpose(0, 3, 1, 2))),
                   torch.from_numpy(allo.reshape(-1, 9).astype(np.float32)),
                   torch.from_numpy(w.astype(np.float32)), torch.from_numpy(sil.astype(np.float32)),
                   torch.from_numpy(intr.astype(np.float32)), torch.from_numpy(arrays["t"].astype(np.float32)),
                   torch.from_numpy(R.astype(np.float32)), torch.from_numpy(R_ray.astype(np.float32)))
