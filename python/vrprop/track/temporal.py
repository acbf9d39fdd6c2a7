"""Temporal stage: a prop's measured poses, frame after frame -> the state published.

The paper's smoothing (`window` 3): the orientation by spherical linear interpolation, the position
and the blend-shape weights averaged, over the current and the previous two measured frames.
Optionally a One-Euro filter instead (Casiez et al., CHI 2012): a low-pass per component whose
cutoff rises with the component's speed, so a still prop does not jitter and a moving one does not
lag. A frame without a measurement (the prop not found, or lost) reports the last state held, as
PREDICTED, for up to `predict_frames` frames, then LOST; a measurement after a loss starts afresh.

Orientations are unit quaternions (x, y, z, w); a mean of k of them is taken as successive slerps
(the i-th joins with weight 1/i), which for the small turns between frames is their mean on the
sphere, and is the same in the native stage.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

TRACKING, PREDICTED, LOST = "tracking", "predicted", "lost"
DEFAULT_FRAME_S = 1 / 30      # the time step when capture times do not advance (a camera's 30 fps)


@dataclass(frozen=True)
class TemporalOptions:
    window: int = 1                      # measured frames averaged; 1: none, 3: the paper's (current + previous two)
    one_euro: bool = False               # a One-Euro filter instead of the window
    min_cutoff_hz: float = 1.0           # One-Euro: cutoff for a still prop (lower: steadier, more lag)
    beta: float = 0.5                    # One-Euro: cutoff rise per unit of speed (higher: less lag when moving)
    derivative_cutoff_hz: float = 1.0    # One-Euro: cutoff of the speed estimate itself
    predict_frames: int = 0              # frames a missing prop is reported PREDICTED (held) before LOST


@dataclass
class Measurement:
    R: np.ndarray           # (3, 3)
    t: np.ndarray           # (3,)
    weights: np.ndarray     # (n,)
    confidence: float


@dataclass
class TemporalState:
    state: str              # TRACKING, PREDICTED or LOST
    q: np.ndarray           # (4,) x, y, z, w with w >= 0 (identity when lost)
    t: np.ndarray
    weights: np.ndarray
    confidence: float       # the last measurement's (0 when lost)

    @property
    def R(self) -> np.ndarray:
        return Rotation.from_quat(self.q).as_matrix()


def quaternion(R: np.ndarray) -> np.ndarray:
    q = Rotation.from_matrix(R).as_quat()
    return q if q[3] >= 0 else -q


def slerp(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    """From unit quaternion a towards b by the share s of the shorter arc."""
    dot = float(a @ b)
    if dot < 0:
        b, dot = -b, -dot
    if dot > 0.9995:                         # nearly equal: the arc is a line
        q = a + s * (b - a)
    else:
        theta = math.acos(min(dot, 1.0))
        q = (math.sin((1 - s) * theta) * a + math.sin(s * theta) * b) / math.sin(theta)
    q = q / np.linalg.norm(q)
    return q if q[3] >= 0 else -q


def mean_quaternion(qs) -> np.ndarray:
    mean = qs[0]
    for i, q in enumerate(qs[1:], start=2):
        mean = slerp(mean, q, 1.0 / i)
    return mean


def _alpha(cutoff_hz: float, dt: float) -> float:
    tau = 1.0 / (2 * math.pi * cutoff_hz)
    return 1.0 / (1.0 + tau / dt)


class OneEuro:
    """One-Euro filter over a vector (each component filtered alike)."""

    def __init__(self, options: TemporalOptions):
        self.o = options
        self.x: np.ndarray | None = None
        self.dx: np.ndarray | None = None

    def __call__(self, x: np.ndarray, dt: float) -> np.ndarray:
        if self.x is None:
            self.x, self.dx = x.copy(), np.zeros_like(x)
            return self.x
        dx = (x - self.x) / dt
        self.dx = self.dx + _alpha(self.o.derivative_cutoff_hz, dt) * (dx - self.dx)
        cutoff = self.o.min_cutoff_hz + self.o.beta * np.abs(self.dx)
        tau = 1.0 / (2 * math.pi * cutoff)
        self.x = self.x + (x - self.x) / (1.0 + tau / dt)
        return self.x


class Temporal:
    """Per frame: `state = temporal(measurement or None, capture_time_s)`."""

    def __init__(self, options: TemporalOptions = TemporalOptions()):
        if options.window < 1 or options.predict_frames < 0:
            raise ValueError("temporal: window must be >= 1, predict_frames >= 0")
        if options.one_euro and not (options.min_cutoff_hz > 0 and options.beta >= 0 and options.derivative_cutoff_hz > 0):
            raise ValueError("temporal: One-Euro cutoffs must be positive, beta >= 0")
        self.o = options
        self._reset()

    def _reset(self) -> None:
        self.history: deque = deque(maxlen=self.o.window)
        self.filters = None
        self.last: TemporalState | None = None
        self.last_time: float | None = None
        self.missing = 0

    def __call__(self, m: Measurement | None, time_s: float) -> TemporalState:
        if m is None:
            return self._missing()
        if self.missing:          # back after frames without it: nothing of before is averaged in
            self._reset()
        q = quaternion(m.R)
        t, w = np.asarray(m.t, np.float64), np.asarray(m.weights, np.float64)
        if self.o.one_euro:
            q, t, w = self._one_euro(q, t, w, time_s)
        else:
            q, t, w = self._window(q, t, w)
        self.last_time = time_s
        self.last = TemporalState(TRACKING, q, t, w, float(m.confidence))
        return self.last

    def _window(self, q, t, w):
        self.history.append((q, t, w))
        qs, ts, ws = zip(*self.history)
        return mean_quaternion(list(qs)), np.mean(ts, axis=0), np.mean(ws, axis=0)

    def _one_euro(self, q, t, w, time_s):
        dt = time_s - self.last_time if self.last_time is not None else DEFAULT_FRAME_S
        if not dt > 0:
            dt = DEFAULT_FRAME_S
        if self.filters is None:
            self.filters = [OneEuro(self.o) for _ in range(3)]
        elif float(q @ self.filters[0].x) < 0:   # the same turn as the filtered one, not the far way round
            q = -q
        q = self.filters[0](q, dt)
        q = q / np.linalg.norm(q)
        return (q if q[3] >= 0 else -q), self.filters[1](t, dt).copy(), self.filters[2](w, dt).copy()

    def _missing(self) -> TemporalState:
        self.missing += 1
        if self.last is not None and self.missing <= self.o.predict_frames:
            s = self.last
            return TemporalState(PREDICTED, s.q, s.t, s.weights, s.confidence)
        self.last = None
        return TemporalState(LOST, np.array([0.0, 0, 0, 1]), np.zeros(3), np.zeros(0), 0.0)
