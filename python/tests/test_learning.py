"""VRProp-Net+ learning pipeline pieces (issue: segmentation reference, training, ONNX export)."""

import dataclasses
import math

import numpy as np
import pytest
import torch

from vrprop import props
from vrprop.learn.geometry import coarse_mesh
from vrprop.track.geometry import crop_centre, ray_rotation
from vrprop.learn.loss import VRPropLoss, orthonormalise
from vrprop.learn.model import NetConfig, VRPropNet, project_to_so3
from vrprop.learn.soft_silhouette import soft_silhouette
from vrprop.track.crop import crop_box, crop_square, network_input
from vrprop.track.segment import BACKGROUND, classify, flatten, mahalanobis_lut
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


def _dense_soft_silhouette(uv, faces, size, sigma):
    """Every pixel with every triangle, written out per pixel: what the culled rasteriser must equal."""
    out = torch.zeros(uv.shape[0], size, size, dtype=uv.dtype)
    for b in range(uv.shape[0]):
        for y in range(size):
            for x in range(size):
                p, empty = torch.tensor([x, y], dtype=uv.dtype), torch.ones((), dtype=uv.dtype)
                for f in faces:
                    a, bb, c = uv[b, f[0]], uv[b, f[1]], uv[b, f[2]]
                    d2 = min(_seg_d2(p, a, bb), _seg_d2(p, bb, c), _seg_d2(p, c, a))
                    e = [(q[0] - s[0]) * (p[1] - s[1]) - (q[1] - s[1]) * (p[0] - s[0]) for s, q in ((a, bb), (bb, c), (c, a))]
                    inside = all(v >= 0 for v in e) or all(v <= 0 for v in e)
                    coverage = 1 / (1 + math.exp(min(700.0, -(d2 if inside else -d2) / sigma)))
                    empty = empty * max(1 - coverage, 1e-6)   # the rasteriser's clamp (a log of 0 otherwise)
                out[b, y, x] = 1 - empty
    return out


def _seg_d2(p, a, b):
    t = ((p - a) @ (b - a) / max(float((b - a) @ (b - a)), 1e-12)).clamp(0, 1)
    return float(((p - a - t * (b - a)) ** 2).sum())


@pytest.mark.parametrize("sigma", [0.1, 1.0])
def test_culled_soft_silhouette_equals_every_pixel_with_every_triangle(sigma):
    torch.manual_seed(1)
    uv = torch.rand(2, 6, 2, dtype=torch.float64) * 14 - 1   # some vertices off the image
    faces = torch.tensor([[0, 1, 2], [2, 3, 4], [1, 4, 5], [0, 3, 5]])
    got = soft_silhouette(uv, faces, 12, sigma)
    assert torch.allclose(got, _dense_soft_silhouette(uv, faces, 12, sigma), atol=1e-9)
    assert 0.05 < float(got.mean()) < 0.95   # the meshes cover part of the image, not none or all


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


@pytest.fixture(scope="module")
def cup_segmenter():
    from vrprop.track.segment import Segmenter
    return Segmenter(props.load(REPO / "samples" / "props" / "cup"), focal_px=600.0)


def test_the_prop_is_the_region_showing_most_sections_not_the_largest_clutter(cup_segmenter):
    sections = np.full((200, 300), BACKGROUND, np.uint8)
    sections[20:60, 20:50], sections[20:60, 50:70] = 0, 1        # the prop: two sections side by side
    sections[100:190, 150:290] = 2                                # a bigger blob in one of its colours
    sections[45, 52:54] = BACKGROUND                              # a 2-pixel crack does not split the prop
    sections[150, 10], sections[5, 200] = 0, 1                    # speckle
    region = cup_segmenter.region(sections)
    assert region[20:60, 20:70].sum() == (sections[20:60, 20:70] != BACKGROUND).sum()
    assert region.sum() == (sections[20:60, 20:70] != BACKGROUND).sum()
    # Alone, the clutter is taken (there is nothing better), and nothing at all gives nothing.
    only = np.where(np.arange(300)[None, :] >= 150, sections, BACKGROUND).astype(np.uint8)
    assert cup_segmenter.region(only)[100:190, 150:290].all()
    assert not cup_segmenter.region(np.full((9, 9), BACKGROUND, np.uint8)).any()


def test_with_depth_flat_paint_in_the_props_colours_is_passed_over(cup_segmenter):
    """Seen edge-on, a prop may show one section; a poster in two of its colours must not take over:
    a prop stands out from what is behind it, paint does not."""
    sections = np.full((200, 300), BACKGROUND, np.uint8)
    sections[20:60, 20:24] = 2                                      # the prop, edge-on, 0.6 m away
    sections[100:120, 150:250], sections[120:124, 150:250] = 1, 2   # a poster on the wall, 2 m away
    depth = np.full(sections.shape, 2.0, np.float32)
    depth[20:60, 20:24] = 0.6
    assert cup_segmenter.region(sections)[110, 200]            # by colour alone, the poster wins
    region = cup_segmenter.region(sections, depth)
    assert region[30, 21] and not region[110, 200]
    depth[:] = 2.0                                                  # the prop lying flat on the wall too:
    assert cup_segmenter.region(sections, depth)[110, 200]     # nothing stands out, colour decides


