"""`vrprop synth`: synthetic training data and egocentric sequences."""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from .. import props


def add_parser(sub) -> None:
    p = sub.add_parser("synth", help="render synthetic training data or egocentric sequences")
    cmd = p.add_subparsers(dest="synth_command", metavar="WHAT", required=True)
    d = cmd.add_parser("dataset", help="a sharded, resumable training set of one prop",
                       description="Render training samples (paper §3.1) of one prop into shards of crops + ground "
                                   "truth. Deterministic by --seed; re-running resumes where it stopped.")
    d.add_argument("--prop", required=True, help="bundle folder, or a name in samples/props")
    d.add_argument("--n", type=int, required=True, help="number of samples")
    d.add_argument("--out", required=True, help="dataset folder")
    d.add_argument("--seed", type=int, default=0)
    d.add_argument("--shard-size", type=int, default=500)
    d.add_argument("--workers", type=int, default=None, help="processes (default: every core)")
    d.add_argument("--crop", type=parse_crop, default=None, metavar="fixed:SIDE|silhouette:SCALE",
                   help="the square around the centroid: SIDE frame pixels, or SCALE x the silhouette's RMS radius "
                        "(default: the bundle's; training writes the dataset's rule into the bundle)")
    d.add_argument("--store-size", type=int, default=None, help="stored crop side (default: the bundle's input size)")
    d.add_argument("--no-depth-noise", action="store_true")
    d.add_argument("--preview", action="store_true", help="also write preview.png, a contact sheet of full frames")
    s = cmd.add_parser("sequence", help="an egocentric RGB-D sequence (samples/README.md has the format)")
    s.add_argument("--props", default="cup,pizza", help="comma-separated bundle folders or names (default %(default)s)")
    s.add_argument("--frames", type=int, default=90)
    s.add_argument("--fps", type=float, default=30.0)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--no-depth-noise", action="store_true")
    s.add_argument("--condition", default="held", help="what the scene adds, as `vrprop eval --scene egocentric` "
                   "names them: held (default), resting, clutter, hand, lighting, stress_depth")
    s.add_argument("--out", required=True, help="sequence folder")


def parse_crop(text: str):
    """`fixed:384` or `silhouette:4` -> CropRule (argparse type)."""
    from ..track.crop import CropRule
    mode, _, value = text.partition(":")
    try:
        return CropRule.from_json({"mode": mode, "side": int(value)} if mode == "fixed" else
                                  {"mode": mode, "scale": float(value)})
    except ValueError as e:
        raise argparse.ArgumentTypeError(f"{text!r}: {e} (expected fixed:SIDE or silhouette:SCALE)") from None


def _bundle_path(name: str) -> Path:
    p = Path(name)
    return p if p.exists() or "/" in name else Path("samples/props") / name


def _bar(total: int, unit: str):
    from tqdm import tqdm
    return tqdm(total=total, unit=unit, dynamic_ncols=True, file=sys.stderr)


def preview_sheet(bundle_path: Path, n: int = 16, seed: int = 0) -> np.ndarray:
    """A contact sheet (RGB) of samples of a prop: the first two full frames, then the crops
    around the centroid that the network sees, each with its silhouette outlined."""
    from ..track.crop import crop_box, crop_square, silhouette_spread
    from ..synth import SampleGenerator
    from ..synth.contact_sheet import contact_sheet
    b = props.load(bundle_path)
    gen = SampleGenerator(b.model)
    rng = np.random.default_rng([seed, 999_999])
    frames, crops = [], []
    try:
        for i in range(n):
            s = gen.sample(rng)
            if i < 2:
                frames.append(s.rgb)
            box = crop_box(s.centroid, b.crop.side_for(silhouette_spread(*np.nonzero(s.mask)[::-1], s.centroid)))
            crop = crop_square(s.rgb, box, 256)
            outline = crop_square(s.mask.astype(np.uint8), box, 256, labels=True)
            contours, _ = cv2.findContours(outline, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
            crops.append(cv2.drawContours(crop.copy(), contours, -1, (255, 255, 255), 1))
    finally:
        gen.close()
    return contact_sheet(frames, cols=2, thumb_width=424), contact_sheet(crops, cols=8, thumb_width=106)


def write_preview(bundle_path: Path, png: Path, seed: int = 0) -> None:
    frames, crops = preview_sheet(bundle_path, seed=seed)
    width = max(frames.shape[1], crops.shape[1])
    pad = lambda im: np.pad(im, ((0, 0), (0, width - im.shape[1]), (0, 0)), constant_values=32)  # noqa: E731
    cv2.imwrite(str(png), cv2.cvtColor(np.concatenate([pad(frames), pad(crops)]), cv2.COLOR_RGB2BGR))


def run(args: argparse.Namespace) -> int:
    from ..synth import dataset, sequence
    try:
        if args.synth_command == "dataset":
            path = _bundle_path(args.prop)
            b = props.load(path)
            spec = dataset.DatasetSpec(str(path.resolve()), args.n, args.seed, args.shard_size,
                                       args.crop or b.crop, args.store_size or b.input_size,
                                       not args.no_depth_noise)
            bar = _bar(args.n, "img")
            t0 = time.monotonic()

            def progress(done, total, rate):
                bar.n = done
                bar.set_postfix_str(f"{rate:.1f} img/s this run")
                bar.refresh()

            dataset.generate(spec, Path(args.out), args.workers, progress)
            bar.close()
            if args.preview:
                write_preview(path, Path(args.out) / "preview.png", args.seed)
            print(f"{args.out}: {args.n} samples of {b.name} in {spec.shards} shards ({time.monotonic() - t0:.0f} s)",
                  file=sys.stderr)
            return 0
        from ..learn.egocentric import conditions
        if args.condition not in conditions():
            print(f"vrprop synth: unknown condition {args.condition!r}; known: {list(conditions())}", file=sys.stderr)
            return 2
        bundles = [props.load(_bundle_path(n)) for n in args.props.split(",")]
        bar = _bar(args.frames, "frame")
        config = sequence.SequenceConfig(args.frames, args.fps, args.seed, not args.no_depth_noise,
                                         **conditions()[args.condition])
        path = sequence.write_sequence(bundles, Path(args.out), config, progress=lambda i: bar.update(1))
        bar.close()
        print(f"{path}: {args.frames} frames of {', '.join(b.name for b in bundles)}", file=sys.stderr)
        return 0
    except (props.BundleError, dataset.DatasetError) as e:
        print(f"vrprop synth: {e}", file=sys.stderr)
        return 2
