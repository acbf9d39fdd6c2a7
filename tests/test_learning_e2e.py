"""The researcher's path through the command line, on a tiny scale: render a dataset, train (GMM
fit, network, ONNX export into the bundle), resume, and evaluate on an unseen sequence."""
import json
import shutil
import subprocess
import sys

import numpy as np

from conftest import REPO

# Seconds of training on 24 samples teach nothing that carries to unseen frames (measured: the network's rotation
# error on `vrprop eval`'s frames is as bad as an untrained one's), but they do fit the samples trained on: 12 s
# took the mean rotation error there from 133 to 81 degrees. The test asks for a quarter of that.
LEARNT_DEG = 12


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

    untrained = tmp_path / "untrained"  # the same bundle (its fitted GMMs) with the network as initialised
    shutil.copytree(bundle, untrained)
    vrprop("train", "--prop", str(untrained), "--data", str(tmp_path / "data"), "--run", str(tmp_path / "run0"),
           "--minutes", "0", "--threads", "1", "--input-size", "64")

    again = vrprop("train", "--prop", str(bundle), "--data", str(tmp_path / "data"), "--run", str(run),
                   "--minutes", "0.15", "--threads", "1", "--batch", "8", "--input-size", "64")
    assert "resuming at step" in again.stderr
    assert json.loads(again.stdout.strip().splitlines()[-1])["steps"] > summary["steps"]

    samples = training_samples(bundle, tmp_path / "data")
    exported = onnx_outputs(bundle / "model.onnx", samples)
    assert np.abs(exported - checkpoint_outputs(run / "checkpoint.pt", samples)).max() < 1e-4
    learnt, initial = rotation_error_deg(exported, samples), rotation_error_deg(onnx_outputs(untrained / "model.onnx",
                                                                                            samples), samples)
    assert learnt < initial - LEARNT_DEG, (learnt, initial)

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


def training_samples(bundle_dir, data_dir):
    """The dataset's samples as the trainer feeds them: segmented, flattened crops with their truth."""
    from vrprop import props
    from vrprop.learn.data import build_tensors
    from vrprop.synth import dataset
    bundle = props.load(bundle_dir)
    manifest, arrays = dataset.load(data_dir)
    return build_tensors(arrays, bundle, manifest["intrinsics"], bundle.threshold, bundle.input_size)


def onnx_outputs(model_file, samples) -> np.ndarray:
    """The exported file run by onnxruntime itself, not the exporter's own report of it."""
    import onnxruntime as ort
    session = ort.InferenceSession(str(model_file), providers=["CPUExecutionProvider"])
    inputs = samples.inputs.numpy().astype(np.float32) / 255
    return session.run(None, {session.get_inputs()[0].name: inputs})[0]


def checkpoint_outputs(checkpoint, samples) -> np.ndarray:
    """The network the run exports (its best if it evaluated one, else its last), run by torch."""
    import torch
    from vrprop.learn.model import NetConfig, VRPropNet
    state = torch.load(checkpoint, map_location="cpu", weights_only=False)
    net = VRPropNet(NetConfig(samples.weights.shape[1], state["input_size"]))
    net.load_state_dict(state["best_state"] or state["model"])
    with torch.no_grad():
        return net.eval()(samples.inputs.float() / 255).numpy()


def rotation_error_deg(outputs: np.ndarray, samples) -> float:
    """Mean angle between the predicted and the true camera-frame rotations."""
    import torch
    from vrprop.learn.model import project_to_so3
    from vrprop.learn.train import rotation_error_deg as angles
    R = samples.ray @ project_to_so3(torch.as_tensor(outputs[:, :9]))
    return float(angles(R, samples.R).mean())
