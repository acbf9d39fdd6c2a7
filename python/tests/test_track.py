"""The tracking reference's golden data (native_plugin/tests/data/tracking/<prop>, which holds the
native tracker to this reference) must be what the reference computes today: regenerated into a
temporary folder, every stage's figures agree with the committed ones. After a deliberate change
to a stage, regenerate it with `python -m vrprop.track.golden`."""
from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
COMMITTED = REPO / "native_plugin" / "tests" / "data" / "tracking"


@pytest.mark.parametrize("name", ["box", "pizza"])   # a rigid prop and a blend-shape one
def test_golden_tracking_data_is_what_the_reference_computes_today(name, tmp_path):
    from vrprop.track.golden import export_prop
    committed = json.loads((COMMITTED / name / "golden.json").read_text())
    fresh_dir = export_prop(name, len(committed["frames"]), committed["seed"], tmp_path)
    fresh = json.loads((fresh_dir / "golden.json").read_text())
    assert fresh["surface_samples"] == committed["surface_samples"]
    assert fresh["refine_options"] == committed["refine_options"]
    for i, (a, b) in enumerate(zip(fresh["frames"], committed["frames"])):
        for image in ("color", "depth", "classes", "sections", "input"):
            assert np.array_equal(cv2.imread(str(fresh_dir / a[image]), cv2.IMREAD_UNCHANGED),
                                  cv2.imread(str(COMMITTED / name / b[image]), cv2.IMREAD_UNCHANGED)), f"frame {i} {image}"
        assert (a["segmented_pixels"], a["crop_box"], a["rois_after"]) == (b["segmented_pixels"], b["crop_box"], b["rois_after"])
        for key in ("centroid", "spread", "network_output", "R_network", "weights_network", "position"):
            assert np.allclose(a[key], b[key], atol=1e-6), f"frame {i} {key}"
        ra, rb = a["refine"]["result"], b["refine"]["result"]
        assert ra["accepted"] == rb["accepted"] and ra["points"] == rb["points"]
        for key in ("R", "t", "weights", "residual_m"):
            assert np.allclose(ra[key], rb[key], atol=1e-6), f"frame {i} refine {key}"


def test_the_tracker_follows_a_rendered_prop_from_frame_to_frame():
    """The assembled reference: each stage's output is there and the refined pose is close."""
    from vrprop import props
    from vrprop.learn.evaluate import rms_cm, sequence_frames
    from vrprop.synth.camera import Intrinsics
    from vrprop.track.tracker import Tracker
    bundle = props.load(REPO / "samples" / "props" / "box")
    tracker = Tracker(bundle, Intrinsics())
    for i, f in enumerate(sequence_frames(bundle, 8300, 3)):
        p = tracker(f.rgb, f.depth)
        assert p is not None and p.refined is not None and p.refined.accepted
        assert p.network_input.shape == (bundle.input_size, bundle.input_size, 3)
        assert set(tracker.stage_ms) == {"segment", "network", "position", "refine"}
        gt = bundle.model.deformed(f.w) @ f.R.T + f.t
        assert rms_cm(bundle.model.deformed(p.refined.weights) @ p.refined.R.T + p.refined.t, gt) < 0.5
        assert (tracker.previous is not None) == p.refined.accepted
