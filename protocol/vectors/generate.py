#!/usr/bin/env python3
"""Writes the golden vectors of protocol v1.0 (see ../README.md) from an explicit byte layout.

This file is deliberately independent of every codec: it spells out offsets with struct, so a
codec that drifts from the spec disagrees with these files. Standard library only.
Run: python3 protocol/vectors/generate.py   (rewrites protocol/vectors/*.bin and *.json)
"""
from __future__ import annotations

import json
import math
import struct
import sys
from pathlib import Path

OUT = Path(__file__).resolve().parent
FRAMES = ["camera", "world"]
STATES = ["lost", "tracking", "predicted"]
TYPE_PROP_STATE, TYPE_FRAME_BUNDLE, TYPE_CAMERA_POSE = 1, 2, 3


def f32(x: float) -> float:
    """The double that an f32 field holding x decodes to."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def header(message_type: int, body: bytes, major: int = 1, minor: int = 0, magic: bytes = b"VRPM") -> bytes:
    return magic + struct.pack("<BBHI", major, minor, message_type, len(body))


def record(*, seq, capture, publish, pos, quat, conf, frame, state, prop_id, weights, extra=b"",
           weight_count=None, id_length=None) -> bytes:
    pid = prop_id.encode("ascii")
    n_w = len(weights) if weight_count is None else weight_count
    n_id = len(pid) if id_length is None else id_length
    fixed = struct.pack("<QQQ3f4ffBBBBHH", seq, capture, publish, *pos, *quat, conf,
                        frame, state, n_id, 0, n_w, 0)
    assert len(fixed) == 64
    return fixed + pid + struct.pack(f"<{len(weights)}f", *weights) + extra


def record_json(*, seq, capture, publish, pos, quat, conf, frame, state, prop_id, weights, **_):
    return {
        "sequence": seq, "capture_time_ns": capture, "publish_time_ns": publish,
        "prop_id": prop_id, "frame": FRAMES[frame], "tracking_state": STATES[state],
        "position": [f32(v) for v in pos], "orientation": [f32(v) for v in quat],
        "confidence": f32(conf), "weights": [f32(v) for v in weights],
    }


def bundle_body(records: list[bytes], count=None) -> bytes:
    body = struct.pack("<HH", len(records) if count is None else count, 0)
    for r in records:
        body += struct.pack("<I", len(r)) + r
    return body


def camera_body(*, seq, capture, publish, pos, quat, conf, state, extra=b"") -> bytes:
    b = struct.pack("<QQQ3f4ffB3x", seq, capture, publish, *pos, *quat, conf, state)
    assert len(b) == 60
    return b + extra


def camera_json(*, seq, capture, publish, pos, quat, conf, state, **_):
    return {"sequence": seq, "capture_time_ns": capture, "publish_time_ns": publish,
            "position": [f32(v) for v in pos], "orientation": [f32(v) for v in quat],
            "confidence": f32(conf), "tracking_state": STATES[state]}


def unit(q):
    n = math.sqrt(sum(v * v for v in q))
    return [v / n for v in q]


CUP = dict(seq=42, capture=1_765_000_000_123_456_789, publish=1_765_000_000_124_000_000,
           pos=[0.125, -0.0625, 0.6], quat=unit([0.1, -0.2, 0.3, 0.9]), conf=0.875,
           frame=1, state=1, prop_id="cup", weights=[])
PIZZA = dict(CUP, seq=7, prop_id="pizza", weights=[0.5, 0.25], frame=0)
SPONGE = dict(CUP, seq=8, prop_id="sponge-2_B", weights=[0.1, 0.9], state=2, conf=0.5)
LOST = dict(CUP, seq=9, prop_id="box", state=0, conf=0.0, quat=[0.0, 0.0, 0.0, 1.0], pos=[0.0, 0.0, 0.0])
MANY = dict(CUP, seq=2**64 - 1, capture=2**64 - 2, publish=2**64 - 1, prop_id="p" * 64,
            weights=[i / 1023 for i in range(1024)])
CAMERA = dict(seq=3, capture=1_765_000_000_100_000_000, publish=1_765_000_000_100_500_000,
              pos=[0.01, -0.35, -0.4], quat=unit([0.7, 0.0, 0.0, 0.7]), conf=1.0, state=1)


def valid_vectors():
    yield "prop_state_rigid", *_ps(CUP)
    yield "prop_state_two_weights_camera_frame", *_ps(PIZZA)
    yield "prop_state_predicted", *_ps(SPONGE)
    yield "prop_state_lost", *_ps(LOST)
    yield "prop_state_many_weights", *_ps(MANY)
    # A newer minor version with a field a 1.0 reader does not know: skipped, not an error.
    body = record(**PIZZA, extra=b"\x11\x22\x33\x44\x55")
    yield "prop_state_future_minor", header(TYPE_PROP_STATE, body, minor=7) + body, \
        {"type": "prop_state", "record": record_json(**PIZZA)}
    recs = [record(**CUP), record(**PIZZA), record(**LOST)]
    body = bundle_body(recs)
    yield "frame_bundle_three", header(TYPE_FRAME_BUNDLE, body) + body, \
        {"type": "frame_bundle", "records": [record_json(**r) for r in (CUP, PIZZA, LOST)]}
    body = bundle_body([])
    yield "frame_bundle_empty", header(TYPE_FRAME_BUNDLE, body) + body, {"type": "frame_bundle", "records": []}
    recs = [record(**CUP, extra=b"\xAA" * 8), record(**SPONGE)]
    body = bundle_body(recs) + b"\x01\x02"  # a future bundle-level field after the records
    yield "frame_bundle_future_minor", header(TYPE_FRAME_BUNDLE, body, minor=1) + body, \
        {"type": "frame_bundle", "records": [record_json(**CUP), record_json(**SPONGE)]}
    body = camera_body(**CAMERA)
    yield "camera_pose", header(TYPE_CAMERA_POSE, body) + body, {"type": "camera_pose", "pose": camera_json(**CAMERA)}


def _ps(r: dict):
    body = record(**r)
    return header(TYPE_PROP_STATE, body) + body, {"type": "prop_state", "record": record_json(**r)}


def invalid_vectors():
    good_body = record(**PIZZA)
    good = header(TYPE_PROP_STATE, good_body) + good_body
    yield "invalid_empty", b"", "truncated"
    yield "invalid_short_header", good[:11], "truncated"
    yield "invalid_truncated_body", good[:-3], "truncated"
    yield "invalid_trailing_bytes", good + b"\x00", "length_mismatch"
    yield "invalid_bad_magic", b"VRPX" + good[4:], "bad_magic"
    yield "invalid_future_major", good[:4] + b"\x02" + good[5:], "unsupported_version"
    yield "invalid_message_type", good[:6] + struct.pack("<H", 99) + good[8:], "unknown_message_type"
    short = good_body[:40]
    yield "invalid_record_shorter_than_fixed_part", header(TYPE_PROP_STATE, short) + short, "truncated"

    def ps(expect, **over):
        body = record(**dict(PIZZA, **{k: v for k, v in over.items() if k in PIZZA}),
                      **{k: v for k, v in over.items() if k not in PIZZA})
        return header(TYPE_PROP_STATE, body) + body, expect

    yield "invalid_weight_count_past_buffer", *ps("weights_out_of_bounds", weight_count=200)
    yield "invalid_too_many_weights", *ps("too_many", weight_count=1025)
    yield "invalid_nan_quaternion", *ps("non_finite", quat=[float("nan"), 0.0, 0.0, 1.0])
    yield "invalid_inf_position", *ps("non_finite", pos=[0.0, float("inf"), 0.5])
    yield "invalid_nan_weight", *ps("non_finite", weights=[0.5, float("nan")])
    yield "invalid_quaternion_not_unit", *ps("not_unit_quaternion", quat=[0.0, 0.0, 0.0, 0.5])
    yield "invalid_weight_above_one", *ps("out_of_range", weights=[0.5, 1.5])
    yield "invalid_negative_confidence", *ps("out_of_range", conf=-0.25)
    yield "invalid_frame_enum", *ps("invalid_enum", frame=2)
    yield "invalid_tracking_state_enum", *ps("invalid_enum", state=3)
    yield "invalid_empty_prop_id", *ps("invalid_prop_id", id_length=0, prop_id="")
    yield "invalid_prop_id_character", *ps("invalid_prop_id", prop_id="cup/../x")
    yield "invalid_prop_id_past_buffer", *ps("truncated", id_length=60, prop_id="pizza", weights=[])
    recs = [record(**CUP)]
    body = bundle_body(recs, count=2)
    yield "invalid_bundle_count_past_body", header(TYPE_FRAME_BUNDLE, body) + body, "truncated"
    body = bundle_body(recs)
    body = body[:4] + struct.pack("<I", len(recs[0]) + 100) + body[8:]
    yield "invalid_bundle_record_length_past_body", header(TYPE_FRAME_BUNDLE, body) + body, "truncated"
    body = bundle_body([record(**dict(CUP, quat=[0.0, 0.0, 0.0, 2.0]))])
    yield "invalid_bundle_bad_record", header(TYPE_FRAME_BUNDLE, body) + body, "not_unit_quaternion"
    body = struct.pack("<HH", 257, 0)
    yield "invalid_bundle_too_many", header(TYPE_FRAME_BUNDLE, body) + body, "too_many"
    body = camera_body(**CAMERA)[:50]
    yield "invalid_camera_pose_truncated", header(TYPE_CAMERA_POSE, body) + body, "truncated"
    body = camera_body(**dict(CAMERA, state=5))
    yield "invalid_camera_pose_state", header(TYPE_CAMERA_POSE, body) + body, "invalid_enum"

    def cam(expect, **over):
        body = camera_body(**dict(CAMERA, **over))
        return header(TYPE_CAMERA_POSE, body) + body, expect

    # Each of the camera pose's value rules (§5, 4), then several broken at once: the first check names it.
    yield "invalid_camera_pose_nan_position", *cam("non_finite", pos=[0.01, float("nan"), -0.4])
    yield "invalid_camera_pose_inf_orientation", *cam("non_finite", quat=[float("inf"), 0.0, 0.0, 1.0])
    yield "invalid_camera_pose_nan_confidence", *cam("non_finite", conf=float("nan"))
    yield "invalid_camera_pose_not_unit", *cam("not_unit_quaternion", quat=[0.0, 0.0, 0.0, 0.9])
    yield "invalid_camera_pose_confidence_above_one", *cam("out_of_range", conf=1.5)
    yield "invalid_camera_pose_negative_confidence", *cam("out_of_range", conf=-0.1)
    yield "invalid_camera_pose_order_state_before_values", *cam("invalid_enum", state=7, pos=[float("nan"), 0.0, 0.0])
    yield "invalid_camera_pose_order_non_finite_before_unit", *cam("non_finite", pos=[float("inf"), 0.0, 0.0],
                                                                    quat=[0.0, 0.0, 0.0, 0.5])
    yield "invalid_camera_pose_order_unit_before_range", *cam("not_unit_quaternion", quat=[0.0, 0.0, 0.0, 0.5], conf=2.0)
    yield "invalid_order_enum_before_values", *ps("invalid_enum", frame=9, weights=[0.5, float("nan")])
    yield "invalid_order_non_finite_before_range", *ps("non_finite", weights=[1.5, float("nan")])


def main(out: Path = OUT) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for old in list(out.glob("*.bin")) + list(out.glob("*.json")):
        old.unlink()
    n = 0
    for name, blob, message in valid_vectors():
        (out / f"{name}.bin").write_bytes(blob)
        (out / f"{name}.json").write_text(json.dumps({"valid": True, "message": message}, indent=1) + "\n")
        n += 1
    for name, blob, error in invalid_vectors():
        (out / f"{name}.bin").write_bytes(blob)
        (out / f"{name}.json").write_text(json.dumps({"valid": False, "error": error}) + "\n")
        n += 1
    print(f"wrote {n} vectors to {out}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else OUT)
