"""Props and prop bundles (issue: props and synthetic data)."""
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from vrprop import props
from vrprop.props import catalog

REPO = Path(__file__).resolve().parents[2]
SHIPPED = REPO / "samples" / "props"


def signed_volume(v, f):
    return np.einsum("ij,ij->i", v[f[:, 0]], np.cross(v[f[:, 1]], v[f[:, 2]])).sum() / 6


@pytest.mark.parametrize("name,n_weights,largest_cm", [("box", 0, (6, 8.5)), ("cup", 0, (9, 11)),
                                                       ("pizza", 2, (14, 18)), ("sponge", 2, (9, 11))])
def test_catalog_props_have_real_size_and_the_papers_blend_shapes(name, n_weights, largest_cm):
    p = catalog.build(name)
    assert p.n_weights == n_weights
    assert largest_cm[0] <= p.dimensions().max() * 100 <= largest_cm[1]
    assert signed_volume(p.vertices, p.faces) > 0, "faces must wind outwards"
    assert np.allclose((p.vertices.max(0) + p.vertices.min(0)) / 2, 0, atol=1e-6), "origin at the bbox centre"
    assert len({s.color for s in p.sections}) == len(p.sections) >= 3


def test_cup_is_about_9_cm_tall():
    assert abs(catalog.cup().dimensions()[2] - 0.09) < 1e-6


def test_blend_shapes_deform_linearly():
    p = catalog.pizza()
    w = np.array([0.3, 0.8], np.float32)
    assert np.allclose(p.deformed(w), p.vertices + 0.3 * p.blend_shapes[0] + 0.8 * p.blend_shapes[1], atol=1e-7)
    assert np.abs(p.deformed([1, 0]) - p.vertices).max() > 0.02, "a full fold moves the slice by centimetres"
    with pytest.raises(ValueError, match="2 blend shapes"):
        p.deformed([0.5])


def test_seen_from_above_or_below_the_sponge_is_not_the_same_turned_half_way_round():
    """A half turn about the thickness axis keeps the outline; only the faces' paint can tell the two
    apart, and seen square-on to the top or the scourer the end cap is out of view."""
    p = catalog.sponge()
    v, sec = p.vertices, p.vertex_sections
    inside = (np.abs(v[:, :2]) < np.abs(v[:, :2]).max(0) - 1e-6).all(1)   # not on an edge shared with a side
    for face in (inside & (v[:, 2] > v[:, 2].max() - 1e-6), inside & (v[:, 2] < v[:, 2].min() + 1e-6)):
        centroids = {k: v[face & (sec == k), :2].mean(0) for k in np.unique(sec[face])}
        moved = max(np.linalg.norm(c - (-c)) for c in centroids.values())   # (x, y) -> (-x, -y)
        assert moved > 0.05, centroids


def test_edge_on_the_pizza_shows_which_side_it_is_seen_from():
    """Turned half way about its long axis, the slice's left edge takes the place of its right:
    the two must not share a colour, or an edge-on slice looks the same both ways round."""
    p = catalog.pizza()
    v, sec = p.vertices, p.vertex_sections
    walls = (np.abs(v[:, 2]) < 1e-6) & (v[:, 0] < v[:, 0].max() - 0.03)   # mid-thickness, short of the crust rim
    left, right = set(sec[walls & (v[:, 1] > 0)]), set(sec[walls & (v[:, 1] < 0)])
    assert left and right and left.isdisjoint(right), (left, right)


@pytest.mark.parametrize("name", list(catalog.PROPS))
def test_bundle_round_trip_keeps_vertices_faces_and_blend_shapes(name, tmp_path):
    model = catalog.build(name)
    props.write(props.new_bundle(model, tmp_path / name))
    b = props.load(tmp_path / name)
    assert b.name == name
    assert np.array_equal(b.model.vertices, model.vertices)
    assert np.array_equal(b.model.faces, model.faces)
    assert np.array_equal(b.model.vertex_sections, model.vertex_sections)
    assert b.model.blend_shape_names == model.blend_shape_names
    w = np.linspace(0.1, 0.9, model.n_weights)
    assert np.array_equal(b.model.deformed(w), model.deformed(w))
    assert [s.color for s in b.model.sections] == [tuple(round(c, 6) for c in s.color) for s in model.sections]
    assert np.allclose(b.weight_mean, 0.5) and np.allclose(b.weight_std, 1 / np.sqrt(12))


