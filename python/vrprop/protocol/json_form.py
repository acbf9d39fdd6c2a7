"""The JSON form of a decoded message: what the golden vectors store and `vrprop listen --json` prints."""
from __future__ import annotations

from typing import Any

from .messages import CameraPose, FrameBundle, Message, PropState


def record_dict(s: PropState) -> dict[str, Any]:
    return {
        "sequence": s.sequence, "capture_time_ns": s.capture_time_ns, "publish_time_ns": s.publish_time_ns,
        "prop_id": s.prop_id, "frame": s.frame.name.lower(), "tracking_state": s.tracking_state.name.lower(),
        "position": list(s.position), "orientation": list(s.orientation), "confidence": s.confidence,
        "weights": list(s.weights),
    }


def message_dict(m: Message) -> dict[str, Any]:
    if isinstance(m, PropState):
        return {"type": "prop_state", "record": record_dict(m)}
    if isinstance(m, FrameBundle):
        return {"type": "frame_bundle", "records": [record_dict(r) for r in m.records]}
    if isinstance(m, CameraPose):
        return {"type": "camera_pose", "pose": {
            "sequence": m.sequence, "capture_time_ns": m.capture_time_ns, "publish_time_ns": m.publish_time_ns,
            "position": list(m.position), "orientation": list(m.orientation), "confidence": m.confidence,
            "tracking_state": m.tracking_state.name.lower()}}
    raise TypeError(f"not a protocol message: {type(m).__name__}")
