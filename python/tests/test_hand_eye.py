"""Hand-eye calibration (track/hand_eye.py, `vrprop calibrate hand-eye`) on synthetic pairs with a known answer."""
import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vrprop.cli import main
from vrprop.track.geometry import pose_from_json, pose_to_json
from vrprop.track.hand_eye import calibrate_hand_eye
from vrprop.track.localisation import camera_from_headset

TEST_SEED = 20261217   # not a tuning seed: nothing here was tuned


def transform(rotvec_deg, t) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(np.radians(rotvec_deg)).as_matrix()
    T[:3, 3] = t
    return T


def synthetic_pairs(rng, n=12, noise_mm=0.0, noise_deg=0.0):
    """A headset turning about different axes over a board lying still; the board measured by the camera."""
    X = transform([3, -88, 2], [0.03, -0.02, 0.08])             # camera on the headset's front, looking down-ish
    T_world_board = transform([180, 0, 30], [0.4, 0.1, -1.0])
    heads, boards = [], []
    for _ in range(n):
        H = transform(rng.uniform(-35, 35, 3), rng.uniform(-0.2, 0.2, 3) + [0, 0, 0.3])
        B = np.linalg.inv(H @ X) @ T_world_board                  # T_camera_board
        B = transform(rng.normal(0, noise_deg, 3), rng.normal(0, noise_mm / 1000, 3)) @ B
        heads.append(H)
        boards.append(B)
    return X, T_world_board, heads, boards


def angle_deg(A, B) -> float:
    return float(np.degrees(Rotation.from_matrix(A[:3, :3].T @ B[:3, :3]).magnitude()))


def test_exact_pairs_give_the_extrinsic_and_the_board_back():
    X, T_world_board, heads, boards = synthetic_pairs(np.random.default_rng(TEST_SEED))
    r = calibrate_hand_eye(heads, boards)
    assert np.allclose(r.T_headset_camera, X, atol=1e-6)
    assert np.allclose(r.T_world_board, T_world_board, atol=1e-6)
    assert r.residual_mm < 1e-3 and r.residual_deg < 1e-4 and r.pairs == 12


@pytest.mark.parametrize("method", ["park", "tsai", "daniilidis"])
def test_noisy_pairs_give_the_extrinsic_within_the_noise_and_say_how_well_they_agree(method):
    X, _, heads, boards = synthetic_pairs(np.random.default_rng(TEST_SEED + 1), n=30, noise_mm=1.0, noise_deg=0.2)
    r = calibrate_hand_eye(heads, boards, method)
    assert np.linalg.norm(r.T_headset_camera[:3, 3] - X[:3, 3]) < 0.004, method   # 1 mm, 0.2 deg per pair at ~1 m
    assert angle_deg(r.T_headset_camera, X) < 0.3, method
    assert 0.5 < r.residual_mm < 30 and 0.05 < r.residual_deg < 1.0, "the residual reports the pairs' disagreement"


def test_too_few_pairs_a_still_headset_or_a_bad_rotation_is_named():
    X, _, heads, boards = synthetic_pairs(np.random.default_rng(TEST_SEED + 2))
    with pytest.raises(ValueError, match="at least 3"):
        calibrate_hand_eye(heads[:2], boards[:2])
    with pytest.raises(ValueError, match="they come in pairs"):
        calibrate_hand_eye(heads, boards[:-1])
    still = [heads[0] @ transform([0.5 * i, 0, 0], [0.01 * i, 0, 0]) for i in range(5)]
    with pytest.raises(ValueError, match="turned at most"):
        calibrate_hand_eye(still, boards[:5])
    bent = [h.copy() for h in heads]
    bent[3][:3, :3] *= 1.1
    with pytest.raises(ValueError, match=r"headset poses\[3\]: its rotation is not a rotation"):
        calibrate_hand_eye(bent, boards)
    with pytest.raises(ValueError, match="method"):
        calibrate_hand_eye(heads, boards, "magic")


def test_the_camera_pose_from_a_headset_is_the_headset_pose_then_the_extrinsic():
    H, X = transform([10, 20, 30], [1, 2, 3]), transform([-5, 0, 90], [0.05, 0, 0.1])
    assert np.allclose(camera_from_headset(H, X), H @ X)
    p = np.array([0.1, 0.2, 0.3, 1])
    assert np.allclose(camera_from_headset(H, X) @ p, H @ (X @ p)), "a camera point goes to the headset, then the world"


def test_poses_in_json_round_trip_and_bad_ones_are_named():
    T = transform([10, -40, 75], [0.1, -0.2, 0.3])
    assert np.allclose(pose_from_json(pose_to_json(T), "x"), T, atol=1e-9)
    with pytest.raises(ValueError, match="pairs\\[0\\].headset: orientation is not a unit quaternion"):
        pose_from_json({"position": [0, 0, 0], "orientation": [0, 0, 0, 2]}, "pairs[0].headset")
    with pytest.raises(ValueError, match="position"):
        pose_from_json({"position": [0, float("nan"), 0], "orientation": [0, 0, 0, 1]}, "p")
    with pytest.raises(ValueError, match="position and orientation"):
        pose_from_json({"orientation": [0, 0, 0, 1]}, "p")


def test_the_command_writes_the_extrinsic_a_tracker_takes(tmp_path, capsys):
    X, _, heads, boards = synthetic_pairs(np.random.default_rng(TEST_SEED + 3), n=15, noise_mm=0.5, noise_deg=0.1)
    pairs = tmp_path / "pairs.json"
    pairs.write_text(json.dumps({"format": "vrprop-hand-eye-pairs", "format_version": 1,
                                 "pairs": [{"headset": pose_to_json(h), "board": pose_to_json(b)} for h, b in zip(heads, boards)]}))
    out = tmp_path / "extrinsic.json"
    assert main(["calibrate", "hand-eye", "--pairs", str(pairs), "--out", str(out)]) == 0
    assert "from 15 pairs" in capsys.readouterr().out
    result = json.loads(out.read_text())
    assert result["format"] == "vrprop-extrinsic" and result["pairs"] == 15
    got = pose_from_json(result["headset_to_camera"], "headset_to_camera")
    assert np.linalg.norm(got[:3, 3] - X[:3, 3]) < 0.003 and angle_deg(got, X) < 0.2

    pairs.write_text(json.dumps({"format": "vrprop-hand-eye-pairs", "pairs": [{"headset": pose_to_json(heads[0])}]}))
    assert main(["calibrate", "hand-eye", "--pairs", str(pairs), "--out", str(out)]) == 2
    assert "pairs[0].board" in capsys.readouterr().err
