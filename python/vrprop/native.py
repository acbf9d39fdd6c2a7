"""Python bindings to the native tracker (ctypes over native_plugin/include/vrprop.h).

    tracker = NativeTracker(["samples/props/cup"], Intrinsics())
    results = tracker(rgb, depth_m)          # one NativeResult per prop, in bundle order

The library is build/native/lib/libvrprop.so of this checkout (`make build`), or the file named
by VRPROP_LIBRARY. Every failing call raises NativeError with the library's message.
"""
from __future__ import annotations

import ctypes as C
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

REPO = Path(__file__).resolve().parents[2]
DEFAULT_LIBRARY = REPO / "build" / "native" / "lib" / "libvrprop.so"
MAX_PROP_ID = 64
TRACKING, PREDICTED = 1, 2   # vrp_tracking_state
FRAME_WORLD = 1         # vrp_frame
PIXEL_RGB8 = 0          # vrp_pixel_format
DEPTH_F32 = 1           # vrp_depth_format


class NativeError(RuntimeError):
    """A native call failed; `status` is the vrp_status name."""

    def __init__(self, status: str, message: str):
        super().__init__(f"{status}: {message}")
        self.status = status


class _Intrinsics(C.Structure):
    _fields_ = [("fx", C.c_double), ("fy", C.c_double), ("cx", C.c_double), ("cy", C.c_double),
                ("width", C.c_uint32), ("height", C.c_uint32)]


class _BoardOptions(C.Structure):
    _fields_ = [("size", C.c_uint32), ("dictionary", C.c_char_p), ("markers_x", C.c_uint32), ("markers_y", C.c_uint32),
                ("marker_length_m", C.c_float), ("marker_separation_m", C.c_float), ("first_marker_id", C.c_uint32),
                ("min_markers", C.c_uint32), ("max_reprojection_px", C.c_float), ("white_balance", C.c_int32)]


class _Pose(C.Structure):
    _fields_ = [("position", C.c_float * 3), ("orientation", C.c_float * 4)]


class _TrackerOptions(C.Structure):
    _fields_ = [("size", C.c_uint32), ("api_version", C.c_uint32), ("intrinsics", _Intrinsics),
                ("bundle_paths", C.POINTER(C.c_char_p)), ("bundle_count", C.c_uint32),
                ("intra_op_threads", C.c_uint32), ("refine", C.c_int32), ("refine_flip_search", C.c_int32),
                ("refine_flip_cost_m", C.c_float), ("roi_margin", C.c_float), ("roi_pad", C.c_uint32),
                ("board", C.POINTER(_BoardOptions)), ("smoothing_window", C.c_uint32), ("one_euro", C.c_int32),
                ("one_euro_min_cutoff_hz", C.c_float), ("one_euro_beta", C.c_float),
                ("one_euro_derivative_cutoff_hz", C.c_float), ("predict_frames", C.c_uint32),
                ("async_mode", C.c_int32), ("publisher", C.c_void_p), ("headset_to_camera", _Pose), ("prop_threads", C.c_uint32)]


class _CameraPose(C.Structure):
    _fields_ = [("size", C.c_uint32), ("tracking_state", C.c_int32), ("sequence", C.c_uint64),
                ("capture_time_ns", C.c_uint64), ("publish_time_ns", C.c_uint64), ("position", C.c_float * 3),
                ("orientation", C.c_float * 4), ("confidence", C.c_float)]


class _LocalisationInfo(C.Structure):
    _fields_ = [("size", C.c_uint32), ("found", C.c_int32), ("markers", C.c_uint32), ("reprojection_px", C.c_float),
                ("localisation_us", C.c_float), ("white_balance", C.c_float * 3), ("white_samples", C.c_uint32)]


class _Frame(C.Structure):
    _fields_ = [("size", C.c_uint32), ("width", C.c_uint32), ("height", C.c_uint32),
                ("color", C.c_void_p), ("color_format", C.c_int32), ("color_stride", C.c_uint32),
                ("depth", C.c_void_p), ("depth_format", C.c_int32), ("depth_stride", C.c_uint32),
                ("depth_scale", C.c_float), ("capture_time_ns", C.c_uint64), ("headset_pose", C.POINTER(_Pose))]


