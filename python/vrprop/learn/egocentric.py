"""Evaluation on egocentric scenes, the way the SDK is used: a head-mounted camera moving over a
table with the ArUco board, two props of shared colours held above it (or resting on it), under
conditions real scenes add one at a time: clutter in the props' own colours, a hand gripping the
prop, a white-balance and exposure shift, harsher depth noise.

Every prop in the scene is tracked in every frame (one tracker per prop, as the SDK does), so a
track that wanders onto the other prop, or onto clutter, shows as error here. Per prop and
condition: mean, median and 95th percentile RMS vertex error, rotation error, weight MAE, the
share of catastrophic frames (over 2 cm, or lost while in view) and the longest run of frames on
the wrong target. This module measures; it does not track.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..props.bundle import Bundle
from ..track.geometry import rotation_deg
from .evaluate import rms_cm

# Seeds: the published table uses TEST_SEED onwards; anything tuned is tuned on TUNING_SEED onwards.
TEST_SEED = 5000
TUNING_SEED = 6000
SCENES = (("box", "pizza"), ("cup", "sponge"))   # each pair shares colours (the pizza wears all the box's)
CATASTROPHIC_CM = 2.0        # an error a user sees at a glance: the virtual prop visibly elsewhere
MIN_VISIBLE_PIXELS = 300     # frames showing less of the prop are not scored (it is out of view)


def conditions() -> dict[str, dict]:
    """Condition name -> SequenceConfig fields. 'held' is the plain scene; each other adds one thing."""
    from ..synth.depth_noise import D435_STRESS
    return {
        "held": {},
        "resting": {"lift_m": (0.0, 0.01)},          # on the table: no depth step around the prop
        "clutter": {"clutter": 16},                  # blocks in both props' colours, up to the props' depth
        "hand": {"hand": True},                      # fingers over the first prop
        "lighting": {"colour_shift": 0.25},          # white balance / exposure off by up to ~28 % per channel
        "stress_depth": {"depth_model": dict(D435_STRESS)},
    }


@dataclass
class PropFrame:
    tracked: bool
    rms_cm: float | None = None
    rotation_deg: float | None = None
    weight_mae: float | None = None
    wrong_target: bool = False     # tracked, but its centre further than the prop's radius from the prop's
    ms: float | None = None        # what tracking the prop took this frame (its tracker's stages, every region fitted)


@dataclass
class PropRun:
    frames: list[PropFrame] = field(default_factory=list)


def camera_from_world(T_wc: np.ndarray, T_wp: np.ndarray) -> np.ndarray:
    return np.linalg.inv(T_wc) @ T_wp


def score(bundle: Bundle, pose, T_cp: np.ndarray, w_true: np.ndarray) -> PropFrame:
    """One prop's frame: pose is (R, t, weights) in the camera frame or None (lost)."""
    if pose is None:
        return PropFrame(False)
    R, t, w = pose
    model = bundle.model
    truth = model.deformed(w_true) @ T_cp[:3, :3].T + T_cp[:3, 3]
    ours = model.deformed(np.asarray(w, np.float32)) @ R.T + t
    wrong = float(np.linalg.norm(t - T_cp[:3, 3])) > model.radius()
    mae = float(np.abs(np.asarray(w) - w_true).mean()) if model.n_weights else 0.0
    return PropFrame(True, rms_cm(ours, truth), rotation_deg(R, T_cp[:3, :3]), mae, wrong)


class PythonBackend:
    """The reference: the board's localisation and white balance, then one vrprop.track.tracker.Tracker per prop.
    After a frame, `prop_ms` holds what tracking each prop took (its stages summed)."""

    def __init__(self, bundles: list[Bundle], intrinsics):
        from ..track.localisation import BoardSpec, Localiser
        from ..track.tracker import Tracker
        from ..track.white_balance import WhiteBalance
        self.trackers = [Tracker(b, intrinsics) for b in bundles]
        self.localiser, self.white = Localiser(BoardSpec(), intrinsics), WhiteBalance(BoardSpec(), intrinsics)

    def __call__(self, rgb, depth):
        camera = self.localiser(rgb)
        self.white.measure(rgb, camera.T_world_camera if camera.found else None)
        rgb = self.white.apply(rgb)
        out, self.prop_ms = [], []
        for tracker in self.trackers:
            p = tracker(rgb, depth)
            self.prop_ms.append(sum(tracker.stage_ms.values()))
            if p is None or (p.refined is None and p.t_depth is None):
                out.append(None)
            elif p.refined is not None and p.refined.accepted:
                out.append((p.refined.R, p.refined.t, p.refined.weights))
            else:
                out.append((p.R, p.t_depth, p.weights))
        return out


