"""The command paths a researcher runs (`vrprop props`, `synth`, `segment sweep`), each on a tiny input, judged by
what it wrote. The same `main` the `vrprop` entry point calls, in this process."""
import json
import re
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from vrprop import props
from vrprop.cli import main
from vrprop.synth import dataset

REPO = Path(__file__).resolve().parents[2]
SHIPPED = REPO / "samples" / "props"


def _learned(bundle) -> tuple:
    """What training adds to a bundle: the colour mixtures, their threshold and the network file."""
    return json.dumps(bundle.gmms, sort_keys=True, default=str), bundle.threshold, bundle.model_file


def test_props_build_writes_bundles_that_props_check_accepts(tmp_path, capsys):
    assert main(["props", "build", "box", "pizza", "--out", str(tmp_path)]) == 0
    built = {name: props.load(tmp_path / name) for name in ("box", "pizza")}
    for name, bundle in built.items():
        assert bundle.name == name and not bundle.gmms and bundle.model_file is None
        assert len(bundle.model.vertices) == len(props.load(SHIPPED / name).model.vertices)  # the catalog's mesh
    capsys.readouterr()
    assert main(["props", "check", str(tmp_path / "box"), str(tmp_path / "pizza")]) == 0
    printed = capsys.readouterr().out
    for name, bundle in built.items():
        assert f": ok ({name}, {len(bundle.model.vertices)} vertices, {bundle.model.n_weights} blend shapes, " \
               "model not trained yet, GMMs not fitted yet)" in printed, printed


def test_props_check_names_what_is_wrong_and_fails(tmp_path, capsys):
    shutil.copytree(SHIPPED / "box", tmp_path / "box")
    (tmp_path / "box" / "mesh.glb").write_bytes(b"not a glb")
    assert main(["props", "check", str(SHIPPED / "cup"), str(tmp_path / "box")]) == 1
    out = capsys.readouterr()
    assert "mesh.glb" in out.err and ": ok (cup" in out.out


def test_a_rebuilt_bundle_keeps_its_gmms_and_model_while_its_paint_is_the_same(tmp_path, capsys):
    folder = tmp_path / "box"
    assert main(["props", "build", "box", "--out", str(tmp_path)]) == 0
    for trained in ("prop.json", "model.onnx"):  # as `vrprop train` leaves it
        shutil.copy(SHIPPED / "box" / trained, folder / trained)
    assert main(["props", "build", "box", "--out", str(tmp_path)]) == 0
    assert _learned(props.load(folder)) == _learned(props.load(SHIPPED / "box"))
    assert (folder / "model.onnx").read_bytes() == (SHIPPED / "box" / "model.onnx").read_bytes()

    doc = json.loads((folder / "prop.json").read_text())
    doc["sections"][0]["color"] = [0.1, 0.9, 0.1]  # the mixtures learnt another paint
    (folder / "prop.json").write_text(json.dumps(doc))
    capsys.readouterr()
    assert main(["props", "build", "box", "--out", str(tmp_path)]) == 0
    assert "GMMs and model were dropped" in capsys.readouterr().err
    rebuilt = props.load(folder)
    assert not rebuilt.gmms and rebuilt.model_file is None and not (folder / "model.onnx").exists()


def test_synth_sequence_writes_the_frames_it_was_asked_for(tmp_path):
    out = tmp_path / "seq"
    assert main(["synth", "sequence", "--props", "box", "--frames", "2", "--condition", "hand", "--out", str(out)]) == 0
    doc = json.loads((out / "sequence.json").read_text())
    assert [p["name"] for p in doc["props"]] == ["box"] and len(doc["frames"]) == 2
    for frame in doc["frames"]:
        color = cv2.imread(str(out / frame["color"]), cv2.IMREAD_UNCHANGED)
        depth = cv2.imread(str(out / frame["depth"]), cv2.IMREAD_UNCHANGED)
        assert color.shape == (doc["intrinsics"]["height"], doc["intrinsics"]["width"], 3)
        assert depth.dtype == np.uint16 and (depth > 0).mean() > 0.5


def test_synth_sequence_refuses_an_unknown_condition_by_name(tmp_path, capsys):
    assert main(["synth", "sequence", "--props", "box", "--condition", "fog", "--out", str(tmp_path / "s")]) == 2
    assert "unknown condition 'fog'" in capsys.readouterr().err and not (tmp_path / "s").exists()


@pytest.fixture(scope="module")
def box_dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("data")
    assert main(["synth", "dataset", "--prop", "box", "--n", "4", "--shard-size", "2", "--workers", "1",
                 "--preview", "--out", str(out)]) == 0
    return out


def test_synth_dataset_writes_its_samples_and_a_preview_sheet(box_dataset):
    _, arrays = dataset.load(box_dataset)
    assert len(arrays["rgb"]) == 4 and arrays["labels"].max() > 0
    sheet = cv2.imread(str(box_dataset / "preview.png"))
    assert sheet is not None and sheet.shape[0] > 100 and sheet.std() > 10  # pictures, not a blank page


def _sweep_rows(printed: str) -> list[tuple]:
    rows = re.findall(r"^\| ([\d.]+)( \(bundle\))? \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \|$", printed, re.M)
    return [(float(t), bool(mark), float(right), float(taken), float(iou)) for t, mark, right, taken, iou in rows]


def test_segment_sweep_reports_every_threshold_and_a_wider_one_takes_more(box_dataset, capsys):
    assert main(["segment", "sweep", "--prop", "box", "--data", str(box_dataset), "--samples", "4",
                 "--thresholds", "1.5", "3", "6"]) == 0
    rows = _sweep_rows(capsys.readouterr().out)
    assert [r[0] for r in rows] == [1.5, 3.0, 6.0]
    assert [r[1] for r in rows] == [False, True, False]  # the bundle's own threshold is marked
    rights, taken = [r[2] for r in rows], [r[3] for r in rows]
    assert rights == sorted(rights) and taken == sorted(taken) and rights[-1] > rights[0]
    assert rows[1][2] > 0.8 and all(0 <= r[4] <= 1 for r in rows)


def test_segment_sweep_without_a_dataset_says_so(tmp_path, capsys):
    assert main(["segment", "sweep", "--prop", "box", "--data", str(tmp_path / "none")]) == 2
    assert "vrprop segment sweep:" in capsys.readouterr().err
