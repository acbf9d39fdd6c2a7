"""The headless sample app (`vrprop-track`) on rendered sequences: world-frame poses in
results.json near the ground truth, every bad input named, counted and survived, and `make demo`'s
script end to end on a tiny sequence (tracker -> zenoh -> Python and C# subscribers -> report)."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import BUILD, REPO

TRACK = BUILD / "native" / "bin" / "vrprop-track"
PROPS = REPO / "samples" / "props"


@pytest.fixture(scope="module")
def sequence(tmp_path_factory):
    """Four frames of the box and the pizza over the board, fingers over the box."""
    from vrprop import props
    from vrprop.synth.sequence import SequenceConfig, write_sequence
    out = tmp_path_factory.mktemp("headless") / "seq"
    write_sequence([props.load(PROPS / n) for n in ("box", "pizza")], out, SequenceConfig(frames=4, seed=11, hand=True))
    return out


def track(args, cwd=None, timeout=240):
    if not TRACK.exists():
        pytest.fail(f"{TRACK} is missing: run `make build` first")
    return subprocess.run([str(TRACK), *map(str, args)], capture_output=True, text=True, timeout=timeout, cwd=cwd)


def test_every_frame_is_tracked_in_the_world_frame_near_the_ground_truth(sequence, tmp_path):
    out = track([sequence, "--no-publish", "--out", tmp_path / "results.json"])
    assert out.returncode == 0, out.stderr
    assert "4 frames tracked in" in out.stderr
    results = json.loads((tmp_path / "results.json").read_text())
    truth = json.loads((sequence / "sequence.json").read_text())["frames"]
    assert results["props"] == ["box", "pizza"] and len(results["frames"]) == 4
    assert results["summary"]["frames_tracked"] == 4 and results["summary"]["frames_skipped"] == 0
    for got, gt in zip(results["frames"], truth):
        assert got["index"] == gt["index"] and got["camera"]["found"]
        assert np.linalg.norm(np.subtract(got["camera"]["position"], gt["camera_pose_world"]["position"])) < 0.003
        for name in ("box", "pizza"):
            p = got["props"][name]
            assert p["frame"] == "world" and p["tracking_state"] == "tracking", (name, p)
            error = np.linalg.norm(np.subtract(p["position"], gt["props"][name]["position"]))
            assert error < 0.03, f"{name} frame {gt['index']}: {100 * error:.1f} cm from the truth"
            assert set(p["stage_ms"]) == {"segment", "crop", "network", "position", "refine", "agreement"}


def test_a_missing_frame_is_named_counted_and_the_rest_tracked(sequence, tmp_path):
    broken = tmp_path / "seq"
    shutil.copytree(sequence, broken)
    (broken / "frames" / "000001_depth.png").unlink()
    (broken / "frames" / "000002_color.png").write_bytes(b"not a png")
    out = track([broken, "--no-publish", "--props", PROPS, "--out", tmp_path / "results.json"])
    assert out.returncode == 1, out.stderr
    assert "frame 1 skipped" in out.stderr and "000001_depth.png: missing" in out.stderr
    assert "frame 2 skipped" in out.stderr and "000002_color.png" in out.stderr
    results = json.loads((tmp_path / "results.json").read_text())
    assert [f["index"] for f in results["frames"]] == [0, 3]
    assert results["summary"]["frames_skipped"] == 2


@pytest.mark.parametrize("damage, message", [
    (lambda d: (d / "sequence.json").write_text("{ not json"), "not JSON"),
    (lambda d: (d / "sequence.json").unlink(), "cannot be read"),
    (lambda d: _edit(d, lambda doc: doc.pop("intrinsics")), 'missing "intrinsics"'),
    (lambda d: _edit(d, lambda doc: doc["intrinsics"].update(fx="wide")), "intrinsics.fx"),
    (lambda d: _edit(d, lambda doc: doc["props"][0].update(bundle="nowhere/box")), "nowhere/box"),
    (lambda d: _edit(d, lambda doc: doc["board"].update(dictionary="DICT_9X9_1")), "DICT_9X9_1"),
])
def test_an_unusable_sequence_is_a_clear_error(sequence, tmp_path, damage, message):
    broken = tmp_path / "seq"
    shutil.copytree(sequence, broken)
    damage(broken)
    out = track([broken, "--no-publish", "--out", tmp_path / "results.json"])
    assert out.returncode == 2
    assert message in out.stderr, out.stderr
    assert "Traceback" not in out.stderr and "terminate" not in out.stderr


def _edit(folder, change):
    doc = json.loads((folder / "sequence.json").read_text())
    change(doc)
    (folder / "sequence.json").write_text(json.dumps(doc))


def test_headset_poses_in_the_sequence_and_the_extrinsic_give_the_camera_pose(sequence, tmp_path):
    from scipy.spatial.transform import Rotation
    from vrprop.track.geometry import pose_from_json, pose_to_json
    X = np.eye(4)
    X[:3, :3], X[:3, 3] = Rotation.from_euler("xz", [-75, 5], degrees=True).as_matrix(), [0.01, -0.03, 0.09]
    T_board_headset = np.eye(4)   # the headset's world is not the board's: shifted and turned
    T_board_headset[:3, :3], T_board_headset[:3, 3] = Rotation.from_euler("z", 30, degrees=True).as_matrix(), [1, 2, 0]
    headset_world = tmp_path / "seq"
    shutil.copytree(sequence, headset_world)
    expected = []

    def add_headset_poses(doc):
        for frame in doc["frames"]:
            T_headset_world_camera = np.linalg.inv(T_board_headset) @ pose_from_json(frame["camera_pose_world"], "truth")
            frame["headset_pose"] = pose_to_json(T_headset_world_camera @ np.linalg.inv(X))
            expected.append(T_headset_world_camera)
    _edit(headset_world, add_headset_poses)
    (tmp_path / "extrinsic.json").write_text(json.dumps({"format": "vrprop-extrinsic", "format_version": 1,
                                                        "headset_to_camera": pose_to_json(X)}))
    out = track([headset_world, "--no-publish", "--out", tmp_path / "results.json", "--headset-extrinsic", tmp_path / "extrinsic.json"])
    assert out.returncode == 0, out.stderr
    results = json.loads((tmp_path / "results.json").read_text())
    truth = json.loads((sequence / "sequence.json").read_text())["frames"]
    assert len(results["frames"]) == len(expected) == len(truth) == 4
    for got, T, gt in zip(results["frames"], expected, truth):
        assert got["camera"]["found"]
        assert np.allclose(got["camera"]["position"], T[:3, 3], atol=1e-5), "the headset's pose, not the board's"
        box = got["props"]["box"]
        assert box["frame"] == "world" and box["tracking_state"] == "tracking"
        in_headset_world = np.linalg.inv(T_board_headset) @ np.append(gt["props"]["box"]["position"], 1)
        assert np.linalg.norm(np.subtract(box["position"], in_headset_world[:3])) < 0.03

    (tmp_path / "extrinsic.json").write_text(json.dumps({"format": "something else"}))
    bad = track([headset_world, "--no-publish", "--headset-extrinsic", tmp_path / "extrinsic.json"])
    assert bad.returncode == 2 and "vrprop-extrinsic" in bad.stderr


def test_hand_eye_from_a_sequence_detects_the_board_in_each_frame_and_names_a_headset_that_hardly_turned(sequence, tmp_path):
    from vrprop.track.geometry import pose_from_json, pose_to_json
    seq = tmp_path / "seq"
    shutil.copytree(sequence, seq)

    def add_headset_poses(doc):   # the headset is the camera (identity extrinsic); the recorded head barely turns
        for frame in doc["frames"]:
            frame["headset_pose"] = pose_to_json(pose_from_json(frame["camera_pose_world"], "truth"))
    _edit(seq, add_headset_poses)
    out = subprocess.run([sys.executable, "-m", "vrprop", "calibrate", "hand-eye", "--sequence", str(seq), "--out",
                          str(tmp_path / "extrinsic.json")], capture_output=True, text=True, cwd=REPO, timeout=300)
    assert out.returncode == 2 and "the headset turned at most" in out.stderr, out.stderr
    assert not (tmp_path / "extrinsic.json").exists()
    _edit(seq, lambda doc: doc["frames"][1].pop("headset_pose"))
    out = subprocess.run([sys.executable, "-m", "vrprop", "calibrate", "hand-eye", "--sequence", str(seq)],
                         capture_output=True, text=True, cwd=REPO, timeout=300)
    assert out.returncode == 2 and "frames[1] has no headset_pose" in out.stderr, out.stderr


def track_to_subscribers(sequence, rig: str, declare, results) -> subprocess.CompletedProcess:
    """Runs vrprop-track on `sequence`, publishing as `rig` to a zenoh session of this test that listens;
    `declare(session)` declares the test's subscribers first (undeclared once the app is done)."""
    import zenoh
    from conftest import free_port
    from vrprop.transport import loopback_config
    port = free_port()
    with zenoh.open(zenoh.Config.from_json5(loopback_config(listen=True, port=port))) as session:
        subscribers = declare(session)
        out = track([sequence, "--connect", "--port", str(port), "--rig", rig, "--wait-subscribers", "10", "--quiet",
                     "--out", results])
        time.sleep(0.5)  # the last messages in flight
        for s in subscribers:
            s.undeclare()
    return out


