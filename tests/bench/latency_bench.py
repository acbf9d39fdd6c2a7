#!/usr/bin/env python3
"""Tracking latency benchmark: camera capture -> Python and C# subscriber receipt, through the whole product.

`vrprop-track --realtime` replays a rendered egocentric sequence at its own 30 fps, stamping each
frame with the time the sequence's clock says it was captured (as a camera would), tracks it with
the native tracker (sync: in the call; async: on the tracker's worker, the newest frame winning)
and publishes; `vrprop listen` and the C# `VRPropListen.exe` receive, each in its own process. Per case: frames given, tracked and
dropped, the tracked frame rate, and capture -> receipt latency of the prop states (median, p99).
Cases: one prop and two props of shared colours, each sync and async. Target (the runtime issue):
p99 <= 15 ms with one prop.

    .venv/bin/python tests/bench/latency_bench.py [--out build/bench] [--frames 150]

Writes latency.json and latency.md into --out. The sequences are rendered once into --out.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests"))
from conftest import BUILD, NATIVE_LIB, VRPROP_CLI, free_port, wait_listening  # noqa: E402

TRACK = BUILD / "native" / "bin" / "vrprop-track"
CSHARP_LISTENER = BUILD / "csharp" / "VRPropListen.exe"
SEED = 7300          # apart from the evaluation's and the tuning seeds
TARGET_P99_MS = 15.0
SCENES = {"box": ("box",), "box+pizza": ("box", "pizza")}


def sequence(out: Path, props: tuple[str, ...], frames: int) -> Path:
    from vrprop import props as bundles
    from vrprop.synth.sequence import SequenceConfig, write_sequence
    folder = out / f"latency_{'_'.join(props)}_{frames}"
    if not (folder / "sequence.json").exists():
        print(f"latency bench: rendering {folder}", flush=True)
        write_sequence([bundles.load(REPO / "samples" / "props" / p) for p in props], folder,
                       SequenceConfig(frames=frames, seed=SEED))
    return folder


def prop_state_latencies_ms(lines) -> list[float]:
    """Capture -> receipt of every prop state in a --json listener's output (Python's and C#'s write the same lines)."""
    latencies = []
    for line in lines:
        item = json.loads(line)
        if item.get("message", {}).get("type") == "prop_state":
            latencies.append((item["received_ns"] - item["message"]["record"]["capture_time_ns"]) / 1e6)
    return latencies


def percentiles(latencies: list[float]) -> dict | None:
    if not latencies:
        return None
    return {"median": float(np.median(latencies)), "p99": float(np.percentile(latencies, 99)), "max": float(np.max(latencies))}


