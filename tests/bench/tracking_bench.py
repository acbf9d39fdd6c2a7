#!/usr/bin/env python3
"""Tracking benchmark: the native tracker (libvrprop.so through vrprop.native) against the Python
reference (vrprop.track.tracker.Tracker) on the very same rendered 848x480 frames of an unseen
sequence per prop, both pinned to one core: per-stage median and p99, the total, the ratio; four
props in one frame; the native tracker's memory over many frames. Writes tracking.json and tracking.md.

    .venv/bin/python tests/bench/tracking_bench.py [--out build/bench] [--frames 30] [--memory-frames 10000]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):   # one core: numpy too
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
PY_STAGES = ("segment", "network", "position", "refine", "agreement")
NATIVE_STAGES = ("segment", "crop", "network", "position", "refine", "agreement", "total")
WARM_UP = 2   # frames left out: the first full-frame searches and ONNX Runtime's first runs


def stats(values) -> dict:
    v = np.asarray(values, np.float64)
    return {"median": float(np.median(v)), "p99": float(np.percentile(v, 99)), "mean": float(v.mean())}


def python_times(tracker, frames) -> dict:
    per = {s: [] for s in PY_STAGES + ("total",)}
    for i, f in enumerate(frames):
        start = time.perf_counter()
        tracker(f.rgb, f.depth)
        total = 1000 * (time.perf_counter() - start)
        if i >= WARM_UP:
            for s in PY_STAGES:
                per[s].append(tracker.stage_ms.get(s, 0.0))
            per["total"].append(total)
    return {s: stats(v) for s, v in per.items()}


def native_times(tracker, frames, prop_index: int = 0) -> dict:
    per = {s: [] for s in NATIVE_STAGES + ("wall",)}
    for i, f in enumerate(frames):
        start = time.perf_counter()
        results = tracker(f.rgb, f.depth)
        wall = 1000 * (time.perf_counter() - start)
        if i >= WARM_UP:
            for s in NATIVE_STAGES:
                per[s].append(results[prop_index].stage_ms[s])
            per["wall"].append(wall)   # with the Python call and result copies around it
    return {s: stats(v) for s, v in per.items()}


def rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def memory_run(tracker, frames, count: int) -> dict:
    """RSS after the first tenth of `count` frames and at the end (frames cycled)."""
    checkpoints = {}
    for i in range(count):
        f = frames[i % len(frames)]
        tracker(f.rgb, f.depth)
        if i + 1 in (count // 10, count):
            checkpoints[i + 1] = rss_mb()
    first, last = checkpoints[count // 10], checkpoints[count]
    return {"frames": count, "rss_mb_at_tenth": first, "rss_mb_at_end": last, "growth_pct": 100 * (last - first) / first}


def four_props_frames(bundles, k, count: int, seed: int = 7100):
    """Frames with all the bundles' props in view at once (a 2 x 2 layout), moving a little."""
    from vrprop.learn.evaluate import Frame
    from vrprop.synth.backgrounds import background, background_depth
    from vrprop.synth.camera import euler_xyz, pose_matrix
    from vrprop.synth.depth_noise import apply_depth_noise
    from vrprop.synth.renderer import Lighting, PropInstance, Renderer
    rng = np.random.default_rng(seed)
    bg, bg_depth = background(rng, k.height, k.width), background_depth(rng, k.height, k.width, k)
    spots = [(230, 150), (620, 150), (230, 340), (620, 340)]
    renderer = Renderer(k)
    out = []
    try:
        for i in range(count):
            inst = [PropInstance(b.model, pose_matrix(euler_xyz(0.3 + 0.05 * i, 0.5 * j + 0.04 * i, 0.1),
                                                      k.backproject(u + 2 * i, v, 0.7)),
                                 np.full(b.model.n_weights, 0.5, np.float32)) for j, (b, (u, v)) in enumerate(zip(bundles, spots))]
            r = renderer.render(inst, lighting=Lighting())
            mask = r.labels > 0
            depth = apply_depth_noise(np.where(mask, r.depth, bg_depth), rng)
            out.append(Frame(np.where(mask[..., None], r.color, bg), depth.astype(np.float32), depth, None, None, None, mask))
    finally:
        renderer.close()
    return out


def clutter_times(count: int, seed: int = 7300) -> dict:
    """The region choice's cost among clutter: the native tracker (box and pizza, one tracker) on the
    same egocentric scene without and with the clutter condition (blocks of both props' colours,
    some against the props): per prop, total ms and candidate regions fitted per frame."""
    from vrprop import props
    from vrprop.learn.egocentric import conditions
    from vrprop.native import NativeTracker
    from vrprop.synth.camera import Intrinsics
    from vrprop.synth.sequence import SequenceConfig, render_frames
    k = Intrinsics()
    names = ("box", "pizza")
    bundles = [props.load(REPO / "samples" / "props" / n) for n in names]
    out = {}
    for condition in ("held", "clutter"):
        tracker = NativeTracker([b.path for b in bundles], k)
        per = {n: {"total": [], "candidates": []} for n in names}
        config = SequenceConfig(frames=count, seed=seed, **conditions()[condition])
        for i, f in enumerate(render_frames(bundles, config, k)):
            results = tracker(np.ascontiguousarray(f.rendered.color), f.rendered.depth.astype(np.float32))
            if i >= WARM_UP:
                for n, r in zip(names, results):
                    per[n]["total"].append(r.stage_ms["total"])
                    per[n]["candidates"].append(r.candidates)
        out[condition] = {n: {"total": stats(v["total"]), "candidates_mean": float(np.mean(v["candidates"]))}
                          for n, v in per.items()}
    return out


