"""The messages of protocol v1 as plain dataclasses (protocol/README.md §2)."""
from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum


class Frame(IntEnum):
    CAMERA = 0  # OpenCV camera: x right, y down, z forward
    WORLD = 1   # ArUco board frame, origin at the board centre


class TrackingState(IntEnum):
    LOST = 0
    TRACKING = 1
    PREDICTED = 2


class MessageType(IntEnum):
    PROP_STATE = 1
    FRAME_BUNDLE = 2
    CAMERA_POSE = 3


@dataclass
class PropState:
    """One prop's pose and blend-shape weights for one camera frame."""

    prop_id: str
    sequence: int = 0
    capture_time_ns: int = 0
    publish_time_ns: int = 0
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)  # x, y, z, w
    confidence: float = 0.0
    frame: Frame = Frame.CAMERA
    tracking_state: TrackingState = TrackingState.LOST
    weights: list[float] = field(default_factory=list)


@dataclass
class FrameBundle:
    """Every prop of one frame in one message."""

    records: list[PropState] = field(default_factory=list)


@dataclass
class CameraPose:
    """The camera's pose in the world frame (T_world_camera)."""

    sequence: int = 0
    capture_time_ns: int = 0
    publish_time_ns: int = 0
    position: tuple[float, float, float] = (0.0, 0.0, 0.0)
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    confidence: float = 0.0
    tracking_state: TrackingState = TrackingState.LOST


Message = PropState | FrameBundle | CameraPose
