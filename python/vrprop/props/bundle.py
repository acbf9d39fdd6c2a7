"""Prop bundles: the unit a user adds (a folder the native tracker, C# and Python all load).

    samples/props/<name>/prop.json   what the prop is and how to track it
    samples/props/<name>/mesh.glb    neutral mesh + morph targets (see gltf.py)
    samples/props/<name>/model.onnx  the trained network (once trained)

`load(path)` validates everything and fails with a BundleError naming the file and the field.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..track.crop import CropRule
from ..segment.gmm import SectionGMM
from .gltf import read_glb, write_glb
from .model import PropModel

FORMAT = "vrprop-prop"
FORMAT_VERSION = 1
NAME_CHARS = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-")


class BundleError(ValueError):
    """A defective bundle; the message starts with the file and the field."""


@dataclass
class Bundle:
    path: Path
    model: PropModel
    weight_mean: np.ndarray             # (n,) to un-standardise the network's weights
    weight_std: np.ndarray              # (n,)
    input_size: int = 96                # network input, pixels (samples/docs/training.md: why 96)
    crop: CropRule = CropRule()         # the square around the centroid in the frame
    threshold: float = 2.0              # Mahalanobis distance below which a pixel joins a section
    gmms: list[SectionGMM] | None = None  # one per section, once fitted
    model_file: str | None = None       # "model.onnx", once trained
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.model.name

    @property
    def palette(self) -> np.ndarray:
        """(sections, 3) uint8: each section's colour as the network sees it flattened."""
        return np.array([[round(c * 255) for c in s.color] for s in self.model.sections], np.uint8)

    def require_gmms(self) -> list[SectionGMM]:
        """The fitted section GMMs; BundleError while there are none."""
        if self.gmms is None:
            raise BundleError(f"{self.path}: segmentation.gmm is not fitted yet (vrprop train fits it)")
        return self.gmms

    def to_json(self) -> dict[str, Any]:
        m = self.model
        out = {
            "format": FORMAT, "format_version": FORMAT_VERSION, "name": m.name, "units": "metres",
            "mesh": "mesh.glb", "model": self.model_file,
            "dimensions_m": [round(float(x), 6) for x in m.dimensions()],
            "sections": [{"name": s.name, "color": [round(float(c), 6) for c in s.color]} for s in m.sections],
            "blend_shapes": list(m.blend_shape_names),
            "weights": {"mean": self.weight_mean.tolist(), "std": self.weight_std.tolist()},
            "network": {"input_size": self.input_size, "crop": self.crop.to_json()},
            "segmentation": {"threshold": self.threshold, "gmm": None if self.gmms is None else [
                {"section": s.name, "weights": g.weights.tolist(), "means": g.means.tolist(),
                 "covariances": g.covariances.tolist()} for s, g in zip(m.sections, self.gmms)]},
        }
        out.update(self.extra)
        return out


def new_bundle(model: PropModel, path: Path) -> Bundle:
    """A bundle for a freshly modelled prop: weights U(0,1) standardised with their exact moments."""
    n = model.n_weights
    return Bundle(path, model, np.full(n, 0.5), np.full(n, 1 / math.sqrt(12)))


def write(bundle: Bundle, path: Path | None = None) -> Path:
    """Writes prop.json and mesh.glb (leaves model.onnx alone). Returns the folder."""
    folder = Path(path or bundle.path)
    folder.mkdir(parents=True, exist_ok=True)
    write_glb(bundle.model, folder / "mesh.glb")
    tmp = folder / "prop.json.tmp"
    tmp.write_text(json.dumps(bundle.to_json(), indent=1) + "\n")
    tmp.replace(folder / "prop.json")  # never a half-written prop.json
    bundle.path = folder
    return folder


# ---- loading ------------------------------------------------------------------------------------

