"""Pinhole intrinsics in the OpenCV convention (x right, y down, z forward), and poses."""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

# pyrender's camera looks down -z with y up: an OpenCV pose P becomes P @ CV_TO_GL for a camera,
# and CV_TO_GL @ P for an object seen by a camera at the origin.
CV_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True)
class Intrinsics:
    """Defaults: Intel RealSense D435 colour camera at 848x480 (paper §3.1)."""

    fx: float = 622.084
    fy: float = 622.154
    cx: float = 426.034
    cy: float = 245.07
    width: int = 848
    height: int = 480

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0, self.cx], [0, self.fy, self.cy], [0, 0, 1]])

    def project(self, points: np.ndarray) -> np.ndarray:
        """(N,3) camera-frame points -> (N,2) pixel coordinates (u right, v down)."""
        p = np.asarray(points, np.float64)
        return np.stack([self.fx * p[:, 0] / p[:, 2] + self.cx, self.fy * p[:, 1] / p[:, 2] + self.cy], -1)

    def backproject(self, u: float, v: float, z: float) -> np.ndarray:
        return np.array([(u - self.cx) / self.fx * z, (v - self.cy) / self.fy * z, z])

    def to_dict(self) -> dict:
        return asdict(self)


def pose_matrix(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def euler_xyz(a: float, b: float, c: float) -> np.ndarray:
    """R = Rz(c) Ry(b) Rx(a): the paper draws each angle from U(0, 2 pi)."""
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rz = np.array([[cc, -sc, 0], [sc, cc, 0], [0, 0, 1]])
    return rz @ ry @ rx


def quaternion_xyzw(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w) of a rotation matrix, w >= 0."""
    from scipy.spatial.transform import Rotation
    q = Rotation.from_matrix(R).as_quat()
    return q if q[3] >= 0 else -q


def look_at(position: np.ndarray, target: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Rotation of an OpenCV camera at `position` looking at `target`, image-up along `up`."""
    z = target - position
    z = z / np.linalg.norm(z)
    x = np.cross(z, up)
    x = x / np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=1)
