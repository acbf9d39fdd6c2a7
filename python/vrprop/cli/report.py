"""`vrprop report`: what a tracking run delivered, against the sequence's ground truth.

Reads a sequence (sequence.json with ground truth), what `vrprop-track` wrote (results.json: the
frames it tracked, when each was captured) and what a subscriber received (`vrprop listen
--record`: every message with its receive time), and writes into OUT: report.md (RMS vertex error
per prop, fps, capture->receipt latency, messages lost), errors.png and latency.png (plots over
the frames), contact_sheet.jpg and tracking.gif (frames with the received poses drawn as mesh
outlines, placed by the received camera pose). Scores are of the received poses: what a client got.
"""
from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from .. import props

SHEET_FRAMES = 8          # frames on the contact sheet, evenly spaced
GIF_WIDTH = 424           # half the D435's width: the GIF stays a few MB
GIF_FPS = 10
JPEG_QUALITY = 85


def add_parser(sub) -> None:
    p = sub.add_parser("report", help="score a tracking run's received poses against a sequence's ground truth",
                       description="Scores what a subscriber received from vrprop-track against the sequence's ground "
                                   "truth and writes report.md, plots, a contact sheet and a GIF.")
    p.add_argument("sequence", help="the sequence folder vrprop-track read")
    p.add_argument("--results", required=True, help="vrprop-track's results.json")
    p.add_argument("--received", required=True, help="the messages a subscriber received (vrprop listen --record)")
    p.add_argument("--out", required=True, help="folder for report.md and the pictures")


def matrix(pose: dict) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(pose["orientation"]).as_matrix()
    T[:3, 3] = pose["position"]
    return T


@dataclass
class Received:
    """What arrived, by the frame (capture time) it belongs to."""
    props: dict[str, dict[int, dict]] = field(default_factory=dict)   # prop -> capture ns -> record
    cameras: dict[int, dict] = field(default_factory=dict)            # capture ns -> camera pose
    bundles: int = 0
    latency_ms: dict[str, list[float]] = field(default_factory=dict)  # per prop (state messages) and "camera"
    decode_errors: int = 0
    summary: dict = field(default_factory=dict)


def read_received(path: Path) -> Received:
    got = Received()
    for n, line in enumerate(path.read_text().splitlines(), 1):
        try:
            item = json.loads(line)
        except json.JSONDecodeError as e:
            raise ValueError(f"{path}:{n}: not JSON ({e.msg}): the recording is damaged") from None
        if "summary" in item:
            got.summary = item["summary"]
            continue
        if "error" in item:
            got.decode_errors += 1
            continue
        m, received = item["message"], item["received_ns"]
        if m["type"] == "prop_state":
            r = m["record"]
            got.props.setdefault(r["prop_id"], {})[r["capture_time_ns"]] = r
            got.latency_ms.setdefault(r["prop_id"], []).append((received - r["capture_time_ns"]) / 1e6)
        elif m["type"] == "frame_bundle":
            got.bundles += 1
        elif m["type"] == "camera_pose":
            got.cameras[m["pose"]["capture_time_ns"]] = m["pose"]
            got.latency_ms.setdefault("camera", []).append((received - m["pose"]["capture_time_ns"]) / 1e6)
    return got


def received_pose(record: dict | None):
    """(R, t, weights) of a received prop record in the world frame (measured or predicted: what a
    client shows), or None when lost or absent."""
    if record is None or record["tracking_state"] == "lost":
        return None
    T = matrix(record)
    return T[:3, :3], T[:3, 3], np.asarray(record["weights"], np.float32)


def to_camera(pose_world, T_world_camera: np.ndarray):
    if pose_world is None:
        return None
    R, t, w = pose_world
    T_cw = np.linalg.inv(T_world_camera)
    return T_cw[:3, :3] @ R, T_cw[:3, :3] @ t + T_cw[:3, 3], w


