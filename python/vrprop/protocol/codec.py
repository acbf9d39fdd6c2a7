"""Encoder and decoder of protocol v1 (protocol/README.md). Never reads past the buffer: every
length is checked before the bytes it covers are touched, and every error is a DecodeError."""
from __future__ import annotations

import math
import re
import struct

from .errors import DecodeError, ErrorCode
from .messages import CameraPose, Frame, FrameBundle, Message, MessageType, PropState, TrackingState

MAGIC = b"VRPM"
VERSION_MAJOR = 1
VERSION_MINOR = 0
HEADER = struct.Struct("<4sBBHI")            # magic, major, minor, type, body_length
RECORD_FIXED = struct.Struct("<QQQ3f4ffBBBBHH")  # 64 bytes, §2.2
CAMERA = struct.Struct("<QQQ3f4ffB3x")       # 60 bytes, §2.3
BUNDLE_HEAD = struct.Struct("<HH")
RECORD_LENGTH = struct.Struct("<I")
MAX_WEIGHTS = 1024
MAX_BUNDLE_RECORDS = 256
MAX_PROP_ID = 64
QUATERNION_TOLERANCE = 1e-3
PROP_ID = re.compile(rb"[A-Za-z0-9_-]+")


def _fail(code: ErrorCode, detail: str):
    raise DecodeError(code, detail)


def _check_pose(where: str, position, orientation, confidence: float, weights=()) -> None:
    values = (*position, *orientation, confidence, *weights)
    if not all(math.isfinite(v) for v in values):
        _fail(ErrorCode.NON_FINITE, f"{where}: NaN or infinity in position, orientation, confidence or weights")
    norm = math.sqrt(sum(q * q for q in orientation))
    if abs(norm - 1.0) > QUATERNION_TOLERANCE:
        _fail(ErrorCode.NOT_UNIT_QUATERNION, f"{where}: orientation has norm {norm:.6g}, not 1")
    if not 0.0 <= confidence <= 1.0:
        _fail(ErrorCode.OUT_OF_RANGE, f"{where}: confidence {confidence} outside 0-1")
    for i, w in enumerate(weights):
        if not 0.0 <= w <= 1.0:
            _fail(ErrorCode.OUT_OF_RANGE, f"{where}: weight {i} = {w} outside 0-1")


def _enum(cls, value: int, where: str):
    try:
        return cls(value)
    except ValueError:
        _fail(ErrorCode.INVALID_ENUM, f"{where}: {cls.__name__} value {value} is not defined")


def decode_record(buf: memoryview, where: str = "record") -> PropState:
    """Decodes one PropState record occupying all of `buf` (trailing bytes: newer fields)."""
    if len(buf) < RECORD_FIXED.size:
        _fail(ErrorCode.TRUNCATED, f"{where}: {len(buf)} bytes, fixed part needs {RECORD_FIXED.size}")
    (seq, capture, publish, px, py, pz, qx, qy, qz, qw, conf,
     frame, state, id_len, _r0, n_weights, _r1) = RECORD_FIXED.unpack_from(buf, 0)
    frame = _enum(Frame, frame, f"{where}.frame")
    state = _enum(TrackingState, state, f"{where}.tracking_state")
    if not 1 <= id_len <= MAX_PROP_ID:
        _fail(ErrorCode.INVALID_PROP_ID, f"{where}: prop_id_length {id_len} outside 1-{MAX_PROP_ID}")
    if n_weights > MAX_WEIGHTS:
        _fail(ErrorCode.TOO_MANY, f"{where}: weight_count {n_weights} over {MAX_WEIGHTS}")
    id_end = RECORD_FIXED.size + id_len
    if id_end > len(buf):
        _fail(ErrorCode.TRUNCATED, f"{where}: prop_id of {id_len} bytes runs past the record ({len(buf)} bytes)")
    raw_id = bytes(buf[RECORD_FIXED.size:id_end])
    if not PROP_ID.fullmatch(raw_id):
        _fail(ErrorCode.INVALID_PROP_ID, f"{where}: prop_id {raw_id!r} has characters outside [A-Za-z0-9_-]")
    weights_end = id_end + 4 * n_weights
    if weights_end > len(buf):
        _fail(ErrorCode.WEIGHTS_OUT_OF_BOUNDS,
              f"{where}: {n_weights} weights need {weights_end} bytes, record has {len(buf)}")
    weights = list(struct.unpack_from(f"<{n_weights}f", buf, id_end))
    _check_pose(where, (px, py, pz), (qx, qy, qz, qw), conf, weights)
    return PropState(prop_id=raw_id.decode("ascii"), sequence=seq, capture_time_ns=capture,
                     publish_time_ns=publish, position=(px, py, pz), orientation=(qx, qy, qz, qw),
                     confidence=conf, frame=frame, tracking_state=state, weights=weights)


