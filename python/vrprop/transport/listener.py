"""A subscriber that decodes protocol messages and counts what it sees (used by `vrprop listen`,
the end-to-end tests and the transport benchmark)."""
from __future__ import annotations

import logging
import queue
import threading
import time
from dataclasses import dataclass

import zenoh

from .. import protocol
from .stats import StreamStats

log = logging.getLogger("vrprop.listen")


@dataclass
class Received:
    key: str
    received_ns: int                      # when zenoh handed us the sample (time.time_ns)
    message: protocol.Message | None      # None when the sample did not decode
    error: protocol.DecodeError | None = None
    payload: bytes = b""                  # the sample as it arrived (what `vrprop record` keeps)


class Listener:
    """Subscribes to `key_expr`; `receive()` returns decoded samples in arrival order.

    The zenoh callback only timestamps and queues, so a slow consumer never stalls zenoh's threads;
    decoding and counting happen in the caller's thread. Liveliness tokens of props are followed
    too: `live_props` is the set of `<rig>/<prop_id>` currently published.
    """

    def __init__(self, key_expr: str, config: zenoh.Config):
        self.stats = StreamStats()
        self.live_props: set[str] = set()
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._lock = threading.Lock()
        self.session = zenoh.open(config)
        self._subscriber = self.session.declare_subscriber(key_expr, self._on_sample)
        self._liveliness = self.session.liveliness().declare_subscriber("vrprop/*/prop/*", self._on_token, history=True)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        self._queue.put((time.time_ns(), str(sample.key_expr), sample.payload.to_bytes()))

    def _on_token(self, sample: zenoh.Sample) -> None:
        name = str(sample.key_expr).removeprefix("vrprop/").replace("/prop/", "/")
        with self._lock:
            if sample.kind == zenoh.SampleKind.PUT:
                self.live_props.add(name)
            else:
                self.live_props.discard(name)

    def receive(self, timeout: float | None = None) -> Received | None:
        """The next sample, decoded and counted; None if nothing arrived within `timeout` seconds."""
        try:
            received_ns, key, payload = self._queue.get(timeout=timeout)
        except queue.Empty:
            return None
        try:
            message = protocol.decode(payload)
        except protocol.DecodeError as e:
            self.stats.decode_errors += 1
            self.stats.errors_by_rule[e.code.value] += 1
            log.warning("dropped a message on %s: %s", key, e)
            return Received(key, received_ns, None, e, payload)
        self.stats.messages += 1
        self.stats.arrived(received_ns)
        if isinstance(message, protocol.CameraPose):
            self.stats.sequence(key, message.sequence)
        else:
            for r in [message] if isinstance(message, protocol.PropState) else message.records:
                self.stats.sequence(f"{key}#{r.prop_id}", r.sequence)
                self.stats.latencies_ns.append(received_ns - r.capture_time_ns)
        return Received(key, received_ns, message, None, payload)

    def close(self) -> None:
        self._liveliness.undeclare()
        self._subscriber.undeclare()
        self.session.close()

    def __enter__(self) -> "Listener":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