def percentile(values, q) -> float | None:
    return float(np.percentile(values, q)) if len(values) else None


def run(args: argparse.Namespace) -> int:
    try:
        return _report(Path(args.sequence), Path(args.results), Path(args.received), Path(args.out))
    except (OSError, ValueError, KeyError) as e:
        print(f"vrprop report: {e}", file=sys.stderr)
        return 2


def _report(seq: Path, results_path: Path, received_path: Path, out: Path) -> int:
    from ..learn.egocentric import MIN_VISIBLE_PIXELS, PropRun, score, summarise
    from ..synth.camera import Intrinsics
    doc = json.loads((seq / "sequence.json").read_text())
    results = json.loads(results_path.read_text())
    got = read_received(received_path)
    k = Intrinsics(**doc["intrinsics"])
    bundles = [props.load(seq / p["bundle"]) for p in doc["props"]]
    names = [b.name for b in bundles]
    truth = {f["index"]: f for f in doc["frames"]}
    out.mkdir(parents=True, exist_ok=True)

    runs = {n: PropRun() for n in names}
    errors = {n: {"frame": [], "position_cm": [], "rotation_deg": [], "weight_mae": []} for n in names}
    pictures = []
    for f in results["frames"]:
        gt, capture = truth[f["index"]], f["capture_time_ns"]
        camera = got.cameras.get(capture)
        poses = {}
        for b in bundles:
            pose = received_pose(got.props.get(b.name, {}).get(capture))
            poses[b.name] = pose
            g = gt["props"][b.name]
            if g["visible_pixels"] < MIN_VISIBLE_PIXELS:
                continue
            T_wp = matrix(g)
            scored = score(b, pose, T_wp, np.asarray(g["weights"], np.float32))
            runs[b.name].frames.append(scored)
            if pose is not None:
                e = errors[b.name]
                e["frame"].append(f["index"])
                e["position_cm"].append(100 * float(np.linalg.norm(pose[1] - T_wp[:3, 3])))
                e["rotation_deg"].append(scored.rotation_deg)
                e["weight_mae"].append(scored.weight_mae)
        pictures.append((f["index"], gt, camera, poses))

    summaries = {n: summarise([runs[n]]) for n in names}
    _plot_errors(errors, out / "errors.png")
    _plot_latency(got, out / "latency.png")
    _pictures(seq, pictures, bundles, k, out)
    _write_markdown(out / "report.md", seq, results, got, summaries, names)
    print((out / "report.md").read_text())
    return 0


def _frame_rgb(seq: Path, gt: dict) -> np.ndarray:
    return np.ascontiguousarray(cv2.imread(str(seq / gt["color"]))[..., ::-1])


def _drawn(seq: Path, item, bundles, k) -> np.ndarray:
    index, gt, camera, poses = item
    from .evaluate_egocentric import outline_props
    img = _frame_rgb(seq, gt)
    if camera is not None:
        T_wc = matrix(camera)
        img = outline_props(img, bundles, [to_camera(poses[b.name], T_wc) for b in bundles], k)
    cv2.putText(img, f"frame {index}", (8, 24), cv2.FONT_HERSHEY_SIMPLEX, 0.7, (255, 255, 255), 2, cv2.LINE_AA)
    return img


