"""`vrprop eval --scene egocentric`: every prop of two-prop scenes tracked under each condition
(vrprop.learn.egocentric), written to egocentric.md / egocentric.json with a picture per scene."""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from .. import props
from .evaluate import _fmt

OUTLINE_COLOURS = ((255, 255, 0), (255, 0, 255), (0, 255, 255))  # per prop: yellow, magenta, cyan
JPEG_QUALITY = 85    # the pictures are photographs of a scene: a tenth of the PNG's size
PICTURE_FRAME = 20   # the frame of each condition's first sequence shown in the picture (or its last)


def _scene_bundles(spec: str):
    from .synth import _bundle_path
    return [props.load(_bundle_path(name)) for name in spec.split("+")]


def outline_props(image_rgb: np.ndarray, bundles, poses, k) -> np.ndarray:
    """A copy of the image with each prop's silhouette at its pose (R, t, weights in the camera frame;
    None: not drawn) outlined in its colour."""
    from ..track.agreement import filled_silhouette
    img = image_rgb.copy()
    for b, pose, colour in zip(bundles, poses, OUTLINE_COLOURS):
        if pose is None:
            continue
        R, t, w = pose
        verts = b.model.deformed(np.asarray(w, np.float32)) @ R.T + t
        mask = filled_silhouette(verts, b.model.faces, k, img.shape[:2])
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        cv2.drawContours(img, contours, -1, colour, 2)
    return img