def create_times(bundle_paths, k, repeats: int = 3) -> dict:
    """vrp_tracker_create's wall time (bundles read and checked, colour LUTs built, ONNX Runtime
    sessions made): per prop alone and for all of them in one tracker, the median of `repeats`."""
    from vrprop.native import NativeTracker

    def median_ms(paths):
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            tracker = NativeTracker(paths, k)
            times.append(1000 * (time.perf_counter() - start))
            del tracker
        return float(np.median(times))
    out = {p.name: median_ms([p]) for p in bundle_paths}
    out["all"] = median_ms(list(bundle_paths))
    return out


def localisation_times(count: int, seed: int = 7200) -> dict:
    """The localisation stage alone, native (through the tracker's timings) and the reference, on the
    same frames of an egocentric sequence (the board in view, the box and the pizza over it)."""
    from vrprop import props
    from vrprop.native import NativeTracker
    from vrprop.synth.camera import Intrinsics
    from vrprop.synth.sequence import SequenceConfig, render_frames
    from vrprop.track.localisation import BoardSpec, Localiser
    k, board = Intrinsics(), BoardSpec()
    bundles = [props.load(REPO / "samples" / "props" / n) for n in ("box", "pizza")]
    native = NativeTracker([bundles[0].path], k, board=board)
    reference = Localiser(board, k)
    per = {"native": [], "python": []}
    for i, f in enumerate(render_frames(bundles, SequenceConfig(frames=count, seed=seed), k, board)):
        rgb = np.ascontiguousarray(f.rendered.color)
        native(rgb, f.rendered.depth.astype(np.float32))
        start = time.perf_counter()
        reference(rgb)
        if i >= WARM_UP:
            per["python"].append(1000 * (time.perf_counter() - start))
            per["native"].append(native.camera_pose().localisation_ms)
    return {s: stats(v) for s, v in per.items()}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "build" / "bench"))
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--memory-frames", type=int, default=10000)
    ap.add_argument("--props", nargs="+", default=["box", "cup", "pizza", "sponge"])
    args = ap.parse_args()
    cores = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_setaffinity") else []
    if cores:
        os.sched_setaffinity(0, {cores[0]})   # one core for both trackers
    from vrprop import props
    from vrprop.learn.evaluate import sequence_frames
    from vrprop.native import NativeTracker
    from vrprop.synth.camera import Intrinsics
    from vrprop.track.tracker import Tracker
    k = Intrinsics()
    rows, frames_by_prop = [], {}
    for name in args.props:
        bundle = props.load(REPO / "samples" / "props" / name)
        frames = list(sequence_frames(bundle, 7000, args.frames))    # a seed apart from vrprop eval's
        frames_by_prop[name] = frames
        native = native_times(NativeTracker([bundle.path], k), frames)
        python = python_times(Tracker(bundle, k), frames)
        row = {"prop": name, "native": native, "python": python,
               "speedup_median": python["total"]["median"] / native["total"]["median"]}
        rows.append(row)
        print(f"tracking bench: {name}: native {native['total']['median']:.2f} ms (p99 {native['total']['p99']:.2f}), "
              f"python {python['total']['median']:.1f} ms: {row['speedup_median']:.0f}x", flush=True)
    bundles = [props.load(REPO / "samples" / "props" / n) for n in args.props]
    multi_frames = four_props_frames(bundles, k, args.frames)   # rendered once: one core, then two
    multi = native_times(NativeTracker([b.path for b in bundles], k), multi_frames)
    print(f"tracking bench: {len(bundles)} props in one frame: {multi['wall']['median']:.2f} ms "
          f"({1000 / multi['wall']['median']:.0f} fps)", flush=True)
    multi_two = None
    if len(cores) >= 2:   # the props on two threads, two cores (its threads are made at create: on both cores)
        os.sched_setaffinity(0, set(cores[:2]))
        multi_two = native_times(NativeTracker([b.path for b in bundles], k, prop_threads=2), multi_frames)
        os.sched_setaffinity(0, {cores[0]})
        print(f"tracking bench: {len(bundles)} props in one frame on two threads: {multi_two['wall']['median']:.2f} ms "
              f"({1000 / multi_two['wall']['median']:.0f} fps)", flush=True)
    memory = memory_run(NativeTracker([bundles[0].path], k), frames_by_prop[args.props[0]], args.memory_frames)
    print(f"tracking bench: memory over {memory['frames']} frames: {memory['rss_mb_at_tenth']:.1f} -> "
          f"{memory['rss_mb_at_end']:.1f} MB ({memory['growth_pct']:+.2f} %)", flush=True)
    create = create_times([b.path for b in bundles], k)
    print("tracking bench: tracker creation: " + ", ".join(f"{n} {ms:.0f} ms" for n, ms in create.items()), flush=True)
    localisation = localisation_times(args.frames)
    clutter = clutter_times(args.frames)
    print("tracking bench: among clutter: " + ", ".join(
        f"{n} {clutter['held'][n]['total']['median']:.1f} -> {clutter['clutter'][n]['total']['median']:.1f} ms"
        for n in clutter["held"]), flush=True)
    print(f"tracking bench: localisation: native {localisation['native']['median']:.2f} ms, "
          f"python {localisation['python']['median']:.2f} ms", flush=True)
    meta = {"date": time.strftime("%Y-%m-%d %H:%M"), "machine": f"{platform.machine()}, {os.cpu_count()} cores, "
            "the bench pinned to one", "command": "make bench (tests/bench/tracking_bench.py)", "frames": args.frames,
            "warm_up": WARM_UP}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "tracking.json").write_text(json.dumps({"meta": meta, "results": rows, "four_props": multi,
                                                   "four_props_two_threads": multi_two,
                                                   "memory": memory, "localisation": localisation, "clutter": clutter,
                                                   "create_ms": create}, indent=1) + "\n")
    (out / "tracking.md").write_text(report(meta, rows, multi, multi_two, memory, len(bundles), localisation, clutter,
                                            create))
    print((out / "tracking.md").read_text())
    return 0


