"""Synthetic data: renderer ground truth, datasets and egocentric sequences (issue: props and synthetic data)."""
import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vrprop import props
from vrprop.track.crop import CropRule
from vrprop.synth import SampleConfig, SampleGenerator, dataset
from vrprop.synth.board import BoardSpec
from vrprop.synth.sequence import SequenceConfig, write_sequence

REPO = Path(__file__).resolve().parents[2]
BUNDLES = REPO / "samples" / "props"


@pytest.fixture(scope="module", params=["box", "cup", "pizza", "sponge"])
def generator(request):
    g = SampleGenerator(props.load(BUNDLES / request.param).model, config=SampleConfig(depth_noise=False))
    yield g
    g.close()


def test_ground_truth_vertices_project_inside_the_rendered_silhouette(generator):
    rng = np.random.default_rng(1)
    for _ in range(4):
        s = generator.sample(rng, with_vertices=True)
        uv = generator.intrinsics.project(s.vertices)
        inside = (uv[:, 0] >= 0) & (uv[:, 0] < 847.5) & (uv[:, 1] >= 0) & (uv[:, 1] < 479.5)
        px = np.round(uv[inside]).astype(int)
        grown = cv2.dilate(s.mask.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0  # rounding: 1 px
        assert grown[px[:, 1], px[:, 0]].mean() > 0.995
        assert np.all(s.labels[s.mask] > 0) and not np.any(s.labels[~s.mask])


def test_depth_and_centroid_agree_with_the_pose(generator):
    rng = np.random.default_rng(2)
    radius = np.linalg.norm(generator.model.dimensions()) / 2
    through_origin = 0
    for _ in range(4):
        s = generator.sample(rng)
        u, v = np.round(generator.intrinsics.project(s.t[None])[0]).astype(int)
        if 0 <= u < 848 and 0 <= v < 480 and s.mask[v, u]:
            # The surface seen through the object's origin lies between the origin and the camera.
            assert s.t[2] - radius - 0.002 <= s.depth[v, u] <= s.t[2] + radius
            through_origin += 1
        assert np.isclose(s.centroid, np.argwhere(s.mask)[:, ::-1].mean(0)).all()
        assert 0.3 <= s.t[2] <= 1.2 and np.all((0 <= s.weights) & (s.weights <= 1))
        assert np.allclose(s.R @ s.R.T, np.eye(3), atol=1e-9)
    assert through_origin >= 2  # the depth rule held on at least half the samples, not skipped on all


def test_samples_are_deterministic_by_seed(generator):
    a = generator.sample(np.random.default_rng(7))
    b = generator.sample(np.random.default_rng(7))
    assert np.array_equal(a.rgb, b.rgb) and np.array_equal(a.depth, b.depth) and np.array_equal(a.R, b.R)


def test_dataset_is_sharded_resumable_and_deterministic(tmp_path):
    spec = dataset.DatasetSpec(str(BUNDLES / "pizza"), n=5, seed=3, shard_size=2, store_size=64)
    dataset.generate(spec, tmp_path, workers=1)
    manifest, data = dataset.load(tmp_path)
    assert manifest["shards"] == 3 and data["rgb"].shape == (5, 64, 64, 3) and data["weights"].shape == (5, 2)
    first = (tmp_path / "shard-00001.npz").read_bytes()
    (tmp_path / "shard-00001.npz").unlink()
    with pytest.raises(dataset.DatasetError, match="shard-00001.npz: missing"):
        dataset.load(tmp_path)
    dataset.generate(spec, tmp_path, workers=1)  # resumes: renders only the missing shard
    assert (tmp_path / "shard-00001.npz").read_bytes() == first
    with pytest.raises(dataset.DatasetError, match="other settings"):
        dataset.generate(dataset.DatasetSpec(spec.prop, n=5, seed=4, shard_size=2, store_size=64), tmp_path, workers=1)
    assert dataset.crop_rule(manifest) == spec.crop
    with pytest.raises(dataset.DatasetError, match="other settings"):
        dataset.generate(dataset.DatasetSpec(spec.prop, n=5, seed=3, shard_size=2, store_size=64,
                                             crop=CropRule("fixed", side=384)), tmp_path, workers=1)
    # The threshold sweep on it: a looser threshold gives more prop pixels their section, and takes
    # more background.
    from vrprop.cli.segment import sweep
    rows = sweep(props.load(BUNDLES / "pizza"), data["rgb"], data["labels"], [1.5, 3.0, 6.0])
    assert rows[0]["right"] < rows[1]["right"] <= rows[2]["right"] <= 1
    assert rows[0]["background_taken"] <= rows[1]["background_taken"] < rows[2]["background_taken"]


# ---- egocentric sequences, read back by a reader written here from samples/README.md alone ----

@pytest.fixture(scope="module")
def sequence_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("seq")
    bundles = [props.load(BUNDLES / n) for n in ("cup", "pizza")]
    write_sequence(bundles, out, SequenceConfig(frames=3, depth_noise=False))
    return out


def read_sequence(folder: Path):
    doc = json.loads((folder / "sequence.json").read_text())
    frames = []
    for f in doc["frames"]:
        color = cv2.imread(str(folder / f["color"]), cv2.IMREAD_COLOR)[..., ::-1]
        depth = cv2.imread(str(folder / f["depth"]), cv2.IMREAD_UNCHANGED)
        frames.append((f, color, depth))
    assert len(frames) == 3  # the fixture's: every test that loops over them looks at each
    return doc, frames


def matrix(pose):
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(pose["orientation"]).as_matrix()
    T[:3, 3] = pose["position"]
    return T


def test_sequence_files_are_what_samples_readme_describes(sequence_dir):
    doc, frames = read_sequence(sequence_dir)
    assert doc["format"] == "vrprop-sequence" and len(frames) == 3
    assert [p["name"] for p in doc["props"]] == ["cup", "pizza"]
    k = doc["intrinsics"]
    for f, color, depth in frames:
        assert color.shape == (k["height"], k["width"], 3) and depth.dtype == np.uint16
        assert set(f["props"]) == {"cup", "pizza"}
        for name, gt in f["props"].items():
            assert np.isclose(np.linalg.norm(gt["orientation"]), 1)
            assert len(gt["weights"]) == (2 if name == "pizza" else 0)
    stamps = [f["timestamp_ns"] for f, _, _ in frames]
    assert np.allclose(np.diff(stamps), 1e9 / doc["fps"], atol=1)


# The depth seen at a prop origin's pixel is its surface facing the camera: in front of the origin by
# 3.6 cm for the cup (its wall, 4.2 cm out) and 0.9-1.1 cm for the pizza on the fixture's frames.
SURFACE_IN_FRONT_M = 0.045


def test_sequence_depth_in_millimetres_matches_the_props_ground_truth(sequence_dir):
    doc, frames = read_sequence(sequence_dir)
    k = doc["intrinsics"]
    checked = 0
    for f, _, depth in frames:
        T_cw = np.linalg.inv(matrix(f["camera_pose_world"]))
        for name, gt in f["props"].items():
            p = (T_cw @ matrix(gt))[:3, 3]  # prop origin in the camera frame
            u, v = round(k["fx"] * p[0] / p[2] + k["cx"]), round(k["fy"] * p[1] / p[2] + k["cy"])
            if gt["visible_pixels"] > 500 and 0 <= u < k["width"] and 0 <= v < k["height"] and depth[v, u]:
                assert 0 <= p[2] - depth[v, u] / 1000 < SURFACE_IN_FRONT_M, (name, depth[v, u], p)
                checked += 1
    assert checked == 2 * len(frames)   # both props in view in every frame: no check was passed over


def test_the_aruco_board_in_the_frames_gives_the_ground_truth_camera_pose(sequence_dir):
    doc, frames = read_sequence(sequence_dir)
    b = doc["board"]
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, b["dictionary"]))
    board = cv2.aruco.GridBoard((b["markers_x"], b["markers_y"]), b["marker_length_m"], b["marker_separation_m"], dictionary)
    detector = cv2.aruco.ArucoDetector(dictionary, cv2.aruco.DetectorParameters())
    k = doc["intrinsics"]
    K = np.array([[k["fx"], 0, k["cx"]], [0, k["fy"], k["cy"]], [0, 0, 1]])
    w, h = BoardSpec(**b).size_m
    for f, color, _ in frames:
        corners, ids, _ = detector.detectMarkers(np.ascontiguousarray(color[..., ::-1]))
        assert ids is not None and len(ids) >= 20
        obj, img = board.matchImagePoints(corners, ids)
        ok, rvec, tvec = cv2.solvePnP(obj, img, K, None)
        assert ok
        # World = board frame moved to the centre of the marker area.
        T_world_board = np.eye(4)
        T_world_board[:2, 3] = [-w / 2, -h / 2]
        T_cb = np.linalg.inv(matrix(f["camera_pose_world"])) @ T_world_board
        R_est = cv2.Rodrigues(rvec)[0]
        assert Rotation.from_matrix(R_est.T @ T_cb[:3, :3]).magnitude() < np.radians(0.5)
        assert np.linalg.norm(tvec.ravel() - T_cb[:3, 3]) < 0.003


