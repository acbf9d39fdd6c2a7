"""VRProp-Net+ learning pipeline pieces (issue: segmentation reference, training, ONNX export)."""

import numpy as np
import pytest
import torch

from vrprop import props
from vrprop.learn.geometry import coarse_mesh, crop_centre, ray_rotation
from vrprop.learn.loss import VRPropLoss, orthonormalise
from vrprop.learn.model import NetConfig, VRPropNet, project_to_so3
from vrprop.learn.soft_silhouette import soft_silhouette
from vrprop.segment import BACKGROUND, classify, crop_box, crop_square, flatten, mahalanobis_lut
from vrprop.props.bundle import SectionGMM
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_soft_silhouette_gradients_match_finite_differences():
    torch.manual_seed(0)
    uv = (torch.rand(2, 5, 2, dtype=torch.float64) * 6 + 1).requires_grad_()
    faces = torch.tensor([[0, 1, 2], [1, 3, 4], [0, 2, 4]])
    assert torch.autograd.gradcheck(lambda u: soft_silhouette(u, faces, 8, sigma=2.0), (uv,), eps=1e-6, atol=1e-5)


def test_soft_silhouette_covers_a_triangle_and_nothing_far_away():
    uv = torch.tensor([[[2.0, 2.0], [13.0, 2.0], [2.0, 13.0]]])
    sil = soft_silhouette(uv, torch.tensor([[0, 1, 2]]), 16, sigma=0.1)[0]
    assert sil[4, 4] > 0.99 and sil[14, 14] < 1e-3 and sil[0, 15] < 1e-3


def test_ray_rotation_turns_the_optical_axis_onto_the_ray():
    u, v = np.array([10.0, 426.034, 800.0]), np.array([20.0, 245.07, 470.0])
    R = ray_rotation(u, v, 622.084, 622.154, 426.034, 245.07)
    d = np.stack([(u - 426.034) / 622.084, (v - 245.07) / 622.154, np.ones(3)], -1)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    assert np.allclose(R @ np.array([0, 0, 1.0]), d) and np.allclose(R[1], np.eye(3))
    assert np.allclose(R @ R.transpose(0, 2, 1), np.eye(3)) and np.allclose(np.linalg.det(R), 1)
    assert np.allclose(crop_centre(np.array([[100, 50, 384]])), ([291.5], [241.5]))


def test_rigid_props_have_no_shape_branch_and_outputs_have_the_documented_layout():
    rigid, deformable = VRPropNet(NetConfig(0)), VRPropNet(NetConfig(2))
    assert rigid.shape is None and deformable.shape is not None
    x = torch.rand(3, 3, 128, 128)
    assert rigid.eval()(x).shape == (3, 9) and deformable.eval()(x).shape == (3, 11)
    R = project_to_so3(torch.randn(5, 9))
    assert torch.allclose(R @ R.transpose(1, 2), torch.eye(3).expand(5, 3, 3), atol=1e-5)
    assert torch.allclose(torch.linalg.det(R), torch.ones(5), atol=1e-5)


def test_orthonormalise_keeps_a_rotation_and_fixes_a_near_one():
    R = torch.from_numpy(ray_rotation(np.array([100.0]), np.array([300.0]), 600, 600, 424, 240)).float()
    assert torch.allclose(orthonormalise(R.reshape(1, 9)), R, atol=1e-6)
    noisy = orthonormalise(R.reshape(1, 9) + 0.05 * torch.randn(1, 9))
    assert torch.allclose(noisy @ noisy.transpose(1, 2), torch.eye(3)[None], atol=1e-5)


def test_loss_is_zero_for_a_perfect_prediction_except_the_silhouette_sampling():
    b = props.load(REPO / "samples" / "props" / "pizza")
    from vrprop.learn.data import Tensors
    n = 2
    R = torch.eye(3).expand(n, 3, 3).contiguous()
    t = Tensors(torch.zeros(n, 3, 8, 8, dtype=torch.uint8), R.reshape(n, 9), torch.zeros(n, 2), torch.zeros(n, 32, 32),
                torch.tensor([[40.0, 40.0, 15.5, 15.5]] * n), torch.tensor([[0.0, 0.0, 0.6]] * n), R, R)
    loss = VRPropLoss(coarse_mesh(b.model), b.weight_mean, b.weight_std, sil_samples=2)
    pred = torch.cat([t.rotation, t.weights], 1).requires_grad_()
    total, parts = loss(pred, t)
    assert parts["Lp"] == 0 and parts["Ls"] == 0 and parts["Lrp"] > 0  # the GT silhouette here is empty
    total.backward()
    assert pred.grad is not None and torch.isfinite(pred.grad).all() and pred.grad[:, :9].abs().sum() > 0


# ---- segmentation reference --------------------------------------------------------------------

def gmm(mean, var):
    return SectionGMM(np.array([1.0]), np.array([mean], float), np.array([np.eye(3) * var]))


def test_mahalanobis_lut_applies_the_threshold_and_picks_the_nearest_section():
    lut = mahalanobis_lut([gmm([200, 20, 20], 100.0), gmm([20, 200, 20], 100.0)], threshold=2.0)
    px = np.array([[200, 20, 20], [215, 20, 20], [221, 20, 20], [20, 200, 20], [110, 110, 20]], np.uint8)
    # distance 0 and 1.5 sigma join the red section; 2.1 sigma does not; the middle point joins nothing
    assert classify(px, lut).tolist() == [0, 0, BACKGROUND, 1, BACKGROUND]
    near_both = mahalanobis_lut([gmm([100, 100, 100], 400.0), gmm([110, 100, 100], 400.0)], threshold=3.0)
    assert classify(np.array([[108, 100, 100]], np.uint8), near_both)[0] == 1