class _Fields:
    """Typed access to prop.json with errors that name the file and the field."""

    def __init__(self, file: Path, data: Any):
        self.file, self.data = file, data

    def fail(self, where: str, problem: str):
        raise BundleError(f"{self.file}: {where}: {problem}")

    def get(self, obj: dict, key: str, where: str, kind, required: bool = True):
        if not isinstance(obj, dict):
            self.fail(where, "must be an object")
        if key not in obj or obj[key] is None:
            if required:
                self.fail(f"{where}{key}", "missing")
            return None
        v = obj[key]
        if kind is float and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        if not isinstance(v, kind) or isinstance(v, bool) and kind is not bool:
            self.fail(f"{where}{key}", f"must be {getattr(kind, '__name__', kind)}, got {type(v).__name__}")
        return v

    def array(self, value: Any, where: str, shape: tuple) -> np.ndarray:
        try:
            a = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            self.fail(where, "must be an array of numbers")
        if a.shape != shape:
            self.fail(where, f"must have shape {shape}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            self.fail(where, "contains NaN or infinity")
        return a


def load(path: str | Path) -> Bundle:
    """Loads and validates a bundle folder (or its prop.json)."""
    path = Path(path)
    folder = path.parent if path.name == "prop.json" else path
    file = folder / "prop.json"
    try:
        data = json.loads(file.read_text())
    except FileNotFoundError:
        raise BundleError(f"{file}: missing (a prop bundle is a folder with prop.json and mesh.glb)") from None
    except json.JSONDecodeError as e:
        raise BundleError(f"{file}: not valid JSON: {e}") from None
    f = _Fields(file, data)
    if f.get(data, "format", "", str) != FORMAT:
        f.fail("format", f"must be {FORMAT!r}")
    if f.get(data, "format_version", "", int) > FORMAT_VERSION:
        f.fail("format_version", f"{data['format_version']} is newer than this reader ({FORMAT_VERSION})")
    name = f.get(data, "name", "", str)
    if not name or set(name) - NAME_CHARS or len(name) > 64:
        f.fail("name", "1-64 characters from [A-Za-z0-9_-] (it becomes the protocol's prop id)")
    if f.get(data, "units", "", str) != "metres":
        f.fail("units", "must be 'metres'")

    sections = f.get(data, "sections", "", list)
    if not sections:
        f.fail("sections", "at least one section")
    for i, s in enumerate(sections):
        f.get(s, "name", f"sections[{i}].", str)
        color = f.array(f.get(s, "color", f"sections[{i}].", list), f"sections[{i}].color", (3,))
        if np.any(color < 0) or np.any(color > 1):
            f.fail(f"sections[{i}].color", "components must be in 0-1")
    blend_shapes = f.get(data, "blend_shapes", "", list)
    if len(set(blend_shapes)) != len(blend_shapes) or not all(isinstance(b, str) and b for b in blend_shapes):
        f.fail("blend_shapes", "must be distinct non-empty names")
    n = len(blend_shapes)
    weights = f.get(data, "weights", "", dict)
    mean = f.array(f.get(weights, "mean", "weights.", list), "weights.mean", (n,))
    std = f.array(f.get(weights, "std", "weights.", list), "weights.std", (n,))
    if np.any(std <= 0):
        f.fail("weights.std", "must be positive")
    network = f.get(data, "network", "", dict)
    input_size = f.get(network, "input_size", "network.", int)
    if not 16 <= input_size <= 1024:
        f.fail("network.input_size", "must be 16-1024 pixels")
    raw_crop = f.get(network, "crop", "network.", dict)
    try:
        crop = CropRule.from_json(raw_crop)
    except ValueError as e:
        f.fail("network.crop", str(e))
    seg = f.get(data, "segmentation", "", dict)
    threshold = f.get(seg, "threshold", "segmentation.", float)
    if not threshold > 0:
        f.fail("segmentation.threshold", "must be positive")
    gmms = None
    raw_gmms = f.get(seg, "gmm", "segmentation.", list, required=False)
    if raw_gmms is not None:
        if len(raw_gmms) != len(sections):
            f.fail("segmentation.gmm", f"one mixture per section ({len(sections)}), got {len(raw_gmms)}")
        gmms = []
        for i, gm in enumerate(raw_gmms):
            raw_w = f.get(gm, "weights", f"segmentation.gmm[{i}].", list)
            w = f.array(raw_w, f"segmentation.gmm[{i}].weights", (len(raw_w),))
            k = len(w)
            if k < 1:
                f.fail(f"segmentation.gmm[{i}].weights", "at least one component")
            means = f.array(gm.get("means"), f"segmentation.gmm[{i}].means", (k, 3))
            cov = f.array(gm.get("covariances"), f"segmentation.gmm[{i}].covariances", (k, 3, 3))
            if np.any(np.linalg.eigvalsh(cov) <= 0):
                f.fail(f"segmentation.gmm[{i}].covariances", "must be positive definite")
            gmms.append(SectionGMM(w, means, cov))

    mesh_name = f.get(data, "mesh", "", str)
    mesh_file = folder / mesh_name
    if not mesh_file.exists():
        raise BundleError(f"{mesh_file}: missing (named by {file}: mesh)")
    try:
        model = read_glb(mesh_file, name)
    except ValueError as e:
        raise BundleError(str(e)) from None
    if [s.name for s in model.sections] != [s["name"] for s in sections]:
        raise BundleError(f"{mesh_file}: materials {[s.name for s in model.sections]} do not match "
                          f"{file}: sections {[s['name'] for s in sections]}")
    if model.blend_shape_names != blend_shapes:
        raise BundleError(f"{mesh_file}: morph targets {model.blend_shape_names} do not match {file}: blend_shapes {blend_shapes}")
    if not np.all(np.isfinite(model.vertices)) or not np.all(np.isfinite(model.blend_shapes)):
        raise BundleError(f"{mesh_file}: vertices or morph targets contain NaN or infinity")
    for s, sec in zip(model.sections, sections):
        s.color = tuple(float(c) for c in sec["color"])
    model_file = f.get(data, "model", "", str, required=False)
    if model_file is not None and not (folder / model_file).exists():
        raise BundleError(f"{folder / model_file}: missing (named by {file}: model)")
    known = {"format", "format_version", "name", "units", "mesh", "model", "dimensions_m", "sections", "blend_shapes",
             "weights", "network", "segmentation"}
    return Bundle(folder, model, mean, std, input_size, crop, threshold, gmms, model_file,
                  {k: v for k, v in data.items() if k not in known})