@pytest.mark.parametrize("name", list(catalog.PROPS))
def test_shipped_bundles_match_the_catalog(name):
    shipped = props.load(SHIPPED / name)
    assert np.array_equal(shipped.model.vertices, catalog.build(name).vertices), "run `vrprop props build`"


def test_shipped_meshes_pass_the_khronos_gltf_validator_with_morph_targets():
    files = sorted(str(SHIPPED / n / "mesh.glb") for n in catalog.PROPS)
    out = subprocess.run(["node", str(REPO / "scripts" / "gltf" / "validate.mjs"), *files], capture_output=True, text=True)
    reports = [json.loads(line) for line in out.stdout.splitlines()]
    assert out.returncode == 0 and len(reports) == 4, out.stderr + out.stdout
    for r in reports:
        assert r["numErrors"] == 0 and r["numWarnings"] == 0, r["messages"]
        assert r["info"]["hasMorphTargets"] == (r["file"].split("/")[-2] in ("pizza", "sponge")), r["file"]


# ---- defective bundles: each names the file and the field ---------------------------------------

@pytest.fixture
def bundle_copy(tmp_path):
    dest = tmp_path / "pizza"
    shutil.copytree(SHIPPED / "pizza", dest)
    return dest


def edit(folder: Path, change):
    data = json.loads((folder / "prop.json").read_text())
    change(data)
    (folder / "prop.json").write_text(json.dumps(data))


@pytest.mark.parametrize("change,message", [
    (lambda d: d["sections"][1].__setitem__("color", [1, float("nan"), 0]), "sections[1].color: contains NaN"),
    (lambda d: d["sections"][0].__setitem__("color", [1, 2, 0]), "sections[0].color: components must be in 0-1"),
    (lambda d: d["weights"].__setitem__("mean", [0.5]), "weights.mean: must have shape (2,)"),
    (lambda d: d["weights"].__setitem__("std", [0.3, 0]), "weights.std: must be positive"),
    (lambda d: d.__setitem__("blend_shapes", ["fold", "twist"]), "do not match"),
    (lambda d: d.__setitem__("model", "absent.onnx"), "absent.onnx: missing"),
    (lambda d: d.__setitem__("units", "inches"), "units: must be 'metres'"),
    (lambda d: d.pop("network"), "network: missing"),
    (lambda d: d["network"].__setitem__("crop", {"mode": "zoom"}), "network.crop: mode: one of fixed, silhouette"),
    (lambda d: d["network"].__setitem__("crop", {"mode": "silhouette", "scale": 0}), "network.crop: scale: a number, 1-20"),
    (lambda d: d["network"].__setitem__("crop", {"mode": "fixed", "side": 9.5}), "network.crop: side: a whole number"),
    (lambda d: d["network"].__setitem__("crop_size", 384) or d["network"].pop("crop"), "network.crop: missing"),
    (lambda d: d.__setitem__("name", "my prop"), "name: 1-64 characters"),
    (lambda d: d["segmentation"].__setitem__("gmm", [{"weights": [1], "means": [[1, 2, 3]],
                                                      "covariances": [[[1, 0, 0], [0, 1, 0], [0, 0, -1]]]}] * len(d["sections"])),
     "segmentation.gmm[0].covariances: must be positive definite"),
])
def test_defective_prop_json_names_file_and_field(bundle_copy, change, message):
    edit(bundle_copy, change)
    with pytest.raises(props.BundleError) as e:
        props.load(bundle_copy)
    assert message in str(e.value) and str(bundle_copy) in str(e.value)


def test_missing_or_corrupt_mesh_is_named(bundle_copy):
    (bundle_copy / "mesh.glb").write_bytes(b"glTF not really")
    with pytest.raises(props.BundleError, match="mesh.glb: not a readable glTF"):
        props.load(bundle_copy)
    (bundle_copy / "mesh.glb").unlink()
    with pytest.raises(props.BundleError, match="mesh.glb: missing"):
        props.load(bundle_copy)


def test_not_json_and_not_a_bundle(tmp_path):
    with pytest.raises(props.BundleError, match="prop.json: missing"):
        props.load(tmp_path)
    (tmp_path / "prop.json").write_text("{ nope")
    with pytest.raises(props.BundleError, match="not valid JSON"):
        props.load(tmp_path)