def test_flatten_paints_each_section_in_its_colour_and_background_black():
    sections = np.array([[0, 1], [BACKGROUND, 0]], np.uint8)
    flat = flatten(sections, np.array([[255, 0, 0], [0, 0, 255]], np.uint8))
    assert flat.tolist() == [[[255, 0, 0], [0, 0, 255]], [[0, 0, 0], [255, 0, 0]]]


def test_crop_is_centred_on_the_centroid_and_black_outside_the_frame():
    img = np.full((480, 848), 7, np.uint8)
    assert crop_box((10.2, 20.7), 100) == (-40, -29, 100)
    out = crop_square(img, crop_box((10.2, 20.7), 100), 100)
    assert out[0, 0] == 0 and out[99, 99] == 7 and out[29, 40] == 7 and out[28, 40] == 0


# ---- training: checkpoints, resumption, bad input -----------------------------------------------

def tiny_data(n=24, n_weights=2):
    from vrprop.learn.data import Tensors
    g = torch.Generator().manual_seed(0)
    R = torch.eye(3).expand(n, 3, 3).contiguous()
    return Tensors(torch.randint(0, 255, (n, 3, 32, 32), dtype=torch.uint8, generator=g), R.reshape(n, 9),
                   torch.randn(n, n_weights, generator=g), torch.zeros(n, 32, 32), torch.tensor([[40.0, 40.0, 15.5, 15.5]] * n),
                   torch.tensor([[0.0, 0.0, 0.6]] * n), R, R)


def tiny_trainer(tmp_path, loss=None, **kw):
    from vrprop.learn.train import TrainConfig, Trainer
    b = props.load(REPO / "samples" / "props" / "pizza")
    loss = loss or VRPropLoss(coarse_mesh(b.model), b.weight_mean, b.weight_std, sil_samples=2)
    cfg = TrainConfig(minutes=kw.pop("minutes", 0.03), batch=8, eval_every=2, threads=1, val_fraction=0.25, **kw)
    return Trainer(tiny_data(), 2, 32, loss, cfg, tmp_path, b.weight_std)


def test_training_checkpoints_and_resumes(tmp_path):
    t = tiny_trainer(tmp_path)
    t.run(progress=False)
    assert t.step > 0 and (tmp_path / "checkpoint.pt").exists() and t.history.val
    again = tiny_trainer(tmp_path)
    assert again.resume() and again.step == t.step and again.history.val == t.history.val
    again.run(progress=False)
    assert again.step > t.step
    t.plot(tmp_path / "curve.png")
    assert (tmp_path / "curve.png").stat().st_size > 1000


def test_a_corrupt_checkpoint_is_a_clear_error(tmp_path):
    from vrprop.learn.train import TrainError
    (tmp_path / "checkpoint.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(TrainError, match="checkpoint.pt: unreadable checkpoint"):
        tiny_trainer(tmp_path).resume()


def test_a_nan_loss_stops_training_with_the_best_model_restored(tmp_path):
    from vrprop.learn.train import TrainError
    b = props.load(REPO / "samples" / "props" / "pizza")
    real = VRPropLoss(coarse_mesh(b.model), b.weight_mean, b.weight_std, sil_samples=2)
    calls = {"n": 0}

    def flaky(pred, batch):
        calls["n"] += 1
        total, parts = real(pred, batch)
        return (total * float("nan"), parts) if calls["n"] > 6 else (total, parts)

    t = tiny_trainer(tmp_path, loss=flaky, minutes=1)
    with pytest.raises(TrainError, match="loss became nan"):
        t.run(progress=False)
    assert all(torch.isfinite(p).all() for p in t.model.state_dict().values() if p.is_floating_point())


def test_onnx_export_matches_torch(tmp_path):
    from vrprop.learn.export import export_onnx
    model = VRPropNet(NetConfig(2, 32)).eval()
    diff = export_onnx(model, tmp_path / "model.onnx", 32)
    assert diff < 1e-4 and (tmp_path / "model.onnx").exists()


@pytest.mark.parametrize("name", ["box", "cup", "pizza", "sponge"])
def test_golden_segmentation_data_for_the_native_tests_matches_the_reference(name):
    """native_plugin/tests/data/segmentation/<prop> must be what this reference computes today
    (regenerate with `vrprop segment golden --prop NAME --out ...` after changing it)."""
    import cv2
    import json
    from vrprop.segment import Segmenter, crop_box
    folder = REPO / "native_plugin" / "tests" / "data" / "segmentation" / name
    if not folder.exists():
        pytest.skip(f"no golden data for {name} yet (its GMMs are fitted by vrprop train)")
    golden = json.loads((folder / "golden.json").read_text())
    bundle = props.load(REPO / golden["bundle"])
    seg = Segmenter(bundle, golden["roi_margin"], golden["min_pixels"])
    for f in golden["frames"]:
        rgb = cv2.imread(str(folder / f["input"]))[..., ::-1]
        s = seg(np.ascontiguousarray(rgb))
        assert np.array_equal(s.sections, cv2.imread(str(folder / f["sections"]), cv2.IMREAD_UNCHANGED))
        assert s.count == f["segmented_pixels"] and np.allclose(s.centroid, f["centroid"])
        box = crop_box(s.centroid, bundle.crop_size)
        assert list(box) == f["crop_box"]
        crop = seg.network_input(np.ascontiguousarray(rgb), box, bundle.input_size)
        assert np.array_equal(crop, cv2.imread(str(folder / f["crop"]))[..., ::-1])
        assert [list(r) if r else None for r in seg.rois] == f["rois_after"]
