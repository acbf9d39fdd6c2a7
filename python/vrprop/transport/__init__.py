"""zenoh transport for Python clients: session configs and a listener that decodes and counts."""
from .config import DEFAULT_PORT, load_config, loopback_config
from .listener import Listener, Received
from .stats import SequenceTracker, StreamStats

__all__ = ["DEFAULT_PORT", "load_config", "loopback_config", "Listener", "Received", "SequenceTracker", "StreamStats"]
