"""Decode errors of protocol v1 (protocol/README.md §5): one code per broken rule."""
from __future__ import annotations

from enum import Enum


class ErrorCode(str, Enum):
    TRUNCATED = "truncated"
    LENGTH_MISMATCH = "length_mismatch"
    BAD_MAGIC = "bad_magic"
    UNSUPPORTED_VERSION = "unsupported_version"
    UNKNOWN_MESSAGE_TYPE = "unknown_message_type"
    INVALID_ENUM = "invalid_enum"
    INVALID_PROP_ID = "invalid_prop_id"
    TOO_MANY = "too_many"
    WEIGHTS_OUT_OF_BOUNDS = "weights_out_of_bounds"
    NON_FINITE = "non_finite"
    NOT_UNIT_QUATERNION = "not_unit_quaternion"
    OUT_OF_RANGE = "out_of_range"


class DecodeError(ValueError):
    """A message that breaks the spec; `code` names the rule, the text says where."""

    def __init__(self, code: ErrorCode, detail: str):
        super().__init__(f"{code.value}: {detail}")
        self.code = code
        self.detail = detail
