"""`vrprop eval`: accuracy of a trained prop on unseen synthetic sequences, beside the paper's Table 1."""
from __future__ import annotations

import argparse
import fcntl
import json
import sys
from pathlib import Path

import cv2

from .. import props


def add_parser(sub) -> None:
    p = sub.add_parser("eval", help="RMS vertex error of a trained prop on unseen sequences (paper Table 1)",
                       description="Renders --sequences unseen 100-frame sequences (seeds apart from training), "
                                   "tracks them with the bundle's model.onnx and reports RMS vertex error (cm) with "
                                   "ground-truth position (a), with position from depth (b) and refined against depth (c, "
                                   "also under harsher D435_STRESS depth noise), rotation error and weight MAE.")
    p.add_argument("--scene", choices=("room", "egocentric"), default="room",
                   help="room: one prop in front of a static cluttered room, camera fixed (the paper's Table 1); "
                        "egocentric: a head-mounted camera over a table, two props of shared colours, under each "
                        "condition of --condition (egocentric.md)")
    p.add_argument("--prop", action="append", help="bundle folder or name; repeat for several (room: required); "
                   "egocentric: a scene's props joined by '+', e.g. box+pizza (default: box+pizza and cup+sponge)")
    p.add_argument("--condition", action="append", help="egocentric only: held, resting, clutter, hand, lighting, "
                   "stress_depth (default: all)")
    p.add_argument("--sequences", type=int, default=None, help="sequences per prop (room: 3) or per scene and "
                   "condition (egocentric: 2)")
    p.add_argument("--frames", type=int, default=None, help="frames per sequence (room: 100, egocentric: 40)")
    p.add_argument("--seed", type=int, default=None, help="first sequence's seed (the next ones follow); "
                   "room: 1000 for the published table; egocentric: 5000 (test seeds; tune on 6000+)")
    p.add_argument("--backend", choices=("python", "native", "both"), default="python",
                   help="the Python reference tracker, the native one (build/native/lib/libvrprop.so; its output (c) "
                        "only), or both on the very same frames, side by side")
    p.add_argument("--out", default="samples/docs", help="where accuracy.md, accuracy.json and eval_<prop>.png go")


def _fmt(v, digits=3):
    return "—" if v is None else f"{v:.{digits}f}"


def _pct(v):
    return "—" if v is None else f"{100 * v:.0f} %"


def table_row(name: str, out: Path) -> dict | None:
    """The prop's row of out/accuracy.json as it stands (a native-only run keeps the reference's figures)."""
    path = out / "accuracy.json"
    return json.loads(path.read_text()).get(name) if path.exists() else None


