#!/usr/bin/env python3
"""Soak benchmark: memory and message loss over a long run of the whole product.

`vrprop-track --realtime --loop --async` replays a rendered egocentric sequence of the box and the
pizza at 30 fps for --seconds (default 600, the runtime issue's 10 minutes), publishing to
`vrprop listen` (Python) and `VRPropListen.exe` (C#), each in its own process. Every 10 s the
tracker's resident memory is read from /proc; the first minute is warm-up (ONNX Runtime's arenas,
zenoh's buffers). Reported: RSS after warm-up and at the end (target: within 5 %), frames given,
tracked and dropped, and per subscriber the messages received and those lost (sequence gaps;
target: none).

    .venv/bin/python tests/bench/soak_bench.py [--out build/bench] [--seconds 600]

Writes soak.json and soak.md into --out.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from conftest import NATIVE_LIB, VRPROP_CLI, free_port, wait_listening  # noqa: E402
from latency_bench import CSHARP_LISTENER, TRACK, sequence  # noqa: E402

WARM_UP_S = 60          # arenas and buffers grow to their working size in the first minute
SAMPLE_EVERY_S = 10
TARGET_RSS_GROWTH = 0.05


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError(f"no VmRSS for {pid}")


def summary_line(path: Path) -> dict:
    """The last line of a --json listener's output: its summary (Python: {"summary": {...}}; C# the same)."""
    lines = [line for line in path.read_text().splitlines() if line.strip()]
    return json.loads(lines[-1])["summary"] if lines else {}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "build" / "bench"))
    ap.add_argument("--seconds", type=float, default=600)
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    seq = sequence(out, ("box", "pizza"), 150)
    env = dict(os.environ, LD_LIBRARY_PATH=f"{NATIVE_LIB}:{os.environ.get('LD_LIBRARY_PATH', '')}")
    listeners = {"python": [*VRPROP_CLI, "listen", "--json", "--quiet", "--idle", "10"],
                 "csharp": ["mono", str(CSHARP_LISTENER), "--json", "--quiet", "--idle", "10"]}
    procs, ports = {}, {}
    samples = []
    try:
        for who, argv in listeners.items():
            ports[who] = free_port()
            procs[who] = subprocess.Popen(argv + ["--listen", "--port", str(ports[who])], stdout=open(out / f"soak-{who}.jsonl", "w"),
                                          stderr=subprocess.DEVNULL, env=env, cwd=REPO)
            wait_listening(ports[who], procs[who])
        argv = [str(TRACK), str(seq), "--realtime", "--loop", "--async", "--connect", "--wait-subscribers", "10", "--quiet",
                "--out", str(out / "soak-results.json")]
        for port in ports.values():
            argv += ["--endpoint", f"tcp/127.0.0.1:{port}"]
        track = subprocess.Popen(argv, env=env, stderr=subprocess.DEVNULL)
        start = time.monotonic()
        while time.monotonic() - start < args.seconds and track.poll() is None:
            time.sleep(SAMPLE_EVERY_S)
            samples.append((round(time.monotonic() - start), rss_mb(track.pid)))
            print(f"soak bench: {samples[-1][0]} s, tracker RSS {samples[-1][1]:.0f} MB", flush=True)
        track.send_signal(signal.SIGINT)   # a clean stop: the results so far are written
        track.wait(timeout=60)
        for p in procs.values():
            p.wait(timeout=60)
    finally:
        for p in list(procs.values()) + ([track] if "track" in locals() else []):
            if p.poll() is None:
                p.kill()
    results = json.loads((out / "soak-results.json").read_text())["summary"]
    warm = [mb for t, mb in samples if t >= WARM_UP_S]
    row = {"seconds": round(time.monotonic() - start), "rss_mb_after_warm_up": warm[0] if warm else None,
           "rss_mb_end": warm[-1] if warm else None, "rss_growth": (warm[-1] / warm[0] - 1) if len(warm) > 1 else None,
           "frames_submitted": results["frames_submitted"], "frames_tracked": results["frames_tracked"],
           "frames_dropped": results["frames_dropped"], "frames_published": results.get("frames_published"),
           "subscribers": {who: {k: summary_line(out / f"soak-{who}.jsonl").get(k) for k in ("messages", "gaps", "missing", "decode_errors")}
                           for who in listeners},
           "rss_samples": samples}
    meta = {"date": time.strftime("%Y-%m-%d %H:%M"), "machine": f"{platform.machine()}, {os.cpu_count()} cores",
            "command": f"tests/bench/soak_bench.py --seconds {args.seconds:g}"}
    (out / "soak.json").write_text(json.dumps({"meta": meta, "result": row}, indent=1) + "\n")
    (out / "soak.md").write_text(report(meta, row))
    print((out / "soak.md").read_text())
    return 0


def report(meta, r) -> str:
    growth = f"{100 * r['rss_growth']:+.1f} %" if r["rss_growth"] is not None else "-"
    lines = [f"# Soak benchmark\n\n{meta['date']}, {meta['machine']}; command: `{meta['command']}`\n",
             "`vrprop-track --realtime --loop --async` on the box and the pizza at 30 fps, publishing to a Python and a C# "
             f"subscriber. Targets: tracker RSS within {100 * TARGET_RSS_GROWTH:.0f} % after the first minute, no message lost.\n",
             "| seconds | RSS after 1 min (MB) | RSS at the end (MB) | growth | frames given / tracked / dropped | "
             "Python: messages, missing | C#: messages, missing |", "|---:|---:|---:|---:|---|---|---|"]
    py, cs = r["subscribers"]["python"], r["subscribers"]["csharp"]
    lines.append(f"| {r['seconds']} | {r['rss_mb_after_warm_up']:.0f} | {r['rss_mb_end']:.0f} | {growth} | "
                 f"{r['frames_submitted']} / {r['frames_tracked']} / {r['frames_dropped']} | {py['messages']}, {py['missing']} | "
                 f"{cs['messages']}, {cs['missing']} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
