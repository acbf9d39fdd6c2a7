"""Training datasets: sharded, resumable, deterministic by seed, generated on every core.

    <out>/dataset.json        what was asked for (prop, n, seed, shard size, crop) and the shards' status
    <out>/shard-NNNNN.npz     crops + ground truth of samples [N * shard_size, (N + 1) * shard_size)
    <out>/preview.png         a contact sheet of the first samples (with --preview)

A shard's samples depend only on (seed, shard index), so any number of workers, interrupted and
resumed any number of times, writes the same files. A shard is written to a temporary name and
renamed, so a file that exists is complete.
"""
from __future__ import annotations

import json
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from ..props import bundle as bundle_io
from ..track.crop import CropRule
from .camera import Intrinsics

FORMAT = "vrprop-dataset"
FORMAT_VERSION = 1


@dataclass(frozen=True)
class DatasetSpec:
    prop: str              # bundle folder
    n: int
    seed: int = 0
    shard_size: int = 500
    crop: CropRule = CropRule()  # the square around the centroid (the bundle's)
    store_size: int = 96  # stored crops are store_size x store_size (the network input)
    depth_noise: bool = True

    @property
    def shards(self) -> int:
        return (self.n + self.shard_size - 1) // self.shard_size


class DatasetError(ValueError):
    pass


def shard_path(out: Path, i: int) -> Path:
    return out / f"shard-{i:05d}.npz"


def _render_shard(spec: DatasetSpec, index: int, out: str) -> tuple[int, int, float]:
    """Worker: renders shard `index` and writes it atomically. Returns (index, samples, seconds)."""
    # Imported here: the renderer (Mesa's LLVM) must never load into a process that imports torch's
    # triton (its own LLVM), which crashes; loading a dataset for training needs neither.
    from .backgrounds import BackgroundPool
    from .samples import CropSampler, SampleConfig
    t0 = time.monotonic()
    bundle = bundle_io.load(spec.prop)
    intr = Intrinsics()
    gen = CropSampler(bundle.model, spec.crop, spec.store_size, intr, SampleConfig(depth_noise=spec.depth_noise))
    rng = np.random.default_rng([spec.seed, index])
    pool = BackgroundPool(rng, intr.height, intr.width, size=24)
    start, stop = index * spec.shard_size, min((index + 1) * spec.shard_size, spec.n)
    s, n_w = spec.store_size, bundle.model.n_weights
    arrays = {"rgb": np.zeros((stop - start, s, s, 3), np.uint8), "labels": np.zeros((stop - start, s, s), np.uint8),
              "depth": np.zeros((stop - start, s, s), np.float16), "R": np.zeros((stop - start, 3, 3), np.float32),
              "t": np.zeros((stop - start, 3), np.float32), "weights": np.zeros((stop - start, n_w), np.float32),
              "centroid": np.zeros((stop - start, 2), np.float32), "crop_box": np.zeros((stop - start, 3), np.int32)}
    try:
        for j in range(stop - start):
            sample = gen.sample(rng, pool)
            arrays["rgb"][j], arrays["labels"][j], arrays["depth"][j] = sample.rgb, sample.labels, sample.depth
            arrays["R"][j], arrays["t"][j], arrays["weights"][j] = sample.R, sample.t, sample.weights
            arrays["centroid"][j], arrays["crop_box"][j] = sample.centroid, sample.box
    finally:
        gen.close()
    final = shard_path(Path(out), index)
    tmp = final.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, **arrays)
    os.replace(tmp, final)
    return index, stop - start, time.monotonic() - t0


def _manifest(spec: DatasetSpec, out: Path) -> dict:
    b = bundle_io.load(spec.prop)
    return {"format": FORMAT, "format_version": FORMAT_VERSION, "spec": {**asdict(spec), "crop": spec.crop.to_json()},
            "prop_name": b.name, "blend_shapes": b.model.blend_shape_names, "intrinsics": Intrinsics().to_dict(),
            "shards": spec.shards}


def generate(spec: DatasetSpec, out: Path, workers: int | None = None, progress=None) -> dict:
    """Renders the missing shards of a dataset; returns the manifest. `progress(done, total, rate)`
    is called as shards complete, with the samples/s of this run."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    manifest_path = out / "dataset.json"
    manifest = _manifest(spec, out)
    if manifest_path.exists():
        old = json.loads(manifest_path.read_text())
        if old.get("spec") != manifest["spec"]:
            raise DatasetError(f"{out} holds a dataset made with other settings ({old.get('spec')}); "
                               "use another --out, or delete it to start again")
    manifest_path.write_text(json.dumps(manifest, indent=1) + "\n")
    for stale in out.glob("*.tmp.npz"):  # left by an interrupted run
        stale.unlink()
    todo = [i for i in range(spec.shards) if not shard_path(out, i).exists()]
    done = spec.n - sum(min(spec.shard_size, spec.n - i * spec.shard_size) for i in todo)
    t0, made = time.monotonic(), 0
    if progress:
        progress(done, spec.n, 0.0)
    workers = workers or os.cpu_count() or 1
    with ProcessPoolExecutor(max_workers=min(workers, max(1, len(todo))), mp_context=get_context("spawn")) as ex:
        futures = [ex.submit(_render_shard, spec, i, str(out)) for i in todo]
        for f in as_completed(futures):
            _, count, _ = f.result()
            done += count
            made += count
            if progress:
                progress(done, spec.n, made / (time.monotonic() - t0))
    return manifest


def crop_rule(manifest: dict) -> CropRule:
    """The crop rule a dataset was rendered with."""
    try:
        return CropRule.from_json(manifest["spec"]["crop"])
    except KeyError:
        raise DatasetError("dataset.json: spec.crop missing (made by an older vrprop); render the dataset again") from None
    except ValueError as e:
        raise DatasetError(f"dataset.json: spec.crop: {e}") from None


def load(out: Path) -> tuple[dict, dict[str, np.ndarray]]:
    """All shards of a complete dataset, concatenated. DatasetError names a missing or bad shard."""
    out = Path(out)
    try:
        manifest = json.loads((out / "dataset.json").read_text())
    except FileNotFoundError:
        raise DatasetError(f"{out}/dataset.json: missing (not a dataset folder)") from None
    parts = []
    for i in range(manifest["shards"]):
        p = shard_path(out, i)
        if not p.exists():
            raise DatasetError(f"{p}: missing; run `vrprop synth dataset` again with the same settings to finish it")
        try:
            with np.load(p) as z:
                parts.append({k: z[k] for k in z.files})
        except Exception as e:
            raise DatasetError(f"{p}: unreadable ({e}); delete it and resume generation") from None
    return manifest, {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
