"""Localisation: the camera's pose in the world frame from the ArUco board in the colour image.

Markers (corners refined to sub-pixel) -> the board's corners in the world frame -> PnP (IPPE: the
board is a plane) -> RMS reprojection error. A frame that carries the headset's own pose takes the
camera's pose from it instead (camera_from_headset). A pose is accepted with at least `min_markers` markers
and an error under `max_reprojection_px`; otherwise the last accepted pose is kept and the camera
is reported lost for this frame.

Board frame (OpenCV 4.6 and 4.7+ alike): origin at the top-left corner of marker 0, x along the
columns, y down the rows of the printed board, z into the board. The world frame is the board frame
moved to the centre of the marker area (so the table is z = 0 and "up" is -z).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class BoardSpec:
    dictionary: str = "DICT_4X4_50"
    markers_x: int = 5
    markers_y: int = 7
    marker_length_m: float = 0.04
    marker_separation_m: float = 0.01
    first_marker_id: int = 0
    margin_m: float = 0.02  # white paper around the markers

    @property
    def size_m(self) -> tuple[float, float]:
        """Width (along x) and height (along y) of the marker area."""
        return (self.markers_x * self.marker_length_m + (self.markers_x - 1) * self.marker_separation_m,
                self.markers_y * self.marker_length_m + (self.markers_y - 1) * self.marker_separation_m)

    @property
    def marker_count(self) -> int:
        return self.markers_x * self.markers_y

    def world_from_board(self) -> np.ndarray:
        """4x4 T_world_board: the world origin sits at the centre of the marker area."""
        T = np.eye(4)
        T[:2, 3] = [-self.size_m[0] / 2, -self.size_m[1] / 2]
        return T

    def opencv_dictionary(self):
        if not self.dictionary.startswith("DICT_") or not hasattr(cv2.aruco, self.dictionary):
            raise ValueError(f"board.dictionary: {self.dictionary!r} is not an OpenCV ArUco dictionary (e.g. DICT_4X4_50)")
        return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))

    def opencv_board(self):
        ids = np.arange(self.first_marker_id, self.first_marker_id + self.marker_count)
        return cv2.aruco.GridBoard((self.markers_x, self.markers_y), self.marker_length_m, self.marker_separation_m,
                                   self.opencv_dictionary(), ids)

    def image(self, px_per_m: float = 2000) -> np.ndarray:
        """The printed board, margin included, as a grey image: 1 px = 1 / px_per_m metres."""
        w, h = (round(s * px_per_m) for s in self.size_m)
        m = round(self.margin_m * px_per_m)
        return self.opencv_board().generateImage((w + 2 * m, h + 2 * m), marginSize=m, borderBits=1)

    def to_dict(self) -> dict:
        return asdict(self)


def marker_corners_world(board: BoardSpec, marker_id: int) -> np.ndarray | None:
    """(4, 3) world points of a marker's corners in OpenCV's order (top-left, top-right,
    bottom-right, bottom-left of the printed marker); None for an id not on the board."""
    i = marker_id - board.first_marker_id
    if not 0 <= i < board.marker_count:
        return None
    pitch = board.marker_length_m + board.marker_separation_m
    x, y, s = (i % board.markers_x) * pitch, (i // board.markers_x) * pitch, board.marker_length_m
    w, h = board.size_m
    return np.array([[x, y, 0], [x + s, y, 0], [x + s, y + s, 0], [x, y + s, 0]]) - [w / 2, h / 2, 0]


@dataclass(frozen=True)
class LocalisationOptions:
    min_markers: int = 2                # 8 corners over two markers: a steady plane pose; one marker flips
    max_reprojection_px: float = 2.0    # sub-pixel corners reproject within ~0.5 px; a misread id or a bent board does not
    threshold_window_px: int = 13       # one adaptive-threshold window finds 20-80 px markers as OpenCV's three do, at half the time


@dataclass
class CameraPoseEstimate:
    found: bool                          # a pose was accepted this frame
    T_world_camera: np.ndarray | None    # this frame's when found, else the last accepted (None before any)
    markers: int                         # board markers detected this frame
    reprojection_px: float               # RMS of this frame's fit; NaN without one


def camera_from_headset(T_world_headset: np.ndarray, T_headset_camera: np.ndarray) -> np.ndarray:
    """The camera's pose from the headset's own tracking and the camera's fixed pose on the headset
    (the hand-eye extrinsic): T_world_camera = T_world_headset T_headset_camera. It replaces the
    board when a frame carries the headset's pose."""
    return np.asarray(T_world_headset, np.float64) @ np.asarray(T_headset_camera, np.float64)


def pose_matrix(rvec: np.ndarray, tvec: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(np.asarray(rvec, np.float64))[0]
    T[:3, 3] = np.ravel(tvec)
    return T


class Localiser:
    """Per frame: `estimate = localiser(rgb)`; keeps the last accepted pose between frames."""

    def __init__(self, board: BoardSpec, intrinsics, options: LocalisationOptions = LocalisationOptions()):
        self.board, self.options = board, options
        self.K = np.asarray(intrinsics.K, np.float64)
        parameters = cv2.aruco.DetectorParameters()
        parameters.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        parameters.adaptiveThreshWinSizeMin = parameters.adaptiveThreshWinSizeMax = options.threshold_window_px
        self._detector = cv2.aruco.ArucoDetector(board.opencv_dictionary(), parameters)
        self.last: np.ndarray | None = None

    def detect(self, rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World points (N, 3) and image points (N, 2) of the board's detected marker corners."""
        corners, ids, _ = self._detector.detectMarkers(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY))
        world, image = [], []
        for marker_id, c in zip([] if ids is None else ids.ravel(), corners):
            w = marker_corners_world(self.board, int(marker_id))
            if w is not None:
                world.append(w)
                image.append(c.reshape(4, 2))
        if not world:
            return np.zeros((0, 3)), np.zeros((0, 2))
        return np.concatenate(world), np.concatenate(image).astype(np.float64)

    def solve(self, world: np.ndarray, image: np.ndarray) -> tuple[np.ndarray, float] | None:
        """T_world_camera and the RMS reprojection error (pixels), or None when PnP fails."""
        ok, rvec, tvec = cv2.solvePnP(world, image, self.K, None, flags=cv2.SOLVEPNP_IPPE)
        if not ok:
            return None
        projected = cv2.projectPoints(world, rvec, tvec, self.K, None)[0].reshape(-1, 2)
        rms = float(np.sqrt(np.mean(np.sum((projected - image) ** 2, axis=1))))
        return np.linalg.inv(pose_matrix(rvec, tvec)), rms

    def __call__(self, rgb: np.ndarray) -> CameraPoseEstimate:
        world, image = self.detect(rgb)
        markers = len(world) // 4
        fit = self.solve(world, image) if markers >= self.options.min_markers else None
        if fit is not None and fit[1] <= self.options.max_reprojection_px:
            self.last = fit[0]
            return CameraPoseEstimate(True, fit[0], markers, fit[1])
        return CameraPoseEstimate(False, self.last, markers, fit[1] if fit else float("nan"))
