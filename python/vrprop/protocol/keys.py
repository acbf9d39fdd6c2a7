"""Key expressions of protocol v1 (protocol/README.md §1)."""
from __future__ import annotations

import re

ROOT = "vrprop"
NAME = re.compile(r"[A-Za-z0-9_-]{1,64}")


def _name(kind: str, value: str) -> str:
    if not NAME.fullmatch(value):
        raise ValueError(f"{kind} {value!r}: 1-64 characters from [A-Za-z0-9_-]")
    return value


def prop_state(rig: str, prop_id: str) -> str:
    return f"{ROOT}/{_name('rig', rig)}/prop/{_name('prop id', prop_id)}/state"


def frame_bundle(rig: str) -> str:
    return f"{ROOT}/{_name('rig', rig)}/frame"


def camera_pose(rig: str) -> str:
    return f"{ROOT}/{_name('rig', rig)}/camera/pose"


def liveliness(rig: str, prop_id: str) -> str:
    return f"{ROOT}/{_name('rig', rig)}/prop/{_name('prop id', prop_id)}"


def subscription(rig: str | None = None, prop_id: str | None = None) -> str:
    """What `vrprop listen` subscribes to: everything, one rig, or one prop of one rig."""
    if rig is None and prop_id is None:
        return f"{ROOT}/**"
    rig_part = "*" if rig is None else _name("rig", rig)
    if prop_id is None:
        return f"{ROOT}/{rig_part}/**"
    return f"{ROOT}/{rig_part}/prop/{_name('prop id', prop_id)}/state"
