#!/usr/bin/env python3
"""samples/docs/segmentation_<prop>.png: what the segmentation makes of a cluttered frame.

Left to right: the colour frame; every pixel classified at the paper's threshold (2) with nothing
else; the tracker's segmentation (the bundle's threshold, ROIs, the prop's region, depth check) with
the network's crop square; the network's input.

    .venv/bin/python scripts/docs/segmentation_figure.py --prop cup [--seed 3] [--out samples/docs]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

REPO = Path(__file__).resolve().parents[2]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prop", default="cup")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--out", default=str(REPO / "samples" / "docs"))
    args = ap.parse_args()
    from vrprop import props
    from vrprop.learn.evaluate import smooth_motion
    from vrprop.track.crop import crop_box, network_input
    from vrprop.track.segment import Segmenter, classify, flatten, mahalanobis_lut
    from vrprop.synth.backgrounds import background, background_depth
    from vrprop.synth.camera import Intrinsics, pose_matrix
    from vrprop.synth.depth_noise import apply_depth_noise
    from vrprop.synth.renderer import Lighting, PropInstance, Renderer

    bundle = props.load(REPO / "samples" / "props" / args.prop)
    k = Intrinsics()
    rng = np.random.default_rng(args.seed)
    bg, bg_depth = background(rng, k.height, k.width), background_depth(rng, k.height, k.width, k)
    R, t, w = smooth_motion(rng, 1, bundle.model.n_weights, k, float(np.linalg.norm(bundle.model.dimensions()) / 2))[0]
    renderer = Renderer(k)
    try:
        r = renderer.render([PropInstance(bundle.model, pose_matrix(R, t), w)], lighting=Lighting.random(rng))
    finally:
        renderer.close()
    mask = r.labels > 0
    rgb = np.where(mask[..., None], r.color, bg).astype(np.uint8)
    depth = apply_depth_noise(np.where(mask, r.depth, bg_depth), rng)

    colors = bundle.palette
    naive = flatten(classify(rgb, mahalanobis_lut(bundle.gmms, 2.0)), colors)
    seg = Segmenter(bundle, focal_px=float(k.fx))
    s = seg(rgb, depth)
    tracked = flatten(s.sections, colors)
    box = crop_box(s.centroid, bundle.crop.side_for(s.spread))
    u0, v0, side = box
    cv2.rectangle(tracked, (u0, v0), (u0 + side - 1, v0 + side - 1), (255, 255, 255), 2)
    net = network_input(rgb, box, bundle.input_size, seg.lut, seg.palette)
    panels = [rgb, naive, tracked, cv2.resize(net, (k.height, k.height), interpolation=cv2.INTER_NEAREST)]
    labels = ["frame", "every pixel, threshold 2", f"tracker: threshold {bundle.threshold:g}, prop region, crop",
              "network input"]
    for p, text in zip(panels, labels):
        cv2.putText(p, text, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 2, cv2.LINE_AA)
    sheet = np.concatenate([cv2.resize(p, (p.shape[1] // 2, p.shape[0] // 2), interpolation=cv2.INTER_AREA) for p in panels], 1)
    out = Path(args.out) / f"segmentation_{args.prop}.png"
    cv2.imwrite(str(out), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR))
    print(out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
