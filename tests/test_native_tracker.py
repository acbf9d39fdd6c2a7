"""The native tracker driven from Python (vrprop.native over libvrprop.so): several props in one
rendered frame are each found, bad frames are refused and counted from Python too, and
`vrprop eval --backend both` runs both trackers on the same frames and writes them side by side."""
from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

from conftest import REPO, VRPROP_CLI

PROPS = REPO / "samples" / "props"


@pytest.fixture(scope="module")
def two_props_frame():
    """The box and the cup in one cluttered frame, apart: (rgb, depth, {name: (R, t, w)})."""
    from vrprop import props
    from vrprop.synth.backgrounds import background, background_depth
    from vrprop.synth.camera import Intrinsics, euler_xyz, pose_matrix
    from vrprop.synth.depth_noise import apply_depth_noise
    from vrprop.synth.renderer import Lighting, PropInstance, Renderer
    k = Intrinsics()
    rng = np.random.default_rng(8100)
    truth = {"box": (euler_xyz(0.4, 0.7, 0.2), k.backproject(260, 240, 0.55), np.zeros(0, np.float32)),
             "cup": (euler_xyz(-0.3, 1.9, 0.1), k.backproject(600, 230, 0.6), np.zeros(0, np.float32))}
    bundles = {n: props.load(PROPS / n) for n in truth}
    renderer = Renderer(k)
    try:
        r = renderer.render([PropInstance(bundles[n].model, pose_matrix(R, t), w) for n, (R, t, w) in truth.items()],
                            lighting=Lighting())
    finally:
        renderer.close()
    mask = r.labels > 0
    rgb = np.where(mask[..., None], r.color, background(rng, k.height, k.width))
    depth = apply_depth_noise(np.where(mask, r.depth, background_depth(rng, k.height, k.width, k)), rng)
    return k, bundles, rgb, depth.astype(np.float32), truth


def test_every_prop_in_the_frame_is_found(native_lib_dir, two_props_frame):
    from vrprop.learn.evaluate import rms_cm
    from vrprop.native import NativeTracker
    k, bundles, rgb, depth, truth = two_props_frame
    tracker = NativeTracker([PROPS / "box", PROPS / "cup"], k)
    results = tracker(rgb, depth)
    assert [r.prop for r in results] == ["box", "cup"]
    for r in results:
        R, t, w = truth[r.prop]
        model = bundles[r.prop].model
        error = rms_cm(model.deformed(r.weights) @ r.R.T + r.t, model.deformed(w) @ R.T + t)
        assert r.tracked and error < 1.0, f"{r.prop}: {error:.2f} cm"
        assert abs(r.t[0] - t[0]) < 0.02, f"{r.prop} was placed on the other prop"
    for one, two in zip(results, NativeTracker([PROPS / "box", PROPS / "cup"], k, prop_threads=2)(rgb, depth)):
        assert (one.tracked, one.R.tolist(), one.t.tolist()) == (two.tracked, two.R.tolist(), two.t.tolist())   # threads change nothing


def test_a_bad_frame_is_a_clear_error_counted_and_harmless(native_lib_dir, two_props_frame):
    from vrprop.native import NativeError, NativeTracker
    k, _, rgb, depth, _ = two_props_frame
    tracker = NativeTracker([PROPS / "box"], k)
    with pytest.raises(NativeError, match="VRP_ERROR_BAD_FRAME: .*640x480.*848x480"):
        tracker(rgb[:, :640], depth[:, :640])
    assert tracker.bad_frames() == 1
    assert tracker(rgb, depth)[0].tracked


