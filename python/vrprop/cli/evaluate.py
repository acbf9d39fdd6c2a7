"""`vrprop eval`: accuracy of a trained prop on unseen synthetic sequences, beside the paper's Table 1."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2

from .. import props


def add_parser(sub) -> None:
    p = sub.add_parser("eval", help="RMS vertex error of a trained prop on unseen sequences (paper Table 1)",
                       description="Renders --sequences unseen 100-frame sequences (seeds apart from training), "
                                   "tracks them with the bundle's model.onnx and reports RMS vertex error (cm) with "
                                   "ground-truth position and with position from depth, rotation error and weight MAE.")
    p.add_argument("--prop", required=True, action="append", help="bundle folder or name; repeat for several")
    p.add_argument("--sequences", type=int, default=3)
    p.add_argument("--frames", type=int, default=100)
    p.add_argument("--out", default="samples/docs", help="where accuracy.md, accuracy.json and eval_<prop>.png go")


def _fmt(v, digits=3):
    return "—" if v is None else f"{v:.{digits}f}"


def run(args: argparse.Namespace) -> int:
    from ..learn.evaluate import PAPER_TABLE1_CM, evaluate_sequence, summarise
    from ..synth.contact_sheet import contact_sheet
    from .synth import _bundle_path
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    table_path = out / "accuracy.json"
    table = json.loads(table_path.read_text()) if table_path.exists() else {}
    for name in args.prop:
        try:
            bundle = props.load(_bundle_path(name))
        except props.BundleError as e:
            print(f"vrprop eval: {e}", file=sys.stderr)
            return 2
        results, lost, overlays = [], 0, []
        for s in range(args.sequences):
            r, l, o = evaluate_sequence(bundle, seed=1000 + s, frames=args.frames, keep=2)
            results += r
            lost += l
            overlays += o
            print(f"{bundle.name}: sequence {s + 1}/{args.sequences}: {summarise(r, l)}", file=sys.stderr)
        summary = summarise(results, lost)
        summary["paper_rms_cm"] = PAPER_TABLE1_CM.get(bundle.name)
        table[bundle.name] = summary
        if overlays:
            cv2.imwrite(str(out / f"eval_{bundle.name}.png"), cv2.cvtColor(contact_sheet(overlays, cols=len(overlays), thumb_width=200),
                                                                            cv2.COLOR_RGB2BGR))
        print(json.dumps({bundle.name: summary}))
    table_path.write_text(json.dumps(table, indent=1) + "\n")
    lines = ["# Accuracy on unseen synthetic sequences", "",
             f"`vrprop eval --prop NAME --sequences {args.sequences}` ({args.frames}-frame sequences, seeds 1000+, "
             "cluttered static room, camera fixed, D435 intrinsics; model.onnx through onnxruntime; the full "
             "reference pipeline: GMM segmentation with ROIs, the prop's region and the depth check -> crop -> "
             "network -> position from depth). RMS vertex error in cm, per frame, then averaged over frames (the "
             "median beside it: a few flipped frames weigh heavily on the mean); (a) with the ground-truth "
             "position, as the paper's Table 1; (b) with the position from depth. Where (a) comes from: (a) with "
             "the ground-truth weights (the rotation's share) and with the ground-truth rotation (the weights' share).", "",
             "| prop | RMS (a) cm | (a) median | paper (a) cm | RMS (b) cm | rotation mean / median (deg) | weight MAE | "
             "(a) rotation's share / weights' share | frames tracked |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for name, s in sorted(table.items()):
        lines.append(f"| {name} | {_fmt(s['rms_cm_gt_position'])} | {_fmt(s.get('rms_cm_gt_position_median'))} | "
                     f"{_fmt(s['paper_rms_cm'])} | {_fmt(s['rms_cm_depth_position'])} | "
                     f"{_fmt(s['rotation_deg_mean'], 1)} / {_fmt(s['rotation_deg_median'], 1)} | {_fmt(s['weight_mae'])} | "
                     f"{_fmt(s.get('rms_cm_rotation_only'))} / {_fmt(s.get('rms_cm_weights_only'))} | {s['tracked']}/{s['frames']} |")
    lines += ["", "Overlays (`eval_<prop>.png`): ground-truth silhouette green, prediction magenta.", ""]
    (out / "accuracy.md").write_text("\n".join(lines))
    print((out / "accuracy.md").read_text())
    return 0
