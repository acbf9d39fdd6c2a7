"""samples/csharp_subscriber (VRPropMeshes): received states deform each bundle's mesh on the CPU in
C#, and the result is what the Python reference computes from the same state."""
import json

import numpy as np
from scipy.spatial.transform import Rotation

from conftest import BUILD, REPO, free_port, output, wait_listening
from vrprop.props import bundle

MESHES = BUILD / "csharp" / "VRPropMeshes.exe"
# Unity's axes from the protocol's world frame (protocol/README.md §4): Unity y = -z, Unity z = -y.
WORLD_TO_UNITY = np.array([[1, 0, 0], [0, 0, -1], [0, -1, 0]], float)


def test_received_states_deform_and_pose_every_mesh_as_the_reference_does(processes, tmp_path):
    port = free_port()
    meshes = processes.start(["mono", str(MESHES), "--props", str(REPO / "samples" / "props"), "--listen", "--port", str(port),
                              "--rig", "lab", "--idle", "2", "--json", "--obj", str(tmp_path / "obj")])
    wait_listening(port, meshes)
    pub = processes.publisher("--connect", "--port", str(port), "--props", "cup,pizza:2", "--count", "30", "--rate", "100")
    assert pub.wait(timeout=60) == 0, output(pub)[1]
    meshes.wait(timeout=60)
    out, err = output(meshes)
    assert meshes.returncode == 0, err
    assert "90 messages, 0 malformed" in err
    rows = {r["prop"]: r for r in map(json.loads, out.splitlines())}
    assert set(rows) == {"box", "cup", "pizza", "sponge"}
    assert "centroid" not in rows["box"] and "centroid" not in rows["sponge"], "props never published have no pose"

    for prop in ("cup", "pizza"):
        row = rows[prop]
        model = bundle.load(REPO / "samples" / "props" / prop).model
        assert row["vertices"] == len(model.vertices) and row["frame"] == "world"
        assert np.allclose(row["weights"], np.clip(row["weights"], 0, 1)) and len(row["weights"]) == model.n_weights
        rotation = Rotation.from_quat(row["state_orientation"]).as_matrix()
        posed = np.asarray(row["state_position"]) + model.deformed(row["weights"]) @ rotation.T
        unity = posed @ WORLD_TO_UNITY.T
        assert np.allclose(row["centroid"], unity.mean(0), atol=2e-6), prop
        assert np.allclose(row["min"], unity.min(0), atol=2e-6) and np.allclose(row["max"], unity.max(0), atol=2e-6), prop

        obj = (tmp_path / "obj" / f"{prop}.obj").read_text().splitlines()
        vertices = np.array([[float(x) for x in line.split()[1:]] for line in obj if line.startswith("v ")])
        faces = np.array([[int(x) for x in line.split()[1:]] for line in obj if line.startswith("f ")]) - 1
        assert np.allclose(vertices, posed, atol=2e-6), f"{prop}.obj holds the posed mesh in the world frame"
        assert np.array_equal(faces, model.faces), f"{prop}.obj keeps the mesh's triangles"
    assert not (tmp_path / "obj" / "box.obj").exists()


def test_a_folder_without_bundles_or_a_bad_option_is_named(processes, tmp_path):
    empty = processes.start(["mono", str(MESHES), "--props", str(tmp_path)])
    assert empty.wait(timeout=60) == 2
    assert "no prop bundles" in output(empty)[1]
    bad = processes.start(["mono", str(MESHES), "--props", str(tmp_path), "--frobnicate"])
    assert bad.wait(timeout=60) == 2
    assert "unknown option --frobnicate" in output(bad)[1]


def test_without_the_native_library_the_message_names_the_file_and_what_to_do(tmp_path):
    import os
    import subprocess
    env = {k: v for k, v in os.environ.items() if k != "LD_LIBRARY_PATH"}
    out = subprocess.run(["mono", str(BUILD / "csharp" / "VRPropListen.exe"), "--count", "1"], capture_output=True, text=True,
                         cwd=tmp_path, env=env, timeout=60)
    assert out.returncode == 1
    assert "VRP_ERROR_LIBRARY_NOT_FOUND: the VRProp native library libvrprop.so was not found for Unix 64-bit" in out.stderr
    assert "LD_LIBRARY_PATH" in out.stderr and "Runtime/Plugins" in out.stderr
