"""White balance: the colour of the board's white paper, made neutral before segmentation.

The colour models (the sections' GMMs) expect the props' colours as the camera saw them when the
models were fitted; a camera whose white balance drifts (another light, auto white balance)
shifts every colour and the segmentation loses the prop. The board under the props is white paper
between and around its black markers, and once localisation knows where the board lies, the
pixels at the paper between the markers say how the camera renders white. Per channel, the median over the
paper points visible this frame gives the white w; the gains w_mean / w_c make it grey (brightness
is kept: exposure is left alone). Gains are kept from the last frame that measured them, and
applied through one 256-entry table per channel, identical in the native stage.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .localisation import BoardSpec

MIN_SAMPLES = 12        # paper points in view: fewer, and props or hands covering some would sway the median
MIN_WHITE_LEVEL = 40.0  # a darker "white" is paper in shadow or something lying on it, not a colour reference
MAX_GAIN = 2.0          # a channel needing more than 2x (or less than 1/2) is not white paper under another light


@dataclass
class WhiteBalanceEstimate:
    measured: bool            # this frame's paper points gave the gains
    gains: np.ndarray         # (3,) RGB gains in use (this frame's, else the last measured, else ones)
    samples: int              # paper points read this frame


def paper_points(board: BoardSpec) -> np.ndarray:
    """(N, 3) world points on the board's white paper: the middle of each gap between neighbouring
    markers (what every printed board has, whatever its margin), on the plane z = 0."""
    w, h = board.size_m
    pitch, s, sep = board.marker_length_m + board.marker_separation_m, board.marker_length_m, board.marker_separation_m
    points = [(i * pitch + s + sep / 2, j * pitch + s / 2) for j in range(board.markers_y) for i in range(board.markers_x - 1)]
    points += [(i * pitch + s / 2, j * pitch + s + sep / 2) for i in range(board.markers_x) for j in range(board.markers_y - 1)]
    xy = np.array(points, np.float64).reshape(-1, 2) - [w / 2, h / 2]
    return np.column_stack([xy, np.zeros(len(xy))])


def sample_paper(rgb: np.ndarray, points_world: np.ndarray, T_world_camera: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(M, 3) float colours at the paper points that project into the image (nearest pixel)."""
    T_cw = np.linalg.inv(T_world_camera)
    pc = points_world @ T_cw[:3, :3].T + T_cw[:3, 3]
    front = pc[:, 2] > 0
    pc = pc[front]
    u = np.rint(K[0, 0] * pc[:, 0] / pc[:, 2] + K[0, 2]).astype(np.int64)
    v = np.rint(K[1, 1] * pc[:, 1] / pc[:, 2] + K[1, 2]).astype(np.int64)
    h, w = rgb.shape[:2]
    inside = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    return rgb[v[inside], u[inside]].astype(np.float64)


def lower_median(values: np.ndarray) -> float:
    """The (n - 1) // 2-th smallest value: a median that is one of the values, as std::nth_element gives."""
    return float(np.sort(values)[(len(values) - 1) // 2])


def gains_from_white(white: np.ndarray) -> np.ndarray | None:
    """Gains that make `white` grey at its own mean level; None when it is no usable white."""
    if np.min(white) < MIN_WHITE_LEVEL:
        return None
    gains = np.mean(white) / white
    if np.any(gains > MAX_GAIN) or np.any(gains < 1 / MAX_GAIN):
        return None
    return gains


def gain_tables(gains: np.ndarray) -> np.ndarray:
    """(3, 256) uint8: channel c's value x becomes clip(rint(x g_c)) (rint: half to even, as C++'s nearbyint)."""
    x = np.arange(256, dtype=np.float64)
    return np.clip(np.rint(x[None, :] * np.asarray(gains, np.float64)[:, None]), 0, 255).astype(np.uint8)


def apply_gains(rgb: np.ndarray, gains: np.ndarray) -> np.ndarray:
    if np.all(gains == 1):
        return rgb
    tables = gain_tables(gains)
    out = np.empty_like(rgb)
    for c in range(3):
        out[..., c] = tables[c][rgb[..., c]]
    return out


class WhiteBalance:
    """Per frame: `estimate = balance.measure(rgb, T_world_camera or None)`, then `balance.apply(rgb)`."""

    def __init__(self, board: BoardSpec, intrinsics):
        self.points = paper_points(board)
        self.K = np.asarray(intrinsics.K, np.float64)
        self.gains = np.ones(3)

    def measure(self, rgb: np.ndarray, T_world_camera: np.ndarray | None) -> WhiteBalanceEstimate:
        if T_world_camera is None:
            return WhiteBalanceEstimate(False, self.gains.copy(), 0)
        samples = sample_paper(rgb, self.points, T_world_camera, self.K)
        if len(samples) < MIN_SAMPLES:
            return WhiteBalanceEstimate(False, self.gains.copy(), len(samples))
        gains = gains_from_white(np.array([lower_median(samples[:, c]) for c in range(3)]))
        if gains is None:
            return WhiteBalanceEstimate(False, self.gains.copy(), len(samples))
        self.gains = gains
        return WhiteBalanceEstimate(True, gains.copy(), len(samples))

    def apply(self, rgb: np.ndarray) -> np.ndarray:
        return apply_gains(rgb, self.gains)
