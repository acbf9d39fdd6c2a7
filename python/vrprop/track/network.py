"""The network stage: VRProp-Net+ through ONNX Runtime, one session per prop, and its outputs
turned into a camera-frame rotation and blend-shape weights.

Input: NCHW float32 in 0-1, the flattened crop (crop.network_input). Output: 9 rotation entries
(row-major) relative to the ray through the crop's centre, then the standardised weights. The
rotation is projected onto SO(3) and turned by the ray's rotation (geometry.py); the weights are
un-standardised with the bundle's mean and std and clamped to 0-1.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import crop_centre, project_so3, ray_rotation

INTRA_OP_THREADS = 1  # one core per prop: the tracker's budget is per core


@dataclass
class NetworkOutput:
    raw: np.ndarray        # (9 + n,) what the model returned
    R: np.ndarray          # (3, 3) rotation in the camera frame
    weights: np.ndarray    # (n,) float32 blend-shape weights in 0-1


class Network:
    def __init__(self, bundle, intrinsics):
        import onnxruntime as ort
        if bundle.model_file is None:
            raise ValueError(f"{bundle.path}: no trained model (prop.json: model is null); run vrprop train")
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = INTRA_OP_THREADS
        self.session = ort.InferenceSession(str(bundle.path / bundle.model_file), opts,
                                            providers=["CPUExecutionProvider"])
        self.bundle, self.k = bundle, intrinsics

    def __call__(self, flat_crop: np.ndarray, box: tuple[int, int, int]) -> NetworkOutput:
        """`flat_crop`: (S, S, 3) uint8 network input; `box`: the crop's (u0, v0, side) in the frame."""
        b, k = self.bundle, self.k
        x = flat_crop.astype(np.float32).transpose(2, 0, 1)[None] / 255
        raw = self.session.run(None, {"input": x})[0][0]
        u, v = crop_centre(np.array([box]))
        R = ray_rotation(u, v, k.fx, k.fy, k.cx, k.cy)[0] @ project_so3(raw[:9])
        w = np.clip(b.weight_mean + b.weight_std * raw[9:], 0, 1).astype(np.float32)
        return NetworkOutput(raw, R, w)