class _PropState(C.Structure):
    _fields_ = [("size", C.c_uint32), ("prop_id", C.c_char * (MAX_PROP_ID + 1)), ("frame", C.c_int32),
                ("tracking_state", C.c_int32), ("sequence", C.c_uint64), ("capture_time_ns", C.c_uint64),
                ("publish_time_ns", C.c_uint64), ("position", C.c_float * 3), ("orientation", C.c_float * 4),
                ("confidence", C.c_float), ("weights", C.POINTER(C.c_float)), ("weight_capacity", C.c_uint32),
                ("weight_count", C.c_uint32)]


class _Timings(C.Structure):
    _fields_ = [("size", C.c_uint32)] + [(n, C.c_float) for n in
                                         ("segment_us", "crop_us", "network_us", "position_us", "refine_us", "total_us",
                                          "agreement_us")]


class _Detection(C.Structure):
    _fields_ = [("size", C.c_uint32), ("segmented_pixels", C.c_uint32), ("bbox", C.c_int32 * 4),
                ("centroid", C.c_float * 2), ("crop", C.c_int32 * 3), ("refined", C.c_int32),
                ("residual_m", C.c_float), ("depth_points", C.c_uint32), ("candidates", C.c_uint32)]


@dataclass
class NativeCameraPose:
    found: bool                # the board gave this frame's pose
    T_world_camera: np.ndarray # (4, 4): this frame's, else the last accepted (identity before any)
    markers: int
    reprojection_px: float
    confidence: float
    localisation_ms: float
    white_balance: tuple = (1.0, 1.0, 1.0)   # RGB gains applied before segmentation
    white_samples: int = 0                    # paper points read this frame


@dataclass
class NativeResult:
    prop: str
    tracked: bool              # measured this frame (tracking_state TRACKING)
    world: bool                # R, t in the world frame (a tracker with a board that has seen it), else the camera's
    R: np.ndarray              # (3, 3)
    t: np.ndarray              # (3,) metres
    weights: np.ndarray        # (n,) 0-1
    confidence: float
    refined: bool
    residual_m: float
    segmented_pixels: int
    bbox: tuple[int, int, int, int]
    crop: tuple[int, int, int]
    stage_ms: dict[str, float]
    candidates: int = 0        # regions the prop was fitted to
    predicted: bool = False    # not measured this frame: the last state held (tracking_state PREDICTED)


def _check_struct_sizes(lib: C.CDLL) -> None:
    """The option structs here must be the library's: its *_init functions, given room for more,
    write the whole struct of its own version (into a scratch buffer here) and its size, so a
    mismatch is named before any call."""
    for name, struct in (("vrp_tracker_options", _TrackerOptions), ("vrp_board_options", _BoardOptions)):
        scratch = (C.c_uint8 * 4096)()
        getattr(lib, f"{name}_init")(scratch, C.c_uint32(len(scratch)))
        size = C.c_uint32.from_buffer(scratch).value
        if size != C.sizeof(struct):
            raise NativeError("VRP_ERROR_VERSION_MISMATCH", f"{name} is {size} bytes in the library and "
                              f"{C.sizeof(struct)} in vrprop.native: rebuild (`make build`) or update the bindings")


