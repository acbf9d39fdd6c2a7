"""Egocentric RGB-D sequences: a head-mounted camera moving above a table with an ArUco board,
and props moving and deforming smoothly. Written as samples/README.md describes:

    <out>/sequence.json                    intrinsics, board, props, per-frame ground truth
    <out>/frames/NNNNNN_color.png          8-bit RGB
    <out>/frames/NNNNNN_depth.png          16-bit depth in millimetres (0 = no measurement), as RealSense writes
    <out>/frames/NNNNNN_labels.png         8-bit labels: 0 none, else 1 + prop_index * 16 + section
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import cv2
import numpy as np

from ..props.bundle import Bundle
from .board import BoardSpec, board_mesh, table_mesh
from .camera import Intrinsics, euler_xyz, look_at, pose_matrix, quaternion_xyzw
from .clutter import clutter_meshes, hand_mesh, hand_pose
from .depth_noise import apply_depth_noise
from .renderer import LABELS_PER_PROP, Lighting, PropInstance, Renderer, Rendered

FORMAT = "vrprop-sequence"
FORMAT_VERSION = 1
START_NS = 1_765_000_000_000_000_000  # a fixed clock: sequences are reproducible byte for byte


@dataclass
class SequenceConfig:
    frames: int = 90
    fps: float = 30.0
    seed: int = 0
    depth_noise: bool = True
    depth_model: dict = field(default_factory=dict)  # apply_depth_noise's options (e.g. D435_STRESS); {} = its defaults
    lift_m: tuple[float, float] = (0.03, 0.08)  # clearance of each prop's bounding sphere above the table
    clutter: int = 0                 # blocks in the props' own colours on the table, beside and below the props
    hand: bool = False               # a skin-toned hand-like occluder gripping the first prop
    colour_shift: float = 0.0        # white balance and exposure: per-channel gains exp(U(-a, a)) for the sequence


@dataclass
class SequenceFrame:
    index: int
    timestamp_ns: int
    rendered: Rendered               # colour (with the colour shift), depth (with noise), labels
    T_world_camera: np.ndarray
    props: list[PropInstance]        # the props' T_world_prop and weights


def camera_pose(t: float, phase: np.ndarray) -> np.ndarray:
    """Head-like motion: a slow sway over the table, small quick bobbing, gaze near the board."""
    p = np.array([0.12 * np.sin(0.35 * t + phase[0]) + 0.008 * np.sin(2.1 * t),
                  -0.30 + 0.05 * np.sin(0.27 * t + phase[1]),
                  -0.50 + 0.04 * np.sin(0.5 * t + phase[2]) + 0.004 * np.sin(3.3 * t)])
    target = np.array([0.03 * np.sin(0.4 * t + phase[3]), 0.02 * np.cos(0.3 * t), 0.0])
    return pose_matrix(look_at(p, target, np.array([0.0, 0.0, -1.0])), p)


def prop_pose(t: float, k: int, n: int, radius: float, phase: np.ndarray,
              lift_m: tuple[float, float] = (0.03, 0.08)) -> np.ndarray:
    """Held above the table beside the board (its bounding sphere lift_m clear of the table),
    turning and drifting slowly."""
    side = -1 if k % 2 == 0 else 1
    x = side * (0.19 + 0.03 * np.sin(0.6 * t + phase[0]))
    y = -0.08 + 0.16 * (k // 2) / max(1, (n - 1) // 2) + 0.04 * np.sin(0.45 * t + phase[1])
    low, high = lift_m
    z = -(radius + low + (high - low) * (0.5 + 0.5 * np.sin(0.7 * t + phase[2])))
    R = euler_xyz(0.6 * np.sin(0.5 * t + phase[3]) + phase[4], 0.5 * t + phase[5], 0.4 * np.cos(0.3 * t))
    return pose_matrix(R, np.array([x, y, z]))


def prop_weights(t: float, k: int, n_weights: int) -> np.ndarray:
    return (0.5 + 0.5 * np.sin(0.9 * t + np.arange(n_weights) * 1.7 + k)).astype(np.float32)


def _pose_json(T: np.ndarray) -> dict:
    return {"position": [float(x) for x in T[:3, 3]], "orientation": [float(x) for x in quaternion_xyzw(T[:3, :3])]}


def render_frames(bundles: list[Bundle], config: SequenceConfig = SequenceConfig(),
                  intrinsics: Intrinsics = Intrinsics(), board: BoardSpec = BoardSpec()) -> Iterator[SequenceFrame]:
    """The sequence's frames, rendered one at a time (the same seed gives the same frames)."""
    rng = np.random.default_rng(config.seed)
    phases = rng.uniform(0, 2 * np.pi, (len(bundles) + 1, 6))
    renderer = Renderer(intrinsics)
    static = [(board_mesh(board), np.eye(4)), (table_mesh(rng), np.eye(4))]
    if config.clutter:  # drawn after the table, so sequences without clutter keep their frames
        colours = [s.color for b in bundles for s in b.model.sections]
        static += clutter_meshes(np.random.default_rng([config.seed, 1]), colours, config.clutter)
    gains = np.exp(np.random.default_rng([config.seed, 2]).uniform(-config.colour_shift, config.colour_shift, 3))
    hand = hand_mesh() if config.hand else None
    lighting = Lighting(ambient=0.45, key_intensity=3.5, key_direction=np.array([0.2, 0.3, 1.0]))
    radii = [float(np.linalg.norm(b.model.dimensions()) / 2) for b in bundles]
    try:
        for i in range(config.frames):
            t = i / config.fps
            T_wc = camera_pose(t, phases[0])
            instances = [PropInstance(b.model, prop_pose(t, k, len(bundles), radii[k], phases[k + 1], config.lift_m),
                                      prop_weights(t, k, b.model.n_weights)) for k, b in enumerate(bundles)]
            scene = static + ([(hand, hand_pose(instances[0].pose, radii[0], T_wc, t))] if hand else [])
            r = renderer.render(instances, camera_pose=T_wc, lighting=lighting, static=scene)
            if config.depth_noise:
                r.depth = apply_depth_noise(r.depth, rng, **config.depth_model)
            if config.colour_shift:
                r.color = np.clip(r.color * gains, 0, 255).astype(np.uint8)
            yield SequenceFrame(i, START_NS + round(i * 1e9 / config.fps), r, T_wc, instances)
    finally:
        renderer.close()


