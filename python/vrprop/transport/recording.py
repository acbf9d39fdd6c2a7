"""Recordings of VRProp traffic in MCAP (the robotics recording format, mcap.dev): every message as
it arrived, on a channel named by its zenoh key, stamped with its receive time; and their replay
with the original timing.

Channels carry message encoding `vrprop-v1` (the binary message of protocol/README.md) and no
schema; log_time and publish_time are the receive time (ns since the Unix epoch). Files are written
in small zstd chunks, so a recording cut off (a crash, a full disk) loses at most its last chunk.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO, Iterator

from mcap.exceptions import InvalidMagic
from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from .. import __version__

MESSAGE_ENCODING = "vrprop-v1"
CHUNK_BYTES = 16 * 1024   # ~120 messages (a second or two of a tracker) a chunk: what a cut-off file can lose


class Recorder:
    """Writes received samples to an MCAP file: `add(key, payload, received_ns)`, then `close()`."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._stream: BinaryIO = open(self.path, "wb")
        self._writer = Writer(self._stream, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library=f"vrprop {__version__}")
        self._channels: dict[str, int] = {}
        self._sequence = 0
        self.messages = 0

    def add(self, key: str, payload: bytes, received_ns: int) -> None:
        channel = self._channels.get(key)
        if channel is None:
            channel = self._channels[key] = self._writer.register_channel(key, MESSAGE_ENCODING, schema_id=0)
        self._writer.add_message(channel, log_time=received_ns, data=payload, publish_time=received_ns,
                                 sequence=self._sequence)
        self._sequence += 1
        self.messages += 1

    def close(self) -> None:
        if self._stream.closed:
            return
        self._writer.finish()
        self._stream.close()


@dataclass
class Recorded:
    key: str
    payload: bytes
    log_time_ns: int


@dataclass
class Reading:
    """What was read: the messages, and why reading stopped early (None when the file was whole)."""
    messages: list[Recorded] = field(default_factory=list)
    damage: str | None = None


def read(path: str | Path) -> Reading:
    """Every intact message of a recording, in file order. A truncated or corrupt file gives what
    came before the damage, with `damage` saying what was wrong; a file that is not MCAP raises ValueError."""
    path = Path(path)
    out = Reading()
    channels: dict[int, str] = {}
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Channel):
                    channels[record.id] = record.topic
                elif isinstance(record, Message) and record.channel_id in channels:
                    out.messages.append(Recorded(channels[record.channel_id], record.data, record.log_time))
        except Exception as e:  # a damaged file fails in the reader, struct or zstd, each with its own error type
            what = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
            if isinstance(e, InvalidMagic):
                raise ValueError(f"{path}: not an MCAP file ({what})") from None
            if not out.messages:
                raise ValueError(f"{path}: damaged before its first intact message ({what})") from None
            out.damage = what
    return out


def paced(messages: list[Recorded], speed: float, clock=time.monotonic, sleep=time.sleep) -> Iterator[Recorded]:
    """The messages in log-time order, each yielded when its original offset from the first (divided
    by `speed`) has passed; speed <= 0: as fast as possible."""
    ordered = sorted(messages, key=lambda m: m.log_time_ns)
    if not ordered:
        return
    start, first = clock(), ordered[0].log_time_ns
    for m in ordered:
        if speed > 0:
            wait = start + (m.log_time_ns - first) / 1e9 / speed - clock()
            if wait > 0:
                sleep(wait)
        yield m