def run_egocentric(args: argparse.Namespace) -> int:
    from ..learn.egocentric import SCENES, TEST_SEED, conditions, evaluate_scene, summarise
    from ..native import NativeError
    from ..synth.camera import Intrinsics
    from ..synth.contact_sheet import contact_sheet
    all_conditions = conditions()
    chosen = args.condition or list(all_conditions)
    unknown = [c for c in chosen if c not in all_conditions]
    if unknown:
        print(f"vrprop eval: unknown condition(s) {unknown}; known: {list(all_conditions)}", file=sys.stderr)
        return 2
    sequences = 2 if args.sequences is None else args.sequences
    frames = 40 if args.frames is None else args.frames
    seed0 = TEST_SEED if args.seed is None else args.seed
    backends = ["python", "native"] if args.backend == "both" else [args.backend]
    scenes = args.prop or ["+".join(s) for s in SCENES]
    try:
        scene_bundles = {spec: _scene_bundles(spec) for spec in scenes}
    except props.BundleError as e:
        print(f"vrprop eval: {e}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    k = Intrinsics()
    table = {}
    for spec, bundles in scene_bundles.items():
        pictures = []
        for condition in chosen:
            c_index = list(all_conditions).index(condition)  # a condition's seeds do not depend on which others run
            runs = {name: [[] for _ in bundles] for name in backends}
            for s in range(sequences):
                seed = seed0 + 100 * c_index + s
                started = time.monotonic()

                def keep_picture(frame, poses, first=(s == 0), condition=condition):
                    if first and frame.index == min(PICTURE_FRAME, frames - 1):
                        pictures.append((outline_props(frame.rendered.color, bundles, poses[backends[0]], k), condition))

                try:
                    result = evaluate_scene(bundles, all_conditions[condition], seed, frames, backends, keep_picture)
                except (FileNotFoundError, NativeError) as e:   # no native library built, or it refused a bundle
                    print(f"vrprop eval: {e}", file=sys.stderr)
                    return 2
                for name, per_prop in result.items():
                    for i, run in enumerate(per_prop):
                        runs[name][i].append(run)
                print(f"{spec} {condition}: sequence {s + 1}/{sequences} (seed {seed}) in "
                      f"{time.monotonic() - started:.0f} s", file=sys.stderr)
            for name in backends:
                for b, prop_runs in zip(bundles, runs[name]):
                    row = summarise(prop_runs)
                    table.setdefault(name, {}).setdefault(spec, {}).setdefault(b.name, {})[condition] = row
                    print(f"  {name} {b.name}: mean {_fmt(row['rms_cm_mean'])} cm, p95 {_fmt(row['rms_cm_p95'])}, "
                          f"catastrophic {_fmt(row['catastrophic'], 2)}, longest wrong run {row['longest_wrong_run']}, "
                          f"ms per frame {_fmt(row['ms_median'], 1)} / p99 {_fmt(row['ms_p99'], 1)}",
                          file=sys.stderr)
        if pictures:
            sheet = contact_sheet([p for p, _ in pictures], cols=3, thumb_width=424, captions=[c for _, c in pictures])
            cv2.imwrite(str(out / f"egocentric_{spec.replace('+', '_')}.jpg"), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR),
                        [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
    doc = {"seed": seed0, "sequences": sequences, "frames": frames, "conditions": chosen, "results": table}
    (out / "egocentric.json").write_text(json.dumps(doc, indent=1) + "\n")
    write_egocentric_report(out, doc)
    return 0


def write_egocentric_report(out: Path, doc: dict) -> None:
    from ..learn.egocentric import CATASTROPHIC_CM, MIN_VISIBLE_PIXELS, TEST_SEED, TUNING_SEED
    from ..learn.evaluate import PAPER_TABLE1_CM
    kind = "test seeds" if TEST_SEED <= doc["seed"] < TUNING_SEED else "seeds"   # tuning seeds are not a test
    lines = ["# Accuracy on egocentric scenes", "",
             f"`vrprop eval --scene egocentric` ({doc['sequences']} sequences of {doc['frames']} frames per scene and "
             f"condition; {kind} {doc['seed']}+ (condition c, sequence s: seed + 100 c + s); anything tuned is tuned on "
             f"seeds {TUNING_SEED}+). A head-mounted camera sways over a table with the ArUco board; two props of shared "
             "colours are held beside the board, turning and deforming; every prop is tracked in every frame, with the "
             "board's localisation and white balance (its paper makes the colours neutral before segmentation). "
             "Conditions, one change each from `held`: `resting` (on the table: no depth step around the prop), "
             "`clutter` (16 blocks in both props' colours, up to 12 cm tall), `hand` (four skin-toned fingers over the "
             "first prop), `lighting` (white balance and exposure off by up to 28 % per channel), `stress_depth` "
             "(D435_STRESS: correlated depth noise 3.5 mm at 1 m).", "",
             f"Frames showing fewer than {MIN_VISIBLE_PIXELS} pixels of a prop are not scored. RMS vertex error in cm "
             f"over tracked frames; catastrophic: over {CATASTROPHIC_CM:g} cm or lost while in view; wrong target: "
             "tracked with its centre further than the prop's radius from the prop's. ms: what tracking the prop took "
             "a scored frame (its tracker's stages, every region fitted; on whatever else the machine ran), median / "
             "p99 (max).", ""]
    for backend, scenes in doc["results"].items():
        lines += [f"## {backend}", "",
                  "| scene | prop | condition | mean cm | median | p95 | paper (a) | rotation mean / median (deg) | "
                  "weight MAE | catastrophic | wrong-target frames (longest run) | tracked | ms median / p99 (max) |",
                  "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for spec, per_prop in scenes.items():
            for prop, per_condition in per_prop.items():
                for condition, s in per_condition.items():
                    lines.append(f"| {spec} | {prop} | {condition} | {_fmt(s['rms_cm_mean'])} | {_fmt(s['rms_cm_median'])} | "
                                 f"{_fmt(s['rms_cm_p95'])} | {_fmt(PAPER_TABLE1_CM.get(prop))} | "
                                 f"{_fmt(s['rotation_deg_mean'], 1)} / {_fmt(s['rotation_deg_median'], 1)} | "
                                 f"{_fmt(s['weight_mae'])} | {100 * s['catastrophic']:.1f} % | "
                                 f"{s['wrong_target_frames']} ({s['longest_wrong_run']}) | {s['tracked']}/{s['frames']} | "
                                 f"{_fmt(s.get('ms_median'), 1)} / {_fmt(s.get('ms_p99'), 1)} ({_fmt(s.get('ms_max'), 0)}) |")
        lines.append("")
    pictures = sorted(p.name for p in out.glob("egocentric_*.jpg"))
    if pictures:
        lines += ["Pictures: frame 20 (or the last) of each condition's first sequence, in the order above, each tracked prop "
                  "outlined (first prop yellow, second magenta): " + ", ".join(f"[{p}]({p})" for p in pictures), ""]
    (out / "egocentric.md").write_text("\n".join(lines))
    print((out / "egocentric.md").read_text())
