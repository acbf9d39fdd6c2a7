"""The Python codec against every golden vector in protocol/vectors/ (protocol/README.md §6)."""
import json
from pathlib import Path

import pytest

from vrprop import protocol

VECTORS = Path(__file__).resolve().parents[2] / "protocol" / "vectors"
NAMES = sorted(p.stem for p in VECTORS.glob("*.bin"))


def load(name):
    return (VECTORS / f"{name}.bin").read_bytes(), json.loads((VECTORS / f"{name}.json").read_text())


def test_there_are_valid_and_invalid_vectors():
    kinds = [load(n)[1]["valid"] for n in NAMES]
    assert kinds.count(True) >= 8 and kinds.count(False) >= 20


@pytest.mark.parametrize("name", NAMES)
def test_vector_decodes_as_its_json_says(name):
    blob, expected = load(name)
    if expected["valid"]:
        assert protocol.message_dict(protocol.decode(blob)) == expected["message"]
    else:
        with pytest.raises(protocol.DecodeError) as info:
            protocol.decode(blob)
        assert info.value.code.value == expected["error"], str(info.value)


@pytest.mark.parametrize("name", [n for n in NAMES if load(n)[1]["valid"] and "future_minor" not in n])
def test_encoding_the_decoded_message_gives_the_same_bytes(name):
    blob, _ = load(name)
    assert protocol.encode(protocol.decode(blob)) == blob


def test_encoder_refuses_what_a_decoder_would_reject():
    bad = protocol.PropState(prop_id="cup", orientation=(0.0, 0.0, 0.0, 0.5))
    with pytest.raises(protocol.DecodeError, match="not_unit_quaternion"):
        protocol.encode(bad)
    with pytest.raises(ValueError, match="prop_id"):
        protocol.encode(protocol.PropState(prop_id="a/b"))


def test_key_expressions():
    assert protocol.keys.prop_state("lab", "cup") == "vrprop/lab/prop/cup/state"
    assert protocol.keys.subscription() == "vrprop/**"
    assert protocol.keys.subscription(prop_id="cup") == "vrprop/*/prop/cup/state"
    with pytest.raises(ValueError, match="rig"):
        protocol.keys.frame_bundle("a/b")


def test_the_committed_vectors_are_what_the_generator_writes(tmp_path):
    import subprocess
    import sys
    vectors = Path(__file__).resolve().parents[2] / "protocol" / "vectors"
    subprocess.run([sys.executable, str(vectors / "generate.py"), str(tmp_path)], check=True, capture_output=True)
    fresh = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    committed = {p.name: p.read_bytes() for p in vectors.iterdir() if p.suffix in (".bin", ".json")}
    assert fresh.keys() == committed.keys()
    assert [n for n in fresh if fresh[n] != committed[n]] == []
    names = {n.removesuffix(".json") for n in fresh if n.endswith(".json")}
    # Every value rule of the camera pose, and the check order, have a vector (protocol/README.md §5).
    for rule in ("nan_position", "inf_orientation", "nan_confidence", "not_unit", "confidence_above_one",
                 "order_state_before_values", "order_non_finite_before_unit", "order_unit_before_range"):
        assert f"invalid_camera_pose_{rule}" in names
