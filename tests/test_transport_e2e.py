"""Native publisher -> zenoh -> Python and C# subscribers, each in its own process (issue: protocol v1)."""
from __future__ import annotations

import json
import signal
import struct
import time

from conftest import finish, free_port, output, publish, wait_listening

PROPS = "cup,pizza:2"
MESSAGES_PER_FRAME = 3  # one bundle + one state per prop
# Above any camera's frame rate. The publisher drops rather than blocks under congestion (by design:
# a slow subscriber must never stall the tracker), and at 500 frames/s (1500 messages/s to two
# listeners) a loaded CI machine dropped 17 of 600 mid-stream, counted as gaps by both listeners;
# throughput under congestion is the transport bench's and the C# transport test's to measure.
RATE_FPS = 100


def f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def states_by_key(messages: list[dict]) -> dict:
    """(key, prop_id, sequence) -> the record's values, for every record of every message."""
    out = {}
    for m in messages:
        body = m["message"]
        records = body["records"] if body["type"] == "frame_bundle" else [body["record"]]
        for r in records:
            out[(m["key"], r["prop_id"], r["sequence"])] = (r["capture_time_ns"], r["publish_time_ns"], r["position"],
                                                            r["orientation"], r["weights"], r["confidence"], r["frame"])
    return out


def test_python_and_csharp_receive_every_message_and_decode_identical_values(processes, tmp_path):
    frames = 200
    py_port, cs_port = free_port(), free_port()
    expected = frames * MESSAGES_PER_FRAME
    py = processes.python_listener("--listen", "--port", str(py_port), "--count", str(expected), "--duration", "60")
    cs = processes.csharp_listener("--listen", "--port", str(cs_port), "--count", str(expected), "--duration", "60")
    wait_listening(py_port, py)
    wait_listening(cs_port, cs)
    log = tmp_path / "sent.jsonl"
    pub = processes.publisher("--connect", "--endpoint", f"tcp/127.0.0.1:{py_port}", "--endpoint", f"tcp/127.0.0.1:{cs_port}",
                              "--props", PROPS, "--count", str(frames), "--rate", str(RATE_FPS), "--settle-ms", "500", "--log", str(log))
    assert pub.wait(timeout=60) == 0, output(pub)[1]

    py_messages, py_summary = finish(py)
    cs_messages, cs_summary = finish(cs)
    for summary in (py_summary, cs_summary):
        assert summary["messages"] == expected
        assert (summary["decode_errors"], summary["gaps"], summary["restarts"]) == (0, 0, 0)

    py_states, cs_states = states_by_key(py_messages), states_by_key(cs_messages)
    assert len(py_states) == frames * 2 * 2  # per-prop keys + bundle records
    assert py_states == cs_states, "Python and C# decoded different values"

    # ... and both are what the publisher sent (it logs f32 values with 9 significant digits).
    sent = [json.loads(line) for line in log.read_text().splitlines()]
    assert len(sent) == frames * 2
    for s in sent:
        got = py_states[(f"vrprop/lab/prop/{s['prop_id']}/state", s["prop_id"], s["sequence"])]
        assert got[0] == s["capture_time_ns"]
        assert got[2] == [f32(v) for v in s["position"]]
        assert got[3] == [f32(v) for v in s["orientation"]]
        assert got[4] == [f32(v) for v in s["weights"]]
        bundled = py_states[("vrprop/lab/frame", s["prop_id"], s["sequence"])]
        assert bundled == got


def test_a_subscriber_started_before_the_publisher_receives_everything(processes):
    """The default set-up: the subscriber connects, and keeps retrying until the publisher listens."""
    port, frames = free_port(), 20
    py = processes.python_listener("--port", str(port), "--count", str(frames * MESSAGES_PER_FRAME), "--duration", "60")
    time.sleep(1.5)  # the publisher is not there yet
    assert py.poll() is None
    pub = processes.publisher("--listen", "--port", str(port), "--props", PROPS, "--count", str(frames), "--rate", "200")
    assert pub.wait(timeout=60) == 0, output(pub)[1]
    _, summary = finish(py)
    assert summary["messages"] == frames * MESSAGES_PER_FRAME
    assert summary["gaps"] == 0