def test_with_depth_a_prop_beside_its_own_unclassified_side_is_not_taken_for_paint(cup_segmenter):
    """Seen edge-on, a prop may show one section beside its shadowed side, which the colours miss:
    most pixels around the section are then the prop itself, at its own depth, and only some lie
    behind. Paint far away, with the depth noise of 3 m, stays flat."""
    rng = np.random.default_rng(0)
    sections = np.full((200, 300), BACKGROUND, np.uint8)
    depth = (3.0 + 0.0135 * rng.standard_normal(sections.shape)).astype(np.float32)  # a wall, 1.35 cm noise
    depth[10:70, 15:55] = 0.6                                          # the prop, 0.6 m away
    sections[20:60, 45:55] = 2                                         # one stripe at its edge classified
    sections[100:110, 150:160], sections[100:110, 160:170] = 0, 1      # paint in two of its colours
    assert cup_segmenter.region(sections)[105, 155]               # by colour alone, the paint wins
    region = cup_segmenter.region(sections, depth)
    assert region[30, 50] and not region[105, 155]


def test_with_depth_a_prop_touching_same_coloured_clutter_in_the_image_is_cut_free(cup_segmenter):
    sections = np.full((200, 300), BACKGROUND, np.uint8)
    sections[50:90, 50:80], sections[50:90, 80:95] = 0, 1      # the cup, 0.7 m away
    sections[20:180, 95:260] = 0                              # a blue poster right behind it, 2.5 m away
    depth = np.full(sections.shape, 2.5, np.float32)
    depth[50:90, 50:95] = 0.7
    depth[50:90, 95:97] = 0                                   # no depth along the edge, as a stereo camera
    assert cup_segmenter.region(sections)[100, 200]      # one region by colour: cup and poster
    region = cup_segmenter.region(sections, depth)
    assert region[50:90, 50:95].all() and not region[:, 97:].any()


def test_with_depth_a_region_too_large_for_the_prop_at_its_depth_is_passed_over(cup_segmenter):
    sections = np.full((200, 300), BACKGROUND, np.uint8)
    sections[20:40, 20:35], sections[20:40, 35:45] = 0, 1   # the cup, 25 x 20 px at 1.5 m: ~6 x 5 cm
    sections[80:180, 100:250] = 2                          # wall art: 150 x 100 px at 2.5 m: ~60 x 40 cm
    sections[80:180, 250:270] = 0
    depth = np.full(sections.shape, 2.5, np.float32)
    depth[20:40, 20:45] = 1.5
    assert cup_segmenter.region(sections)[100, 150]             # two sections and larger: by colour alone, it wins
    region = cup_segmenter.region(sections, depth)
    assert region[30, 30] and not region[100, 150]


def test_crop_is_centred_on_the_centroid_and_black_outside_the_frame():
    img = np.full((480, 848), 7, np.uint8)
    assert crop_box((10.2, 20.7), 100) == (-40, -29, 100)
    out = crop_square(img, crop_box((10.2, 20.7), 100), 100)
    assert out[0, 0] == 0 and out[99, 99] == 7 and out[29, 40] == 7 and out[28, 40] == 0


def test_silhouette_crop_side_is_a_multiple_of_the_rms_radius_and_has_a_floor():
    from vrprop.track.crop import CropRule, silhouette_spread
    vv, uu = np.mgrid[0:40, 0:10]  # a 10 x 40 pixel rectangle
    uu, vv = uu.ravel().astype(float), vv.ravel().astype(float)
    c = np.array([uu.mean(), vv.mean()])
    spread = silhouette_spread(uu, vv, c)
    assert np.isclose(spread, np.sqrt((100 - 1) / 12 + (1600 - 1) / 12))  # variance of a uniform grid
    rule = CropRule("silhouette", scale=5.0, min_side=32)
    assert rule.side_for(spread) == int(np.floor(5 * spread + 0.5)) > 40  # the rectangle fits
    assert rule.side_for(1.0) == 32
    assert CropRule("fixed", side=384).side_for(spread) == 384
    assert CropRule.from_json(rule.to_json()) == rule


def test_silhouette_crops_hold_the_whole_prop_at_any_distance():
    """Every shipped prop, near and far, lies inside its crop (the scale leaves room for elongated
    props whose centroid is off their middle, like the pizza slice)."""
    from vrprop.track.crop import CropRule
    from vrprop.synth.backgrounds import BackgroundPool
    from vrprop.synth.samples import CropSampler
    for name in ("box", "cup", "pizza", "sponge"):
        sampler = CropSampler(props.load(REPO / "samples" / "props" / name).model, CropRule(), 64)
        rng = np.random.default_rng(5)
        pool = BackgroundPool(rng, 480, 848, size=2)
        try:
            for _ in range(12):
                m = sampler.sample(rng, pool).labels > 0
                assert not (m[0].any() or m[-1].any() or m[:, 0].any() or m[:, -1].any()), name
                assert np.ptp(np.nonzero(m)[1]) > 0.3 * 64 or np.ptp(np.nonzero(m)[0]) > 0.3 * 64, name
        finally:
            sampler.close()