def run_case(seq: Path, asynchronous: bool, out: Path) -> dict:
    env = dict(os.environ, LD_LIBRARY_PATH=f"{NATIVE_LIB}:{os.environ.get('LD_LIBRARY_PATH', '')}")
    name = f"{seq.name}-{'async' if asynchronous else 'sync'}"
    listeners = {
        "python": [*VRPROP_CLI, "listen", "--json", "--idle", "5", "--duration", "600"],
        "csharp": ["mono", str(CSHARP_LISTENER), "--json", "--idle", "5", "--duration", "600"],
    }
    procs, outputs, ports = {}, {}, {}
    try:
        for who, argv in listeners.items():
            ports[who] = free_port()
            outputs[who] = open(out / f"{name}-{who}.jsonl", "w+")
            procs[who] = subprocess.Popen(argv + ["--listen", "--port", str(ports[who])], stdout=outputs[who],
                                          stderr=subprocess.DEVNULL, env=env, cwd=REPO)
            wait_listening(ports[who], procs[who])
        argv = [str(TRACK), str(seq), "--realtime", "--connect", "--wait-subscribers", "10", "--quiet",
                "--out", str(out / f"{name}.json")]
        for port in ports.values():
            argv += ["--endpoint", f"tcp/127.0.0.1:{port}"]
        subprocess.run(argv + (["--async"] if asynchronous else []), check=True, env=env, timeout=900,
                       stderr=subprocess.DEVNULL)
        for p in procs.values():
            p.wait(timeout=60)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
    received = {}
    for who, f in outputs.items():
        f.seek(0)
        received[who] = prop_state_latencies_ms(f)
    summary = json.loads((out / f"{name}.json").read_text())["summary"]
    return {"sequence": seq.name, "mode": "async" if asynchronous else "sync", "submitted": summary["frames_submitted"],
            "tracked": summary["frames_tracked"], "dropped": summary["frames_dropped"],
            "tracked_fps": summary["frames_tracked"] / summary["seconds"], "states_received": len(received["python"]),
            "latency_ms": percentiles(received["python"]),
            "csharp_states_received": len(received["csharp"]), "csharp_latency_ms": percentiles(received["csharp"])}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "build" / "bench"))
    ap.add_argument("--frames", type=int, default=150, help="frames per sequence (30 fps: 150 is 5 s)")
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for scene, props in SCENES.items():
        seq = sequence(out, props, args.frames)
        for asynchronous in (False, True):
            row = run_case(seq, asynchronous, out)
            row["scene"] = scene
            rows.append(row)
            lat = row["latency_ms"] or {"median": float("nan"), "p99": float("nan")}
            cs = row["csharp_latency_ms"] or {"median": float("nan"), "p99": float("nan")}
            print(f"latency bench: {scene} {row['mode']}: {row['tracked']}/{row['submitted']} tracked "
                  f"({row['tracked_fps']:.1f} fps), latency median {lat['median']:.0f} ms, p99 {lat['p99']:.0f} ms (Python), "
                  f"{cs['median']:.0f} / {cs['p99']:.0f} ms (C#)", flush=True)
    meta = {"date": time.strftime("%Y-%m-%d %H:%M"), "machine": f"{platform.machine()}, {os.cpu_count()} cores",
            "command": "make bench (tests/bench/latency_bench.py)", "frames": args.frames, "seed": SEED}
    (out / "latency.json").write_text(json.dumps({"meta": meta, "results": rows}, indent=1) + "\n")
    (out / "latency.md").write_text(report(meta, rows))
    print((out / "latency.md").read_text())
    return 0


def report(meta, rows) -> str:
    lines = [f"# Tracking latency benchmark\n\n{meta['date']}, {meta['machine']}; command: `{meta['command']}`\n",
             f"`vrprop-track --realtime` on rendered egocentric sequences of {meta['frames']} frames at 30 fps (seed "
             f"{meta['seed']}), publishing to `vrprop listen` (Python) and `VRPropListen.exe` (C#) on loopback; capture time = when the sequence's clock says "
             "the frame was captured, so a tracker slower than the camera shows as latency. Target: p99 <= "
             f"{TARGET_P99_MS:.0f} ms with one prop.\n",
             "| props | mode | frames tracked / given | dropped | tracked fps | states received (Python / C#) | "
             "capture -> Python receipt median (ms) | p99 (ms) | capture -> C# receipt median (ms) | p99 (ms) |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]

    def ms(lat, key):
        return f"{lat[key]:.0f}" if lat else "-"
    for r in rows:
        lat, cs = r["latency_ms"], r["csharp_latency_ms"]
        lines.append(f"| {r['scene']} | {r['mode']} | {r['tracked']} / {r['submitted']} | {r['dropped']} | "
                     f"{r['tracked_fps']:.1f} | {r['states_received']} / {r['csharp_states_received']} | "
                     f"{ms(lat, 'median')} | {ms(lat, 'p99')} | {ms(cs, 'median')} | {ms(cs, 'p99')} |")
    lines += ["", "Sync mode tracks every frame and falls behind the camera (latency grows through the run); async "
              "mode tracks the newest frame and drops the rest, so latency stays about one frame's tracking.", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