def test_bad_arguments_are_named():
    out = track(["--frobnicate"])
    assert out.returncode == 2 and "unknown option --frobnicate" in out.stderr
    out = track([])
    assert out.returncode == 2 and "missing SEQUENCE_DIR" in out.stderr


def test_the_demo_script_tracks_publishes_and_reports(sequence, tmp_path):
    """samples/demo.sh (what `make demo` runs) on a four-frame sequence: both subscribers get every message."""
    seq = tmp_path / "seq"
    shutil.copytree(sequence, seq)
    (seq / "recipe").write_text("box,pizza hand frames=4 seed=11\n")  # the script's cache key: it reuses this sequence
    env = {**os.environ, "DEMO_FRAMES": "4", "DEMO_SEED": "11", "DEMO_SEQUENCE": str(seq), "DEMO_OUT": str(tmp_path / "out")}
    out = subprocess.run(["bash", str(REPO / "samples" / "demo.sh")], capture_output=True, text=True, timeout=300, env=env)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "the demo sequence is in" in out.stdout
    report = (tmp_path / "out" / "report.md").read_text()
    for line in ("| `prop/box/state` | 4 | 4 | 0 |", "| `prop/pizza/state` | 4 | 4 | 0 |", "| `camera` | 4 | 4 | 0 |"):
        assert line in report, report
    assert "16 messages, 0 decode errors, 0 gaps" in out.stdout  # the C# and Python subscribers' summaries
    assert out.stdout.count("16 messages, 0 decode errors, 0 gaps") == 2
    box = next(line for line in report.splitlines() if line.startswith("| box | 4 |"))
    mean_cm = float(box.split("|")[4])
    assert mean_cm < 2.0, box
    for picture in ("contact_sheet.jpg", "tracking.gif", "errors.png", "latency.png"):
        assert (tmp_path / "out" / picture).stat().st_size > 10_000, picture