def _decode_bundle(body: memoryview) -> FrameBundle:
    if len(body) < BUNDLE_HEAD.size:
        _fail(ErrorCode.TRUNCATED, f"frame bundle body of {len(body)} bytes, needs {BUNDLE_HEAD.size}")
    count, _ = BUNDLE_HEAD.unpack_from(body, 0)
    if count > MAX_BUNDLE_RECORDS:
        _fail(ErrorCode.TOO_MANY, f"frame bundle count {count} over {MAX_BUNDLE_RECORDS}")
    offset, records = BUNDLE_HEAD.size, []
    for i in range(count):
        if offset + RECORD_LENGTH.size > len(body):
            _fail(ErrorCode.TRUNCATED, f"frame bundle record {i} of {count}: no room for its length")
        (length,) = RECORD_LENGTH.unpack_from(body, offset)
        offset += RECORD_LENGTH.size
        if length > len(body) - offset:
            _fail(ErrorCode.TRUNCATED, f"frame bundle record {i}: length {length} runs past the body")
        records.append(decode_record(body[offset:offset + length], f"record {i}"))
        offset += length
    return FrameBundle(records=records)


def _decode_camera(body: memoryview) -> CameraPose:
    if len(body) < CAMERA.size:
        _fail(ErrorCode.TRUNCATED, f"camera pose body of {len(body)} bytes, needs {CAMERA.size}")
    seq, capture, publish, px, py, pz, qx, qy, qz, qw, conf, state = CAMERA.unpack_from(body, 0)
    state = _enum(TrackingState, state, "camera pose.tracking_state")
    _check_pose("camera pose", (px, py, pz), (qx, qy, qz, qw), conf)
    return CameraPose(sequence=seq, capture_time_ns=capture, publish_time_ns=publish,
                      position=(px, py, pz), orientation=(qx, qy, qz, qw), confidence=conf,
                      tracking_state=state)


def decode(data: bytes | bytearray | memoryview) -> Message:
    """Decodes one message; raises DecodeError naming the first rule it breaks (README §5)."""
    buf = memoryview(data).cast("B")
    if len(buf) < HEADER.size:
        _fail(ErrorCode.TRUNCATED, f"{len(buf)} bytes, the header needs {HEADER.size}")
    magic, major, _minor, mtype, body_length = HEADER.unpack_from(buf, 0)
    if magic != MAGIC:
        _fail(ErrorCode.BAD_MAGIC, f"magic {magic!r}, expected {MAGIC!r}")
    if major != VERSION_MAJOR:
        _fail(ErrorCode.UNSUPPORTED_VERSION, f"protocol version {major}.x, this reader supports {VERSION_MAJOR}.x")
    if mtype not in MessageType._value2member_map_:
        _fail(ErrorCode.UNKNOWN_MESSAGE_TYPE, f"message type {mtype}")
    end = HEADER.size + body_length
    if len(buf) < end:
        _fail(ErrorCode.TRUNCATED, f"{len(buf)} bytes, header announces {end}")
    if len(buf) > end:
        _fail(ErrorCode.LENGTH_MISMATCH, f"{len(buf)} bytes, header announces {end}")
    body = buf[HEADER.size:end]
    if mtype == MessageType.PROP_STATE:
        return decode_record(body)
    if mtype == MessageType.FRAME_BUNDLE:
        return _decode_bundle(body)
    return _decode_camera(body)


def _header(mtype: MessageType, body: bytes) -> bytes:
    return HEADER.pack(MAGIC, VERSION_MAJOR, VERSION_MINOR, mtype, len(body)) + body


def encode_record(s: PropState) -> bytes:
    """Encodes one record; raises ValueError for anything a decoder would reject."""
    raw_id = s.prop_id.encode("ascii", errors="replace")
    if not (1 <= len(raw_id) <= MAX_PROP_ID and PROP_ID.fullmatch(raw_id)):
        raise ValueError(f"prop_id {s.prop_id!r}: 1-{MAX_PROP_ID} characters from [A-Za-z0-9_-]")
    if len(s.weights) > MAX_WEIGHTS:
        raise ValueError(f"{len(s.weights)} weights, at most {MAX_WEIGHTS}")
    fixed = RECORD_FIXED.pack(s.sequence, s.capture_time_ns, s.publish_time_ns, *s.position, *s.orientation,
                              s.confidence, int(s.frame), int(s.tracking_state), len(raw_id), 0, len(s.weights), 0)
    blob = fixed + raw_id + struct.pack(f"<{len(s.weights)}f", *s.weights)
    decode_record(memoryview(blob), f"prop {s.prop_id}")  # the f32 values must pass a reader's checks
    return blob


def encode(message: Message) -> bytes:
    """Encodes a PropState, FrameBundle or CameraPose as one protocol v1.0 message."""
    if isinstance(message, PropState):
        return _header(MessageType.PROP_STATE, encode_record(message))
    if isinstance(message, FrameBundle):
        if len(message.records) > MAX_BUNDLE_RECORDS:
            raise ValueError(f"{len(message.records)} records, at most {MAX_BUNDLE_RECORDS}")
        body = BUNDLE_HEAD.pack(len(message.records), 0)
        for r in message.records:
            blob = encode_record(r)
            body += RECORD_LENGTH.pack(len(blob)) + blob
        return _header(MessageType.FRAME_BUNDLE, body)
    if isinstance(message, CameraPose):
        body = CAMERA.pack(message.sequence, message.capture_time_ns, message.publish_time_ns, *message.position,
                           *message.orientation, message.confidence, int(message.tracking_state))
        _decode_camera(memoryview(body))
        return _header(MessageType.CAMERA_POSE, body)
    raise TypeError(f"cannot encode {type(message).__name__}")
