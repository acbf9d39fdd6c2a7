"""Evaluation on unseen synthetic sequences (paper §4, Table 1): RMS vertex error between the
predicted and ground-truth meshes, (a) with the ground-truth position, (b) through the full pipeline
with the position from depth; plus rotation error and weight MAE.

Runs the shipped model.onnx with onnxruntime, on frames the renderer draws at 848x480: a static
cluttered room, the camera fixed, the prop moving and deforming smoothly in front of it. The whole
tracking path is the reference one: GMM segmentation with ROIs, the prop's region and the depth
check -> crop -> network -> rotation from the crop's ray -> weights clamped to 0-1 -> position from
the depth near the centroid (vrprop.learn.position).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from ..props.bundle import Bundle
from ..segment.crop import crop_square
from ..segment.segmenter import BACKGROUND, Segmenter
from .geometry import crop_centre, ray_rotation
from .position import draw_silhouette, position_from_depth

PAPER_TABLE1_CM = {"box": 0.125, "cup": 0.423, "pizza": 0.618, "sponge": 0.409}  # VRProp-Net+, RMS vertex error


def project_so3(m: np.ndarray) -> np.ndarray:
    u, _, vt = np.linalg.svd(m.reshape(3, 3))
    d = np.sign(np.linalg.det(u @ vt))
    return u @ np.diag([1, 1, d]) @ vt


@dataclass
class Prediction:
    R: np.ndarray
    weights: np.ndarray
    t_depth: np.ndarray | None
    box: tuple[int, int, int]
    mask: np.ndarray


class OnnxTracker:
    """The reference single-frame pipeline (what the native tracker implements)."""

    def __init__(self, bundle: Bundle, intrinsics, depth_window: int = 12):
        import onnxruntime as ort
        if bundle.model_file is None:
            raise ValueError(f"{bundle.path}: no trained model (prop.json: model is null); run vrprop train")
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = 1
        self.session = ort.InferenceSession(str(bundle.path / bundle.model_file), opts, providers=["CPUExecutionProvider"])
        self.bundle, self.k, self.window = bundle, intrinsics, depth_window
        self.segmenter = Segmenter(bundle, focal_px=float(intrinsics.fx))

    def __call__(self, rgb: np.ndarray, depth: np.ndarray) -> Prediction | None:
        b, k = self.bundle, self.k
        seg = self.segmenter(rgb, depth)
        if seg.centroid is None:
            return None
        box = self.segmenter.crop_box(seg, b.crop)
        x = self.segmenter.network_input(rgb, box, b.input_size).astype(np.float32).transpose(2, 0, 1)[None] / 255
        out = self.session.run(None, {"input": x})[0][0]
        u, v = crop_centre(np.array([box]))
        R = ray_rotation(u, v, k.fx, k.fy, k.cx, k.cy)[0] @ project_so3(out[:9])
        w = np.clip(b.weight_mean + b.weight_std * out[9:], 0, 1) if b.model.n_weights else np.zeros(0)
        t = self.position_from_depth(seg.sections != BACKGROUND, seg.centroid, depth, R, w)
        return Prediction(R, w, t, box, seg.sections != BACKGROUND)

    def position_from_depth(self, mask, centroid, depth, R, w) -> np.ndarray | None:
        model = self.bundle.model
        verts = (model.deformed(w) if model.n_weights else model.vertices) @ R.T
        return position_from_depth(verts, model.faces, self.k, mask, centroid, depth, self.window)


@dataclass
class FrameResult:
    rms_gt_position_cm: float
    rms_depth_position_cm: float | None
    rotation_deg: float
    weight_mae: float
    rms_rotation_only_cm: float   # (a) with the ground-truth weights: what the rotation error costs
    rms_weights_only_cm: float    # (a) with the ground-truth rotation: what the weight error costs


@dataclass
class SequenceTruth:
    R: list[np.ndarray] = field(default_factory=list)
    t: list[np.ndarray] = field(default_factory=list)
    w: list[np.ndarray] = field(default_factory=list)


def smooth_motion(rng: np.random.Generator, frames: int, n_weights: int, intrinsics, radius: float):
    """Key poses every 25 frames, slerped and eased: a prop turned and carried in front of the camera."""
    keys = np.arange(0, frames + 25, 25)
    rots = Rotation.from_euler("xyz", rng.uniform(0, 2 * np.pi, (len(keys), 3)))
    slerp = Slerp(keys, rots)
    pos_keys = []
    for _ in keys:
        z = rng.uniform(0.4, 0.9)
        m = radius * intrinsics.fx / z + 20
        pos_keys.append(intrinsics.backproject(rng.uniform(m, intrinsics.width - m), rng.uniform(m, intrinsics.height - m), z))
    pos_keys = np.array(pos_keys)
    phase = rng.uniform(0, 2 * np.pi, n_weights)
    out = []
    for i in range(frames):
        j, f = divmod(i, 25)
        e = 0.5 - 0.5 * np.cos(np.pi * f / 25)
        t = pos_keys[j] * (1 - e) + pos_keys[j + 1] * e
        w = (0.5 + 0.5 * np.sin(2 * np.pi * i / 60 + phase)).astype(np.float32)
        out.append((slerp([i])[0].as_matrix(), t, w))
    return out


def rms_cm(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(((a - b) ** 2).sum(1).mean()) * 100)


def evaluate_sequence(bundle: Bundle, seed: int, frames: int = 100, keep: int = 0):
    """Renders and tracks one sequence. Returns (per-frame results, frames lost, overlay images)."""
    from ..synth.backgrounds import background, background_depth
    from ..synth.camera import Intrinsics, pose_matrix
    from ..synth.depth_noise import apply_depth_noise
    from ..synth.renderer import Lighting, PropInstance, Renderer
    k = Intrinsics()
    rng = np.random.default_rng([seed, 424242])
    model = bundle.model
    renderer = Renderer(k)
    tracker = OnnxTracker(bundle, k)
    bg, bg_depth = background(rng, k.height, k.width), background_depth(rng, k.height, k.width, k)
    lighting = Lighting.random(rng)
    results, lost, overlays = [], 0, []
    try:
        for i, (R, t, w) in enumerate(smooth_motion(rng, frames, model.n_weights, k, float(np.linalg.norm(model.dimensions()) / 2))):
            r = renderer.render([PropInstance(model, pose_matrix(R, t), w)], lighting=lighting)
            mask = r.labels > 0
            rgb = np.where(mask[..., None], r.color, bg)
            depth = apply_depth_noise(np.where(mask, r.depth, bg_depth), rng)
            p = tracker(rgb, depth)
            if p is None:
                lost += 1
                continue
            shape_gt = model.deformed(w) if model.n_weights else model.vertices
            shape_pred = model.deformed(p.weights) if model.n_weights else model.vertices
            gt = shape_gt @ R.T + t
            pv = shape_pred @ p.R.T
            cos = (np.trace(p.R.T @ R) - 1) / 2
            results.append(FrameResult(rms_cm(pv + t, gt), rms_cm(pv + p.t_depth, gt) if p.t_depth is not None else None,
                                       float(np.degrees(np.arccos(np.clip(cos, -1, 1)))),
                                       float(np.abs(p.weights - w).mean()) if model.n_weights else 0.0,
                                       rms_cm(shape_gt @ p.R.T + t, gt), rms_cm(shape_pred @ R.T + t, gt)))
            if len(overlays) < keep and i % 20 == 10:
                overlays.append(overlay(rgb, mask, pv + t, model.faces, k, p.box))
    finally:
        renderer.close()
    return results, lost, overlays


def overlay(rgb, gt_mask, pred_vertices, faces, k, box) -> np.ndarray:
    """The crop region with the ground-truth silhouette (green) and the prediction's (magenta)."""
    pred = draw_silhouette(pred_vertices, faces, k, gt_mask.shape)
    img = rgb.copy()
    for m, color in ((gt_mask.astype(np.uint8), (0, 255, 0)), (pred, (255, 0, 255))):
        contours, _ = cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        cv2.drawContours(img, contours, -1, color, 1)
    u0, v0, side = box
    side = max(96, side // 2)
    cu, cv_ = u0 + box[2] // 2, v0 + box[2] // 2
    return crop_square(img, (cu - side // 2, cv_ - side // 2, side), 256)


def summarise(results: list[FrameResult], lost: int) -> dict:
    depth = [r.rms_depth_position_cm for r in results if r.rms_depth_position_cm is not None]
    return {"frames": len(results) + lost, "tracked": len(results),
            "rms_cm_gt_position": float(np.mean([r.rms_gt_position_cm for r in results])) if results else None,
            "rms_cm_gt_position_median": float(np.median([r.rms_gt_position_cm for r in results])) if results else None,
            "rms_cm_depth_position": float(np.mean(depth)) if depth else None,
            "rotation_deg_mean": float(np.mean([r.rotation_deg for r in results])) if results else None,
            "rotation_deg_median": float(np.median([r.rotation_deg for r in results])) if results else None,
            "rotation_over_45_deg": float(np.mean([r.rotation_deg > 45 for r in results])) if results else None,
            "weight_mae": float(np.mean([r.weight_mae for r in results])) if results else None,
            "rms_cm_rotation_only": float(np.mean([r.rms_rotation_only_cm for r in results])) if results else None,
            "rms_cm_weights_only": float(np.mean([r.rms_weights_only_cm for r in results])) if results else None}
