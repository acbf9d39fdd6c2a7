"""`vrprop segment golden`: reference segmentation input/output pairs for the native plugin's tests."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np

from .. import props


def add_parser(sub) -> None:
    p = sub.add_parser("segment", help="segmentation reference data")
    cmd = p.add_subparsers(dest="segment_command", metavar="ACTION", required=True)
    g = cmd.add_parser("golden", help="write golden segmentation pairs (input frame -> sections, centroid, crop)",
                       description="Renders frames of a prop, runs the reference segmentation (GMM LUT, ROIs, "
                                   "flattening, crop) and writes inputs and expected outputs for the native tests.")
    g.add_argument("--prop", required=True)
    g.add_argument("--frames", type=int, default=2, help="consecutive frames (the second uses the first's ROIs)")
    g.add_argument("--seed", type=int, default=7)
    g.add_argument("--out", required=True)


def golden_frames(bundle, frames: int, seed: int):
    """Consecutive frames of the prop moving slightly over one cluttered background."""
    from ..synth.backgrounds import background
    from ..synth.camera import Intrinsics, euler_xyz, pose_matrix
    from ..synth.renderer import Lighting, PropInstance, Renderer
    k = Intrinsics()
    rng = np.random.default_rng(seed)
    bg = background(rng, k.height, k.width)
    renderer = Renderer(k)
    angles, t = rng.uniform(0, 2 * np.pi, 3), k.backproject(k.width * 0.45, k.height * 0.55, 0.5)
    w = rng.uniform(0, 1, bundle.model.n_weights).astype(np.float32)
    out = []
    try:
        for i in range(frames):
            r = renderer.render([PropInstance(bundle.model, pose_matrix(euler_xyz(*(angles + 0.05 * i)), t + [0.004 * i, 0, 0]), w)],
                                lighting=Lighting())
            out.append(np.where((r.labels > 0)[..., None], r.color, bg))
    finally:
        renderer.close()
    return out


def run(args: argparse.Namespace) -> int:
    from ..segment import Segmenter, crop_box
    from .synth import _bundle_path
    try:
        bundle = props.load(_bundle_path(args.prop))
        seg = Segmenter(bundle)
    except (props.BundleError, ValueError) as e:
        print(f"vrprop segment: {e}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    records = []
    for i, rgb in enumerate(golden_frames(bundle, args.frames, args.seed)):
        s = seg(rgb)
        box = crop_box(s.centroid, bundle.crop_size)
        crop = seg.network_input(rgb, box, bundle.input_size)
        stem = f"frame{i}"
        cv2.imwrite(str(out / f"{stem}_input.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        cv2.imwrite(str(out / f"{stem}_sections.png"), s.sections)
        cv2.imwrite(str(out / f"{stem}_crop.png"), cv2.cvtColor(crop, cv2.COLOR_RGB2BGR))
        records.append({"input": f"{stem}_input.png", "sections": f"{stem}_sections.png", "crop": f"{stem}_crop.png",
                        "segmented_pixels": s.count, "centroid": [float(c) for c in s.centroid], "crop_box": list(box),
                        "rois_after": [list(map(int, r)) if r else None for r in seg.rois]})
    (out / "golden.json").write_text(json.dumps({
        "prop": bundle.name, "bundle": f"samples/props/{bundle.name}", "threshold": bundle.threshold,
        "section_background_value": 255, "roi_margin": seg.roi_margin, "min_pixels": seg.min_pixels,
        "note": "frames are consecutive: frame N is segmented with the ROIs left by frame N-1. sections: the "
                "full-frame segmentation (section index, 255 = background). crop: the network input, i.e. the "
                "colour frame cropped at crop_box (black outside), resized to the input size with INTER_AREA, "
                "then classified with the same LUT and flattened to the section colours.",
        "frames": records}, indent=1) + "\n")
    print(f"{out}: {len(records)} golden frames of {bundle.name}", file=sys.stderr)
    return 0