def _pose_errors(T_estimate: np.ndarray, T_truth: np.ndarray) -> tuple[float, float]:
    """Position (m) and rotation (deg) between two 4x4 poses."""
    angle = Rotation.from_matrix(T_estimate[:3, :3].T @ T_truth[:3, :3]).magnitude()
    return float(np.linalg.norm(T_estimate[:3, 3] - T_truth[:3, 3])), float(np.degrees(angle))


def test_the_localisation_stage_gives_the_ground_truth_camera_pose(sequence_dir):
    from vrprop.synth.camera import Intrinsics
    from vrprop.track.localisation import Localiser
    doc, frames = read_sequence(sequence_dir)
    localiser = Localiser(BoardSpec(**doc["board"]), Intrinsics(**doc["intrinsics"]))
    for f, color, _ in frames:
        e = localiser(np.ascontiguousarray(color))
        assert e.found and e.markers >= 20 and e.reprojection_px < 1.0, (e.markers, e.reprojection_px)
        metres, degrees = _pose_errors(e.T_world_camera, matrix(f["camera_pose_world"]))
        assert metres < 0.003 and degrees < 0.5, (metres, degrees)


def test_without_the_board_the_camera_is_lost_and_its_last_pose_kept(sequence_dir):
    from vrprop.synth.camera import Intrinsics
    from vrprop.track.localisation import Localiser
    doc, frames = read_sequence(sequence_dir)
    localiser = Localiser(BoardSpec(**doc["board"]), Intrinsics(**doc["intrinsics"]))
    blank = np.full_like(frames[0][1], 90)
    first = localiser(blank)
    assert not first.found and first.T_world_camera is None and first.markers == 0
    seen = localiser(np.ascontiguousarray(frames[0][1]))
    assert seen.found
    after = localiser(blank)
    assert not after.found and np.array_equal(after.T_world_camera, seen.T_world_camera)
    with pytest.raises(ValueError, match="DICT_9X9"):
        Localiser(BoardSpec(dictionary="DICT_9X9_50"), Intrinsics(**doc["intrinsics"]))


def test_the_bundles_a_sequence_names_resolve_from_wherever_it_is_written(sequence_dir):
    doc = json.loads((sequence_dir / "sequence.json").read_text())
    assert len(doc["props"]) == 2
    for p in doc["props"]:
        assert (sequence_dir / p["bundle"] / "prop.json").is_file(), p["bundle"]
        assert json.loads((sequence_dir / p["bundle"] / "prop.json").read_text())["name"] == p["name"]