def visible_pixels(labels: np.ndarray, prop_index: int) -> int:
    first = 1 + prop_index * LABELS_PER_PROP
    return int(((labels >= first) & (labels < first + LABELS_PER_PROP)).sum())


def _relative_bundle(bundle: Bundle, out: Path) -> str:
    """The bundle's folder relative to the sequence, so the pair can move together."""
    return Path(os.path.relpath(Path(bundle.path).resolve(), out.resolve())).as_posix()


def write_sequence(bundles: list[Bundle], out: Path, config: SequenceConfig = SequenceConfig(),
                   intrinsics: Intrinsics = Intrinsics(), board: BoardSpec = BoardSpec(), progress=None) -> Path:
    """Renders and writes a sequence; returns the path of sequence.json."""
    out = Path(out)
    (out / "frames").mkdir(parents=True, exist_ok=True)
    frames = []
    for f in render_frames(bundles, config, intrinsics, board):
        r, stem = f.rendered, f"frames/{f.index:06d}"
        cv2.imwrite(str(out / f"{stem}_color.png"), cv2.cvtColor(r.color, cv2.COLOR_RGB2BGR))
        cv2.imwrite(str(out / f"{stem}_depth.png"), np.clip(np.round(r.depth * 1000), 0, 65535).astype(np.uint16))
        cv2.imwrite(str(out / f"{stem}_labels.png"), r.labels)
        props_gt = {b.name: {**_pose_json(inst.pose), "weights": [float(w) for w in inst.weights],
                             "visible_pixels": visible_pixels(r.labels, k)}
                    for k, (b, inst) in enumerate(zip(bundles, f.props))}
        frames.append({"index": f.index, "timestamp_ns": f.timestamp_ns,
                       "color": f"{stem}_color.png", "depth": f"{stem}_depth.png", "labels": f"{stem}_labels.png",
                       "camera_pose_world": _pose_json(f.T_world_camera), "props": props_gt})
        if progress:
            progress(f.index + 1)
    doc = {
        "format": FORMAT, "format_version": FORMAT_VERSION,
        "intrinsics": intrinsics.to_dict(), "depth_scale_m": 0.001, "fps": config.fps, "seed": config.seed,
        "frames_world": "world = ArUco board frame moved to the board centre (x along columns, y down rows, z into the board)",
        "board": board.to_dict(),
        "props": [{"name": b.name, "label_base": 1 + k * LABELS_PER_PROP, "blend_shapes": b.model.blend_shape_names,
                   "bundle": _relative_bundle(b, out)} for k, b in enumerate(bundles)],
        "frames": frames,
    }
    path = out / "sequence.json"
    path.write_text(json.dumps(doc, indent=1) + "\n")
    return path
