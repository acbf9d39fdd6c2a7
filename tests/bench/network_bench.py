#!/usr/bin/env python3
"""Network benchmark: VRProp-Net+ at several input sizes (the paper's is 384 x 384):
ONNX Runtime inference latency (batch 1, one thread, as the tracker runs it) and training
throughput (batch 64, one thread). Writes network.json and network.md into --out.

    .venv/bin/python tests/bench/network_bench.py [--out build/bench] [--sizes 64 96 128]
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


def silhouette_loss_ms(torch, samples: int, repeats: int = 10) -> tuple[float, int]:
    """Median time of the soft silhouette's forward + backward as the loss runs it, meshes placed
    where a crop puts them (about 60 % of the 32 px image); and the coarse mesh's face count."""
    from vrprop import props
    from vrprop.learn.geometry import coarse_mesh
    from vrprop.learn.soft_silhouette import soft_silhouette
    v, f, _ = coarse_mesh(props.load(REPO / "samples" / "props" / "pizza").model)
    v, f = torch.as_tensor(v), torch.as_tensor(f)
    g = torch.Generator().manual_seed(0)
    uv = v[None, :, :2] / float(v[:, :2].abs().max()) * 10 + 16 + torch.randn(samples, 1, 2, generator=g)
    uv.requires_grad_()
    times = []
    for _ in range(repeats + 2):
        t0 = time.perf_counter()
        soft_silhouette(uv, f, 32, 0.1).mean().backward()
        times.append(time.perf_counter() - t0)
    return 1000 * float(np.median(times[2:])), len(f)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "build" / "bench"))
    ap.add_argument("--sizes", type=int, nargs="+", default=[64, 96, 128])
    ap.add_argument("--repeats", type=int, default=200)
    args = ap.parse_args()
    import onnxruntime as ort
    import torch
    from vrprop.learn.export import export_onnx
    from vrprop.learn.model import NetConfig, VRPropNet
    from vrprop.learn.train import TrainConfig, _inputs
    torch.set_num_threads(1)
    rows = []
    for size in args.sizes:
        model = VRPropNet(NetConfig(2, size)).to(memory_format=torch.channels_last)  # as the trainer runs it
        opt = torch.optim.Adam(model.parameters())
        x = _inputs(torch.randint(0, 256, (64, 3, size, size), dtype=torch.uint8))
        for i in range(4):  # 1 warm-up + 3 timed training steps
            if i == 1:
                t0 = time.perf_counter()
            loss = model(x).pow(2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        train_per_s = 3 * 64 / (time.perf_counter() - t0)
        with tempfile.TemporaryDirectory() as d:
            path = Path(d) / "m.onnx"
            export_onnx(model.eval().to(memory_format=torch.contiguous_format), path, size)
            so = ort.SessionOptions()
            so.intra_op_num_threads = 1
            sess = ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])
            inp = np.random.rand(1, 3, size, size).astype(np.float32)
            for _ in range(10):
                sess.run(None, {"input": inp})
            times = []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                sess.run(None, {"input": inp})
                times.append(time.perf_counter() - t0)
        rows.append({"input_size": size, "fraction_of_paper": size / 384, "train_img_per_s_1thread": train_per_s,
                     "ort_ms_median": 1000 * float(np.median(times)), "ort_ms_p99": 1000 * float(np.percentile(times, 99))})
        print(f"network bench: {size}: train {train_per_s:.0f} img/s, onnxruntime {rows[-1]['ort_ms_median']:.2f} ms", flush=True)
    sil_samples = TrainConfig().sil_samples
    sil_ms, sil_faces = silhouette_loss_ms(torch, sil_samples)
    print(f"network bench: silhouette loss {sil_ms:.0f} ms", flush=True)
    meta = {"date": time.strftime("%Y-%m-%d %H:%M"), "machine": f"{platform.machine()}, {os.cpu_count()} cores",
            "command": "make bench (tests/bench/network_bench.py)"}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "network.json").write_text(json.dumps({"meta": meta, "results": rows, "silhouette_loss_ms": sil_ms}, indent=1) + "\n")
    base = rows[-1]
    lines = [f"# Network benchmark\n\n{meta['date']}, {meta['machine']}; command: `{meta['command']}`\n",
             "VRProp-Net+ (1.2 M parameters) at input sizes that are fractions of the paper's 384 x 384 input. "
             "Inference: onnxruntime, batch 1, one thread. Training: batch 64, one thread, forward + backward + Adam "
             "in the trainer's channels-last layout (no silhouette loss; it does not depend on the input size). "
             "Ratios are to the largest size, measured in the same run.\n",
             "| input | fraction of the paper's 384 | inference median ms | p99 ms | training img/s | training speed ratio |",
             "|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        lines.append(f"| {r['input_size']} | {r['fraction_of_paper']:.2f} | {r['ort_ms_median']:.2f} | {r['ort_ms_p99']:.2f} | "
                     f"{r['train_img_per_s_1thread']:.0f} | {r['train_img_per_s_1thread'] / base['train_img_per_s_1thread']:.2f}x |")
    lines += ["", f"Silhouette loss (forward + backward, {sil_samples} samples at 32 x 32 px, the pizza's {sil_faces}-face coarse "
              f"mesh, one thread): {sil_ms:.0f} ms per training step, on top of the encoder's time."]
    (out / "network.md").write_text("\n".join(lines) + "\n")
    print((out / "network.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
