"""`make unity-package`: the UPM package a Unity developer adds from disk or tarball."""
import json
import subprocess
import sys
import tarfile

from conftest import REPO


def test_the_package_has_its_version_the_core_sources_the_plugin_and_a_meta_for_every_asset(tmp_path):
    out = subprocess.run([sys.executable, str(REPO / "scripts" / "unity_package.py"), "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    root = tmp_path / "com.vrprop.sdk"
    version = (REPO / "VERSION").read_text().strip()
    manifest = json.loads((root / "package.json").read_text())
    assert manifest["name"] == "com.vrprop.sdk" and manifest["version"] == version
    assert "com.unity.cloud.gltfast" in manifest["dependencies"] and manifest["unity"] == "2021.3"
    assert f"[{version}]" in (root / "CHANGELOG.md").read_text()

    core = sorted(p.relative_to(REPO / "csharp_bindings" / "Core") for p in (REPO / "csharp_bindings" / "Core").rglob("*.cs"))
    assert core and all((root / "Runtime" / "Core" / p).is_file() for p in core)
    assert json.loads((root / "Runtime" / "VRProp.Runtime.asmdef").read_text())["name"] == "VRProp.Runtime"
    assert json.loads((root / "Editor" / "VRProp.Editor.asmdef").read_text())["references"] == ["VRProp.Runtime"]
    plugin = root / "Runtime" / "Plugins" / "Linux" / "x86_64" / "libvrprop.so"
    assert plugin.stat().st_size > 1_000_000 and (plugin.parent / "libonnxruntime.so.1").exists()
    assert "OS: Linux" in plugin.with_name("libvrprop.so.meta").read_text()
    assert not any("stub" in p.name.lower() or p.name.startswith("Unity") for p in root.rglob("*.cs")), "the UnityEngine stand-in is test-only"

    guids = {}
    for asset in root.rglob("*"):
        if asset.suffix == ".meta":
            continue
        meta = asset.with_name(asset.name + ".meta")
        assert meta.exists(), f"{asset} has no .meta"
        guid = meta.read_text().split("guid: ")[1].split()[0]
        assert len(guid) == 32 and guid not in guids, f"{asset}: guid {guid} repeats {guids.get(guid)}"
        guids[guid] = asset
    assert all(p.with_suffix("").exists() for p in root.rglob("*.meta")), "a .meta without its asset"

    with tarfile.open(tmp_path / f"com.vrprop.sdk-{version}.tgz") as tar:
        names = tar.getnames()
    assert "package/package.json" in names and "package/Runtime/Core/Binding/PropBinding.cs" in names

    # Built twice, the GUIDs are the same: scenes and prefabs referencing the package keep working.
    again, fake_libs = tmp_path / "again", tmp_path / "libs"
    fake_libs.mkdir()
    for lib in ("libvrprop.so", "libonnxruntime.so.1"):
        (fake_libs / lib).write_bytes(b"\x7fELF")
    subprocess.run([sys.executable, str(REPO / "scripts" / "unity_package.py"), "--out", str(again), "--native-lib-dir", str(fake_libs)],
                   check=True, capture_output=True, timeout=300)
    assert (again / "com.vrprop.sdk" / "Runtime" / "VRPropBinding.cs.meta").read_text() == (root / "Runtime" / "VRPropBinding.cs.meta").read_text()
