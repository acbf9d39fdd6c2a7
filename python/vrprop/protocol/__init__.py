"""Protocol v1: the wire format every VRProp client decodes (spec: protocol/README.md)."""
from . import keys
from .codec import MAGIC, VERSION_MAJOR, VERSION_MINOR, decode, decode_record, encode, encode_record
from .errors import DecodeError, ErrorCode
from .json_form import message_dict, record_dict
from .messages import CameraPose, Frame, FrameBundle, Message, MessageType, PropState, TrackingState

__all__ = ["keys", "MAGIC", "VERSION_MAJOR", "VERSION_MINOR", "decode", "decode_record", "encode", "encode_record",
           "DecodeError", "ErrorCode", "message_dict", "record_dict", "CameraPose", "Frame", "FrameBundle", "Message", "MessageType", "PropState",
           "TrackingState"]
