"""`vrprop listen` and the C# listener as users run them, fed by a publisher in this test whose every message is
known: sequence gaps and restarts counted, latency percentiles from known capture times, the --rig / --prop / --key
filters, the live table and the idle stop."""
from __future__ import annotations

import time

import pytest

from conftest import VRPROP_CLI, finish, free_port, output, publish, wait_listening

LAB, OTHER = "lab", "other"
CUP_SEQUENCES = [0, 1, 2, 5, 6, 9, 10, 0, 1]   # 3-4 and 7-8 lost (2 gaps, 4 missing), then a restart
PIZZA_SEQUENCES = list(range(8))
SECOND_NS = 1_000_000_000


def state(prop: str, sequence: int, capture_ns: int) -> bytes:
    from vrprop import protocol
    return protocol.encode(protocol.PropState(prop, sequence=sequence, capture_time_ns=capture_ns,
                                              publish_time_ns=time.time_ns(), position=(0.0, 0.0, 0.5),
                                              orientation=(0.0, 0.0, 0.0, 1.0), confidence=0.5,
                                              tracking_state=protocol.TrackingState.TRACKING))


def gaps_and_known_latencies() -> tuple[list, list[float]]:
    """The cup's stream with gaps and a restart, the pizza's whole; the i-th message captured i+1 s before it is sent,
    so the listeners' latencies are 1, 2, ... seconds plus the transport's few milliseconds."""
    streams = [("cup", s) for s in CUP_SEQUENCES] + [("pizza", s) for s in PIZZA_SEQUENCES]
    messages = [(f"vrprop/{LAB}/prop/{prop}/state",
                 lambda now, prop=prop, seq=seq, age=(i + 1) * SECOND_NS: state(prop, seq, now - age))
                for i, (prop, seq) in enumerate(streams)]
    return messages, [float(i + 1) for i in range(len(streams))]


def nearest_rank(values: list[float], q: float) -> float:
    return sorted(values)[round(q * (len(values) - 1))]


def test_both_listeners_count_gaps_missing_messages_restarts_and_latency_percentiles(processes):
    messages, ages_s = gaps_and_known_latencies()
    ports = [free_port(), free_port()]
    py = processes.python_listener("--listen", "--port", str(ports[0]), "--count", str(len(messages)), "--duration", "60")
    cs = processes.csharp_listener("--listen", "--port", str(ports[1]), "--count", str(len(messages)), "--duration", "60")
    for port, proc in zip(ports, (py, cs)):
        wait_listening(port, proc)
    publish(ports, messages)
    for name, proc in (("python", py), ("csharp", cs)):
        _, summary = finish(proc)
        assert summary["messages"] == len(messages), (name, summary)
        assert (summary["gaps"], summary["missing"], summary["restarts"]) == (2, 4, 1), (name, summary)
        latency = summary["latency_ms"]
        assert latency["samples"] == len(messages), (name, latency)
        for q, field in ((0.5, "median"), (0.99, "p99"), (1.0, "max")):
            expected_ms = nearest_rank(ages_s, q) * 1e3
            assert expected_ms <= latency[field] < expected_ms + 500, (name, field, latency)


def test_rig_prop_and_key_filters_pass_only_their_streams_and_idle_ends_the_listener(processes):
    """Four listeners, each told one filter (or none), all fed the same four streams; each stops by itself 2 s
    after its last message (--idle), long before its --duration."""
    streams = {(LAB, "cup"), (LAB, "pizza"), (OTHER, "cup"), (OTHER, "sponge")}
    filters = {"none": ([], streams),  # also what lets every stream's publisher see a match before it sends
               "rig and prop": (["--rig", LAB, "--prop", "cup"], {(LAB, "cup")}),
               "rig": (["--rig", OTHER], {(OTHER, "cup"), (OTHER, "sponge")}),
               "key": (["--key", "vrprop/*/prop/cup/state"], {(LAB, "cup"), (OTHER, "cup")})}
    ports = {name: free_port() for name in filters}
    started = time.monotonic()
    listeners = {name: processes.python_listener("--listen", "--port", str(ports[name]), "--idle", "2",
                                                 "--duration", "60", *args)
                 for name, (args, _) in filters.items()}
    for name, proc in listeners.items():
        wait_listening(ports[name], proc)
    per_stream = 5
    publish(list(ports.values()), [(f"vrprop/{rig}/prop/{prop}/state", lambda now, prop=prop, s=s: state(prop, s, now))
                                   for s in range(per_stream) for rig, prop in sorted(streams)])
    for name, (_, wanted) in filters.items():
        got, summary = finish(listeners[name])
        seen = {(m["key"].split("/")[1], m["message"]["record"]["prop_id"]) for m in got}
        assert seen == wanted, (name, seen)
        assert summary["messages"] == per_stream * len(wanted) and summary["gaps"] == 0, (name, summary)
    assert time.monotonic() - started < 40, "a listener waited for --duration instead of stopping when idle"


def test_the_live_table_shows_one_row_per_prop_with_its_last_state(processes, tmp_path):
    port = free_port()
    listener = processes.start([*VRPROP_CLI, "listen", "--table", "--listen", "--port", str(port), "--idle", "2",
                                "--duration", "60"], env={"COLUMNS": "200"})  # wide enough for a row on one line
    wait_listening(port, listener)
    publish([port], [(f"vrprop/{LAB}/prop/{prop}/state", lambda now, prop=prop, s=s: state(prop, s, now - SECOND_NS))
                     for prop, last in (("cup", 4), ("pizza", 2)) for s in range(last + 1)])
    listener.wait(timeout=60)
    out, err = output(listener)
    assert listener.returncode == 0, err
    rows = {cells[0]: cells for cells in ([c.strip() for c in line.strip("│┃ ").split("│")] for line in out.splitlines())
            if cells and cells[0] in ("cup", "pizza")}
    assert set(rows) == {"cup", "pizza"}, out
    assert rows["cup"][1:3] == ["tracking", "4"] and rows["pizza"][1:3] == ["tracking", "2"], rows
    assert rows["cup"][3] == "(+0.000, +0.000, +0.500)" and rows["cup"][5] == "0.50", rows
    assert float(rows["cup"][7]) == pytest.approx(1000, abs=500)  # captured a second before it was sent
    assert "8 messages, 0 decode errors, 0 gaps" in err
