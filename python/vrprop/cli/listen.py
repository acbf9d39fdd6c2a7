"""`vrprop listen`: subscribe to prop states and print them, one line each, as JSON, or as a live table."""
from __future__ import annotations

import argparse
import json
import sys

from .. import protocol
from ..protocol import keys
from ..transport import DEFAULT_PORT, Listener, Received, load_config
from .subscribing import StopRules


def add_parser(sub) -> None:
    p = sub.add_parser("listen", help="print prop states published over zenoh",
                       description="Subscribe to VRProp messages and print them. Sequence gaps, publisher "
                                   "restarts and undecodable messages are counted and summed up at the end.")
    p.add_argument("--rig", help="only this rig (default: every rig)")
    p.add_argument("--prop", help="only this prop's state messages")
    p.add_argument("--key", help="a zenoh key expression instead of --rig/--prop")
    p.add_argument("--config", help="zenoh JSON5 config file (default: loopback peer connecting to --port)")
    p.add_argument("--port", type=int, default=DEFAULT_PORT, help="loopback port of the default config (%(default)s)")
    p.add_argument("--listen", action="store_true",
                   help="default config only: listen on --port (publishers connect) instead of connecting to it")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="one JSON object per line, a summary object last")
    out.add_argument("--table", action="store_true", help="a live table, one row per prop")
    p.add_argument("--quiet", action="store_true", help="print no message, only the summary (latency, gaps, errors)")
    p.add_argument("--count", type=int, help="stop after this many decoded messages")
    p.add_argument("--duration", type=float, help="stop after this many seconds")
    p.add_argument("--idle", type=float, help="stop once nothing arrived for this many seconds (after a first message)")
    p.add_argument("--record", metavar="FILE",
                   help="also write every message to FILE as JSON lines (key, receive time, message), the summary last")


def _vec(v, fmt="{:+.3f}") -> str:
    return "(" + ", ".join(fmt.format(x) for x in v) + ")"


def _line(r: Received) -> str:
    if r.message is None:
        return f"{r.key}  DECODE ERROR {r.error}"
    m = r.message
    if isinstance(m, protocol.CameraPose):
        return f"{r.key}  #{m.sequence} {m.tracking_state.name.lower()}  pos={_vec(m.position)} m  q={_vec(m.orientation)}"
    records = [m] if isinstance(m, protocol.PropState) else m.records
    parts = []
    for s in records:
        latency_ms = (r.received_ns - s.capture_time_ns) / 1e6
        w = " ".join(f"{x:.2f}" for x in s.weights)
        parts.append(f"{s.prop_id} #{s.sequence} {s.tracking_state.name.lower()} {s.frame.name.lower()}  "
                     f"pos={_vec(s.position)} m  q={_vec(s.orientation)}  conf={s.confidence:.2f}  w=[{w}]  "
                     f"latency={latency_ms:.2f} ms")
    return f"{r.key}  " + (" | ".join(parts) if parts else "(empty frame)")


def _json(r: Received) -> str:
    if r.message is None:
        return json.dumps({"key": r.key, "received_ns": r.received_ns, "error": r.error.code.value, "detail": str(r.error)})
    return json.dumps({"key": r.key, "received_ns": r.received_ns, "message": protocol.message_dict(r.message)})


class _Table:
    """One row per prop, redrawn a few times a second."""

    def __init__(self):
        from rich.live import Live
        self.rows: dict[str, tuple] = {}
        self.live = Live(self._render(), refresh_per_second=8, transient=False)

    def _render(self):
        from rich.table import Table
        t = Table(title="vrprop listen")
        for c in ("prop", "state", "seq", "position (m)", "orientation (xyzw)", "conf", "weights", "latency ms"):
            t.add_column(c)
        for key in sorted(self.rows):
            t.add_row(*self.rows[key])
        return t

    def update(self, r: Received, listener: Listener) -> None:
        m = r.message
        if m is None or isinstance(m, protocol.CameraPose):
            return
        for s in [m] if isinstance(m, protocol.PropState) else m.records:
            self.rows[s.prop_id] = (s.prop_id, s.tracking_state.name.lower(), str(s.sequence), _vec(s.position),
                                    _vec(s.orientation, "{:+.2f}"), f"{s.confidence:.2f}",
                                    " ".join(f"{x:.2f}" for x in s.weights),
                                    f"{(r.received_ns - s.capture_time_ns) / 1e6:.2f}")
        self.live.update(self._render())


def run(args: argparse.Namespace) -> int:
    try:
        key = args.key or keys.subscription(args.rig, args.prop)
        config = load_config(args.config, listen=args.listen, port=args.port)
    except ValueError as e:
        print(f"vrprop listen: {e}", file=sys.stderr)
        return 2
    rules = StopRules(args)
    table = _Table() if args.table else None
    if not args.json:
        print(f"listening on {key} (Ctrl-C to stop)", file=sys.stderr)
    try:
        record = open(args.record, "w") if args.record else None
    except OSError as e:
        print(f"vrprop listen: --record: cannot write {args.record}: {e.strerror}", file=sys.stderr)
        return 2
    with Listener(key, config) as listener:
        if table:
            table.live.start()
        try:
            for r in rules.receive(listener, lambda: listener.stats.messages):
                if record:
                    record.write(_json(r) + "\n")
                if table:
                    table.update(r, listener)
                elif not args.quiet:
                    print(_json(r) if args.json else _line(r), flush=True)
        except KeyboardInterrupt:
            pass
        finally:
            if table:
                table.live.stop()
        summary = listener.stats.as_dict()
        summary["live_props"] = sorted(listener.live_props)
    if record:
        record.write(json.dumps({"summary": summary}) + "\n")
        record.close()
    if args.json:
        print(json.dumps({"summary": summary}), flush=True)
    else:
        lat = summary["latency_ms"]
        latency = (f"; latency capture->receipt median {lat['median']:.3f} ms, p99 {lat['p99']:.3f} ms"
                   if lat["samples"] else "")
        print(f"{summary['messages']} messages, {summary['decode_errors']} decode errors, {summary['gaps']} gaps "
              f"({summary['missing']} missing), {summary['restarts']} publisher restarts{latency}", file=sys.stderr)
    return 0
