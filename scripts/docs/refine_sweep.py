#!/usr/bin/env python3
"""How the depth refinement's options change its accuracy: tracks one unseen sequence once (the
network's output and the segmented depth kept), then re-runs only the refinement per option set.
RMS vertex error cm (mean / median), rotation error deg and weight MAE, as vrprop eval measures
them; tune on seeds apart from vrprop eval's (1000-1002).

    .venv/bin/python scripts/docs/refine_sweep.py --prop pizza --seed 5001 [--track] "" "turns=False" "turn_points=300"

(Frames the tracker loses, and frames without a position from depth, are left out; with --track
the previous fit then comes from the last frame kept.)
"""
from __future__ import annotations

import argparse
import ast
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]


def parse_options(spec: str) -> dict:
    """'turns=False, iterations=30' -> {'turns': False, 'iterations': 30} (literals only)."""
    out = {}
    for part in filter(None, (p.strip() for p in spec.split(","))):
        key, _, value = part.partition("=")
        out[key.strip()] = ast.literal_eval(value.strip())
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prop", required=True)
    ap.add_argument("--seed", type=int, default=5000)
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--track", action="store_true", help="pass each frame the last one's fit, as the tracker does")
    ap.add_argument("options", nargs="*", default=[""], help='RefineOptions fields, e.g. "turns=False, iterations=30"')
    args = ap.parse_args()
    from vrprop import props
    from vrprop.learn.evaluate import refined_errors, rms_cm, sequence_frames
    from vrprop.track.geometry import rotation_deg
    from vrprop.track.tracker import Tracker
    from vrprop.track.refine import DepthRefiner, RefineOptions
    from vrprop.synth.camera import Intrinsics
    bundle, k = props.load(REPO / "samples" / "props" / args.prop), Intrinsics()
    model = bundle.model
    tracker = Tracker(bundle, k, refine=False)
    kept = []
    for f in sequence_frames(bundle, args.seed, args.frames):
        p = tracker(f.rgb, f.depth)
        if p is not None and p.t_depth is not None:
            gt = (model.deformed(f.w) if model.n_weights else model.vertices) @ f.R.T + f.t
            kept.append((f, p, gt))
    net = [rms_cm((model.deformed(p.weights) if model.n_weights else model.vertices) @ p.R.T + f.t, gt) for f, p, gt in kept]
    print(f"{args.prop}, seed {args.seed}: {len(kept)} frames with a position from depth; network (a) "
          f"{np.mean(net):.3f} / {np.median(net):.3f} cm, rotation {np.mean([rotation_deg(p.R, f.R) for f, p, _ in kept]):.2f} deg")
    for spec in args.options:
        refiner = DepthRefiner(model, k, RefineOptions(**parse_options(spec)))
        rms, rot, wmae, t0, previous = [], [], [], time.perf_counter(), None
        for f, p, gt in kept:
            fit = refiner(p.sections, f.depth, p.R, p.t_depth, p.weights, previous)
            if args.track:
                previous = fit if fit.accepted else None
            e = refined_errors(model, fit, f.R, gt)
            rms.append(e[0])
            rot.append(e[1])
            wmae.append(float(np.abs(fit.weights - f.w).mean()) if model.n_weights else 0.0)
        ms = 1000 * (time.perf_counter() - t0) / max(1, len(kept))
        print(f"  {spec or 'defaults'}: (c) {np.mean(rms):.3f} / {np.median(rms):.3f} cm, rotation {np.mean(rot):.2f} / "
              f"{np.median(rot):.2f} deg, weight MAE {np.mean(wmae):.3f}, {ms:.0f} ms/frame", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
