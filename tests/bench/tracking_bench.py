#!/usr/bin/env python3
"""Tracking benchmark: what each stage of the reference pipeline (vrprop.track.tracker.Tracker,
the one the native tracker is held to) takes per frame, for each shipped prop, on rendered
848x480 frames of an unseen sequence: segmentation, network, position from depth, and the depth
refinement with and without its flip search (the turns). Writes tracking.json and tracking.md.

    .venv/bin/python tests/bench/tracking_bench.py [--out build/bench] [--frames 30]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
STAGES = ("segment", "network", "position", "refine")


def stage_medians(tracker, sequence) -> dict:
    """Median ms of each stage over the frames (the first two, warm-up, left out)."""
    per_stage = {s: [] for s in STAGES}
    for i, f in enumerate(sequence):
        tracker(f.rgb, f.depth)
        if i >= 2:
            for s in STAGES:
                if s in tracker.stage_ms:
                    per_stage[s].append(tracker.stage_ms[s])
    return {s: float(np.median(v)) if v else None for s, v in per_stage.items()}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "build" / "bench"))
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--props", nargs="+", default=["box", "cup", "pizza", "sponge"])
    args = ap.parse_args()
    from vrprop import props
    from vrprop.learn.evaluate import sequence_frames
    from vrprop.track.tracker import Tracker
    from vrprop.track.refine import RefineOptions
    from vrprop.synth.camera import Intrinsics
    k = Intrinsics()
    rows = []
    for name in args.props:
        bundle = props.load(REPO / "samples" / "props" / name)
        sequence = list(sequence_frames(bundle, 7000, args.frames))    # a seed apart from vrprop eval's
        full = stage_medians(Tracker(bundle, k), sequence)
        no_turns = stage_medians(Tracker(bundle, k, refine=RefineOptions(turns=False)), sequence)
        rows.append({"prop": name, **{f"{s}_ms": full[s] for s in STAGES}, "refine_without_turns_ms": no_turns["refine"]})
        print(f"tracking bench: {name}: " + ", ".join(f"{s} {full[s]:.1f} ms" for s in STAGES)
              + f", refine without turns {no_turns['refine']:.1f} ms", flush=True)
    meta = {"date": time.strftime("%Y-%m-%d %H:%M"), "machine": f"{platform.machine()}, {os.cpu_count()} cores",
            "command": "make bench (tests/bench/tracking_bench.py)", "frames": args.frames}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "tracking.json").write_text(json.dumps({"meta": meta, "results": rows}, indent=1) + "\n")
    lines = [f"# Tracking benchmark\n\n{meta['date']}, {meta['machine']}; command: `{meta['command']}`\n",
             f"The Python reference pipeline (numpy, OpenCV, onnxruntime with one thread), median ms per stage over "
             f"{args.frames - 2} rendered 848x480 frames of one unseen sequence per prop. The refinement's share is what "
             "the native tracker should win back first; the turns (the flip search) are most of it.\n",
             "| prop | segment ms | network ms | position ms | refine ms | refine without turns ms | refine / network |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['prop']} | {r['segment_ms']:.1f} | {r['network_ms']:.1f} | {r['position_ms']:.1f} | "
                     f"{r['refine_ms']:.1f} | {r['refine_without_turns_ms']:.1f} | {r['refine_ms'] / r['network_ms']:.1f}x |")
    (out / "tracking.md").write_text("\n".join(lines) + "\n")
    print((out / "tracking.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