def test_smoothing_options_reach_the_tracker_and_bad_ones_are_named(sequence, tmp_path):
    plain = track([sequence, "--no-publish", "--out", tmp_path / "plain.json", "--quiet"])
    smooth = track([sequence, "--no-publish", "--out", tmp_path / "smooth.json", "--quiet", "--smooth", "3",
                    "--predict-frames", "2"])
    assert plain.returncode == 0 and smooth.returncode == 0, smooth.stderr
    a, b = (json.loads((tmp_path / f"{n}.json").read_text())["frames"] for n in ("plain", "smooth"))
    first = [np.subtract(a[0]["props"]["box"]["position"], b[0]["props"]["box"]["position"])]
    assert np.allclose(first, 0, atol=1e-6)   # one measurement: nothing to average yet
    later = np.mean([a[i]["props"]["box"]["position"] for i in (1, 2, 3)], axis=0)
    assert np.allclose(b[3]["props"]["box"]["position"], later, atol=1e-5)  # the window's mean of the last three
    bad = track([sequence, "--no-publish", "--out", tmp_path / "bad.json", "--smooth", "0"])
    assert bad.returncode == 2 and "smoothing_window" in bad.stderr


def test_async_mode_at_the_sequences_rate_tracks_the_newest_frames_and_counts_the_rest(sequence, tmp_path):
    out = track([sequence, "--no-publish", "--async", "--realtime", "--out", tmp_path / "r.json", "--quiet"])
    assert out.returncode == 0, out.stderr
    results = json.loads((tmp_path / "r.json").read_text())
    summary = results["summary"]
    assert summary["frames_submitted"] == 4
    assert summary["frames_tracked"] + summary["frames_dropped"] == 4 and summary["frames_tracked"] >= 1
    assert 1 <= len(results["frames"]) <= summary["frames_tracked"]   # the app records what it sees tracked when it looks
    indices = [f["index"] for f in results["frames"]]
    assert indices == sorted(set(indices)) and indices[-1] == 3   # in order, each once, the last frame tracked
    truth = json.loads((sequence / "sequence.json").read_text())["frames"]
    for f in results["frames"]:
        gt = truth[f["index"]]["props"]["box"]["position"]
        assert np.linalg.norm(np.subtract(f["props"]["box"]["position"], gt)) < 0.03


