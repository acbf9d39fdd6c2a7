"""Hand-eye calibration: the fixed pose of the RGB-D camera on a headset (T_headset_camera) from
pairs of the headset's own pose in its world (T_world_headset, from the headset's tracking) and
the ArUco board's pose in the camera (T_camera_board, from localisation) taken at the same
instants while the board stays still. With X = T_headset_camera, every pair satisfies
T_world_headset X T_camera_board = T_world_board (one fixed pose), the classic AX = XB problem that
OpenCV's calibrateHandEye solves. The residual says how well the pairs agree: the spread of the
board's pose in the headset's world, each pair giving one estimate of it.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

METHODS = {"tsai": cv2.CALIB_HAND_EYE_TSAI, "park": cv2.CALIB_HAND_EYE_PARK, "horaud": cv2.CALIB_HAND_EYE_HORAUD,
           "andreff": cv2.CALIB_HAND_EYE_ANDREFF, "daniilidis": cv2.CALIB_HAND_EYE_DANIILIDIS}
MIN_PAIRS = 3             # two motions with different rotation axes at least: fewer leave X undetermined
MIN_ROTATION_DEG = 5.0    # motions turning less than this add noise, not information


@dataclass
class HandEyeResult:
    T_headset_camera: np.ndarray   # 4x4, the extrinsic to give the tracker
    T_world_board: np.ndarray      # 4x4, where the pairs put the board (their mean)
    residual_mm: float             # RMS distance of each pair's board position from the mean
    residual_deg: float            # RMS angle of each pair's board orientation from the mean
    pairs: int
    largest_turn_deg: float        # the widest rotation between any two headset poses used


def rotation_angle_deg(R: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0))))


def _check(poses: list[np.ndarray], what: str) -> None:
    for i, T in enumerate(poses):
        T = np.asarray(T, np.float64)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise ValueError(f"{what}[{i}]: not a finite 4x4 pose")
        if not np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-4) or np.linalg.det(T[:3, :3]) < 0:
            raise ValueError(f"{what}[{i}]: its rotation is not a rotation (orientation not a unit quaternion?)")


def largest_turn_deg(poses: list[np.ndarray]) -> float:
    return max((rotation_angle_deg(a[:3, :3].T @ b[:3, :3]) for i, a in enumerate(poses) for b in poses[i + 1:]), default=0.0)


def calibrate_hand_eye(T_world_headset: list[np.ndarray], T_camera_board: list[np.ndarray], method: str = "park") -> HandEyeResult:
    """X = T_headset_camera from simultaneous pairs; ValueError naming what is wrong with the input."""
    if len(T_world_headset) != len(T_camera_board):
        raise ValueError(f"{len(T_world_headset)} headset poses but {len(T_camera_board)} board poses: they come in pairs")
    if len(T_world_headset) < MIN_PAIRS:
        raise ValueError(f"{len(T_world_headset)} pairs: at least {MIN_PAIRS} are needed, with the headset turned about different axes")
    if method not in METHODS:
        raise ValueError(f"method {method!r}: one of {', '.join(METHODS)}")
    _check(T_world_headset, "headset poses")
    _check(T_camera_board, "board poses")
    turn = largest_turn_deg(T_world_headset)
    if turn < MIN_ROTATION_DEG:
        raise ValueError(f"the headset turned at most {turn:.1f} deg between poses: turn it (>= {MIN_ROTATION_DEG:.0f} deg, "
                         "about different axes) while the camera sees the board")
    R, t = cv2.calibrateHandEye([T[:3, :3] for T in T_world_headset], [T[:3, 3] for T in T_world_headset],
                                [T[:3, :3] for T in T_camera_board], [T[:3, 3] for T in T_camera_board], method=METHODS[method])
    X = np.eye(4)
    X[:3, :3], X[:3, 3] = R, np.ravel(t)
    boards = [H @ X @ B for H, B in zip(T_world_headset, T_camera_board)]
    mean = _mean_pose(boards)
    residual_mm = float(np.sqrt(np.mean([np.sum((b[:3, 3] - mean[:3, 3]) ** 2) for b in boards])) * 1000)
    residual_deg = float(np.sqrt(np.mean([rotation_angle_deg(mean[:3, :3].T @ b[:3, :3]) ** 2 for b in boards])))
    return HandEyeResult(X, mean, residual_mm, residual_deg, len(boards), turn)


def _mean_pose(poses: list[np.ndarray]) -> np.ndarray:
    """Mean position and the rotation nearest the mean rotation matrix (its polar factor)."""
    U, _, Vt = np.linalg.svd(np.mean([T[:3, :3] for T in poses], axis=0))
    T = np.eye(4)
    T[:3, :3] = U @ np.diag([1, 1, np.linalg.det(U @ Vt)]) @ Vt
    T[:3, 3] = np.mean([T_[:3, 3] for T_ in poses], axis=0)
    return T