# ---- training: checkpoints, resumption, bad input -----------------------------------------------

def tiny_data(n=24, n_weights=2):
    from vrprop.learn.data import Tensors
    g = torch.Generator().manual_seed(0)
    R = torch.eye(3).expand(n, 3, 3).contiguous()
    return Tensors(torch.randint(0, 255, (n, 3, 32, 32), dtype=torch.uint8, generator=g), R.reshape(n, 9),
                   torch.randn(n, n_weights, generator=g), torch.zeros(n, 32, 32), torch.tensor([[40.0, 40.0, 15.5, 15.5]] * n),
                   torch.tensor([[0.0, 0.0, 0.6]] * n), R, R)


def tiny_trainer(tmp_path, loss=None, input_size=32, **kw):
    from vrprop.learn.train import TrainConfig, Trainer
    b = props.load(REPO / "samples" / "props" / "pizza")
    loss = loss or VRPropLoss(coarse_mesh(b.model), b.weight_mean, b.weight_std, sil_samples=2)
    cfg = TrainConfig(minutes=kw.pop("minutes", 0.03), batch=8, eval_every=2, threads=1, val_fraction=0.25, **kw)
    return Trainer(tiny_data(), 2, input_size, loss, cfg, tmp_path, b.weight_std)


def test_training_checkpoints_and_resumes(tmp_path):
    t = tiny_trainer(tmp_path)
    t.run(progress=False)
    assert t.step > 0 and (tmp_path / "checkpoint.pt").exists() and t.history.val
    assert t.best_val == min(t.history.val_vertex_cm) == t.history.val_vertex_cm[t.history.best()]  # picks by vertices
    again = tiny_trainer(tmp_path)
    assert again.resume() and again.step == t.step and again.history.val == t.history.val
    again.run(progress=False)
    assert again.step > t.step
    t.plot(tmp_path / "curve.png")
    assert (tmp_path / "curve.png").stat().st_size > 1000


def test_early_stop_waits_while_either_validation_measure_still_falls():
    """The box run of session 5: the vertex RMS wandered +-0.05 cm for 8 evaluations while the loss
    and rotation error still fell. Only evaluations that improve neither count towards the stop."""
    from vrprop.learn.train import History
    h = History(val_vertex_cm=[0.80, 0.67, 0.72, 0.71, 0.73, 0.68, 0.67], val=[0.030, 0.026, 0.025, 0.026, 0.024, 0.025, 0.023])
    assert h.stale() == 0 and h.best() == 1                     # the loss fell last: not stale; export stays at 0.67
    h.val_vertex_cm += [0.70, 0.69]
    h.val += [0.024, 0.0235]
    assert h.stale() == 2
    h.val_vertex_cm.append(0.66)
    h.val.append(0.030)
    assert h.stale() == 0 and h.best() == 9                     # a new vertex low alone resets it too
    assert History().stale() == 0
    # A run resumed from before the vertex RMS: both measures from its first vertex RMS on.
    assert History(val_vertex_cm=[1.0, 1.1], val=[0.01, 0.03, 0.02]).stale() == 0


def test_batchnorm_statistics_are_recalibrated_to_the_current_weights(tmp_path):
    """After recalibration the feature BatchNorm's running mean is the average, over training batches,
    of what the current encoder feeds it in training mode; not a stale average of earlier weights."""
    import copy
    t = tiny_trainer(tmp_path)
    t.model.norm.running_mean.fill_(5.0)  # stale statistics
    t.recalibrate_batchnorm(batches=60)
    probe, seen = copy.deepcopy(t.model).train(), []
    probe.norm.register_forward_hook(lambda m, inputs, out: seen.append(inputs[0]))
    with torch.no_grad():
        for i in range(0, len(t.train_set), t.config.batch):
            probe(t.train_set.inputs[i:i + t.config.batch].float() / 255)
    features = torch.cat(seen)
    # (batches of 8 random images: each batch's own BatchNorm2d statistics move the features a little)
    assert torch.allclose(t.model.norm.running_mean, features.mean(0), atol=0.25 * float(features.std()))
    assert t.model.norm.momentum == 0.1  # training goes on with the usual momentum


