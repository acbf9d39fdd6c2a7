"""`vrprop segment golden`: reference segmentation input/output pairs for the native plugin's tests.
`vrprop segment sweep`: how well each threshold epsilon separates a prop from clutter, measured on a dataset."""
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
    w = cmd.add_parser("sweep", help="measure the segmentation threshold epsilon on a dataset",
                       description="Classifies the dataset's crops with the bundle's GMMs at several thresholds and "
                                   "reports, against the rendered labels, the share of prop pixels given the right "
                                   "section, the share of background taken for the prop, and the IoU.")
    w.add_argument("--prop", required=True)
    w.add_argument("--data", help="dataset folder (default data/<prop>)")
    w.add_argument("--samples", type=int, default=500)
    w.add_argument("--thresholds", type=float, nargs="+", default=[2.0, 2.5, 3.0, 3.5, 4.0])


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


def sweep(bundle, rgb: np.ndarray, labels: np.ndarray, thresholds) -> list[dict]:
    """Per threshold: right (prop pixels classified to their own section), background_taken, IoU."""
    from ..track.segment import BACKGROUND, classify, mahalanobis_lut
    prop = labels > 0
    rows = []
    for eps in thresholds:
        seg = classify(rgb, mahalanobis_lut(bundle.require_gmms(), eps))
        right = ((seg.astype(np.int32) == labels.astype(np.int32) - 1) & prop).sum()
        taken = ((seg != BACKGROUND) & ~prop).sum()
        rows.append({"threshold": eps, "right": right / prop.sum(), "background_taken": taken / max(1, (~prop).sum()),
                     "iou": right / ((seg != BACKGROUND) | prop).sum()})
    return rows


def run_sweep(args: argparse.Namespace) -> int:
    from ..synth import dataset
    from .synth import _bundle_path
    try:
        bundle = props.load(_bundle_path(args.prop))
        bundle.require_gmms()
        _, arrays = dataset.load(Path(args.data or f"data/{bundle.name}"))
    except (props.BundleError, dataset.DatasetError) as e:
        print(f"vrprop segment sweep: {e}", file=sys.stderr)
        return 2
    n = min(args.samples, len(arrays["rgb"]))
    print(f"{bundle.name}: the last {n} samples of the dataset\n\n| threshold | prop pixels right | background taken | IoU |\n"
          "|---:|---:|---:|---:|")
    for r in sweep(bundle, arrays["rgb"][-n:], arrays["labels"][-n:], args.thresholds):
        mark = " (bundle)" if r["threshold"] == bundle.threshold else ""
        print(f"| {r['threshold']:g}{mark} | {r['right']:.3f} | {r['background_taken']:.4f} | {r['iou']:.3f} |")
    return 0


def run(args: argparse.Namespace) -> int:
    if args.segment_command == "sweep":
        return run_sweep(args)
    from ..track.crop import crop_box, network_input
    from ..track.segment import Segmenter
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
        box = crop_box(s.centroid, bundle.crop.side_for(s.spread))
        crop = network_input(rgb, box, bundle.input_size, seg.lut, seg.palette)
        stem = f"frame{i}"
        cv2.imwrite(str(out / f"{stem}_input.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
        cv2.imwrite(str(out / f"{stem}_sections.png"), s.sections)
        cv2.imwrite(str(out / f"{stem}_crop.png"), cv2.cvtColor(crop, cv2.COLOR_RGB2BGR))
        records.append({"input": f"{stem}_input.png", "sections": f"{stem}_sections.png", "crop": f"{stem}_crop.png",
                        "segmented_pixels": s.count, "centroid": [float(c) for c in s.centroid], "spread": s.spread,
                        "crop_box": list(box),
                        "rois_after": [list(map(int, r)) if r else None for r in seg.rois]})
    (out / "golden.json").write_text(json.dumps({
        "prop": bundle.name, "bundle": f"samples/props/{bundle.name}", "threshold": bundle.threshold,
        "section_background_value": 255, "roi_margin": seg.options.roi_margin, "min_pixels": seg.options.min_pixels,
        "join": seg.options.region.join, "section_pixels": seg.options.region.section_pixels,
        "crop": bundle.crop.to_json(), "input_size": bundle.input_size,
        "note": "frames are consecutive: frame N is segmented with the ROIs left by frame N-1. sections: the "
                "full-frame segmentation (section index, 255 = background) after keeping only the prop's region: "
                "the segmented pixels dilated by a (2 join + 1)^2 square, 8-connected components, the component "
                "with the most sections of at least section_pixels pixels, then the most segmented pixels, then "
                "the lowest label (the frames have no depth, so no depth checks); ROIs come from the kept pixels. "
                "spread: RMS distance of the segmented pixels from the centroid; crop_box: (u0, v0, side), side "
                "from the crop rule (fixed, or floor(scale * spread + 0.5) but at least min_side). crop: the "
                "network input, i.e. the colour frame cropped at crop_box (black outside), resized to input_size "
                "with INTER_AREA, then classified with the same LUT and flattened to the section colours.",
        "frames": records}, indent=1) + "\n")
    print(f"{out}: {len(records)} golden frames of {bundle.name}", file=sys.stderr)
    return 0
