#!/usr/bin/env python3
"""The training table of samples/docs/training.md, from the runs' train_summary.json files, and the
loss curves copied beside it (training_<prop>.png).

    .venv/bin/python scripts/docs/training_table.py --runs runs [--out samples/docs] box cup pizza sponge

A run is a folder under --runs (s5/cup is fine); its curve is copied as training_<its prop>.png.
"""
from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("props", nargs="+")
    ap.add_argument("--runs", default=str(REPO / "runs"))
    ap.add_argument("--out", default=str(REPO / "samples" / "docs"))
    ap.add_argument("--no-curves", action="store_true", help="print the table only (for runs that are not shipped)")
    args = ap.parse_args()
    rows = ["| run | input px | silhouette samples | roll | threads | minutes | steps | samples seen | exported step | "
            "val vertex RMS (cm) | val loss | val rotation error (deg, mean) | val weight MAE | ONNX vs torch |",
            "|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for name in args.props:
        run = Path(args.runs) / name
        s = json.loads((run / "train_summary.json").read_text())
        c = s["config"]
        onnx = f"{s['onnx_max_abs_diff']:.1e}" if "onnx_max_abs_diff" in s else "—"  # --no-export runs have none
        # Runs before the vertex error and the roll augmentation have neither field.
        vertex = f"{s['best_val_vertex_cm']:.2f}" if s.get("best_val_vertex_cm") is not None else "—"
        roll = {True: "yes", False: "no"}.get(c.get("roll"), "no")
        rows.append(f"| {name} | {s.get('input_size', '—')} | {c['sil_samples']} | {roll} | {c['threads']} | {s['minutes']:.1f} | "
                    f"{s['steps']} | {s['steps'] * c['batch']} | {s['best_step']} | {vertex} | {s['best_val_loss']:.4f} | "
                    f"{s['val_rotation_deg']:.1f} | {s['val_weight_mae']:.3f} | {onnx} |")
        if not args.no_curves:
            shutil.copy(run / "loss_curve.png", Path(args.out) / f"training_{s['prop']}.png")
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
