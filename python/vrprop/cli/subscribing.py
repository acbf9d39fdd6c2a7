"""What the subscribing commands (`vrprop listen`, `vrprop record`) share: when their receive loop ends."""
from __future__ import annotations

import signal
import time
from typing import Callable, Iterator

RECEIVE_TIMEOUT_S = 0.1   # how often the rules are checked while nothing arrives


class StopRules:
    """--count, --duration, --idle (after a first message) and SIGTERM, checked once per receive."""

    def __init__(self, args):
        self.count, self.idle = args.count, args.idle
        self.deadline = time.monotonic() + args.duration if args.duration else None
        self.stopped = False
        self.last_arrival: float | None = None
        signal.signal(signal.SIGTERM, self._stop)

    def _stop(self, *_) -> None:
        self.stopped = True

    def done(self, messages: int) -> bool:
        """Before a receive: stop now?"""
        return (self.stopped or (self.count is not None and messages >= self.count)
                or (self.deadline is not None and time.monotonic() >= self.deadline))

    def idled_out(self) -> bool:
        """After a receive that got nothing: has it been quiet for --idle seconds since the last message?"""
        return bool(self.idle) and self.last_arrival is not None and time.monotonic() - self.last_arrival > self.idle

    def receive(self, listener, messages: Callable[[], int]) -> Iterator:
        """The listener's samples until a rule says stop; `messages()` is the count --count is held to."""
        while not self.done(messages()):
            r = listener.receive(timeout=RECEIVE_TIMEOUT_S)
            if r is None:
                if self.idled_out():
                    return
                continue
            self.last_arrival = time.monotonic()
            yield r
