"""Rotations shared by the tracking stages, the training data and the evaluation.

The network predicts a prop's rotation relative to the ray through the crop's centre
(allocentric): a crop hides where the prop sits in the frame, so an egocentric target would leave
an error floor. R_camera = R_ray @ R_allocentric, where R_ray turns the camera's z axis onto that
ray; training builds its targets with the same function the tracker converts back with.
"""
from __future__ import annotations

import numpy as np

from ..protocol.codec import QUATERNION_TOLERANCE


def ray_rotation(u: np.ndarray, v: np.ndarray, fx: float, fy: float, cx: float, cy: float) -> np.ndarray:
    """(N,) pixel coordinates -> (N, 3, 3) rotations taking (0, 0, 1) to the unit ray through (u, v)."""
    d = np.stack([(np.asarray(u) - cx) / fx, (np.asarray(v) - cy) / fy, np.ones_like(u, dtype=np.float64)], -1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    axis = np.stack([-d[..., 1], d[..., 0], np.zeros_like(d[..., 0])], -1)  # z x d
    s = np.linalg.norm(axis, axis=-1)
    c = d[..., 2]
    k = np.where(s[..., None] > 1e-12, axis / np.maximum(s, 1e-12)[..., None], np.array([1.0, 0, 0]))
    K = np.zeros(k.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -k[..., 2], k[..., 1], -k[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = k[..., 2], -k[..., 1], k[..., 0]
    eye = np.broadcast_to(np.eye(3), K.shape)
    return eye + s[..., None, None] * K + (1 - c)[..., None, None] * (K @ K)


def crop_centre(box: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Frame pixel coordinates of the centre of crop boxes (N, 3) = (u0, v0, side)."""
    box = np.asarray(box, np.float64)
    return box[:, 0] + box[:, 2] / 2 - 0.5, box[:, 1] + box[:, 2] / 2 - 0.5


def project_so3(m: np.ndarray) -> np.ndarray:
    """The rotation nearest (Frobenius) to a 3x3 matrix (9 entries, row-major)."""
    u, _, vt = np.linalg.svd(np.asarray(m, np.float64).reshape(3, 3))
    d = np.sign(np.linalg.det(u @ vt))
    return u @ np.diag([1, 1, d]) @ vt


def rotation_deg(a: np.ndarray, b: np.ndarray) -> float:
    """The angle (degrees) of the rotation taking rotation matrix `b` to `a`."""
    cos = (np.trace(a.T @ b) - 1) / 2
    return float(np.degrees(np.arccos(np.clip(cos, -1, 1))))




def pose_from_json(pose, where: str) -> np.ndarray:
    """{"position": [x, y, z], "orientation": [x, y, z, w]} as a 4x4 transform; ValueError naming `where`
    when it is not one (missing fields, non-finite numbers, an orientation that is not a unit quaternion)."""
    from scipy.spatial.transform import Rotation

    if not isinstance(pose, dict) or "position" not in pose or "orientation" not in pose:
        raise ValueError(f"{where}: must be an object with position and orientation")
    try:
        t, q = np.asarray(pose["position"], np.float64), np.asarray(pose["orientation"], np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: position and orientation must be arrays of numbers") from None
    if t.shape != (3,) or not np.all(np.isfinite(t)):
        raise ValueError(f"{where}: position must be 3 finite numbers")
    if q.shape != (4,) or not np.all(np.isfinite(q)) or abs(np.linalg.norm(q) - 1) > QUATERNION_TOLERANCE:  # the protocol's rule
        raise ValueError(f"{where}: orientation is not a unit quaternion (x, y, z, w): {q.tolist()}")
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = Rotation.from_quat(q).as_matrix(), t
    return T


def pose_to_json(T: np.ndarray) -> dict:
    from scipy.spatial.transform import Rotation

    return {"position": [float(x) for x in T[:3, 3]], "orientation": [float(x) for x in Rotation.from_matrix(T[:3, :3]).as_quat()]}