def _pictures(seq: Path, pictures, bundles, k, out: Path) -> None:
    import imageio.v2 as imageio
    from ..synth.contact_sheet import contact_sheet
    if not pictures:
        return
    chosen = np.linspace(0, len(pictures) - 1, min(SHEET_FRAMES, len(pictures))).round().astype(int)
    sheet = contact_sheet([_drawn(seq, pictures[i], bundles, k) for i in chosen], cols=4, thumb_width=424)
    cv2.imwrite(str(out / "contact_sheet.jpg"), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
    frames = []
    for item in pictures:
        img = _drawn(seq, item, bundles, k)
        h = round(img.shape[0] * GIF_WIDTH / img.shape[1])
        frames.append(cv2.resize(img, (GIF_WIDTH, h), interpolation=cv2.INTER_AREA))
    imageio.mimsave(out / "tracking.gif", frames, duration=1000 / GIF_FPS, loop=0)


def _plot_errors(errors: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for name, e in errors.items():
        for ax, key in zip(axes, ("position_cm", "rotation_deg", "weight_mae")):
            ax.plot(e["frame"], e[key], ".-", label=name, markersize=3)
    for ax, label in zip(axes, ("position error (cm)", "rotation error (deg)", "weight error (MAE)")):
        ax.set_ylabel(label)
        ax.set_yscale("symlog", linthresh=0.1 if "MAE" not in label else 0.01)
        ax.grid(alpha=0.3)
    axes[0].legend()
    axes[-1].set_xlabel("frame")
    fig.suptitle("received poses against the ground truth")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _plot_latency(got: Received, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.2))
    for name, values in got.latency_ms.items():
        a.plot(values, ".", markersize=3, label=name)
        b.hist(values, bins=30, alpha=0.5, label=name)
    a.set_xlabel("message")
    a.set_ylabel("capture -> receipt (ms)")
    b.set_xlabel("capture -> receipt (ms)")
    a.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _fmt(v, digits=3) -> str:
    return "-" if v is None else f"{v:.{digits}f}"


def _write_markdown(path: Path, seq: Path, results: dict, got: Received, summaries: dict, names: list[str]) -> None:
    s = results["summary"]
    frames = len(results["frames"])
    lines = [
        "# Tracking demo report", "",
        f"Sequence `{seq}`: {frames} frames tracked by `vrprop-track` in {s['seconds']:.1f} s "
        f"(**{s['fps']:.2f} fps**), {s['frames_skipped']} skipped; every message received by `vrprop listen` over zenoh.",
        "Errors are of the poses the subscriber received (world frame), against the sequence's ground truth; "
        "frames showing fewer than 300 pixels of a prop are not scored.", "",
        "| prop | frames scored | tracked | RMS vertex error mean (cm) | median | p95 | rotation mean (deg) | weight MAE | over 2 cm or lost |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for n in names:
        m = summaries[n]
        lines.append(f"| {n} | {m['frames']} | {m['tracked']} | {_fmt(m['rms_cm_mean'])} | {_fmt(m['rms_cm_median'])} | "
                     f"{_fmt(m['rms_cm_p95'])} | {_fmt(m['rotation_deg_mean'], 1)} | {_fmt(m['weight_mae'])} | "
                     f"{100 * m['catastrophic']:.1f} % |" if m["frames"] else f"| {n} | 0 | - | - | - | - | - | - | - |")
    lines += ["", "| messages | expected | received | lost |", "|---|---:|---:|---:|"]
    for n in names:
        received = len(got.props.get(n, {}))
        lines.append(f"| `prop/{n}/state` | {frames} | {received} | {frames - received} |")
    lines.append(f"| `frame` (bundles) | {frames} | {got.bundles} | {frames - got.bundles} |")
    lines.append(f"| `camera` | {frames} | {len(got.cameras)} | {frames - len(got.cameras)} |")
    lines += ["", f"Decode errors: {got.decode_errors}.", "",
              "| capture -> receipt latency | messages | median (ms) | p99 (ms) |", "|---|---:|---:|---:|"]
    for name, values in got.latency_ms.items():
        lines.append(f"| {name} | {len(values)} | {_fmt(percentile(values, 50), 2)} | {_fmt(percentile(values, 99), 2)} |")
    lines += ["", "The capture time is stamped when a frame is handed to the tracker, so the latency includes the "
              "tracking itself (one frame's work) and the transport.", "",
              "![contact sheet](contact_sheet.jpg)", "", "![errors](errors.png)", "", "![latency](latency.png)", "",
              "[tracking.gif](tracking.gif): every frame.", ""]
    path.write_text("\n".join(lines))