def load_library(path: str | os.PathLike | None = None) -> C.CDLL:
    path = Path(path or os.environ.get("VRPROP_LIBRARY") or DEFAULT_LIBRARY)
    if not path.exists():
        raise FileNotFoundError(f"{path}: the native library is not built (run `make build`, or set VRPROP_LIBRARY)")
    lib = C.CDLL(str(path))
    lib.vrp_last_error.restype = C.c_char_p
    lib.vrp_status_string.restype = C.c_char_p
    lib.vrp_api_version.restype = C.c_uint32
    _check_struct_sizes(lib)
    lib.vrp_tracker_options_init.argtypes = [C.POINTER(_TrackerOptions), C.c_uint32]
    lib.vrp_board_options_init.argtypes = [C.POINTER(_BoardOptions), C.c_uint32]
    lib.vrp_tracker_create.argtypes = [C.POINTER(_TrackerOptions), C.POINTER(C.c_void_p)]
    for name, args in {"vrp_tracker_destroy": [C.c_void_p],
                       "vrp_tracker_process_frame": [C.c_void_p, C.POINTER(_Frame)],
                       "vrp_tracker_prop_count": [C.c_void_p, C.POINTER(C.c_uint32)],
                       "vrp_tracker_get_result": [C.c_void_p, C.c_uint32, C.POINTER(_PropState)],
                       "vrp_tracker_get_timings": [C.c_void_p, C.c_uint32, C.POINTER(_Timings)],
                       "vrp_tracker_get_detection": [C.c_void_p, C.c_uint32, C.POINTER(_Detection)],
                       "vrp_tracker_get_camera_pose": [C.c_void_p, C.POINTER(_CameraPose)],
                       "vrp_tracker_get_localisation": [C.c_void_p, C.POINTER(_LocalisationInfo)],
                       "vrp_tracker_bad_frames": [C.c_void_p, C.POINTER(C.c_uint64)]}.items():
        getattr(lib, name).argtypes = args
        getattr(lib, name).restype = C.c_int32
    return lib


def _pose(T: np.ndarray) -> _Pose:
    T = np.asarray(T, np.float64)
    q = Rotation.from_matrix(T[:3, :3]).as_quat()
    return _Pose((C.c_float * 3)(*T[:3, 3]), (C.c_float * 4)(*q))


