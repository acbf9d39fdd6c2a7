"""The README's 20-line C example compiles warning-free against vrprop.h and receives prop states."""
import subprocess

from conftest import NATIVE_LIB, REPO, free_port


def test_the_readme_c_example_compiles_and_receives_states(processes, tmp_path):
    readme = (REPO / "README.md").read_text()
    code = readme.split("## The C ABI in 20 lines")[1].split("```c")[1].split("```")[0]
    port = free_port()
    # Bounded instead of forever, and on this test's own port.
    code = code.replace("for (;;) {", "for (int i = 0; i < 50; ++i) {").replace(
        "vrp_session_options_default(&so);", f"vrp_session_options_default(&so); so.loopback_port = {port};")
    (tmp_path / "example.c").write_text(code)
    subprocess.run(["cc", "-std=c11", "-Wall", "-Wextra", "-Werror", f"-I{REPO / 'native_plugin' / 'include'}",
                    str(tmp_path / "example.c"), f"-L{NATIVE_LIB}", "-lvrprop", f"-Wl,-rpath,{NATIVE_LIB}",
                    "-o", str(tmp_path / "example")], check=True, capture_output=True, text=True)
    pub = processes.publisher("--listen", "--port", str(port), "--props", "cup", "--count", "40", "--rate", "20")
    out = subprocess.run([str(tmp_path / "example")], capture_output=True, text=True, timeout=60)
    pub.wait(timeout=30)
    lines = out.stdout.splitlines()
    assert out.returncode == 0 and len(lines) >= 10, out.stderr
    assert lines[0].startswith("cup #") and lines[0].endswith("z=0.600 m")
