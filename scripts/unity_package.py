#!/usr/bin/env python3
"""Assembles the Unity package (UPM layout) from its template and what the build made:

    build/unity/com.vrprop.sdk/          "Add package from disk..." -> its package.json
    build/unity/com.vrprop.sdk-X.Y.Z.tgz "Add package from tarball..."

The template (csharp_bindings/unity/com.vrprop.sdk) gets the version from VERSION, the engine-
agnostic C# core (csharp_bindings/Core) under Runtime/Core, the native plug-in and ONNX Runtime under
Runtime/Plugins/Linux/x86_64, and a .meta file with a stable GUID for every file and folder (Unity
ignores assets without one in an immutable package). The test-only UnityEngine stand-in
(csharp_bindings/unity/stub) is never copied. Standard library only.
"""
from __future__ import annotations

import argparse
import hashlib
import shutil
import subprocess
import sys
import tarfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
TEMPLATE = REPO / "csharp_bindings" / "unity" / "com.vrprop.sdk"
CORE = REPO / "csharp_bindings" / "Core"
PACKAGE = "com.vrprop.sdk"
NATIVE_LIBS = ("libvrprop.so", "libonnxruntime.so.1")
PLUGIN_DIR = Path("Runtime") / "Plugins" / "Linux" / "x86_64"
VERSIONED_FILES = ("package.json", "CHANGELOG.md")

FOLDER_META = "fileFormatVersion: 2\nguid: {guid}\nfolderAsset: yes\nDefaultImporter:\n  externalObjects: {{}}\n  userData: \n  assetBundleName: \n  assetBundleVariant: \n"
SCRIPT_META = "fileFormatVersion: 2\nguid: {guid}\nMonoImporter:\n  externalObjects: {{}}\n  serializedVersion: 2\n  defaultReferences: []\n  executionOrder: 0\n  icon: {{instanceID: 0}}\n  userData: \n  assetBundleName: \n  assetBundleVariant: \n"
ASMDEF_META = "fileFormatVersion: 2\nguid: {guid}\nAssemblyDefinitionImporter:\n  externalObjects: {{}}\n  userData: \n  assetBundleName: \n  assetBundleVariant: \n"
TEXT_META = "fileFormatVersion: 2\nguid: {guid}\nTextScriptImporter:\n  externalObjects: {{}}\n  userData: \n  assetBundleName: \n  assetBundleVariant: \n"
DEFAULT_META = "fileFormatVersion: 2\nguid: {guid}\nDefaultImporter:\n  externalObjects: {{}}\n  userData: \n  assetBundleName: \n  assetBundleVariant: \n"
# The Linux plug-in: loaded by the Editor on Linux and by Linux x86_64 players, nowhere else.
PLUGIN_META = """fileFormatVersion: 2
guid: {guid}
PluginImporter:
  externalObjects: {{}}
  serializedVersion: 2
  iconMap: {{}}
  executionOrder: {{}}
  defineConstraints: []
  isPreloaded: 0
  isOverridable: 0
  isExplicitlyReferenced: 0
  validateReferences: 1
  platformData:
  - first:
      Any: 
    second:
      enabled: 0
      settings: {{}}
  - first:
      Editor: Editor
    second:
      enabled: 1
      settings:
        CPU: x86_64
        DefaultValueInitialized: true
        OS: Linux
  - first:
      Standalone: Linux64
    second:
      enabled: 1
      settings:
        CPU: x86_64
  userData: 
  assetBundleName: 
  assetBundleVariant: 
"""
META_BY_SUFFIX = {".cs": SCRIPT_META, ".asmdef": ASMDEF_META, ".md": TEXT_META, ".json": TEXT_META, ".so": PLUGIN_META}


def guid(relative: Path) -> str:
    """Stable across builds and machines, so scenes and prefabs that reference an asset keep working."""
    return hashlib.md5(f"{PACKAGE}/{relative.as_posix()}".encode()).hexdigest()


def meta_for(path: Path, relative: Path) -> str:
    if path.is_dir():
        return FOLDER_META.format(guid=guid(relative))
    if path.name in NATIVE_LIBS:
        return PLUGIN_META.format(guid=guid(relative))
    return META_BY_SUFFIX.get(path.suffix, DEFAULT_META).format(guid=guid(relative))


def write_metas(root: Path) -> int:
    count = 0
    for path in sorted(root.rglob("*")):
        if path.suffix == ".meta":
            continue
        relative = path.relative_to(root)
        path.with_name(path.name + ".meta").write_text(meta_for(path, relative))
        count += 1
    return count


def copy_native(native_lib_dir: Path, plugins: Path) -> None:
    plugins.mkdir(parents=True, exist_ok=True)
    for name in NATIVE_LIBS:
        source = native_lib_dir / name
        if not source.exists():
            sys.exit(f"unity_package: {source} is missing: run `make build` first")
        target = plugins / name
        shutil.copyfile(source, target)
        # Debug symbols are most of the build's file; the package carries the code only.
        if shutil.which("strip") and subprocess.run(["strip", "--strip-unneeded", str(target)], capture_output=True).returncode != 0:
            print(f"unity_package: could not strip {target.name}; copied as it is", file=sys.stderr)


def assemble(out: Path, native_lib_dir: Path) -> Path:
    version = (REPO / "VERSION").read_text().strip()
    root = out / PACKAGE
    if root.exists():
        shutil.rmtree(root)
    shutil.copytree(TEMPLATE, root)
    for name in VERSIONED_FILES:
        f = root / name
        f.write_text(f.read_text().replace("@VERSION@", version))
    shutil.copytree(CORE, root / "Runtime" / "Core", ignore=shutil.ignore_patterns("*.meta"))
    copy_native(native_lib_dir, root / PLUGIN_DIR)
    metas = write_metas(root)
    tarball = out / f"{PACKAGE}-{version}.tgz"
    with tarfile.open(tarball, "w:gz") as tar:
        tar.add(root, arcname="package")   # the layout npm pack and Unity's tarball import use
    print(f"unity package {version}: {root} ({metas} assets with .meta files), {tarball}")
    return root


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--out", type=Path, default=REPO / "build" / "unity", help="where the package and its tarball go")
    p.add_argument("--native-lib-dir", type=Path, default=REPO / "build" / "native" / "lib", help="libvrprop.so and libonnxruntime.so.1")
    args = p.parse_args(argv)
    assemble(args.out, args.native_lib_dir)
    return 0


if __name__ == "__main__":
    sys.exit(main())
