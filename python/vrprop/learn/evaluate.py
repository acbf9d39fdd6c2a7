"""Evaluation on unseen synthetic sequences (paper §4, Table 1): RMS vertex error between the
predicted and ground-truth meshes, (a) with the ground-truth position, (b) through the full pipeline
with the position from depth; plus rotation error and weight MAE.

Runs the shipped model.onnx with onnxruntime, on frames the renderer draws at 848x480: a static
cluttered room, the camera fixed, the prop moving and deforming smoothly in front of it. The whole
tracking path is the reference one: GMM segmentation with ROIs, the prop's region and the depth
check -> crop -> network -> rotation from the crop's ray -> weights clamped to 0-1 -> position from
the depth near the centroid (vrprop.learn.position) -> rotation, position and weights refined
against the segmented depth (vrprop.learn.refine), reported as (c).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from ..props.bundle import Bundle
from ..segment.crop import crop_square
from ..segment.segmenter import BACKGROUND, Segmenter
from .geometry import crop_centre, ray_rotation, rotation_deg
from .position import draw_silhouette, position_from_depth
from .refine import DepthRefiner, RefineOptions, Refinement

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
    sections: np.ndarray                # (H, W) the segmentation: section index or BACKGROUND
    refined: Refinement | None = None   # None without a position from depth or with refinement off


class OnnxTracker:
    """The reference tracking pipeline (what the native tracker implements), a frame at a time; the
    segmenter's ROIs and the last refined pose carry over between frames (`previous`, cleared when
    the prop is lost)."""

    def __init__(self, bundle: Bundle, intrinsics, depth_window: int = 12,
                 refine: bool | RefineOptions = True):
        import onnxruntime as ort
        if bundle.model_file is None:
            raise ValueError(f"{bundle.path}: no trained model (prop.json: model is null); run vrprop train")
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = 1
        self.session = ort.InferenceSession(str(bundle.path / bundle.model_file), opts, providers=["CPUExecutionProvider"])
        self.bundle, self.k, self.window = bundle, intrinsics, depth_window
        self.segmenter = Segmenter(bundle, focal_px=float(intrinsics.fx))
        # refine: True for the default RefineOptions, False for none (the network's pose as it is).
        options = refine if isinstance(refine, RefineOptions) else None
        self.refiner = DepthRefiner(bundle.model, intrinsics, options) if refine is not False else None
        self.stage_ms: dict[str, float] = {}
        self.previous = None   # the last frame's refined (R, t, w): the refinement's tie-breaker

    def __call__(self, rgb: np.ndarray, depth: np.ndarray) -> Prediction | None:
        """One frame; `self.stage_ms` then holds what each stage took (segment, network, position, refine)."""
        b, k = self.bundle, self.k
        clock = time.perf_counter()
        self.stage_ms = {}

        def lap(stage):
            nonlocal clock
            now = time.perf_counter()
            self.stage_ms[stage] = 1000 * (now - clock)
            clock = now

        seg = self.segmenter(rgb, depth)
        lap("segment")
        if seg.centroid is None:
            self.previous = None
            return None
        box = self.segmenter.crop_box(seg, b.crop)
        x = self.segmenter.network_input(rgb, box, b.input_size).astype(np.float32).transpose(2, 0, 1)[None] / 255
        out = self.session.run(None, {"input": x})[0][0]
        u, v = crop_centre(np.array([box]))
        R = ray_rotation(u, v, k.fx, k.fy, k.cx, k.cy)[0] @ project_so3(out[:9])
        w = np.clip(b.weight_mean + b.weight_std * out[9:], 0, 1) if b.model.n_weights else np.zeros(0)
        lap("network")
        t = self.position_from_depth(seg.sections != BACKGROUND, seg.centroid, depth, R, w)
        lap("position")
        refined = self.refiner(seg.sections, depth, R, t, w, self.previous) \
            if self.refiner is not None and t is not None else None
        self.previous = (refined.R, refined.t, refined.weights) if refined is not None and refined.accepted else None
        lap("refine")
        return Prediction(R, w, t, box, seg.sections, refined)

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
    rms_refined_cm: float | None = None       # (c) refined against depth (the tracker's output)
    rotation_refined_deg: float | None = None
    weight_mae_refined: float | None = None
    refine_accepted: bool | None = None
    rms_refined_stress_cm: float | None = None       # (c) on the same frame with D435_STRESS depth noise
    rotation_refined_stress_deg: float | None = None


def refined_errors(model, refined: Refinement | None, R, gt) -> tuple[float, float, np.ndarray] | None:
    """(RMS vertex error cm, rotation error deg, weights) of a refinement; None without one."""
    if refined is None:
        return None
    shape = model.deformed(refined.weights) if model.n_weights else model.vertices
    return rms_cm(shape @ refined.R.T + refined.t, gt), rotation_deg(refined.R, R), refined.weights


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


@dataclass
class Frame:
    rgb: np.ndarray          # (H, W, 3) uint8: the prop in front of the cluttered room
    depth: np.ndarray        # (H, W) metres with the default depth noise, 0 = none
    clean_depth: np.ndarray  # the same without noise (for other noise models)
    R: np.ndarray            # ground truth: rotation, position (m), weights
    t: np.ndarray
    w: np.ndarray
    mask: np.ndarray         # the prop's visible pixels


def sequence_frames(bundle: Bundle, seed: int, frames: int = 100):
    """The frames of one unseen evaluation sequence, as vrprop eval renders them (a generator)."""
    from ..synth.backgrounds import background, background_depth
    from ..synth.camera import Intrinsics, pose_matrix
    from ..synth.depth_noise import apply_depth_noise
    from ..synth.renderer import Lighting, PropInstance, Renderer
    k = Intrinsics()
    rng = np.random.default_rng([seed, 424242])
    model = bundle.model
    renderer = Renderer(k)
    bg, bg_depth = background(rng, k.height, k.width), background_depth(rng, k.height, k.width, k)
    lighting = Lighting.random(rng)
    try:
        for R, t, w in smooth_motion(rng, frames, model.n_weights, k, float(np.linalg.norm(model.dimensions()) / 2)):
            r = renderer.render([PropInstance(model, pose_matrix(R, t), w)], lighting=lighting)
            mask = r.labels > 0
            clean = np.where(mask, r.depth, bg_depth)
            yield Frame(np.where(mask[..., None], r.color, bg), apply_depth_noise(clean, rng), clean, R, t, w, mask)
    finally:
        renderer.close()


def evaluate_sequence(bundle: Bundle, seed: int, frames: int = 100, keep: int = 0):
    """Renders and tracks one sequence. Returns (per-frame results, frames lost, overlay images)."""
    from ..synth.camera import Intrinsics
    from ..synth.depth_noise import D435_STRESS, apply_depth_noise
    k = Intrinsics()
    model = bundle.model
    tracker = OnnxTracker(bundle, k)
    stressed = OnnxTracker(bundle, k)          # the same frames, with harsher depth noise
    stress_rng = np.random.default_rng([seed, 424243])
    results, lost, overlays = [], 0, []
    for i, f in enumerate(sequence_frames(bundle, seed, frames)):
        rgb, R, t, w, mask = f.rgb, f.R, f.t, f.w, f.mask
        p = tracker(rgb, f.depth)
        p_stress = stressed(rgb, apply_depth_noise(f.clean_depth, stress_rng, **D435_STRESS))
        if p is None:
            lost += 1
            continue
        shape_gt = model.deformed(w) if model.n_weights else model.vertices
        shape_pred = model.deformed(p.weights) if model.n_weights else model.vertices
        gt = shape_gt @ R.T + t
        pv = shape_pred @ p.R.T
        result = FrameResult(rms_cm(pv + t, gt), rms_cm(pv + p.t_depth, gt) if p.t_depth is not None else None,
                             rotation_deg(p.R, R), float(np.abs(p.weights - w).mean()) if model.n_weights else 0.0,
                             rms_cm(shape_gt @ p.R.T + t, gt), rms_cm(shape_pred @ R.T + t, gt))
        if (e := refined_errors(model, p.refined, R, gt)) is not None:
            result.rms_refined_cm, result.rotation_refined_deg = e[0], e[1]
            result.refine_accepted = p.refined.accepted
            result.weight_mae_refined = float(np.abs(e[2] - w).mean()) if model.n_weights else 0.0
        if p_stress is not None and (e := refined_errors(model, p_stress.refined, R, gt)) is not None:
            result.rms_refined_stress_cm, result.rotation_refined_stress_deg = e[0], e[1]
        results.append(result)
        if len(overlays) < keep and i % 20 == 10:
            fit = p.refined
            refined = (model.deformed(fit.weights) if model.n_weights else model.vertices) @ fit.R.T + fit.t if fit else None
            overlays.append(overlay(rgb, mask, pv + t, model.faces, k, p.box, refined))
    return results, lost, overlays


def overlay(rgb, gt_mask, pred_vertices, faces, k, box, refined_vertices=None) -> np.ndarray:
    """The crop region with the ground-truth silhouette (green), the network's (magenta, at the
    ground-truth position) and, given, the refined one's (yellow)."""
    outlines = [(gt_mask.astype(np.uint8), (0, 255, 0)), (draw_silhouette(pred_vertices, faces, k, gt_mask.shape), (255, 0, 255))]
    if refined_vertices is not None:
        outlines.append((draw_silhouette(refined_vertices, faces, k, gt_mask.shape), (255, 255, 0)))
    img = rgb.copy()
    for m, color in outlines:
        contours, _ = cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        cv2.drawContours(img, contours, -1, color, 1)
    u0, v0, side = box
    side = max(96, side // 2)
    cu, cv_ = u0 + box[2] // 2, v0 + box[2] // 2
    return crop_square(img, (cu - side // 2, cv_ - side // 2, side), 256)


def summarise(results: list[FrameResult], lost: int) -> dict:
    def stat(name, fn=np.mean):
        values = [getattr(r, name) for r in results if getattr(r, name) is not None]
        return float(fn(values)) if values else None

    def over_45(name):
        return stat(name, lambda v: np.mean(np.array(v) > 45))

    return {"frames": len(results) + lost, "tracked": len(results),
            "rms_cm_gt_position": stat("rms_gt_position_cm"),
            "rms_cm_gt_position_median": stat("rms_gt_position_cm", np.median),
            "rms_cm_depth_position": stat("rms_depth_position_cm"),
            "rotation_deg_mean": stat("rotation_deg"),
            "rotation_deg_median": stat("rotation_deg", np.median),
            "rotation_over_45_deg": over_45("rotation_deg"),
            "weight_mae": stat("weight_mae"),
            "rms_cm_rotation_only": stat("rms_rotation_only_cm"),
            "rms_cm_weights_only": stat("rms_weights_only_cm"),
            "rms_cm_refined": stat("rms_refined_cm"),
            "rms_cm_refined_median": stat("rms_refined_cm", np.median),
            "rotation_deg_refined_mean": stat("rotation_refined_deg"),
            "rotation_deg_refined_median": stat("rotation_refined_deg", np.median),
            "rotation_refined_over_45_deg": over_45("rotation_refined_deg"),
            "weight_mae_refined": stat("weight_mae_refined"),
            "refinement_accepted": stat("refine_accepted"),
            "rms_cm_refined_stress": stat("rms_refined_stress_cm"),
            "rms_cm_refined_stress_median": stat("rms_refined_stress_cm", np.median),
            "rotation_deg_refined_stress_median": stat("rotation_refined_stress_deg", np.median)}
