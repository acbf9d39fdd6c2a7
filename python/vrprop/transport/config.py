"""zenoh session configs: the loopback default (the same as the native plugin's) or a JSON5 file."""
from __future__ import annotations

import json
from pathlib import Path

import zenoh

DEFAULT_PORT = 7447  # VRP_DEFAULT_PORT in vrprop.h


def loopback_config(listen: bool = False, port: int = DEFAULT_PORT, mode: str = "peer") -> str:
    """A peer on 127.0.0.1 that listens on or connects to `port`, with multicast scouting off.

    The long-lived side (the tracker) listens; subscribers connect, and keep retrying until it is up.
    """
    role = "listen" if listen else "connect"
    # The same deeper tx queue as the native default (see native_plugin/src/transport/session.cpp).
    return json.dumps({"mode": mode, role: {"endpoints": [f"tcp/127.0.0.1:{port}"]},
                       "scouting": {"multicast": {"enabled": False}},
                       "transport": {"link": {"tx": {"queue": {"size": {"data": 16}}}}}})


def load_config(path: str | Path | None = None, *, listen: bool = False, port: int = DEFAULT_PORT) -> zenoh.Config:
    """The zenoh config in `path` (JSON5), or the loopback default. Raises ValueError naming the file."""
    if path is None:
        return zenoh.Config.from_json5(loopback_config(listen, port))
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise ValueError(f"cannot read zenoh config {p}: {e.strerror}") from e
    try:
        return zenoh.Config.from_json5(text)
    except Exception as e:  # zenoh raises its own ZError type
        raise ValueError(f"invalid zenoh config {p}: {e}") from e