def run(args: argparse.Namespace) -> int:
    if args.scene == "egocentric":
        from .evaluate_egocentric import run_egocentric
        return run_egocentric(args)
    if not args.prop:
        print("vrprop eval: --prop is required with --scene room", file=sys.stderr)
        return 2
    args.sequences = 3 if args.sequences is None else args.sequences
    args.frames = 100 if args.frames is None else args.frames
    args.seed = 1000 if args.seed is None else args.seed
    from ..learn.evaluate import PAPER_TABLE1_CM, evaluate_sequence, summarise
    from ..synth.contact_sheet import contact_sheet
    from .synth import _bundle_path
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fresh = {}
    for name in args.prop:
        try:
            bundle = props.load(_bundle_path(name))
        except props.BundleError as e:
            print(f"vrprop eval: {e}", file=sys.stderr)
            return 2
        runs, overlays = {}, []
        for s in range(args.sequences):
            out_s, o = evaluate_sequence(bundle, seed=args.seed + s, frames=args.frames, keep=2, backend=args.backend)
            for name, (r, l) in out_s.items():
                results, lost = runs.get(name, ([], 0))
                runs[name] = (results + r, lost + l)
                print(f"{bundle.name} ({name}): sequence {s + 1}/{args.sequences}: {summarise(r, l)}", file=sys.stderr)
            overlays += o
        summary = dict(table_row(bundle.name, out) or {}) if "python" not in runs else summarise(*runs["python"])
        if "native" in runs:
            summary["native"] = summarise(*runs["native"])
        summary["paper_rms_cm"] = PAPER_TABLE1_CM.get(bundle.name)
        fresh[bundle.name] = summary
        if overlays:
            sheet = contact_sheet(overlays, cols=len(overlays), thumb_width=200)
            cv2.imwrite(str(out / f"eval_{bundle.name}.png"), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR))
        print(json.dumps({bundle.name: summary}))
    # Other props' rows stay; an eval of other props running at the same time keeps its rows too.
    with open(out / ".accuracy.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        table_path = out / "accuracy.json"
        table = json.loads(table_path.read_text()) if table_path.exists() else {}
        table.update(fresh)
        tmp = table_path.with_suffix(".tmp")
        tmp.write_text(json.dumps(table, indent=1) + "\n")
        tmp.replace(table_path)
        write_report(out, table, args)
    return 0


def write_report(out: Path, table: dict, args: argparse.Namespace) -> None:
    lines = ["# Accuracy on unseen synthetic sequences", "",
             f"`vrprop eval --prop NAME --sequences {args.sequences}` ({args.frames}-frame sequences, seeds {args.seed}+, "
             "cluttered static room, camera fixed, D435 intrinsics; model.onnx through onnxruntime; the full "
             "reference pipeline: GMM segmentation with ROIs, the prop's region and the depth check -> crop -> "
             "network -> position from depth -> refined against depth). RMS vertex error in cm, per frame, then averaged over frames (the "
             "median beside it: a few flipped frames weigh heavily on the mean); (a) with the ground-truth "
             "position, as the paper's Table 1; (b) with the position from depth. Where (a) comes from: (a) with "
             "the ground-truth weights (the rotation's share) and with the ground-truth rotation (the weights' share).", "",
             "| prop | RMS (a) cm | (a) median | paper (a) cm | RMS (b) cm | rotation mean / median (deg) | "
             "frames off by > 45 deg | weight MAE | (a) rotation's share / weights' share | frames tracked |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for name, s in sorted(table.items()):
        if s.get("rms_cm_gt_position") is None:   # a native-only row: no network-alone figures
            continue
        lines.append(f"| {name} | {_fmt(s['rms_cm_gt_position'])} | {_fmt(s.get('rms_cm_gt_position_median'))} | "
                     f"{_fmt(s['paper_rms_cm'])} | {_fmt(s['rms_cm_depth_position'])} | "
                     f"{_fmt(s['rotation_deg_mean'], 1)} / {_fmt(s['rotation_deg_median'], 1)} | "
                     f"{_pct(s.get('rotation_over_45_deg'))} | {_fmt(s['weight_mae'])} | "
                     f"{_fmt(s.get('rms_cm_rotation_only'))} / {_fmt(s.get('rms_cm_weights_only'))} | "
                     f"{s['tracked']}/{s['frames']} |")
    lines += ["", "## (c) The tracker's output: refined against depth", "",
              "The same frames, the network's rotation and weights and the position from depth then fitted to the "
              "segmented pixels' depths (vrprop.track.refine: section-labelled point-to-plane ICP over rotation, "
              "position and weights, with a search for the network's flips, tracked from frame to frame; "
              "[refinement.md](refinement.md)). The depth model is per-pixel noise of 1.5 mm at 1 m; the stress columns track "
              "the same frames with D435_STRESS depth (3.5 mm at 1 m, most of it correlated over ~6 px, from "
              "Intel's RMS formula), since averaging many pixels' independent noise away flatters the fit.", "",
              "| prop | RMS (c) cm | (c) median | paper (a) cm | (c) stress depth | (c) stress median | "
              "rotation mean / median (deg) | frames off by > 45 deg | weight MAE | refinement taken |",
              "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for name, s in sorted(table.items()):
        if s.get("rms_cm_refined") is None:
            continue
        lines.append(f"| {name} | {_fmt(s['rms_cm_refined'])} | {_fmt(s['rms_cm_refined_median'])} | "
                     f"{_fmt(s['paper_rms_cm'])} | {_fmt(s.get('rms_cm_refined_stress'))} | "
                     f"{_fmt(s.get('rms_cm_refined_stress_median'))} | "
                     f"{_fmt(s['rotation_deg_refined_mean'], 2)} / {_fmt(s['rotation_deg_refined_median'], 2)} | "
                     f"{_pct(s.get('rotation_refined_over_45_deg'))} | {_fmt(s['weight_mae_refined'])} | "
                     f"{_pct(s.get('refinement_accepted'))} |")
    native = [(name, s, s["native"]) for name, s in sorted(table.items()) if s.get("native")]
    if native:
        lines += ["", "## (c) native beside the Python reference", "",
                  "The native tracker (C++, `vrprop eval --backend native`, or `both` to rerun the reference too) on the very same frames as the reference's rows (the same seeds; the frames render identically) against "
                  "the reference; its refinement draws the reference's surface samples, so the two differ by the earlier stages' small differences and where the depth leaves a pose undetermined.", "",
                  "| prop | (c) Python cm | (c) native cm | native / Python | (c) stress Python | (c) stress native | "
                  "native median | native rotation mean / median (deg) | native frames > 45 deg | frames tracked |",
                  "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for name, s, n in native:
            ratio = n["rms_cm_refined"] / s["rms_cm_refined"] if s.get("rms_cm_refined") and n.get("rms_cm_refined") else None
            lines.append(f"| {name} | {_fmt(s.get('rms_cm_refined'))} | {_fmt(n.get('rms_cm_refined'))} | {_fmt(ratio, 2)} | "
                         f"{_fmt(s.get('rms_cm_refined_stress'))} | {_fmt(n.get('rms_cm_refined_stress'))} | "
                         f"{_fmt(n.get('rms_cm_refined_median'))} | "
                         f"{_fmt(n.get('rotation_deg_refined_mean'), 2)} / {_fmt(n.get('rotation_deg_refined_median'), 2)} | "
                         f"{_pct(n.get('rotation_refined_over_45_deg'))} | {n['tracked']}/{n['frames']} |")
    lines += ["", "Overlays (`eval_<prop>.png`): ground-truth silhouette green, the network's prediction (at the "
              "ground-truth position) magenta, the refined one yellow.", ""]
    (out / "accuracy.md").write_text("\n".join(lines))
    print((out / "accuracy.md").read_text())
