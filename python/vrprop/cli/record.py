"""`vrprop record` and `vrprop replay`: VRProp traffic to an MCAP file and back onto zenoh."""
from __future__ import annotations

import argparse
import sys
import time

from ..protocol import keys
from ..transport import DEFAULT_PORT, Listener, load_config
from ..transport.recording import Recorder, paced, read
from .subscribing import StopRules


def _session_arguments(p) -> None:
    p.add_argument("--config", help="zenoh JSON5 config file (default: loopback peer on --port)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help="loopback port of the default config (%(default)s)")
    p.add_argument("--listen", action="store_true", help="default config only: listen on --port instead of connecting")


def add_parser(sub) -> None:
    r = sub.add_parser("record", help="record VRProp messages into an MCAP file",
                       description="Subscribes and writes every VRProp message, with its key and receive time, "
                                   "into an MCAP file (one channel per key, encoding vrprop-v1). Ctrl-C stops and "
                                   "closes the file.")
    r.add_argument("out", help="the .mcap file to write")
    r.add_argument("--rig", help="only this rig (default: every rig)")
    r.add_argument("--prop", help="only this prop's state messages")
    r.add_argument("--key", help="a zenoh key expression instead of --rig/--prop")
    _session_arguments(r)
    r.add_argument("--count", type=int, help="stop after this many messages")
    r.add_argument("--duration", type=float, help="stop after this many seconds")
    r.add_argument("--idle", type=float, help="stop once nothing arrived for this many seconds (after a first message)")
    p = sub.add_parser("replay", help="publish a recording again with its original timing",
                       description="Publishes every message of an MCAP recording on its key, with the recorded "
                                   "spacing (divided by --speed). A truncated or damaged file replays what is intact.")
    p.add_argument("file", help="the .mcap recording")
    p.add_argument("--speed", type=float, default=1.0, help="time factor (2: twice as fast; 0: as fast as possible)")
    p.add_argument("--settle", type=float, default=1.0, help="seconds to wait after opening the session, so that "
                                                              "subscribers are connected before the first message")
    _session_arguments(p)


def run(args: argparse.Namespace) -> int:
    return _record(args) if args.command == "record" else _replay(args)


def _record(args) -> int:
    try:
        key = args.key or keys.subscription(args.rig, args.prop)
        config = load_config(args.config, listen=args.listen, port=args.port)
        recorder = Recorder(args.out)
    except (ValueError, OSError) as e:
        print(f"vrprop record: {e}", file=sys.stderr)
        return 2
    rules = StopRules(args)
    print(f"recording {key} into {args.out} (Ctrl-C to stop)", file=sys.stderr)
    try:
        with Listener(key, config) as listener:
            for r in rules.receive(listener, lambda: recorder.messages):
                recorder.add(r.key, r.payload, r.received_ns)
            errors = listener.stats.decode_errors
    except KeyboardInterrupt:
        errors = None
    finally:
        recorder.close()
    note = "" if errors is None else f" ({errors} did not decode; kept as they came)"
    print(f"{recorder.messages} messages recorded into {args.out}{note}", file=sys.stderr)
    return 0


def _replay(args) -> int:
    import zenoh
    try:
        reading = read(args.file)
        config = load_config(args.config, listen=args.listen, port=args.port)
    except (ValueError, OSError) as e:
        print(f"vrprop replay: {e}", file=sys.stderr)
        return 2
    if reading.damage:
        print(f"vrprop replay: {args.file} is damaged after {len(reading.messages)} messages ({reading.damage}); "
              "replaying those", file=sys.stderr)
    session = zenoh.open(config)
    publishers: dict[str, zenoh.Publisher] = {}
    sent = 0
    try:
        time.sleep(max(0.0, args.settle))
        for m in paced(reading.messages, args.speed):
            pub = publishers.get(m.key)
            if pub is None:
                pub = publishers[m.key] = session.declare_publisher(
                    m.key, congestion_control=zenoh.CongestionControl.BLOCK, express=True)
            pub.put(m.payload)
            sent += 1
        time.sleep(0.2)   # the last messages leave before the session closes
    except KeyboardInterrupt:
        pass
    finally:
        for pub in publishers.values():
            pub.undeclare()
        session.close()
    print(f"{sent} of {len(reading.messages)} messages replayed from {args.file}", file=sys.stderr)
    return 1 if reading.damage else 0