def report(meta, rows, multi, multi_two, memory, n_props, localisation, clutter, create) -> str:
    n = meta["frames"] - meta["warm_up"]
    lines = [f"# Tracking benchmark\n\n{meta['date']}, {meta['machine']}; command: `{meta['command']}`\n",
             f"The native tracker (C++, through its C ABI) and the Python reference on the very same {n} rendered "
             "848x480 frames of one unseen sequence per prop (seed 7000), one prop per tracker, refinement and its "
             "flip search on (while tracking, only for a fit costing over 1.3x the last frame's), every stage after segment summed over the candidate regions fitted, both pinned to one core (ONNX Runtime with one thread). Milliseconds per frame, "
             "median / p99; targets for the native tracker: median <= 10 ms, p99 <= 20 ms, >= 30x the reference.\n",
             "| prop | native total | native segment | crop | network | position | refine | agreement | "
             "Python total | Python refine | native / Python |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]

    def mp(s):
        return f"{s['median']:.2f} / {s['p99']:.2f}"
    for r in rows:
        nat, py = r["native"], r["python"]
        lines.append(f"| {r['prop']} | {mp(nat['total'])} | {mp(nat['segment'])} | {mp(nat['crop'])} | {mp(nat['network'])} | "
                     f"{mp(nat['position'])} | {mp(nat['refine'])} | {mp(nat['agreement'])} | "
                     f"{py['total']['median']:.1f} / {py['total']['p99']:.1f} | "
                     f"{py['refine']['median']:.1f} | {r['speedup_median']:.0f}x faster |")
    two = ("" if multi_two is None else f" On two cores, the props on two threads (`prop_threads` 2; the same results): "
           f"{mp(multi_two['wall'])} ms, {1000 / multi_two['wall']['median']:.0f} fps.")
    lines += ["", f"{n_props} props in one frame (native, one tracker with every bundle, measured around the Python call): "
              f"{mp(multi['wall'])} ms, {1000 / multi['wall']['median']:.0f} fps on one core (target >= 40 fps).{two}", "",
              f"Memory: the process's RSS after {memory['frames'] // 10} and {memory['frames']} frames (the first prop's "
              f"frames cycled): {memory['rss_mb_at_tenth']:.1f} -> {memory['rss_mb_at_end']:.1f} MB, "
              f"{memory['growth_pct']:+.2f} % (target: within 5 %).", "",
              "Tracker creation (`vrp_tracker_create`: bundles read and checked, colour LUTs built, ONNX Runtime "
              "sessions made; median of 3): " + ", ".join(f"{n} {ms:.0f} ms" for n, ms in create.items()) + ".", "",
              f"Localisation (the camera's pose from the ArUco board, once per frame; egocentric frames, seed 7200): "
              f"native {mp(localisation['native'])} ms, the reference {mp(localisation['python'])} ms "
              "(target: native under 5 ms).", "",
              "Among clutter (the region choice's cost: parts of regions merged with clutter, trims and refits; "
              f"native, box and pizza in one tracker, the same egocentric sequence, seed 7300, without and with the "
              "egocentric evaluation's `clutter` condition): ms per frame median / p99, candidate regions fitted per frame.",
              "", "| prop | held | candidates | clutter | candidates |", "|---|---:|---:|---:|---:|"]
    for n in clutter["held"]:
        a, b = clutter["held"][n], clutter["clutter"][n]
        lines.append(f"| {n} | {mp(a['total'])} | {a['candidates_mean']:.1f} | {mp(b['total'])} | {b['candidates_mean']:.1f} |")
    lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
