#!/usr/bin/env python3
"""Rendering benchmark: synthetic training samples per second for each prop (one process), and a
sharded dataset on every core. Writes render.json and render.md into --out.

    .venv/bin/python tests/bench/render_bench.py [--out build/bench] [--samples 40] [--dataset 400]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "build" / "bench"))
    ap.add_argument("--samples", type=int, default=40, help="samples per prop, one process")
    ap.add_argument("--dataset", type=int, default=400, help="samples of the all-cores dataset run")
    args = ap.parse_args()
    from vrprop import props
    from vrprop.synth import SampleGenerator, dataset
    from vrprop.synth.backgrounds import BackgroundPool
    from vrprop.synth.samples import CropSampler

    def timed(draw) -> float:
        draw()  # warm-up: GL context, shaders, uploads
        t0 = time.perf_counter()
        for _ in range(args.samples):
            draw()
        return (time.perf_counter() - t0) / args.samples

    rows = []
    for name in ("box", "cup", "pizza", "sponge"):
        b = props.load(REPO / "samples" / "props" / name)
        rng = np.random.default_rng(0)
        pool = BackgroundPool(rng, 480, 848, size=8)
        full = SampleGenerator(b.model)
        t_full = timed(lambda: full.sample(rng, backgrounds=pool))
        full.close()
        crop = CropSampler(b.model, b.crop, b.input_size)
        t_crop = timed(lambda: crop.sample(rng, pool))
        crop.close()
        rows.append({"prop": name, "samples": args.samples, "full_per_s": 1 / t_full, "crop_per_s": 1 / t_crop})
        print(f"render bench: {name}: full frame {1 / t_full:.1f}/s, crop {1 / t_crop:.1f}/s", flush=True)

    with tempfile.TemporaryDirectory() as d:
        spec = dataset.DatasetSpec(str(REPO / "samples" / "props" / "cup"), n=args.dataset, shard_size=max(1, args.dataset // 4))
        t0 = time.perf_counter()
        dataset.generate(spec, Path(d))
        dt = time.perf_counter() - t0
    ds = {"prop": "cup", "samples": args.dataset, "workers": os.cpu_count(), "per_s": args.dataset / dt, "seconds": dt}
    print(f"render bench: dataset of {args.dataset} on {os.cpu_count()} workers: {ds['per_s']:.1f} samples/s", flush=True)

    meta = {"date": time.strftime("%Y-%m-%d %H:%M"), "machine": f"{platform.machine()}, {os.cpu_count()} cores",
            "renderer": os.environ.get("PYOPENGL_PLATFORM", "osmesa"), "command": "make bench (tests/bench/render_bench.py)"}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "render.json").write_text(json.dumps({"meta": meta, "single_process": rows, "dataset": ds}, indent=1) + "\n")
    lines = [f"# Rendering benchmark\n\n{meta['date']}, {meta['machine']}, {meta['renderer']}; command: `{meta['command']}`\n",
             "Full frame: the 848x480 sample (colour + label pass, background, depth noise, compositing), "
             "`SampleGenerator`. Crop: the network's input rendered directly (quarter-resolution label pass "
             "for the centroid and spread, then the bundle's crop drawn at 128x128), `CropSampler`, what datasets use.\n",
             "| prop | full frames/s (1 process) | crops/s (1 process) |", "|---|---:|---:|"]
    lines += [f"| {r['prop']} | {r['full_per_s']:.1f} | {r['crop_per_s']:.1f} |" for r in rows]
    lines += ["", f"Dataset (`vrprop synth dataset`, cup, {ds['samples']} samples incl. crops, compression and "
                  f"process start-up) on {ds['workers']} workers: **{ds['per_s']:.1f} samples/s**.", ""]
    (out / "render.md").write_text("\n".join(lines))
    print((out / "render.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