def test_subscribers_survive_the_publisher_being_killed_and_restarted(processes):
    py_port, cs_port = free_port(), free_port()
    py = processes.python_listener("--listen", "--port", str(py_port), "--duration", "8")
    cs = processes.csharp_listener("--listen", "--port", str(cs_port), "--duration", "8")
    wait_listening(py_port, py)
    wait_listening(cs_port, cs)
    endpoints = ["--connect", "--endpoint", f"tcp/127.0.0.1:{py_port}", "--endpoint", f"tcp/127.0.0.1:{cs_port}",
                 "--props", PROPS, "--settle-ms", "500"]
    first = processes.publisher(*endpoints, "--count", "100000", "--rate", "200")
    time.sleep(2.0)
    first.send_signal(signal.SIGKILL)
    first.wait()
    second = processes.publisher(*endpoints, "--count", "50", "--rate", "200")
    assert second.wait(timeout=30) == 0, output(second)[1]
    for proc in (py, cs):
        messages, summary = finish(proc)
        assert summary["decode_errors"] == 0
        assert summary["restarts"] >= 1, summary
        # Every state of the second run arrived: the last 50 sequences of each per-prop stream.
        for prop in ("cup", "pizza"):
            key = f"vrprop/lab/prop/{prop}/state"
            seqs = [m["message"]["record"]["sequence"] for m in messages if m["key"] == key]
            restart = max(i for i in range(1, len(seqs)) if seqs[i] < seqs[i - 1])
            assert seqs[restart:] == list(range(50)), (prop, seqs[restart - 3:restart + 3])


def test_bad_messages_are_counted_and_dropped_and_the_next_good_one_still_arrives(processes):
    """Garbage on a vrprop key (truncated, wrong magic, future major version, random bytes) between
    good messages: both subscribers count each as a decode error and keep receiving."""
    from vrprop import protocol

    py_port, cs_port = free_port(), free_port()
    py = processes.python_listener("--listen", "--port", str(py_port), "--count", "20", "--duration", "60")
    cs = processes.csharp_listener("--listen", "--port", str(cs_port), "--count", "20", "--duration", "60")
    wait_listening(py_port, py)
    wait_listening(cs_port, cs)
    good = protocol.encode(protocol.PropState("cup", position=(0.0, 0.0, 0.5), orientation=(0.0, 0.0, 0.0, 1.0),
                                              confidence=0.5, tracking_state=protocol.TrackingState.TRACKING))
    bad = [good[:20], b"XXXX" + good[4:], good[:4] + b"\x09" + good[5:], bytes(range(40)), b""]
    key = "vrprop/lab/prop/cup/state"
    publish([py_port, cs_port], [(key, lambda now, m=m: m) for i in range(20) for m in (good, bad[i % len(bad)])])
    for proc in (py, cs):
        _, summary = finish(proc)
        assert summary["messages"] == 20
        assert summary["decode_errors"] >= 19, summary  # the last bad one may follow the 20th good one


def test_subscribers_discover_live_props_through_liveliness_tokens(processes):
    """The publisher declares a token per prop while it runs; they vanish when it stops."""
    from vrprop.transport import Listener, load_config

    port = free_port()
    with Listener("vrprop/**", load_config(None, listen=True, port=port)) as listener:
        pub = processes.publisher("--connect", "--port", str(port), "--props", PROPS, "--count", "300", "--rate", "100")
        deadline = time.monotonic() + 10
        while listener.live_props != {"lab/cup", "lab/pizza"} and time.monotonic() < deadline:
            listener.receive(timeout=0.05)
        assert listener.live_props == {"lab/cup", "lab/pizza"}
        assert pub.wait(timeout=30) == 0
        deadline = time.monotonic() + 10
        while listener.live_props and time.monotonic() < deadline:
            listener.receive(timeout=0.05)
        assert listener.live_props == set()