def test_a_corrupt_checkpoint_is_a_clear_error(tmp_path):
    from vrprop.learn.train import TrainError
    (tmp_path / "checkpoint.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(TrainError, match="checkpoint.pt: unreadable checkpoint"):
        tiny_trainer(tmp_path).resume()


def test_a_checkpoint_of_another_input_size_is_a_clear_error(tmp_path):
    from vrprop.learn.train import TrainError
    tiny_trainer(tmp_path).save()
    with pytest.raises(TrainError, match="trained on 32 px inputs, asked to go on at 24 px; pass --input-size 32"):
        tiny_trainer(tmp_path, input_size=24).resume()


def test_a_nan_loss_stops_training_with_the_best_model_restored(tmp_path):
    from vrprop.learn.train import TrainError
    b = props.load(REPO / "samples" / "props" / "pizza")
    real = VRPropLoss(coarse_mesh(b.model), b.weight_mean, b.weight_std, sil_samples=2)
    calls = {"n": 0}

    def flaky(pred, batch):
        calls["n"] += 1
        total, parts = real(pred, batch)
        return (total * float("nan"), parts) if calls["n"] > 6 else (total, parts)

    flaky.vertices = real.vertices  # the validation's vertex error poses the loss's coarse mesh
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
    from vrprop.track.region import RegionOptions
    from vrprop.track.segment import Segmenter, SegmentOptions
    folder = REPO / "native_plugin" / "tests" / "data" / "segmentation" / name
    if not folder.exists():
        pytest.skip(f"no golden data for {name} yet (its GMMs are fitted by vrprop train)")
    golden = json.loads((folder / "golden.json").read_text())
    bundle = props.load(REPO / golden["bundle"])
    assert (bundle.crop.to_json(), bundle.threshold, bundle.input_size) == \
        (golden["crop"], golden["threshold"], golden["input_size"]), \
        "the bundle's crop rule, threshold or input size changed: regenerate the golden data"
    seg = Segmenter(bundle, SegmentOptions(golden["roi_margin"], min_pixels=golden["min_pixels"], region=RegionOptions(
        join=golden["join"], section_pixels=golden["section_pixels"], min_pixels=golden["min_pixels"])))
    assert golden["frames"], f"{folder}: no golden frames"
    for f in golden["frames"]:
        rgb = cv2.imread(str(folder / f["input"]))[..., ::-1]
        s = seg(np.ascontiguousarray(rgb))
        assert np.array_equal(s.sections, cv2.imread(str(folder / f["sections"]), cv2.IMREAD_UNCHANGED))
        assert s.count == f["segmented_pixels"] and np.allclose(s.centroid, f["centroid"])
        assert np.isclose(s.spread, f["spread"])
        box = crop_box(s.centroid, bundle.crop.side_for(s.spread))
        assert list(box) == f["crop_box"]
        crop = network_input(np.ascontiguousarray(rgb), box, bundle.input_size, seg.lut, seg.palette)
        assert np.array_equal(crop, cv2.imread(str(folder / f["crop"]))[..., ::-1])
        assert [list(r) if r else None for r in seg.rois] == f["rois_after"]


# ---- position from depth ------------------------------------------------------------------------

def _rendered_sections(name, R, t, w):
    """A prop rendered alone: its section map (BACKGROUND elsewhere) and clean depth."""
    from vrprop.synth.camera import Intrinsics, pose_matrix
    from vrprop.synth.renderer import PropInstance, Renderer
    model = props.load(REPO / "samples" / "props" / name).model
    k = Intrinsics()
    renderer = Renderer(k)
    try:
        r = renderer.render([PropInstance(model, pose_matrix(R, t), w)])
    finally:
        renderer.close()
    sections = np.where(r.labels > 0, r.labels.astype(np.int64) - 1, BACKGROUND).astype(np.uint8)
    return model, k, sections, np.where(r.labels > 0, r.depth, 0).astype(np.float32)


def test_ray_mesh_depths_finds_the_nearest_hit_and_reports_misses():
    from vrprop.track.position import ray_mesh_depths
    near = [[-1, -1, 1.0], [1, -1, 1.0], [0, 1, 1.0]]
    far = [[-1, -1, 2.0], [1, -1, 2.0], [0, 1, 2.0]]
    depth = ray_mesh_depths(np.array([[0, 0, 1.0], [0.1, 0.1, 1.0], [5, 5, 1.0]]), np.array([far, near]))
    assert np.allclose(depth[:2], 1.0) and np.isnan(depth[2])


@pytest.mark.parametrize("name, euler_xyz_deg", [("cup", [0, 0, 0]), ("cup", [-70, 0, 0]), ("sponge", [30, 50, 10])])
def test_position_from_depth_finds_a_rendered_prop_within_millimetres(name, euler_xyz_deg):
    """Rendered depth, the true rotation and weights: the position must come back. With the cup's
    opening towards the camera the depths near the centroid are its inside, not its rim."""
    from scipy.spatial.transform import Rotation
    from vrprop.track.position import position_from_depth
    R = Rotation.from_euler("xyz", euler_xyz_deg, degrees=True).as_matrix()   # [-70, 0, 0]: looking into the cup
    n_weights = props.load(REPO / "samples" / "props" / name).model.n_weights
    w = np.full(n_weights, 0.6, np.float32)
    t = np.array([0.05, -0.03, 0.55])
    model, k, sections, depth = _rendered_sections(name, R, t, w)
    mask = sections != BACKGROUND
    ys, xs = np.nonzero(mask)
    verts = (model.deformed(w) if model.n_weights else model.vertices) @ R.T
    got = position_from_depth(verts, model.faces, k, mask, (xs.mean(), ys.mean()), depth)
    assert np.linalg.norm(got - t) < 0.004, (got, t)


def test_position_from_depth_without_enough_depth_is_none():
    from vrprop.track.position import position_from_depth
    from vrprop.synth.camera import Intrinsics
    model = props.load(REPO / "samples" / "props" / "box").model
    k, mask = Intrinsics(), np.zeros((480, 848), bool)
    mask[200:210, 300:310] = True
    depth = np.zeros((480, 848))
    depth[200:202, 300:302] = 0.5   # four pixels with depth: fewer than it needs
    assert position_from_depth(model.vertices, model.faces, k, mask, (305, 205), depth) is None
    depth[200:203, 300:302] = 0.5
    assert position_from_depth(model.vertices, model.faces, k, mask, (305, 205), depth) is not None


# ---- roll augmentation ---------------------------------------------------------------------------

def test_roll_about_the_ray_is_what_a_camera_turned_about_that_ray_renders():
    """Off the optical axis (where a plain image rotation is not exact): the augmented crop, its
    silhouette and its targets must be those of the prop rendered at the turned pose in the same box."""
    import cv2
    from scipy.spatial.transform import Rotation
    from vrprop.learn.augment import roll_about_ray
    from vrprop.learn.data import Tensors
    from vrprop.track.crop import crop_intrinsics
    from vrprop.synth.camera import Intrinsics, pose_matrix
    from vrprop.synth.renderer import PropInstance, Renderer
    model = props.load(REPO / "samples" / "props" / "sponge").model
    k, S, s, theta = Intrinsics(), 96, 32, 1.1
    R = Rotation.from_euler("xyz", [30, 50, 10], degrees=True).as_matrix()
    t = np.array([0.20, -0.10, 0.5])                                 # ~23 degrees off the optical axis
    u, v = k.project(t[None])[0]
    box = crop_box((u, v), 200)
    cu, cv_ = crop_centre(np.array([box]))
    ray = ray_rotation(cu, cv_, k.fx, k.fy, k.cx, k.cy)[0]
    d = ray[:, 2]                                                    # the crop centre's ray
    Q = Rotation.from_rotvec(theta * d).as_matrix()
    w = np.array([0.5, 0.3], np.float32)
    renderer = Renderer(Intrinsics(1, 1, 0, 0, S, S))
    try:
        camera = renderer.camera(Intrinsics(*crop_intrinsics(k.fx, k.fy, k.cx, k.cy, box, S), S, S))
        masks = [renderer.render([PropInstance(model, pose_matrix(Ri, ti), w)], camera=camera, labels_only=True).labels > 0
                 for Ri, ti in ((R, t), (Q @ R, Q @ t))]
    finally:
        renderer.close()
    small = [cv2.resize(m.astype(np.float32), (s, s), interpolation=cv2.INTER_AREA) for m in masks]
    img = np.repeat(masks[0][None].astype(np.uint8) * 200, 3, 0)
    f32 = lambda a: torch.as_tensor(np.asarray(a), dtype=torch.float32)[None]
    batch = Tensors(torch.from_numpy(img)[None], f32((ray.T @ R).reshape(9)), f32(w), f32(small[0]),
                    f32(crop_intrinsics(k.fx, k.fy, k.cx, k.cy, box, s)), f32(t), f32(R), f32(ray))
    got = roll_about_ray(batch, torch.tensor([theta]))
    turned = got.inputs[0, 0].numpy() == 200
    assert set(np.unique(got.inputs.numpy())) <= {0, 200}            # no colour the flattened input lacks
    iou = (turned & masks[1]).sum() / (turned | masks[1]).sum()
    assert iou > 0.97, iou                                           # 0.983 measured
    assert np.abs(got.silhouette[0].numpy() - small[1]).sum() < 0.08 * small[1].sum()   # 0.043 measured
    assert np.allclose(got.R[0].numpy(), Q @ R, atol=1e-5) and np.allclose(got.t[0].numpy(), Q @ t, atol=1e-6)
    assert np.allclose(ray @ got.rotation[0].numpy().reshape(3, 3), Q @ R, atol=1e-5)
    # A plain rotation of the crop about its centre (either sense) is worse here: the test tells them apart.
    def plain_iou(deg):
        m = cv2.warpAffine(masks[0].astype(np.uint8), cv2.getRotationMatrix2D(((S - 1) / 2, (S - 1) / 2), deg, 1), (S, S)) > 0
        return (m & masks[1]).sum() / (m | masks[1]).sum()
    assert max(plain_iou(math.degrees(theta)), plain_iou(-math.degrees(theta))) < 0.9   # 0.86 measured


# ---- depth refinement ----------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["box", "pizza"])
def test_refinement_brings_a_start_several_degrees_off_back_to_the_rendered_pose(name):
    """Rendered depth and a start 12 degrees, 1.5 cm and (pizza) 0.3 in each weight off: the fit
    must land within half a degree, 2 mm (the pizza, seen from below: 4 mm, its position in its
    own plane held by its outline alone) and 0.05 of each weight."""
    from scipy.spatial.transform import Rotation
    from vrprop.track.geometry import rotation_deg
    from vrprop.track.refine import DepthRefiner
    R = Rotation.from_euler("xyz", [35, -20, 60], degrees=True).as_matrix()
    t = np.array([0.03, 0.02, 0.5])
    w = np.array([0.6, 0.3], np.float32) if name == "pizza" else np.zeros(0, np.float32)
    model, k, sections, depth = _rendered_sections(name, R, t, w)
    off = Rotation.from_rotvec(np.radians(12) * np.array([1.0, 1.0, 0.0]) / np.sqrt(2)).as_matrix()
    got = DepthRefiner(model, k)(sections, depth, off @ R, t + np.array([0.01, -0.005, 0.01]),
                                 np.clip(w + 0.3, 0, 1) if len(w) else w)
    assert got.accepted and got.points > 500
    assert rotation_deg(got.R, R) < 0.5, rotation_deg(got.R, R)
    assert np.linalg.norm(got.t - t) < (0.004 if name == "pizza" else 0.002), (got.t, t)
    assert np.all(np.abs(got.weights - w) < 0.05), (got.weights, w)


def test_refinement_with_too_few_depth_points_returns_the_start_unchanged():
    from vrprop.track.refine import DepthRefiner
    from vrprop.synth.camera import Intrinsics
    model = props.load(REPO / "samples" / "props" / "box").model
    sections = np.full((480, 848), BACKGROUND, np.uint8)
    sections[200:205, 300:305] = 0
    depth = np.where(sections == 0, 0.5, 0).astype(np.float32)       # 25 points: fewer than min_points
    R, t = np.eye(3), np.array([0.0, 0.0, 0.5])
    got = DepthRefiner(model, Intrinsics())(sections, depth, R, t, np.zeros(0))
    assert not got.accepted and got.points == 25 and got.R is R and got.t is t


def test_refinement_ignores_nan_depth_and_returns_a_nan_start_unchanged():
    from scipy.spatial.transform import Rotation
    from vrprop.track.geometry import rotation_deg
    from vrprop.track.refine import DepthRefiner
    R = Rotation.from_euler("xyz", [10, 50, 30], degrees=True).as_matrix()
    t = np.array([0.0, 0.0, 0.5])
    model, k, sections, depth = _rendered_sections("box", R, t, np.zeros(0, np.float32))
    depth[::3, ::3] = np.nan                                          # a driver's invalid pixels
    refiner = DepthRefiner(model, k)
    got = refiner(sections, depth, Rotation.from_euler("x", 8, degrees=True).as_matrix() @ R, t, np.zeros(0))
    assert got.accepted and rotation_deg(got.R, R) < 0.5
    bad = refiner(sections, depth, np.full((3, 3), np.nan), t, np.zeros(0))
    assert not bad.accepted and np.isnan(bad.R).all()


def test_refinement_turns_a_flipped_box_back_by_its_colours():
    """The box's shape is the same turned half about any axis; only its colours tell. A start a
    half turn off (plus a few degrees) must come back through the turns the refinement tries,
    and without them must not."""
    from scipy.spatial.transform import Rotation
    from vrprop.track.geometry import rotation_deg
    from vrprop.track.refine import DepthRefiner, RefineOptions
    R = Rotation.from_euler("xyz", [25, 40, -15], degrees=True).as_matrix()
    t = np.array([-0.02, 0.01, 0.45])
    model, k, sections, depth = _rendered_sections("box", R, t, np.zeros(0, np.float32))
    flipped = R @ Rotation.from_euler("z", 183, degrees=True).as_matrix()
    got = DepthRefiner(model, k)(sections, depth, flipped, t, np.zeros(0))
    assert got.accepted and rotation_deg(got.R, R) < 0.5, rotation_deg(got.R, R)
    stuck = DepthRefiner(model, k, RefineOptions(turns=False))(sections, depth, flipped, t, np.zeros(0))
    assert rotation_deg(stuck.R, R) > 90


def test_the_flip_search_fits_in_full_at_most_turn_ties_of_its_brief_turns_and_only_those_within_its_bar(monkeypatch):
    """The flipped box again: each brief turn costing at most turn_ties_within times the fit (on
    the subset) is fitted in full, the best first, turn_ties of them at most; at a bar of 0 none is,
    and the fit stays flipped."""
    from scipy.spatial.transform import Rotation
    from vrprop.track.geometry import rotation_deg
    from vrprop.track.refine import DepthRefiner, RefineOptions
    R = Rotation.from_euler("xyz", [25, 40, -15], degrees=True).as_matrix()
    t = np.array([-0.02, 0.01, 0.45])
    model, k, sections, depth = _rendered_sections("box", R, t, np.zeros(0, np.float32))
    flipped = R @ Rotation.from_euler("z", 183, degrees=True).as_matrix()
    full_fits = []
    original = DepthRefiner._fit_both
    monkeypatch.setattr(DepthRefiner, "_fit_both", lambda self, *a: full_fits.append(1) or original(self, *a))
    for ties in (1, 3):
        full_fits.clear()
        got = DepthRefiner(model, k, RefineOptions(turn_ties=ties))(sections, depth, flipped, t, np.zeros(0))
        assert got.accepted and rotation_deg(got.R, R) < 0.5, (ties, rotation_deg(got.R, R))
        assert 1 <= len(full_fits) - 1 <= ties, (ties, full_fits)   # the start's fit, then the turns'
    full_fits.clear()
    stuck = DepthRefiner(model, k, RefineOptions(turn_ties_within=0.0))(sections, depth, flipped, t, np.zeros(0))
    assert rotation_deg(stuck.R, R) > 90 and len(full_fits) == 1


def test_while_tracking_a_flip_is_undone_by_the_last_frames_pose_and_the_flip_search_runs_only_on_a_worse_fit(monkeypatch):
    """Tracking: the network's flip is undone by the fit from the last frame's pose, without the
    flip search while that fit costs no more than turns_when_tracking_above times the last frame's;
    a last frame that fitted far better than anything now brings the flip search back."""
    from scipy.spatial.transform import Rotation
    from vrprop.track.geometry import rotation_deg
    from vrprop.track.refine import DepthRefiner
    R = Rotation.from_euler("xyz", [25, 40, -15], degrees=True).as_matrix()
    t = np.array([-0.02, 0.01, 0.45])
    model, k, sections, depth = _rendered_sections("box", R, t, np.zeros(0, np.float32))
    flipped = R @ Rotation.from_euler("z", 183, degrees=True).as_matrix()
    refiner = DepthRefiner(model, k)
    last = refiner(sections, depth, Rotation.from_euler("y", 3, degrees=True).as_matrix() @ R, t, np.zeros(0))
    assert last.accepted and rotation_deg(last.R, R) < 0.5
    searches = []
    original = DepthRefiner._best_turn
    monkeypatch.setattr(DepthRefiner, "_best_turn", lambda self, *a: searches.append(1) or original(self, *a))
    got = refiner(sections, depth, flipped, t, np.zeros(0), last)
    assert got.accepted and rotation_deg(got.R, R) < 0.5 and searches == []
    far_better = dataclasses.replace(last, residual_m=last.residual_m / 10)
    got = refiner(sections, depth, flipped, t, np.zeros(0), far_better)
    assert rotation_deg(got.R, R) < 0.5 and searches == [1]


def test_a_fit_ends_once_its_steps_stop_lowering_the_cost(monkeypatch):
    from scipy.spatial.transform import Rotation
    from vrprop.track.geometry import rotation_deg
    from vrprop.track.refine import DepthRefiner, RefineOptions
    R = Rotation.from_euler("xyz", [10, 50, 30], degrees=True).as_matrix()
    t = np.array([0.0, 0.0, 0.5])
    model, k, sections, depth = _rendered_sections("box", R, t, np.zeros(0, np.float32))
    start = Rotation.from_euler("x", 5, degrees=True).as_matrix() @ R
    evaluations = []
    original = DepthRefiner._pairs
    monkeypatch.setattr(DepthRefiner, "_pairs", lambda self, *a: evaluations.append(1) or original(self, *a))
    counted = {}
    for converged in (0.0, 1e-4):
        evaluations.clear()
        got = DepthRefiner(model, k, RefineOptions(converged=converged, turns=False))(sections, depth, start, t, np.zeros(0))
        assert got.accepted and rotation_deg(got.R, R) < 0.5
        counted[converged] = len(evaluations)
    assert counted[1e-4] < counted[0.0] <= RefineOptions().iterations + 1, counted


def test_a_fit_ends_where_no_step_can_lower_its_cost_without_trying_steps_that_do_not(monkeypatch):
    """The sponge (two blend shapes) from a start 5 degrees, 5 mm and 0.2 in each weight off: near
    its minimum a fit ends once the normal equations promise no step worth `converged` (settled),
    and without that rule after `rejections` trials in a row that did not lower the cost; without
    either, the damping grew to its ceiling a trial at a time. Each rule pairs the points fewer
    times, and the fit ends as good."""
    from scipy.spatial.transform import Rotation
    from vrprop.track import refine
    from vrprop.track.geometry import rotation_deg
    R = Rotation.from_euler("xyz", [35, -20, 60], degrees=True).as_matrix()
    t = np.array([0.03, 0.02, 0.5])
    w = np.array([0.4, 0.4], np.float32)
    model, k, sections, depth = _rendered_sections("sponge", R, t, w)
    start = Rotation.from_euler("x", 5, degrees=True).as_matrix() @ R

    def refined(**options):
        got = refine.DepthRefiner(model, k, refine.RefineOptions(turns=False, **options))(
            sections, depth, start, t + 0.005, w + 0.2)
        assert got.accepted and rotation_deg(got.R, R) < 0.05 and np.linalg.norm(got.t - t) < 0.0005, got
        return got
    both = refined()
    monkeypatch.setattr(refine, "settled", lambda *a: False)
    rejections_only, neither = refined(), refined(rejections=0)
    assert both.pairings < rejections_only.pairings < neither.pairings, (both.pairings, rejections_only.pairings, neither.pairings)
    assert both.residual_m <= 1.001 * neither.residual_m     # 9, 14 and 18 pairings measured, costs equal


def test_settled_compares_the_gauss_newton_steps_predicted_drop_with_the_share_asked():
    from vrprop.track.refine import settled
    H, g = np.diag([4.0, 1.0, 1.0]), np.array([0.02, 0.01, 5.0])   # over the first two, g^T H^-1 g = 2e-4:
    assert settled(H, g, 2, cost=1.0, share=2e-4)                  # a 2e-4 share of the cost needs ~4e-4 of its square
    assert not settled(H, g, 2, cost=1.0, share=0.5e-4)            # 0.5e-4 needs ~1e-4: a step may still give it
    assert not settled(H, g, 3, cost=1.0, share=2e-4)              # the third unknown promises far more


def test_a_fit_that_joins_an_earlier_one_ends_instead_of_crawling_along_its_valley(monkeypatch):
    """Tracking, the last frame's pose 6 mm off along the box's faces: its fit comes within a degree
    of the network start's fit in its first steps, then would slide the rest of the way a little a
    step; with the rule it ends there (costing more, so the network start's fit is returned)."""
    from scipy.spatial.transform import Rotation
    from vrprop.track.geometry import rotation_deg
    from vrprop.track.refine import DepthRefiner, RefineOptions, Refinement
    R = Rotation.from_euler("xyz", [10, 50, 30], degrees=True).as_matrix()
    t = np.array([0.0, 0.0, 0.5])
    model, k, sections, depth = _rendered_sections("box", R, t, np.zeros(0, np.float32))
    start = Rotation.from_euler("x", 3, degrees=True).as_matrix() @ R
    previous = Refinement(R, t + [0.006, 0.0, 0.0], np.zeros(0), 1200, 5e-4, True)
    evaluations, per_fit = [], []
    pairs, fit = DepthRefiner._pairs, DepthRefiner._fit
    monkeypatch.setattr(DepthRefiner, "_pairs", lambda self, *a: evaluations.append(1) or pairs(self, *a))

    def counted_fit(self, *a):
        before = len(evaluations)
        out = fit(self, *a)
        per_fit.append(len(evaluations) - before)
        return out
    monkeypatch.setattr(DepthRefiner, "_fit", counted_fit)
    later, results = {}, {}
    for joined_deg in (0.0, RefineOptions().joined_deg):   # off; on
        per_fit.clear()
        got = DepthRefiner(model, k, RefineOptions(joined_deg=joined_deg, turns=False))(
            sections, depth, start, t, np.zeros(0), previous)
        assert got.accepted and rotation_deg(got.R, R) < 0.5 and np.linalg.norm(got.t - t) < 0.001, (joined_deg, got)
        assert len(per_fit) == 2   # from the network's start, from the last frame's pose
        later[joined_deg], results[joined_deg] = per_fit[1], got
    on = RefineOptions().joined_deg
    assert later[on] <= 3 < later[0.0], later
    assert results[on].residual_m <= 1.001 * results[0.0].residual_m


def test_stress_depth_noise_has_the_stated_spread_and_is_correlated_between_neighbours():
    from vrprop.synth.depth_noise import D435_STRESS, apply_depth_noise
    plane = np.ones((240, 320), np.float32)                           # a wall 1 m away, no edges
    noise = apply_depth_noise(plane, np.random.default_rng(1), dropout=0.0, **D435_STRESS) - plane
    want = np.hypot(D435_STRESS["sigma_at_1m"], D435_STRESS["correlated_at_1m"])
    assert abs(noise.std() - want) < 0.15 * want
    neighbours = np.corrcoef(noise[:, :-1].ravel(), noise[:, 1:].ravel())[0, 1]
    assert neighbours > 0.5
    iid = apply_depth_noise(plane, np.random.default_rng(1), dropout=0.0) - plane
    assert abs(np.corrcoef(iid[:, :-1].ravel(), iid[:, 1:].ravel())[0, 1]) < 0.1


def test_ties_in_fit_go_to_the_network_or_when_tracking_to_the_last_frames_pose():
    from scipy.spatial.transform import Rotation
    from vrprop.track.refine import choose
    turn = Rotation.from_euler("z", 180, degrees=True).as_matrix()
    t, w = np.zeros(3), np.zeros(0)
    network, turned = (np.eye(3), t, w, 1.00), (turn, t, w, 0.98)          # 2 % apart: a tie at 5 %
    assert choose([network, turned], 0.05, None) is network
    assert choose([network, turned], 0.05, turn) is turned                  # tracking: the last frame decides
    clearly = (turn, t, w, 0.90)
    assert choose([network, clearly], 0.05, None) is clearly                # 10 % better is no tie
    assert choose([network, clearly], 0.05, np.eye(3)) is clearly
    nudged = (Rotation.from_euler("z", 3, degrees=True).as_matrix(), t, w, 0.99)
    assert choose([network, nudged], 0.05, np.eye(3)) is nudged             # the same pose: the lower cost