def test_eval_runs_both_trackers_on_the_same_frames(native_lib_dir, tmp_path):
    out = subprocess.run(VRPROP_CLI + ["eval", "--prop", "box", "--sequences", "1", "--frames", "3", "--seed", "8200",
                                       "--backend", "both", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=600, cwd=REPO)
    assert out.returncode == 0, out.stderr
    row = json.loads((tmp_path / "accuracy.json").read_text())["box"]
    native, python = row["native"], row
    assert native["tracked"] == python["tracked"] == 3
    assert native["rms_cm_refined"] < 1.0 and python["rms_cm_refined"] < 1.0
    assert "## (c) native beside the Python reference" in (tmp_path / "accuracy.md").read_text()


def test_egocentric_eval_scores_both_props_of_a_scene_on_both_trackers(native_lib_dir, tmp_path):
    """Two props of shared colours, a hand over the first: each tracker on its own prop, both backends."""
    out = subprocess.run(VRPROP_CLI + ["eval", "--scene", "egocentric", "--prop", "box+pizza", "--condition", "hand",
                                       "--sequences", "1", "--frames", "3", "--seed", "8300", "--backend", "both",
                                       "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=600, cwd=REPO)
    assert out.returncode == 0, out.stderr
    results = json.loads((tmp_path / "egocentric.json").read_text())["results"]
    for backend in ("python", "native"):
        for prop in ("box", "pizza"):
            row = results[backend]["box+pizza"][prop]["hand"]
            assert row["frames"] == row["tracked"] == 3, (backend, prop, row)
            assert row["wrong_target_frames"] == 0 and row["rms_cm_mean"] < 2.0, (backend, prop, row)
            assert 0 < row["ms_median"] <= row["ms_p99"] <= row["ms_max"] < 60_000, (backend, prop, row)   # each prop timed
    for prop in ("box", "pizza"):   # the reference (~10x slower) takes longer on the very same frames
        assert results["python"]["box+pizza"][prop]["hand"]["ms_median"] > results["native"]["box+pizza"][prop]["hand"]["ms_median"]
    assert "| box+pizza | box | hand |" in (tmp_path / "egocentric.md").read_text()
    assert (tmp_path / "egocentric_box_pizza.jpg").exists()


def test_egocentric_eval_names_an_unknown_condition(tmp_path):
    out = subprocess.run(VRPROP_CLI + ["eval", "--scene", "egocentric", "--condition", "fog", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=120, cwd=REPO)
    assert out.returncode == 2 and "unknown condition(s) ['fog']" in out.stderr


@pytest.fixture(scope="module")
def board_sequence(tmp_path_factory):
    """Three frames of the box and the pizza over the board: (doc, [(frame, rgb, depth_m)])."""
    import cv2
    from vrprop import props
    from vrprop.synth.sequence import SequenceConfig, write_sequence
    out = tmp_path_factory.mktemp("board_seq")
    write_sequence([props.load(PROPS / n) for n in ("box", "pizza")], out, SequenceConfig(frames=3, seed=7))
    doc = json.loads((out / "sequence.json").read_text())
    frames = [(f, np.ascontiguousarray(cv2.imread(str(out / f["color"]))[..., ::-1]),
               cv2.imread(str(out / f["depth"]), cv2.IMREAD_UNCHANGED).astype(np.float32) * doc["depth_scale_m"])
              for f in doc["frames"]]
    assert len(frames) == 3  # each test looks at every frame
    return doc, frames


def test_native_localisation_matches_the_reference_and_props_come_out_in_the_world_frame(native_lib_dir, board_sequence):
    from scipy.spatial.transform import Rotation
    from vrprop.native import NativeTracker
    from vrprop.synth.camera import Intrinsics
    from vrprop.track.localisation import BoardSpec, Localiser
    doc, frames = board_sequence
    k, board = Intrinsics(**doc["intrinsics"]), BoardSpec(**doc["board"])
    reference = Localiser(board, k)
    world = NativeTracker([PROPS / "box"], k, board=board)
    camera = NativeTracker([PROPS / "box"], k)
    for f, rgb, depth in frames:
        expected = reference(rgb)
        in_world, in_camera = world(rgb, depth)[0], camera(rgb, depth)[0]
        pose = world.camera_pose()
        assert pose.found and expected.found and pose.markers == expected.markers
        T = pose.T_world_camera
        assert np.linalg.norm(T[:3, 3] - expected.T_world_camera[:3, 3]) < 0.001
        assert Rotation.from_matrix(T[:3, :3].T @ expected.T_world_camera[:3, :3]).magnitude() < np.radians(0.1)
        assert in_world.world and not in_camera.world and in_world.tracked
        assert np.allclose(in_world.t, T[:3, :3] @ in_camera.t + T[:3, 3], atol=1e-5)
        assert np.allclose(in_world.R, T[:3, :3] @ in_camera.R, atol=1e-5)
        truth = np.array(f["props"]["box"]["position"])
        assert np.linalg.norm(in_world.t - truth) < 0.01, (in_world.t, truth)


def test_native_white_balance_is_the_reference_and_brings_back_a_prop_a_colour_cast_hid(native_lib_dir, board_sequence):
    from vrprop.native import NativeTracker
    from vrprop.synth.camera import Intrinsics
    from vrprop.track.localisation import BoardSpec
    from vrprop.track.white_balance import WhiteBalance
    doc, frames = board_sequence
    k, board = Intrinsics(**doc["intrinsics"]), BoardSpec(**doc["board"])
    cast = np.array([0.85, 0.8, 1.05])   # a tuning-seed cast (6404) under which both props were lost without white balance
    balanced, plain = NativeTracker([PROPS / "box", PROPS / "pizza"], k, board=board), \
        NativeTracker([PROPS / "box", PROPS / "pizza"], k, board=board, white_balance=False)
    reference = WhiteBalance(board, k)
    found = {"balanced": 0, "plain": 0}
    for f, rgb, depth in frames:
        shifted = np.clip(rgb * cast, 0, 255).astype(np.uint8)
        with_wb, without = balanced(shifted, depth), plain(shifted, depth)
        pose = balanced.camera_pose()
        expected = reference.measure(shifted, pose.T_world_camera)   # the reference on the native camera pose
        assert expected.measured and pose.white_samples == expected.samples
        assert np.allclose(pose.white_balance, expected.gains, atol=1e-6)
        assert np.allclose(pose.white_balance, cast.mean() / cast, rtol=0.05), "the cast undone, within the paper's shading"
        assert plain.camera_pose().white_balance == (1.0, 1.0, 1.0)
        for name, results in (("balanced", with_wb), ("plain", without)):
            box = results[0]
            truth = np.array(f["props"]["box"]["position"])
            found[name] += box.tracked and np.linalg.norm(box.t - truth) < 0.01
    assert found["balanced"] == len(frames) and found["plain"] == 0, f"box found within 1 cm: {found}"


def test_a_headset_pose_gives_the_camera_pose_as_the_reference_composes_it(native_lib_dir, board_sequence):
    from scipy.spatial.transform import Rotation
    from vrprop.native import NativeTracker
    from vrprop.synth.camera import Intrinsics
    from vrprop.track.localisation import camera_from_headset
    doc, frames = board_sequence
    k = Intrinsics(**doc["intrinsics"])
    X = np.eye(4)   # the camera 8 cm in front of the headset, turned down 80 degrees
    X[:3, :3], X[:3, 3] = Rotation.from_euler("x", -80, degrees=True).as_matrix(), [0.0, -0.02, 0.08]
    headset = NativeTracker([PROPS / "box"], k, headset_to_camera=X)
    camera = NativeTracker([PROPS / "box"], k)
    for i, (f, rgb, depth) in enumerate(frames):
        H = np.eye(4)
        H[:3, :3], H[:3, 3] = Rotation.from_rotvec([0.1 * i, 0.4, -0.2]).as_matrix(), [0.3, 1.5 + 0.01 * i, -0.4]
        in_headset_world, in_camera = headset(rgb, depth, T_world_headset=H)[0], camera(rgb, depth)[0]
        pose = headset.camera_pose()
        expected = camera_from_headset(H, X)
        assert pose.found and pose.confidence == 1.0
        assert np.allclose(pose.T_world_camera, expected, atol=2e-6)
        assert in_headset_world.world and in_headset_world.tracked
        assert np.allclose(in_headset_world.t, expected[:3, :3] @ in_camera.t + expected[:3, 3], atol=1e-5)
    with pytest.raises(Exception, match="headset_pose.position is not finite"):
        bad = np.eye(4)
        bad[1, 3] = np.nan
        headset(frames[0][1], frames[0][2], T_world_headset=bad)
    assert headset.bad_frames() == 1


def test_native_smoothing_and_prediction_are_the_reference_temporal_stage_on_world_poses(native_lib_dir, board_sequence):
    from vrprop.native import NativeTracker
    from vrprop.synth.camera import Intrinsics
    from vrprop.track.localisation import BoardSpec
    from vrprop.track.temporal import Measurement, Temporal, TemporalOptions
    doc, frames = board_sequence
    k, board = Intrinsics(**doc["intrinsics"]), BoardSpec(**doc["board"])
    options = TemporalOptions(window=3, predict_frames=1)
    smoothed = NativeTracker([PROPS / "box"], k, board=board, temporal=options)
    raw = NativeTracker([PROPS / "box"], k, board=board)
    reference = Temporal(options)
    blank = (np.full_like(frames[0][1], 90), np.zeros_like(frames[0][2]))
    states = []
    for i, (rgb, depth) in enumerate([(f[1], f[2]) for f in frames] + [blank, blank]):
        time_s = i / 30
        got, measured = smoothed(rgb, depth, capture_time_ns=round(time_s * 1e9))[0], raw(rgb, depth)[0]
        expected = reference(Measurement(measured.R, measured.t, measured.weights, measured.confidence)
                             if measured.tracked else None, time_s)
        assert (got.tracked, got.predicted) == (expected.state == "tracking", expected.state == "predicted"), i
        states.append(expected.state)
        if expected.state != "lost":
            assert got.world and np.allclose(got.t, expected.t, atol=1e-5), (i, got.t, expected.t)
            assert np.allclose(got.R, expected.R, atol=1e-5), i
    assert states == ["tracking"] * len(frames) + ["predicted", "lost"]  # poses compared on all but the last
