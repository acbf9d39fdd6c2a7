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


def percentile(sorted_values: list[float], q: float) -> float:
    """The q-quantile (0-1) of already sorted values, nearest rank."""
    return sorted_values[min(len(sorted_values) - 1, max(0, round(q * (len(sorted_values) - 1))))]


@dataclass
class StreamStats:
    """Totals over every key a listener receives, and one-way latencies (capture -> receipt)."""

    messages: int = 0
    decode_errors: int = 0
    errors_by_rule: Counter = field(default_factory=Counter)
    streams: dict[str, SequenceTracker] = field(default_factory=dict)
    latencies_ns: list[int] = field(default_factory=list)
    first_received_ns: int | None = None
    last_received_ns: int | None = None

    def arrived(self, received_ns: int) -> None:
        if self.first_received_ns is None:
            self.first_received_ns = received_ns
        self.last_received_ns = received_ns

    def sequence(self, stream: str, sequence: int) -> None:
        self.streams.setdefault(stream, SequenceTracker()).see(sequence)

    def latency_ms(self) -> dict:
        """Median, p99 and max one-way latency in ms (None before any message)."""
        v = sorted(self.latencies_ns)
        if not v:
            return {"median": None, "p99": None, "max": None, "samples": 0}
        return {"median": percentile(v, 0.5) / 1e6, "p99": percentile(v, 0.99) / 1e6, "max": v[-1] / 1e6,
                "samples": len(v)}

    def as_dict(self) -> dict:
        return {
            "messages": self.messages,
            "decode_errors": self.decode_errors,
            "errors_by_rule": dict(self.errors_by_rule),
            "gaps": sum(s.gaps for s in self.streams.values()),
            "missing": sum(s.missing for s in self.streams.values()),
            "restarts": sum(s.restarts for s in self.streams.values()),
            "latency_ms": self.latency_ms(),
            "receive_span_s": ((self.last_received_ns - self.first_received_ns) / 1e9
                               if self.first_received_ns is not None else None),
        }
