"""Accuracy of what we ship: each bundled model, segmenter and refinement, on unseen frames of
`vrprop eval`'s kind, held to the published figures. A worse model, a broken segmentation or a
weaker refinement fails here.

Bounds: twice the mean RMS vertex error the README publishes for the full evaluation (3 sequences
of 100 frames, seeds 1000+), on 8 frames of seed 9000 (used for nothing else). Measured there on
2026-12-17 (native tracker): box 0.10 cm, cup 0.03, pizza 0.21, sponge 0.03; weight MAE <= 0.011."""
import pytest

from conftest import REPO

PUBLISHED_MEAN_CM = {"box": 0.116, "cup": 0.430, "pizza": 0.205, "sponge": 0.071}   # README, Measured
MARGIN = 2.0                 # eight frames vary more than three hundred
MAX_WEIGHT_MAE = 0.05        # 5 % of the weights' range; measured 0.007-0.011
REGRESSION_SEED, FRAMES = 9000, 8


@pytest.mark.parametrize("prop", sorted(PUBLISHED_MEAN_CM))
def test_the_shipped_model_tracks_unseen_frames_as_well_as_published(native_lib_dir, prop):
    from vrprop import props
    from vrprop.learn.evaluate import evaluate_sequence, summarise
    out, _ = evaluate_sequence(props.load(REPO / "samples" / "props" / prop), seed=REGRESSION_SEED, frames=FRAMES, backend="native")
    s = summarise(*out["native"])
    assert s["tracked"] == FRAMES, f"{prop}: {FRAMES - s['tracked']} of {FRAMES} frames lost"
    bound = MARGIN * PUBLISHED_MEAN_CM[prop]
    assert s["rms_cm_refined"] < bound, f"{prop}: mean RMS vertex error {s['rms_cm_refined']:.3f} cm, bound {bound:.3f}"
    assert s["weight_mae_refined"] < MAX_WEIGHT_MAE, f"{prop}: weight MAE {s['weight_mae_refined']:.3f}"
