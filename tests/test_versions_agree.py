"""Every language reports the same product version, read through its own path to the source."""
import ctypes
import subprocess

import vrprop


def test_c_abi_seen_from_python_reports_the_package_version(native_lib_dir):
    lib = ctypes.CDLL(str(native_lib_dir / "libvrprop.so"))
    lib.vrp_version_string.restype = ctypes.c_char_p
    assert lib.vrp_version_string().decode() == vrprop.__version__


def test_only_vrp_symbols_are_exported(native_lib_dir):
    out = subprocess.run(["nm", "-D", "--defined-only", str(native_lib_dir / "libvrprop.so")],
                         check=True, capture_output=True, text=True).stdout
    names = [line.split()[-1] for line in out.splitlines() if line.split()[1] in ("T", "D", "B")]
    assert names, "nm listed no exported symbols"
    leaked = [n for n in names if not n.startswith("vrp_")]
    assert leaked == [], f"libvrprop.so exports non-vrp_ symbols: {leaked[:10]}"