class NativeTracker:
    """The native tracker over one or more prop bundles. `flip_cost_m`: try the flip search only
    when the fit's cost is above this (None: the library's default). `board`: a BoardSpec
    (track/localisation.py) that gives the world frame; results are then in the world frame.
    `temporal`: TemporalOptions (track/temporal.py) of the smoothing and the predicted frames.
    `headset_to_camera`: 4x4 T_headset_camera for frames given a headset pose (default identity).
    `white_balance`: with a board, its white paper makes the colours neutral before segmentation.
    `prop_threads`: threads a frame's props are tracked on (each prop's results do not depend on it)."""

    def __init__(self, bundles: list, intrinsics, refine: bool = True, flip_search: bool = True,
                 flip_cost_m: float | None = None, library: str | None = None, board=None, temporal=None,
                 headset_to_camera: np.ndarray | None = None, white_balance: bool = True, prop_threads: int = 1):
        self.lib = load_library(library)
        o = _TrackerOptions()
        self._check(self.lib.vrp_tracker_options_init(C.byref(o), C.sizeof(o)))
        k = intrinsics
        o.intrinsics = _Intrinsics(k.fx, k.fy, k.cx, k.cy, k.width, k.height)
        self._paths = (C.c_char_p * len(bundles))(*[str(Path(b)).encode() for b in bundles])
        o.bundle_paths, o.bundle_count = self._paths, len(bundles)
        o.refine, o.refine_flip_search = int(refine), int(flip_search)
        if flip_cost_m is not None:
            o.refine_flip_cost_m = flip_cost_m
        if board is not None:
            self._board = _BoardOptions()
            self._check(self.lib.vrp_board_options_init(C.byref(self._board), C.sizeof(self._board)))
            self._board.dictionary = board.dictionary.encode()
            for field in ("markers_x", "markers_y", "marker_length_m", "marker_separation_m", "first_marker_id"):
                setattr(self._board, field, getattr(board, field))
            self._board.white_balance = int(white_balance)
            o.board = C.pointer(self._board)
        if temporal is not None:   # a track.temporal.TemporalOptions
            o.smoothing_window, o.one_euro, o.predict_frames = temporal.window, int(temporal.one_euro), temporal.predict_frames
            o.one_euro_min_cutoff_hz, o.one_euro_beta = temporal.min_cutoff_hz, temporal.beta
            o.one_euro_derivative_cutoff_hz = temporal.derivative_cutoff_hz
        if headset_to_camera is not None:
            o.headset_to_camera = _pose(headset_to_camera)
        o.prop_threads = prop_threads
        self.has_board = board is not None
        handle = C.c_void_p()
        self._check(self.lib.vrp_tracker_create(C.byref(o), C.byref(handle)))
        self.handle = handle
        count = C.c_uint32()
        self._check(self.lib.vrp_tracker_prop_count(self.handle, C.byref(count)))
        self.prop_count = count.value
        self.k = k

    def _check(self, status: int) -> None:
        if status != 0:
            raise NativeError(self.lib.vrp_status_string(status).decode(), self.lib.vrp_last_error().decode())

    def __call__(self, rgb: np.ndarray, depth: np.ndarray, capture_time_ns: int = 0,
                 T_world_headset: np.ndarray | None = None) -> list[NativeResult]:
        """One frame: RGB uint8 (H, W, 3) and depth float32 metres (H, W), 0 = none; optionally the
        headset's pose at capture (4x4), which then gives the camera's pose instead of the board."""
        rgb = np.ascontiguousarray(rgb, np.uint8)
        depth = np.ascontiguousarray(depth, np.float32)
        h, w = depth.shape
        f = _Frame(C.sizeof(_Frame), w, h, rgb.ctypes.data, PIXEL_RGB8, rgb.strides[0],
                   depth.ctypes.data, DEPTH_F32, depth.strides[0], 1.0, capture_time_ns)
        if T_world_headset is not None:
            headset = _pose(T_world_headset)
            f.headset_pose = C.pointer(headset)
        self._check(self.lib.vrp_tracker_process_frame(self.handle, C.byref(f)))
        return [self.result(i) for i in range(self.prop_count)]

    def result(self, i: int) -> NativeResult:
        weights = (C.c_float * 1024)()
        s = _PropState(size=C.sizeof(_PropState), weights=weights, weight_capacity=1024)
        self._check(self.lib.vrp_tracker_get_result(self.handle, i, C.byref(s)))
        t = _Timings(size=C.sizeof(_Timings))
        self._check(self.lib.vrp_tracker_get_timings(self.handle, i, C.byref(t)))
        d = _Detection(size=C.sizeof(_Detection))
        self._check(self.lib.vrp_tracker_get_detection(self.handle, i, C.byref(d)))
        stages = {n[:-3]: getattr(t, n) / 1000 for n, _ in _Timings._fields_[1:]}
        return NativeResult(s.prop_id.decode(), s.tracking_state == TRACKING, s.frame == FRAME_WORLD,
                            Rotation.from_quat(list(s.orientation)).as_matrix(), np.array(s.position, np.float64),
                            np.array(weights[:s.weight_count], np.float32), s.confidence, bool(d.refined),
                            d.residual_m, d.segmented_pixels, tuple(d.bbox), tuple(d.crop), stages, d.candidates,
                            s.tracking_state == PREDICTED)

    def camera_pose(self) -> NativeCameraPose:
        """The camera's pose after the last frame (a tracker with a board, or given headset poses)."""
        p = _CameraPose(size=C.sizeof(_CameraPose))
        self._check(self.lib.vrp_tracker_get_camera_pose(self.handle, C.byref(p)))
        info = _LocalisationInfo(size=C.sizeof(_LocalisationInfo), found=int(p.tracking_state == TRACKING),
                                 reprojection_px=float("nan"))
        if self.has_board:
            self._check(self.lib.vrp_tracker_get_localisation(self.handle, C.byref(info)))
        T = np.eye(4)
        T[:3, :3] = Rotation.from_quat(list(p.orientation)).as_matrix()
        T[:3, 3] = list(p.position)
        return NativeCameraPose(bool(info.found), T, info.markers, info.reprojection_px, p.confidence,
                                info.localisation_us / 1000, tuple(info.white_balance) if self.has_board else (1.0, 1.0, 1.0),
                                info.white_samples)

    def bad_frames(self) -> int:
        n = C.c_uint64()
        self._check(self.lib.vrp_tracker_bad_frames(self.handle, C.byref(n)))
        return n.value

    def close(self) -> None:
        if getattr(self, "handle", None):
            self.lib.vrp_tracker_destroy(self.handle)
            self.handle = None

    def __del__(self):
        self.close()
