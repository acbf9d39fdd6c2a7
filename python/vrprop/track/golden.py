"""Golden data that holds the native tracker to this reference, stage by stage.

    python -m vrprop.track.golden [--props box,cup,pizza,sponge] [--frames 2] [--seed 7000]

writes native_plugin/tests/data/tracking/<prop>/: consecutive frames of an evaluation-style
sequence (the depth quantised to millimetres, as a camera delivers it, and the reference run on
that very depth), and per frame what each stage computed: LUT classes, sections after the region
rule, centroid, spread, crop box, network input and outputs, rotation and weights, position, and
the refinement's start, previous pose and result. The format is in that folder's README.md.
In the same format, native_plugin/tests/data/clutter/<prop>/: frames of egocentric scenes where
blocks of the prop's colours rest against it, so that the region's parts and trims, and which
candidate the track is on, are held too; and native_plugin/tests/data/ties/pizza/: a deeply
folded pizza whose best depth fit is a wrong pose, so that the refinement's ties and the
tracker's choice among them are held; native_plugin/tests/data/wider/box/: an acquisition among
clutter that searches wider.
It also writes native_plugin/tests/data/temporal/golden.json: scripted measurements and what the
temporal stage made of them under a few option sets (`--temporal-only`: that alone).
"""
from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict
from pathlib import Path

import cv2
import numpy as np

REPO = Path(__file__).resolve().parents[3]
OUT = REPO / "native_plugin" / "tests" / "data" / "tracking"
CLUTTER_OUT = REPO / "native_plugin" / "tests" / "data" / "clutter"
# Frames among clutter in both props' colours (the egocentric evaluation's `clutter` condition):
# the box was lost there before parts and trims; on the cup's frame 1 a region merged with clutter
# holds all of the track's pixels, and its own part fewer; the pizza's green wedge meets a green
# block's top at its own depth, and only the crease between them parts them.
CLUTTER_SCENES = {
    "box": {"props": ("box", "pizza"), "track": 0, "condition": "clutter", "seed": 6202, "frames": 2},
    "cup": {"props": ("cup", "sponge"), "track": 0, "condition": "clutter", "seed": 6201, "frames": 2},
    "pizza": {"props": ("box", "pizza"), "track": 1, "condition": "clutter", "seed": 6204, "frames": 2},
}
TIES_OUT = REPO / "native_plugin" / "tests" / "data" / "ties"
# A deep fold that the depth fits better read shallow and turned: the tracker takes a tie.
TIES_SCENE = {"props": ("box", "pizza"), "track": 1, "condition": "held", "seed": 9100, "frames": 2}
WIDER_OUT = REPO / "native_plugin" / "tests" / "data" / "wider"
# The box among clutter, acquired on frame 0 by a fit agreeing 0.49: the wider search's regions are
# fitted too, and none agrees convincingly better, so which regions it adds and that none is taken are held.
WIDER_SCENE = {"props": ("box", "pizza"), "track": 0, "condition": "clutter", "seed": 6203, "frames": 2}
FOLLOWED_OUT = REPO / "native_plugin" / "tests" / "data" / "followed"
# The box among clutter with a search on every frame (search_every 1): on frame 1 no candidate of the
# whole frame's is the region the track follows, which the search then adds as the ROIs segment it.
FOLLOWED_SCENE = {"props": ("box", "pizza"), "track": 0, "condition": "clutter", "seed": 6222, "frames": 2,
                  "search_every": 1}
KEPT_OUT = REPO / "native_plugin" / "tests" / "data" / "kept"
# The cup among clutter, turned about its axis with its handle hidden: on frame 0 a turn of the flip
# search, fitted in full, is the tie taken; on frame 1 the depth's choice turns away from it again
# and the tie continuing the track is kept (keep_agreement).
KEPT_SCENE = {"props": ("cup", "sponge"), "track": 0, "condition": "clutter", "seed": 6226, "frames": 2}
DEPTH_SCALE_M = 0.001  # millimetres, as RealSense and the sequence format store depth


def quantised_depth(depth_m: np.ndarray) -> np.ndarray:
    """Metres -> uint16 millimetres (0 = none)."""
    return np.clip(np.round(depth_m / DEPTH_SCALE_M), 0, 65535).astype(np.uint16)


def depth_metres(depth_mm: np.ndarray) -> np.ndarray:
    """uint16 millimetres -> float32 metres, computed as the native tracker does (float32 product)."""
    return depth_mm.astype(np.float32) * np.float32(DEPTH_SCALE_M)


def _pose(R, t, w) -> dict:
    return {"R": np.asarray(R, float).tolist(), "t": np.asarray(t, float).tolist(), "weights": np.asarray(w, float).tolist()}


def _refinement(r) -> dict:
    return {**_pose(r.R, r.t, r.weights), "points": int(r.points), "residual_m": float(r.residual_m),
            "accepted": bool(r.accepted), "pairings": int(r.pairings)}


