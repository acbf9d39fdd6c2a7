"""`vrprop record` and `vrprop replay` end to end: what the native publisher sends is recorded into
MCAP, replayed onto zenoh with its timing, and a subscriber cannot tell the replay from the original
(same keys, same decoded messages, in order); a cut-off recording replays what is intact."""
from __future__ import annotations

import json
import subprocess

import pytest

from conftest import VRPROP_CLI, Processes, finish, free_port, output, wait_listening

FRAMES = 100           # frames of the scripted motion: 3 messages each (two props' states and the frame bundle)
MESSAGES = 3 * FRAMES
RATE = 100             # frames a second


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """The scripted publisher's motion recorded once: (folder with run.mcap, what the publisher logged it sent)."""
    folder = tmp_path_factory.mktemp("recording")
    processes = Processes(folder)
    try:
        return folder, _record(processes, folder)
    finally:
        processes.kill_all()


def _record(processes, tmp_path):
    port = free_port()
    recorder = processes.start([*VRPROP_CLI, "record", str(tmp_path / "run.mcap"), "--listen", "--port", str(port),
                                "--count", str(MESSAGES), "--duration", "60"])
    wait_listening(port, recorder)
    publisher = processes.publisher("--connect", "--port", str(port), "--props", "cup,pizza:2", "--count", str(FRAMES),
                                    "--rate", str(RATE), "--wait-subscribers", "10", "--settle-ms", "500",
                                    "--log", str(tmp_path / "sent.jsonl"))
    publisher.wait(timeout=60)
    recorder.wait(timeout=60)
    assert recorder.returncode == 0, output(recorder)[1]
    assert f"{MESSAGES} messages recorded" in output(recorder)[1]
    return [json.loads(line) for line in (tmp_path / "sent.jsonl").read_text().splitlines()]


def _replay(processes, path, *args):
    port = free_port()
    listener = processes.python_listener("--listen", "--port", str(port), "--idle", "3", "--duration", "60")
    wait_listening(port, listener)
    replay = subprocess.run([*VRPROP_CLI, "replay", str(path), "--port", str(port), *args],
                            capture_output=True, text=True, timeout=120)
    return replay, finish(listener)


def _by_key(lines):
    out = {}
    for line in lines:
        out.setdefault(line["key"], []).append(line["message"])
    return out


def test_a_replayed_recording_is_what_was_published(processes, recording):
    from vrprop import protocol
    from vrprop.transport.recording import read
    folder, sent = recording
    recorded = read(folder / "run.mcap")
    assert recorded.damage is None and len(recorded.messages) == MESSAGES
    # What was recorded is what the publisher sent: every state of its log, by prop and sequence.
    states = {}
    for m in recorded.messages:
        message = protocol.decode(m.payload)
        if isinstance(message, protocol.PropState):
            states[(message.prop_id, message.sequence)] = message
    assert len(states) == len(sent) == 2 * FRAMES
    for s in sent:
        got = states[(s["prop_id"], s["sequence"])]
        assert list(got.position) == pytest.approx(s["position"]) and list(got.weights) == pytest.approx(s["weights"])

    replay, (received, summary) = _replay(processes, folder / "run.mcap", "--speed", "2")
    assert replay.returncode == 0, replay.stderr
    assert f"{MESSAGES} of {MESSAGES} messages replayed" in replay.stderr
    assert summary["decode_errors"] == 0 and summary["gaps"] == 0
    expected = [{"key": m.key, "message": protocol.message_dict(protocol.decode(m.payload))} for m in recorded.messages]
    assert _by_key(received) == _by_key(expected)
    span = (received[-1]["received_ns"] - received[0]["received_ns"]) / 1e9
    recorded_span = (recorded.messages[-1].log_time_ns - recorded.messages[0].log_time_ns) / 1e9
    assert 0.5 * recorded_span / 2 < span < 2 * recorded_span / 2, (span, recorded_span)  # --speed 2: half the spacing


def test_a_cut_off_recording_replays_what_is_intact(processes, recording, tmp_path):
    whole = (recording[0] / "run.mcap").read_bytes()
    (tmp_path / "cut.mcap").write_bytes(whole[: len(whole) * 2 // 3])
    replay, (received, _) = _replay(processes, tmp_path / "cut.mcap", "--speed", "0")
    assert replay.returncode == 1
    assert "is damaged after" in replay.stderr and "replaying those" in replay.stderr
    assert 0 < len(received) < MESSAGES
    (tmp_path / "junk.mcap").write_bytes(b"not a recording at all")
    junk = subprocess.run([*VRPROP_CLI, "replay", str(tmp_path / "junk.mcap")], capture_output=True, text=True, timeout=60)
    assert junk.returncode == 2 and "not an MCAP file" in junk.stderr and "Traceback" not in junk.stderr
