"""ONNX export of a trained network, checked against torch and run with onnxruntime."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

OPSET = 17


def export_onnx(model: torch.nn.Module, path: Path, input_size: int, check_inputs: int = 8) -> float:
    """Writes one self-contained ONNX file; returns the max abs difference to torch on random inputs."""
    import onnxruntime as ort
    model.eval()
    dummy = torch.rand(1, 3, input_size, input_size)
    path = Path(path)
    tmp = path.with_suffix(".tmp.onnx")
    torch.onnx.export(model, dummy, str(tmp), opset_version=OPSET, input_names=["input"], output_names=["output"],
                      dynamic_axes={"input": {0: "batch"}, "output": {0: "batch"}}, dynamo=False)
    x = torch.rand(check_inputs, 3, input_size, input_size)
    with torch.no_grad():
        expected = model(x).numpy()
    session = ort.InferenceSession(str(tmp), providers=["CPUExecutionProvider"])
    got = session.run(None, {"input": x.numpy()})[0]
    diff = float(np.abs(got - expected).max())
    if not np.all(np.isfinite(got)) or diff > 1e-3:
        tmp.unlink()
        raise RuntimeError(f"the exported model disagrees with torch (max abs diff {diff}); not written")
    tmp.replace(path)
    return diff