class NativeBackend:
    """The native tracker (vrprop.native), every prop in one tracker, with the scene's board (its
    localisation and white balance); poses are scored in the camera frame."""

    def __init__(self, bundles: list[Bundle], intrinsics):
        from ..native import NativeTracker
        from ..track.localisation import BoardSpec
        self.tracker = NativeTracker([b.path for b in bundles], intrinsics, board=BoardSpec())

    def __call__(self, rgb, depth):
        results = self.tracker(rgb, depth)
        self.prop_ms = [r.stage_ms.get("total", 0.0) for r in results]   # each prop's tracking (its total stage)
        T_camera_world = np.linalg.inv(self.tracker.camera_pose().T_world_camera)
        out = []
        for r in results:
            if not r.tracked:
                out.append(None)
            elif r.world:
                out.append((T_camera_world[:3, :3] @ r.R, T_camera_world[:3, :3] @ r.t + T_camera_world[:3, 3], r.weights))
            else:
                out.append((r.R, r.t, r.weights))
        return out


BACKENDS = {"python": PythonBackend, "native": NativeBackend}


def evaluate_scene(bundles: list[Bundle], condition: dict, seed: int, frames: int, backends: list[str],
                   on_frame=None) -> dict[str, list[PropRun]]:
    """Renders one sequence of `bundles` under `condition` and tracks it with each backend on the
    very same frames. Returns {backend: [PropRun per bundle]}. on_frame(frame, poses by backend)
    sees every frame (pictures)."""
    from ..synth.camera import Intrinsics
    from ..synth.sequence import SequenceConfig, render_frames, visible_pixels
    k = Intrinsics()
    trackers = {name: BACKENDS[name](bundles, k) for name in backends}
    runs = {name: [PropRun() for _ in bundles] for name in backends}
    config = SequenceConfig(frames=frames, seed=seed, **condition)
    for f in render_frames(bundles, config, k):
        r = f.rendered
        poses_by_backend = {}
        for name, track in trackers.items():
            poses = track(r.color, r.depth)
            poses_by_backend[name] = poses
            for i, (b, pose, inst) in enumerate(zip(bundles, poses, f.props)):
                if visible_pixels(r.labels, i) < MIN_VISIBLE_PIXELS:
                    continue
                scored = score(b, pose, camera_from_world(f.T_world_camera, inst.pose), inst.weights)
                scored.ms = track.prop_ms[i]
                runs[name][i].frames.append(scored)
        if on_frame:
            on_frame(f, poses_by_backend)
    return runs


def longest_run(flags: list[bool]) -> int:
    best = run = 0
    for flag in flags:
        run = run + 1 if flag else 0
        best = max(best, run)
    return best


def summarise(runs: list[PropRun]) -> dict:
    """Figures over the frames of several sequences of one prop and condition."""
    frames = [f for r in runs for f in r.frames]
    rms = np.array([f.rms_cm for f in frames if f.tracked])
    rot = np.array([f.rotation_deg for f in frames if f.tracked])
    mae = np.array([f.weight_mae for f in frames if f.tracked])
    catastrophic = [not f.tracked or f.rms_cm > CATASTROPHIC_CM for f in frames]
    ms = np.array([f.ms for f in frames if f.ms is not None])

    def stat(values, fn):
        return float(fn(values)) if len(values) else None

    return {"frames": len(frames), "tracked": int(len(rms)),
            "rms_cm_mean": stat(rms, np.mean), "rms_cm_median": stat(rms, np.median),
            "rms_cm_p95": stat(rms, lambda v: np.percentile(v, 95)),
            "rotation_deg_mean": stat(rot, np.mean), "rotation_deg_median": stat(rot, np.median),
            "weight_mae": stat(mae, np.mean),
            "catastrophic": float(np.mean(catastrophic)) if frames else None,
            "wrong_target_frames": int(sum(f.wrong_target for f in frames)),
            "longest_wrong_run": max((longest_run([f.wrong_target for f in r.frames]) for r in runs), default=0),
            "ms_median": stat(ms, np.median), "ms_p99": stat(ms, lambda v: np.percentile(v, 99)), "ms_max": stat(ms, np.max)}
