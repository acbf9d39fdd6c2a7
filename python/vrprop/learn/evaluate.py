"""Evaluation on unseen synthetic sequences (paper §4, Table 1): RMS vertex error between the
predicted and ground-truth meshes, (a) with the ground-truth position, (b) through the full pipeline
with the position from depth; plus rotation error and weight MAE.

Runs the shipped model.onnx through the reference tracker (vrprop.track.tracker) on frames the
renderer draws at 848x480: a static cluttered room, the camera fixed, the prop moving and deforming
smoothly in front of it. (b) is the network's pose placed by the position from depth, (c) the
tracker's output after the depth refinement. This module measures; it does not track.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from ..props.bundle import Bundle
from ..track.crop import crop_square
from ..track.geometry import rotation_deg
from ..track.agreement import filled_silhouette
from ..track.refine import Refinement
from ..track.tracker import Tracker

PAPER_TABLE1_CM = {"box": 0.125, "cup": 0.423, "pizza": 0.618, "sponge": 0.409}  # VRProp-Net+, RMS vertex error


@dataclass
class FrameResult:
    rms_gt_position_cm: float | None = None     # (a) the network's pose at the ground-truth position
    rms_depth_position_cm: float | None = None  # (b) placed by the position from depth
    rotation_deg: float | None = None
    weight_mae: float | None = None
    rms_rotation_only_cm: float | None = None   # (a) with the ground-truth weights: what the rotation error costs
    rms_weights_only_cm: float | None = None    # (a) with the ground-truth rotation: what the weight error costs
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
    shape = model.deformed(refined.weights)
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


BACKENDS = ("python", "native", "both")


def evaluate_sequence(bundle: Bundle, seed: int, frames: int = 100, keep: int = 0, backend: str = "python"):
    """Renders and tracks one sequence. Returns {backend: (per-frame results, frames lost)} and the
    overlay images (of the Python reference). backend "native" tracks with the native tracker
    (vrprop.native; its output only, (c)), "both" runs both on the very same frames."""
    from ..synth.camera import Intrinsics
    from ..synth.depth_noise import D435_STRESS, apply_depth_noise
    k = Intrinsics()
    model = bundle.model
    runs = {}
    if backend in ("python", "both"):   # the same frames twice: the default depth and harsher noise
        runs["python"] = (Tracker(bundle, k), Tracker(bundle, k))
    if backend in ("native", "both"):
        from ..native import NativeTracker
        runs["native"] = (NativeTracker([bundle.path], k), NativeTracker([bundle.path], k))
    stress_rng = np.random.default_rng([seed, 424243])
    out = {name: ([], 0) for name in runs}
    overlays = []
    for i, f in enumerate(sequence_frames(bundle, seed, frames)):
        stress_depth = apply_depth_noise(f.clean_depth, stress_rng, **D435_STRESS)
        gt = model.deformed(f.w) @ f.R.T + f.t
        for name, (tracker, stressed) in runs.items():
            track = _track_python if name == "python" else _track_native
            result, fit = track(tracker, stressed, f, stress_depth, model, gt)
            results, lost = out[name]
            if result is None:
                out[name] = (results, lost + 1)
                continue
            results.append(result)
            if name == "python" and len(overlays) < keep and i % 20 == 10:
                overlays.append(fit)
    return out, [overlay(f_rgb, f_mask, pv, model.faces, k, box, refined) for f_rgb, f_mask, pv, box, refined in overlays]


def _track_python(tracker, stressed, f: Frame, stress_depth, model, gt):
    """(a), (b), (c) and (c) under stress depth of one frame by the reference; and what its overlay needs."""
    R, t, w = f.R, f.t, f.w
    p = tracker(f.rgb, f.depth)
    p_stress = stressed(f.rgb, stress_depth)
    if p is None:
        return None, None
    shape_gt = model.deformed(w)
    shape_pred = model.deformed(p.weights)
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
    fit = p.refined
    refined = model.deformed(fit.weights) @ fit.R.T + fit.t if fit else None
    return result, (f.rgb, f.mask, pv + t, p.box, refined)


def _track_native(tracker, stressed, f: Frame, stress_depth, model, gt):
    """(c) and (c) under stress depth of one frame by the native tracker (it reports its output only)."""
    r = tracker(f.rgb, f.depth)[0]
    r_stress = stressed(f.rgb, stress_depth)[0]
    if not r.tracked:
        return None, None
    result = FrameResult(rms_refined_cm=rms_cm(model.deformed(r.weights) @ r.R.T + r.t, gt),
                         rotation_refined_deg=rotation_deg(r.R, f.R), refine_accepted=r.refined,
                         weight_mae_refined=float(np.abs(r.weights - f.w).mean()) if model.n_weights else 0.0)
    if r_stress.tracked:
        result.rms_refined_stress_cm = rms_cm(model.deformed(r_stress.weights) @ r_stress.R.T + r_stress.t, gt)
        result.rotation_refined_stress_deg = rotation_deg(r_stress.R, f.R)
    return result, None


def overlay(rgb, gt_mask, pred_vertices, faces, k, box, refined_vertices=None) -> np.ndarray:
    """The crop region with the ground-truth silhouette (green), the network's (magenta, at the
    ground-truth position) and, given, the refined one's (yellow)."""
    outlines = [(gt_mask.astype(np.uint8), (0, 255, 0)), (filled_silhouette(pred_vertices, faces, k, gt_mask.shape), (255, 0, 255))]
    if refined_vertices is not None:
        outlines.append((filled_silhouette(refined_vertices, faces, k, gt_mask.shape), (255, 255, 0)))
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
