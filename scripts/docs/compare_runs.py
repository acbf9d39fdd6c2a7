#!/usr/bin/env python3
"""Training runs on one dataset compared the same way: each checkpoint's exported (best) state
evaluated on the dataset's validation split (its last 5 %) with one BatchNorm recalibration (on the
3 x validation-size samples before it), so that runs of different recipes meet on equal terms.

    .venv/bin/python scripts/docs/compare_runs.py --prop samples/props/cup --data data/cup runs/a/checkpoint.pt runs/b/checkpoint.pt
"""
from __future__ import annotations

import argparse
from pathlib import Path

import torch

from vrprop import props
from vrprop.learn.data import build_tensors
from vrprop.learn.geometry import coarse_mesh
from vrprop.learn.loss import VRPropLoss
from vrprop.learn.train import TrainConfig, Trainer
from vrprop.synth import dataset


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prop", required=True, help="bundle folder (its GMMs segment the crops)")
    ap.add_argument("--data", required=True)
    ap.add_argument("--threshold", type=float, default=3.0)
    ap.add_argument("--input-size", type=int, default=96)
    ap.add_argument("checkpoints", nargs="+")
    args = ap.parse_args()
    torch.set_num_threads(1)
    bundle = props.load(Path(args.prop))
    manifest, arrays = dataset.load(Path(args.data))
    n_val = int(len(arrays["rgb"]) * 0.05)
    tail = {k: v[-4 * n_val:] for k, v in arrays.items()}
    tensors = build_tensors(tail, bundle, manifest["intrinsics"], args.threshold, args.input_size)
    loss = VRPropLoss(coarse_mesh(bundle.model), bundle.weight_mean, bundle.weight_std)
    print("| checkpoint | val loss | val rotation (deg) | val weight MAE | val vertex RMS (cm) |\n|---|---:|---:|---:|---:|")
    for path in args.checkpoints:
        state = torch.load(path, map_location="cpu", weights_only=False)
        trainer = Trainer(tensors, bundle.model.n_weights, args.input_size, loss,
                          TrainConfig(threads=1, val_fraction=0.25), Path("/nonexistent"), bundle.weight_std)
        trainer.model.load_state_dict(state["best_state"])
        print("| {} | {:.4f} | {:.2f} | {:.3f} | {:.3f} |".format(path, *trainer.evaluate()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
