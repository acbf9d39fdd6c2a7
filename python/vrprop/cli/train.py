"""`vrprop train`: fit the prop's segmentation GMMs, train VRProp-Net+ on a CPU, export model.onnx."""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from .. import props


def add_parser(sub) -> None:
    p = sub.add_parser("train", help="train a prop's network (and fit its colour GMMs) on this CPU",
                       description="Renders a dataset if --data has none, fits the per-section GMMs, trains "
                                   "VRProp-Net+ within --minutes (resumable: run again to continue), and writes "
                                   "model.onnx into the bundle.")
    p.add_argument("--prop", required=True, help="bundle folder, or a name in samples/props")
    p.add_argument("--data", help="dataset folder (default data/<prop>)")
    p.add_argument("--n", type=int, default=10000, help="samples to render if the dataset is missing (%(default)s)")
    p.add_argument("--run", help="checkpoints, curves and reports (default runs/<prop>)")
    p.add_argument("--minutes", type=float, default=20.0)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--no-cosine", action="store_true", help="constant lr (the paper's schedule, with --lr 1e-4)")
    p.add_argument("--batch", type=int, default=64)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--sil-samples", type=int, default=32, help="samples per batch that get the silhouette loss "
                   "(%(default)s; 0 turns it off)")
    p.add_argument("--no-roll", action="store_true", help="train without turning the crops about their rays "
                   "(the roll augmentation, on by default)")
    p.add_argument("--restart", action="store_true", help="ignore an existing checkpoint")
    p.add_argument("--threshold", type=float, help="segmentation threshold epsilon (Mahalanobis distance) to train and "
                   "ship with (default: the bundle's; `vrprop segment sweep` measures the choices)")
    p.add_argument("--input-size", type=int, help="network input in pixels, at most the dataset's crop size "
                   "(default: the dataset's; smaller crops are resized before segmentation)")
    p.add_argument("--refit-gmm", action="store_true", help="fit the GMMs again even if prop.json has them")
    p.add_argument("--no-export", action="store_true")


def run(args: argparse.Namespace) -> int:
    from ..learn.data import build_tensors
    from ..learn.export import export_onnx
    from ..learn.geometry import coarse_mesh
    from ..learn.loss import VRPropLoss
    from ..learn.train import TrainConfig, Trainer, TrainError
    from ..segment.gmm import fit_section_gmms
    from ..synth import dataset
    from .synth import _bundle_path

    path = _bundle_path(args.prop)
    try:
        bundle = props.load(path)
        data_dir = Path(args.data or f"data/{bundle.name}")
        run_dir = Path(args.run or f"runs/{bundle.name}")
        if not (data_dir / "dataset.json").exists():
            print(f"{data_dir}: no dataset; rendering {args.n} samples", file=sys.stderr)
            spec = dataset.DatasetSpec(str(path.resolve()), args.n, 1, 500, bundle.crop, bundle.input_size)
            dataset.generate(spec, data_dir)
        manifest, arrays = dataset.load(data_dir)
        if manifest["prop_name"] != bundle.name:
            raise dataset.DatasetError(f"{data_dir} holds samples of {manifest['prop_name']}, not {bundle.name}")
        # The network learns the dataset's crops: the bundle must crop the same way at run time.
        crop, stored = dataset.crop_rule(manifest), int(manifest["spec"]["store_size"])
        input_size = args.input_size or stored
        if not 16 <= input_size <= stored:
            raise dataset.DatasetError(f"--input-size {input_size}: must be 16 to the dataset's {stored} px")
        if not args.no_export and (crop, input_size) != (bundle.crop, bundle.input_size):
            print(f"{path}: the exported model comes with the dataset's crop {crop.to_json()} at {input_size} px "
                  f"(the bundle has {bundle.crop.to_json()} at {bundle.input_size} px)", file=sys.stderr)
        if bundle.gmms is None or args.refit_gmm:
            n_fit = min(400, len(arrays["rgb"]))
            bundle.gmms = fit_section_gmms(arrays["rgb"][:n_fit], arrays["labels"][:n_fit], len(bundle.model.sections))
            props.write(bundle)
            print(f"{path}: fitted {len(bundle.gmms)} section GMMs (K=2) on {n_fit} samples", file=sys.stderr)
        threshold = args.threshold or bundle.threshold
        if not threshold > 0:
            raise props.BundleError(f"--threshold must be positive, got {threshold}")
        if args.sil_samples < 0:
            raise TrainError(f"--sil-samples must be 0 or more, got {args.sil_samples}")
        t0 = time.monotonic()
        tensors = build_tensors(arrays, bundle, manifest["intrinsics"], threshold, input_size)
        del arrays
        print(f"{len(tensors)} samples segmented and ready ({time.monotonic() - t0:.0f} s)", file=sys.stderr)
        config = TrainConfig(minutes=args.minutes, lr=args.lr, cosine=not args.no_cosine, batch=args.batch,
                             threads=args.threads, sil_samples=args.sil_samples, roll=not args.no_roll)
        loss = VRPropLoss(coarse_mesh(bundle.model), bundle.weight_mean, bundle.weight_std, c=config.c,
                          sil_samples=config.sil_samples)
        trainer = Trainer(tensors, bundle.model.n_weights, input_size, loss, config, run_dir, bundle.weight_std)
        if not args.restart and trainer.resume():
            print(f"{trainer.checkpoint}: resuming at step {trainer.step} ({trainer.elapsed / 60:.1f} min trained)",
                  file=sys.stderr)
        model = trainer.run()
        trainer.plot(run_dir / "loss_curve.png")
        h = trainer.history
        best = h.best()  # the exported model's evaluation
        summary = {"prop": bundle.name, "input_size": input_size, "steps": trainer.step, "minutes": trainer.elapsed / 60,
                   "best_val_vertex_cm": h.val_vertex_cm[best] if best is not None else None,
                   "best_val_loss": h.val[best] if best is not None else None,
                   "best_step": h.steps[best] if best is not None else None,
                   "val_rotation_deg": h.val_rot_deg[best] if best is not None else None,
                   "val_weight_mae": h.val_w_mae[best] if best is not None else None, "config": vars(config)}
        if not args.no_export:
            diff = export_onnx(model, bundle.path / "model.onnx", input_size)
            # The network learnt inputs made with this crop and threshold: they travel with it.
            bundle.model_file, bundle.crop, bundle.input_size, bundle.threshold = "model.onnx", crop, input_size, threshold
            bundle.extra["network_io"] = {
                "input": "NCHW float32 0-1: the flattened segmentation crop (RGB), input_size x input_size",
                "output": "9 rotation entries (row-major) relative to the ray through the crop centre, "
                          "then the standardised blend-shape weights",
                "rotation": "allocentric: R_camera = R_ray @ R, R_ray turning the camera z axis onto the ray",
                "opset": 17}
            props.write(bundle)
            summary["onnx_max_abs_diff"] = diff
            print(f"{bundle.path / 'model.onnx'}: exported, max |onnxruntime - torch| = {diff:.2e}", file=sys.stderr)
        (run_dir / "train_summary.json").write_text(json.dumps(summary, indent=1) + "\n")
        print(json.dumps(summary))
        return 0
    except (props.BundleError, dataset.DatasetError, TrainError) as e:
        print(f"vrprop train: {e}", file=sys.stderr)
        return 2