def test_a_props_liveliness_token_follows_its_tracking(sequence, tmp_path):
    """Frames 0-1 show the box, frame 2 is blank (the box lost), frame 3 shows it again: subscribers
    see its token appear, go and come back."""
    import threading

    import cv2
    seq = tmp_path / "seq"
    shutil.copytree(sequence, seq)
    blank = cv2.imread(str(seq / "frames" / "000002_color.png")) * 0
    cv2.imwrite(str(seq / "frames" / "000002_color.png"), blank)
    cv2.imwrite(str(seq / "frames" / "000002_depth.png"), np.zeros(blank.shape[:2], np.uint16))
    events, lock = [], threading.Lock()

    def on_token(sample):
        with lock:
            events.append((str(sample.kind), str(sample.key_expr)))
    out = track_to_subscribers(seq, "lt", lambda session: [
        session.liveliness().declare_subscriber("vrprop/lt/prop/box", on_token),
        session.declare_subscriber("vrprop/lt/**", lambda sample: None)],  # what --wait-subscribers waits for
        tmp_path / "r.json")
    assert out.returncode == 0, out.stderr
    states = [f["props"]["box"]["tracking_state"] for f in json.loads((tmp_path / "r.json").read_text())["frames"]]
    assert states == ["tracking", "tracking", "lost", "tracking"], states
    kinds = [kind.rsplit(".", 1)[-1] for kind, _ in events]
    assert kinds[:3] == ["PUT", "DELETE", "PUT"], events   # (the last DELETE: the session closing)


def test_the_camera_pose_of_every_frame_reaches_a_subscriber_as_the_app_wrote_it(sequence, tmp_path):
    """vrp_publisher_publish_camera_pose end to end: the tracker's camera pose of each frame, published on
    `vrprop/<rig>/camera/pose`, decodes to the pose results.json holds for that frame (float32 on the wire)."""
    import threading

    from vrprop import protocol
    received, lock = [], threading.Lock()

    def on_pose(sample):
        with lock:
            received.append((str(sample.key_expr), protocol.decode(bytes(sample.payload))))
    out = track_to_subscribers(sequence, "cp", lambda session: [
        session.declare_subscriber("vrprop/cp/camera/pose", on_pose)], tmp_path / "r.json")
    assert out.returncode == 0, out.stderr
    frames = json.loads((tmp_path / "r.json").read_text())["frames"]
    assert len(received) == len(frames) == 4, received
    for i, ((key, pose), frame) in enumerate(zip(received, frames)):
        assert key == "vrprop/cp/camera/pose" and isinstance(pose, protocol.CameraPose)
        assert pose.sequence == i and pose.tracking_state == protocol.TrackingState.TRACKING
        assert np.allclose(pose.position, frame["camera"]["position"], atol=1e-6)
        assert np.allclose(pose.orientation, frame["camera"]["orientation"], atol=1e-6)
