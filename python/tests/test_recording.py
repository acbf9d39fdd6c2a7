"""Recordings of VRProp traffic (transport/recording.py): MCAP written and read back, replay pacing, damage."""
from __future__ import annotations

import pytest


def test_a_recording_keeps_keys_payloads_and_times_and_replays_them_paced(tmp_path):
    from vrprop.transport.recording import Recorded, Recorder, paced, read
    recorder = Recorder(tmp_path / "r.mcap")
    sent = [("vrprop/lab/prop/cup/state", bytes([i]) * 40, 1_000_000_000 + i * 50_000_000) for i in range(30)]
    sent.append(("vrprop/lab/frame", b"\x00" * 10, 1_000_000_000 + 29 * 50_000_000))
    for key, payload, t in sent:
        recorder.add(key, payload, t)
    recorder.close()
    reading = read(tmp_path / "r.mcap")
    assert reading.damage is None
    assert [(m.key, m.payload, m.log_time_ns) for m in reading.messages] == sent

    now, waits = [0.0], []

    def sleep(s):
        waits.append(s)
        now[0] += s
    out = list(paced([Recorded(k, p, t) for k, p, t in reversed(sent)], 2.0, clock=lambda: now[0], sleep=sleep))
    assert [m.log_time_ns for m in out] == sorted(t for _, _, t in sent)   # in time order whatever the file order
    assert now[0] == pytest.approx(29 * 0.05 / 2)                          # the recorded span at twice the speed
    assert list(paced(reading.messages, 0.0, clock=lambda: 0.0, sleep=sleep)) and len(waits) == 29


def test_a_damaged_recording_gives_what_is_intact_and_a_foreign_file_is_named(tmp_path):
    from vrprop.transport.recording import Recorder, read
    recorder = Recorder(tmp_path / "r.mcap")
    for i in range(2000):
        recorder.add(f"vrprop/lab/prop/p{i % 3}/state", bytes([i % 256]) * 100, i)
    recorder.close()
    whole = (tmp_path / "r.mcap").read_bytes()
    (tmp_path / "cut.mcap").write_bytes(whole[: len(whole) // 2])
    reading = read(tmp_path / "cut.mcap")
    assert reading.damage and 0 < len(reading.messages) < 2000
    assert [m.log_time_ns for m in reading.messages] == list(range(len(reading.messages)))
    (tmp_path / "x.mcap").write_bytes(b"PNG and friends")
    with pytest.raises(ValueError, match="not an MCAP file"):
        read(tmp_path / "x.mcap")
