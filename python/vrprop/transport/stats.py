"""Counting what a subscriber sees: messages, decode errors, sequence gaps and publisher restarts."""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field


@dataclass
class SequenceTracker:
    """Follows one stream's sequence numbers (protocol: +1 per published state).

    A jump forward is a gap (messages lost); a step back means the publisher restarted.
    """

    expected: int | None = None
    gaps: int = 0
    missing: int = 0
    restarts: int = 0

    def see(self, sequence: int) -> None:
        if self.expected is not None:
            if sequence > self.expected:
                self.gaps += 1
                self.missing += sequence - self.expected
            elif sequence < self.expected:
                self.restarts += 1
        self.expected = sequence + 1


@dataclass
class StreamStats:
    """Totals over every key a listener receives."""

    messages: int = 0
    decode_errors: int = 0
    errors_by_rule: Counter = field(default_factory=Counter)
    streams: dict[str, SequenceTracker] = field(default_factory=dict)

    def sequence(self, stream: str, sequence: int) -> None:
        self.streams.setdefault(stream, SequenceTracker()).see(sequence)

    def as_dict(self) -> dict:
        return {
            "messages": self.messages,
            "decode_errors": self.decode_errors,
            "errors_by_rule": dict(self.errors_by_rule),
            "gaps": sum(s.gaps for s in self.streams.values()),
            "missing": sum(s.missing for s in self.streams.values()),
            "restarts": sum(s.restarts for s in self.streams.values()),
        }
