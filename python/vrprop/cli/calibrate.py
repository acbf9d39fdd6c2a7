"""`vrprop calibrate hand-eye`: the headset-to-camera extrinsic for the tracker's headset poses.

Input: pairs of the headset's pose in its world and the board's pose in the camera, taken at the
same instants while the board lies still and the headset turns about different axes. Either a
pairs file (format vrprop-hand-eye-pairs 1: pairs[] of {headset, board}, each {position,
orientation}; board = T_camera_board) or a sequence whose sequence.json gives frames[].headset_pose
(T_world_headset), in which case the board is detected in each frame. Output: extrinsic.json
(format vrprop-extrinsic 1: headset_to_camera {position, orientation} = T_headset_camera, what
vrp_tracker_options.headset_to_camera and `vrprop-track --headset-extrinsic` take) and the
residual: how far apart the pairs put the board.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import cv2
import numpy as np

from ..track.geometry import pose_from_json, pose_to_json
from ..track.hand_eye import METHODS, calibrate_hand_eye

PAIRS_FORMAT, EXTRINSIC_FORMAT = "vrprop-hand-eye-pairs", "vrprop-extrinsic"


def add_parser(sub) -> None:
    p = sub.add_parser("calibrate", help="calibrations: hand-eye (headset to camera)",
                       description="Calibrations the tracker needs beyond the camera's intrinsics.")
    kinds = p.add_subparsers(dest="kind", metavar="KIND", required=True)
    h = kinds.add_parser("hand-eye", help="the camera's fixed pose on a headset, from (headset pose, board pose) pairs",
                         description=__doc__.split("\n\n", 1)[1])
    source = h.add_mutually_exclusive_group(required=True)
    source.add_argument("--pairs", type=Path, help="a vrprop-hand-eye-pairs JSON file")
    source.add_argument("--sequence", type=Path, help="a sequence folder whose frames carry headset_pose")
    h.add_argument("--method", choices=sorted(METHODS), default="park", help="OpenCV's hand-eye method (default park)")
    h.add_argument("--out", type=Path, default=Path("extrinsic.json"), help="where the extrinsic goes (default extrinsic.json)")


def read_pairs(path: Path) -> tuple[list[np.ndarray], list[np.ndarray]]:
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise ValueError(f"{path}: missing") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not valid JSON: {e}") from None
    if not isinstance(data, dict) or data.get("format") != PAIRS_FORMAT:
        raise ValueError(f"{path}: format must be {PAIRS_FORMAT!r}")
    pairs = data.get("pairs")
    if not isinstance(pairs, list):
        raise ValueError(f"{path}: pairs must be an array")
    heads, boards = [], []
    for i, pair in enumerate(pairs):
        if not isinstance(pair, dict):
            raise ValueError(f"{path}: pairs[{i}] must be an object")
        heads.append(pose_from_json(pair.get("headset"), f"{path}: pairs[{i}].headset"))
        boards.append(pose_from_json(pair.get("board"), f"{path}: pairs[{i}].board"))
    return heads, boards


def pairs_from_sequence(folder: Path) -> tuple[list[np.ndarray], list[np.ndarray], int]:
    """Headset poses from sequence.json, board poses from the frames; also the frames without a board."""
    from ..synth.camera import Intrinsics
    from ..track.localisation import BoardSpec, Localiser

    file = folder / "sequence.json"
    try:
        doc = json.loads(file.read_text())
        localiser = Localiser(BoardSpec(**doc["board"]), Intrinsics(**doc["intrinsics"]))
        frames = doc["frames"]
    except FileNotFoundError:
        raise ValueError(f"{file}: missing") from None
    except (json.JSONDecodeError, KeyError, TypeError) as e:
        raise ValueError(f"{file}: not a sequence with a board ({e})") from None
    heads, boards, missed = [], [], 0
    for i, frame in enumerate(frames):
        if "headset_pose" not in frame:
            raise ValueError(f"{file}: frames[{i}] has no headset_pose")
        bgr = cv2.imread(str(folder / frame["color"]), cv2.IMREAD_COLOR)
        if bgr is None:
            raise ValueError(f"{folder / frame['color']}: missing or not an image")
        rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        estimate = localiser(rgb)
        if not estimate.found:
            missed += 1
            continue
        heads.append(pose_from_json(frame["headset_pose"], f"{file}: frames[{i}].headset_pose"))
        boards.append(np.linalg.inv(estimate.T_world_camera))   # the board (world) frame seen from the camera
    return heads, boards, missed


def run(args) -> int:
    try:
        if args.pairs is not None:
            heads, boards = read_pairs(args.pairs)
            missed = 0
        else:
            heads, boards, missed = pairs_from_sequence(args.sequence)
        result = calibrate_hand_eye(heads, boards, args.method)
    except ValueError as e:
        print(f"vrprop calibrate hand-eye: {e}", file=sys.stderr)
        return 2
    out = {"format": EXTRINSIC_FORMAT, "format_version": 1, "headset_to_camera": pose_to_json(result.T_headset_camera),
           "method": args.method, "pairs": result.pairs, "frames_without_board": missed,
           "residual_mm": round(result.residual_mm, 3), "residual_deg": round(result.residual_deg, 4),
           "largest_turn_deg": round(result.largest_turn_deg, 2)}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1) + "\n")
    t = out["headset_to_camera"]["position"]
    print(f"headset -> camera: position ({t[0]:.4f}, {t[1]:.4f}, {t[2]:.4f}) m, from {result.pairs} pairs "
          f"(largest turn {result.largest_turn_deg:.0f} deg); the pairs agree on the board to {result.residual_mm:.2f} mm RMS, "
          f"{result.residual_deg:.3f} deg; written to {args.out}")
    return 0
