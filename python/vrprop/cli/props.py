"""`vrprop props`: write the catalog's prop bundles, or check a bundle."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .. import props


def add_parser(sub) -> None:
    p = sub.add_parser("props", help="write or check prop bundles",
                       description="Write the procedural props of the catalog as bundles (prop.json + mesh.glb), "
                                   "or validate an existing bundle.")
    cmd = p.add_subparsers(dest="props_command", metavar="ACTION", required=True)
    b = cmd.add_parser("build", help="write bundles of catalog props (keeps a trained model and fitted GMMs)")
    b.add_argument("names", nargs="*", help=f"props to write (default: all of {', '.join(props.catalog.PROPS)})")
    b.add_argument("--out", default="samples/props", help="folder that receives <name>/ (default %(default)s)")
    c = cmd.add_parser("check", help="validate bundles; prints what is wrong, exit status 1 if anything is")
    c.add_argument("paths", nargs="+", help="bundle folders")


def _paint(model) -> tuple:
    """What GMMs and a trained network depend on besides the mesh: sections, colours, blend shapes."""
    return [(sec.name, tuple(round(c, 6) for c in sec.color)) for sec in model.sections], list(model.blend_shape_names)


def run(args: argparse.Namespace) -> int:
    if args.props_command == "build":
        for name in args.names or list(props.catalog.PROPS):
            folder = Path(args.out) / name
            fresh = props.new_bundle(props.catalog.build(name), folder)
            if (folder / "prop.json").exists():  # a rebuilt mesh keeps what was learned for the prop
                try:
                    old = props.load(folder)
                    if _paint(old.model) == _paint(fresh.model):
                        fresh.gmms, fresh.threshold, fresh.model_file = old.gmms, old.threshold, old.model_file
                        fresh.weight_mean, fresh.weight_std = old.weight_mean, old.weight_std
                        fresh.input_size, fresh.crop = old.input_size, old.crop
                    else:  # colour models and network learnt another prop
                        (folder / "model.onnx").unlink(missing_ok=True)
                        print(f"vrprop props build: {name}'s sections or blend shapes changed; its GMMs and "
                              "model were dropped (vrprop train makes new ones)", file=sys.stderr)
                except props.BundleError as e:
                    print(f"vrprop props build: replacing a defective bundle ({e})", file=sys.stderr)
            props.write(fresh)
            m = fresh.model
            print(f"{folder}: {len(m.vertices)} vertices, {len(m.faces)} triangles, "
                  f"{len(m.sections)} sections, blend shapes {m.blend_shape_names or 'none'}")
        return 0
    bad = 0
    for path in args.paths:
        try:
            b = props.load(path)
            print(f"{path}: ok ({b.name}, {len(b.model.vertices)} vertices, {b.model.n_weights} blend shapes, "
                  f"model {'trained' if b.model_file else 'not trained yet'}, GMMs {'fitted' if b.gmms else 'not fitted yet'})")
        except props.BundleError as e:
            print(f"{e}", file=sys.stderr)
            bad += 1
    return 1 if bad else 0