def export_prop(name: str, frames: int, seed: int, out_root: Path = OUT) -> Path:
    """Golden frames of one prop from an evaluation-style sequence (learn.evaluate)."""
    from .. import props
    from ..learn.evaluate import sequence_frames
    bundle = props.load(REPO / "samples" / "props" / name)
    return _export(bundle, ((f.rgb, f.depth) for f in sequence_frames(bundle, seed, frames)), seed, out_root / name)


def export_clutter(name: str, out_root: Path = CLUTTER_OUT) -> Path:
    """Golden frames of a prop (CLUTTER_SCENES) in an egocentric scene among clutter in both props'
    colours, colours as rendered."""
    return export_scene(CLUTTER_SCENES[name], out_root)


def export_wider(out_root: Path = WIDER_OUT) -> Path:
    """Golden frames (WIDER_SCENE) where the first frame's acquisition searches wider."""
    return export_scene(WIDER_SCENE, out_root)


def export_ties(out_root: Path = TIES_OUT) -> Path:
    """Golden frames of the pizza where the refinement's choice is a wrong pose and one of its ties,
    agreeing better with the region, is taken."""
    return export_scene(TIES_SCENE, out_root)


def export_followed(out_root: Path = FOLLOWED_OUT) -> Path:
    """Golden frames (FOLLOWED_SCENE) where a search adds the region followed to its candidates."""
    return export_scene(FOLLOWED_SCENE, out_root)


def export_kept(out_root: Path = KEPT_OUT) -> Path:
    """Golden frames (KEPT_SCENE) where a tie continuing the track is kept."""
    return export_scene(KEPT_SCENE, out_root)


def export_scene(scene: dict, out_root: Path) -> Path:
    """Golden frames of one prop (`track`) of an egocentric scene of `props` under `condition`
    (and the tracker's `search_every`, if given)."""
    from .. import props
    from ..learn.egocentric import conditions
    from ..synth.camera import Intrinsics
    from ..synth.sequence import SequenceConfig, render_frames
    bundles = [props.load(REPO / "samples" / "props" / n) for n in scene["props"]]
    config = SequenceConfig(frames=scene["frames"], seed=scene["seed"], **conditions()[scene["condition"]])
    frames = ((f.rendered.color, f.rendered.depth) for f in render_frames(bundles, config, Intrinsics()))
    tracked = bundles[scene["track"]]
    return _export(tracked, frames, scene["seed"], out_root / tracked.name, scene.get("search_every"))


