#!/usr/bin/env python3
"""Transport benchmark: native publisher -> Python subscriber and -> C# subscriber on loopback.

For each subscriber: 1 kHz for 10 s (one prop with two weights, one message per frame), then a
flood (as fast as the publisher can send). Reports median / p99 / max one-way latency (capture
timestamp -> receipt in the subscriber process), messages/s and loss, against the targets of the
protocol issue (median <= 0.2 ms, p99 <= 1 ms, no loss at 1 kHz).

    .venv/bin/python tests/bench/transport_bench.py [--out build/bench] [--seconds 10] [--flood 50000]

Writes transport.json and transport.md into --out. Machine noise matters (2 shared cores): compare
numbers from one run only.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tests"))
from conftest import CSHARP_LISTENER, NATIVE_LIB, PUBLISHER, VRPROP_CLI, free_port, wait_listening  # noqa: E402

TARGETS = {"median_ms": 0.2, "p99_ms": 1.0}


def run_case(subscriber: str, rate: float, frames: int, tmp: Path) -> dict:
    port = free_port()
    env = dict(os.environ, LD_LIBRARY_PATH=f"{NATIVE_LIB}:{os.environ.get('LD_LIBRARY_PATH', '')}")
    # A subscriber that lost messages never reaches --count: --idle ends it 3 s after the last one.
    common = ["--listen", "--port", str(port), "--json", "--quiet", "--count", str(frames), "--idle", "3",
              "--duration", str(frames / rate + 60 if rate else 120)]
    argv = ([*VRPROP_CLI, "listen", *common] if subscriber == "python" else ["mono", str(CSHARP_LISTENER), *common])
    out = open(tmp / f"{subscriber}-{rate}.out", "w+")
    sub = subprocess.Popen(argv, stdout=out, stderr=subprocess.DEVNULL, text=True, env=env, cwd=REPO)
    try:
        wait_listening(port, sub)
        t0 = time.monotonic()
        pub = subprocess.run([str(PUBLISHER), "--connect", "--port", str(port), "--props", "pizza:2", "--no-bundle",
                              "--count", str(frames), "--rate", str(rate), "--settle-ms", "500"],
                             capture_output=True, text=True, env=env, timeout=frames / max(rate, 1) + 60)
        if pub.returncode != 0:
            raise RuntimeError(f"publisher failed: {pub.stderr}")
        # The publisher's own line says how long sending took ("N frames of 1 props in S s").
        send_s = float(pub.stderr.rsplit(" in ", 1)[1].split(" s")[0])
        sub.wait(timeout=120)
        wall = time.monotonic() - t0
    finally:
        if sub.poll() is None:
            sub.kill()
    out.seek(0)
    lines = [json.loads(line) for line in out.read().splitlines() if line.strip()]
    summary = lines[-1]["summary"] if lines and "summary" in lines[-1] else None
    if summary is None:
        raise RuntimeError(f"{subscriber} subscriber printed no summary")
    received = summary["messages"]
    lat = summary["latency_ms"]
    return {"subscriber": subscriber, "mode": "1 kHz" if rate else "flood", "rate_hz": rate, "sent": frames,
            "received": received, "lost": frames - received, "send_s": send_s,
            "sent_per_s": frames / send_s if send_s else None,
            "received_per_s": received / summary["receive_span_s"] if summary.get("receive_span_s") else None,
            "median_ms": lat["median"], "p99_ms": lat["p99"], "max_ms": lat["max"], "decode_errors": summary["decode_errors"],
            "wall_s": wall}


def markdown(results: list[dict], meta: dict) -> str:
    rows = ["| subscriber | mode | sent | received | lost | sent msgs/s | received msgs/s | median ms | p99 ms | max ms |",
            "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in results:
        rows.append(f"| {r['subscriber']} | {r['mode']} | {r['sent']} | {r['received']} | {r['lost']} | "
                    f"{r['sent_per_s']:.0f} | {r['received_per_s']:.0f} | {r['median_ms']:.3f} | {r['p99_ms']:.3f} | {r['max_ms']:.3f} |")
    verdict = []
    for r in results:
        if r["mode"] == "1 kHz":
            ok = r["median_ms"] <= TARGETS["median_ms"] and r["p99_ms"] <= TARGETS["p99_ms"] and r["lost"] == 0
            verdict.append(f"- {r['subscriber']} at 1 kHz: {'meets' if ok else 'misses'} the targets "
                           f"(median <= {TARGETS['median_ms']} ms, p99 <= {TARGETS['p99_ms']} ms, no loss)")
    return (f"# Transport benchmark\n\n{meta['date']}, {meta['machine']}; command: `{meta['command']}`\n\n"
            "One-way latency = receipt time in the subscriber process - the publisher's capture timestamp "
            "(same host, same clock). One prop with two weights, one message per frame, loopback TCP.\n\n"
            + "\n".join(rows) + "\n\n" + "\n".join(verdict) + "\n")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "build" / "bench"))
    ap.add_argument("--seconds", type=float, default=10.0, help="length of the 1 kHz runs")
    ap.add_argument("--flood", type=int, default=50000, help="messages in the flood runs")
    args = ap.parse_args()
    for path in (PUBLISHER, CSHARP_LISTENER):
        if not path.exists():
            print(f"{path} is missing: run `make build` first", file=sys.stderr)
            return 2
    results = []
    with tempfile.TemporaryDirectory() as d:
        for subscriber in ("python", "csharp"):
            for rate, frames in ((1000.0, int(1000 * args.seconds)), (0.0, args.flood)):
                print(f"transport bench: {subscriber}, {'1 kHz' if rate else 'flood'}, {frames} messages ...", flush=True)
                r = run_case(subscriber, rate, frames, Path(d))
                print(f"  received {r['received']}/{r['sent']}, median {r['median_ms']:.3f} ms, p99 {r['p99_ms']:.3f} ms", flush=True)
                results.append(r)
    meta = {"date": time.strftime("%Y-%m-%d %H:%M"), "machine": f"{platform.machine()}, {os.cpu_count()} cores",
            "command": "make bench (tests/bench/transport_bench.py)"}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "transport.json").write_text(json.dumps({"meta": meta, "targets": TARGETS, "results": results}, indent=1) + "\n")
    (out / "transport.md").write_text(markdown(results, meta))
    print((out / "transport.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
