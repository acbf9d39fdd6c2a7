"""The researcher's path through the command line, on a tiny scale: render a dataset, train (GMM
fit, network, ONNX export into the bundle), resume, and evaluate on an unseen sequence."""
import json
import shutil
import subprocess
import sys

from conftest import REPO


def vrprop(*args, timeout=600):
    out = subprocess.run([sys.executable, "-m", "vrprop", *args], capture_output=True, text=True, cwd=REPO, timeout=timeout)
    assert out.returncode == 0, f"vrprop {' '.join(args)} failed:\n{out.stderr[-3000:]}"
    return out


def test_dataset_train_export_resume_and_eval_from_the_command_line(tmp_path):
    bundle = tmp_path / "pizza"
    shutil.copytree(REPO / "samples" / "props" / "pizza", bundle)
    prop_json = json.loads((bundle / "prop.json").read_text())
    prop_json["model"], prop_json["segmentation"]["gmm"] = None, None  # as freshly modelled
    prop_json["network"]["crop"] = {"mode": "fixed", "side": 384}
    (bundle / "prop.json").write_text(json.dumps(prop_json))
    (bundle / "model.onnx").unlink(missing_ok=True)

    vrprop("synth", "dataset", "--prop", str(bundle), "--n", "24", "--shard-size", "12", "--workers", "1",
           "--crop", "silhouette:4.5", "--out", str(tmp_path / "data"))
    run = tmp_path / "run"
    out = vrprop("train", "--prop", str(bundle), "--data", str(tmp_path / "data"), "--run", str(run),
                 "--minutes", "0.05", "--threads", "1", "--batch", "8", "--threshold", "2.5", "--input-size", "64")
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    assert summary["steps"] > 0 and summary["onnx_max_abs_diff"] < 1e-3
    trained = json.loads((bundle / "prop.json").read_text())
    assert trained["model"] == "model.onnx" and (bundle / "model.onnx").exists()
    assert len(trained["segmentation"]["gmm"]) == len(trained["sections"])  # one mixture per section
    # The model travels with the crop rule and threshold its inputs were made with.
    assert trained["network"]["crop"] == {"mode": "silhouette", "scale": 4.5, "min_side": 32}
    assert trained["segmentation"]["threshold"] == 2.5
    assert trained["network"]["input_size"] == 64  # the dataset's larger crops, resized
    assert (run / "loss_curve.png").exists() and (run / "checkpoint.pt").exists()

    again = vrprop("train", "--prop", str(bundle), "--data", str(tmp_path / "data"), "--run", str(run),
                   "--minutes", "0.05", "--threads", "1", "--batch", "8", "--input-size", "64")
    assert "resuming at step" in again.stderr
    assert json.loads(again.stdout.strip().splitlines()[-1])["steps"] > summary["steps"]

    (tmp_path / "eval").mkdir()
    shipped = json.loads((REPO / "samples" / "docs" / "accuracy.json").read_text())
    (tmp_path / "eval" / "accuracy.json").write_text(json.dumps({"box": shipped["box"]}))  # another prop's row
    vrprop("eval", "--prop", str(bundle), "--sequences", "1", "--frames", "4", "--out", str(tmp_path / "eval"))
    table = json.loads((tmp_path / "eval" / "accuracy.json").read_text())
    assert table["pizza"]["frames"] == 4 and table["pizza"]["paper_rms_cm"] == 0.618
    # The colour model fitted above finds the pizza and depth places it, however little the network learnt (all 4
    # frames tracked here); a pose so bad that the region choice drops it may lose a frame on a slower machine.
    assert table["pizza"]["tracked"] >= 1, table["pizza"]
    assert table["pizza"]["rms_cm_rotation_only"] >= 0 and table["pizza"]["rms_cm_weights_only"] >= 0
    assert 0 <= table["pizza"]["rotation_over_45_deg"] <= 1
    assert "| pizza |" in (tmp_path / "eval" / "accuracy.md").read_text()
    assert table["box"] == shipped["box"] and "| box |" in (tmp_path / "eval" / "accuracy.md").read_text()