def _export(bundle, frames, seed: int, out: Path, search_every: int | None = None) -> Path:
    """Tracks (rgb, depth in metres) frames with the reference and writes what each stage computed
    (the tracker searching the whole frame every `search_every` frames, default its own)."""
    from ..synth.camera import Intrinsics
    from .region import creases
    from .segment import classify
    from .tracker import Tracker, TrackOptions
    name = bundle.name
    k = Intrinsics()
    tracker = Tracker(bundle, k, options=TrackOptions(search_every=search_every or TrackOptions.search_every))
    out.mkdir(parents=True, exist_ok=True)
    records = []
    for i, (rgb, depth_m) in enumerate(frames):
        mm = quantised_depth(depth_m)
        depth = depth_metres(mm)
        previous = tracker.previous
        p = tracker(rgb, depth)
        stem = f"frame{i}"
        cv2.imwrite(str(out / f"{stem}_color.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        cv2.imwrite(str(out / f"{stem}_depth.png"), mm)
        cv2.imwrite(str(out / f"{stem}_classes.png"), classify(rgb, tracker.segmenter.lut))
        if p is None:
            raise RuntimeError(f"{name}: frame {i} of seed {seed} has no prop: choose another seed")
        cv2.imwrite(str(out / f"{stem}_sections.png"), p.sections)
        cv2.imwrite(str(out / f"{stem}_input.png"), cv2.cvtColor(p.network_input, cv2.COLOR_RGB2BGR))
        fg = p.sections != 255
        vv, uu = np.nonzero(fg)
        centroid = np.array([uu.mean(), vv.mean()])
        r, taken = p.depth_fit, p.refined
        records.append({
            "color": f"{stem}_color.png", "depth": f"{stem}_depth.png", "classes": f"{stem}_classes.png",
            "sections": f"{stem}_sections.png", "input": f"{stem}_input.png",
            "segmented_pixels": int(fg.sum()), "centroid": centroid.tolist(),
            "crease_pixels": int(creases(depth, k.fx, (k.cx, k.cy), tracker.segmenter.options.region).sum()),
            "spread": float(np.sqrt(((uu - centroid[0]) ** 2 + (vv - centroid[1]) ** 2).mean())),
            "crop_box": list(map(int, p.box)),
            "network_output": np.asarray(p.raw, float).tolist(),
            "R_network": p.R.tolist(), "weights_network": np.asarray(p.weights, float).tolist(),
            "position": None if p.t_depth is None else p.t_depth.tolist(),
            "rois_after": [list(map(int, roi)) if roi else None for roi in tracker.segmenter.rois],
            "agreement": float(p.agreement), "candidates": int(p.candidates),
            "region_followed_added": bool(p.followed_added),
            "refine": None if r is None else {
                "start": _pose(p.R, p.t_depth, p.weights),
                "previous": None if previous is None else {**_pose(previous.R, previous.t, previous.weights),
                                                              "residual_m": float(previous.residual_m)},
                "result": _refinement(r),
                "ties": [_refinement(tie) for tie in r.ties],
                "taken": {**_pose(taken.R, taken.t, taken.weights), "residual_m": float(taken.residual_m)}},
        })
    samples = tracker.refiner.samples
    doc = {"prop": name, "bundle": f"samples/props/{name}", "seed": seed,
           "intrinsics": {"fx": k.fx, "fy": k.fy, "cx": k.cx, "cy": k.cy, "width": k.width, "height": k.height},
           "depth_scale_m": DEPTH_SCALE_M,
           "surface_samples": {"face": samples.face.tolist(), "bary": samples.bary.tolist()},
           "refine_options": asdict(tracker.refiner.options),
           "frames": records}
    (out / "golden.json").write_text(json.dumps(doc) + "\n")
    return out


TEMPORAL_OUT = REPO / "native_plugin" / "tests" / "data" / "temporal" / "golden.json"
TEMPORAL_CASES = {   # option sets the native temporal stage is held to
    "none": {},
    "paper_window": {"window": 3, "predict_frames": 2},
    "one_euro": {"one_euro": True, "min_cutoff_hz": 1.5, "beta": 0.3, "predict_frames": 3},
}


def temporal_inputs(seed: int = 0, frames: int = 40) -> list[dict]:
    """A prop turning and moving with measurement noise, two blend-shape weights, missing for a
    few frames twice (shorter and longer than the cases' predict_frames), then turned sharply;
    capture times at 30 fps with jitter."""
    from scipy.spatial.transform import Rotation
    rng = np.random.default_rng(seed)
    out, time_s = [], 100.0
    for i in range(frames):
        time_s += 1 / 30 + rng.uniform(-0.004, 0.004)
        if i in (12, 13) or 25 <= i < 30:
            out.append({"time_s": time_s, "measured": None})
            continue
        turn = Rotation.from_rotvec([0.05 * i, 0.2 + 0.03 * i, -0.1]) * Rotation.from_rotvec(rng.normal(0, 0.01, 3))
        if i >= 30:
            turn = turn * Rotation.from_rotvec([0, 0, 0.9 * np.pi])  # a sudden turn: slerps over a wide arc
        out.append({"time_s": time_s, "measured": {
            "R": turn.as_matrix().tolist(), "t": (np.array([0.1 + 0.004 * i, -0.05, 0.6]) + rng.normal(0, 0.002, 3)).tolist(),
            "weights": np.clip([0.5 + 0.01 * i, 0.3], 0, 1).tolist(), "confidence": float(rng.uniform(0.5, 0.9))}})
    return out


def export_temporal(path: Path = TEMPORAL_OUT) -> Path:
    """Inputs and the reference's outputs of the temporal stage under each case's options."""
    from .temporal import Measurement, Temporal, TemporalOptions
    inputs = temporal_inputs()
    cases = {}
    for name, fields in TEMPORAL_CASES.items():
        temporal, outputs = Temporal(TemporalOptions(**fields)), []
        for item in inputs:
            m = item["measured"]
            s = temporal(Measurement(np.array(m["R"]), np.array(m["t"]), np.array(m["weights"]), m["confidence"])
                         if m else None, item["time_s"])
            outputs.append({"state": s.state, "q": s.q.tolist(), "t": s.t.tolist(), "weights": s.weights.tolist(),
                            "confidence": s.confidence})
        cases[name] = {"options": {**asdict(TemporalOptions()), **fields}, "outputs": outputs}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"inputs": inputs, "cases": cases}, indent=1) + "\n")
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m vrprop.track.golden", description=__doc__.split("\n\n")[0])
    ap.add_argument("--props", default="box,cup,pizza,sponge")
    ap.add_argument("--frames", type=int, default=2)
    ap.add_argument("--seed", type=int, default=7000, help="sequence seed (apart from evaluation and tuning seeds)")
    ap.add_argument("--temporal-only", action="store_true", help="only the temporal stage's golden data")
    args = ap.parse_args(argv)
    print(f"{export_temporal()}: the temporal stage's golden data", file=sys.stderr)
    if args.temporal_only:
        return 0
    for name in args.props.split(","):
        out = export_prop(name, args.frames, args.seed)
        print(f"{out}: {args.frames} golden frames of {name}", file=sys.stderr)
    for name, scene in CLUTTER_SCENES.items():
        print(f"{export_clutter(name)}: {scene['frames']} golden frames among clutter", file=sys.stderr)
    print(f"{export_ties()}: {TIES_SCENE['frames']} golden frames where a tie is taken", file=sys.stderr)
    print(f"{export_wider()}: {WIDER_SCENE['frames']} golden frames where an acquisition searches wider", file=sys.stderr)
    print(f"{export_followed()}: {FOLLOWED_SCENE['frames']} golden frames where a search adds the region followed",
          file=sys.stderr)
    print(f"{export_kept()}: {KEPT_SCENE['frames']} golden frames where a tie continuing the track is kept",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
