"""scripts/test_summary.py, which decides whether `make test` passed: skips show, a suite that skipped
itself or ran nothing fails, NUnit's invalid tests fail."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "test_summary.py"


def summary(tmp_path, files: dict[str, str]) -> tuple[int, str]:
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    out = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path), *[f"{n.split('.')[0]}={n}" for n in files]],
                         capture_output=True, text=True)
    return out.returncode, out.stdout


def junit(tests: int, failures: int = 0, skipped: int = 0) -> str:
    return f'<testsuites><testsuite tests="{tests}" failures="{failures}" errors="0" skipped="{skipped}"/></testsuites>'


def nunit(total: int, failures: int = 0, not_run: int = 0, invalid: int = 0) -> str:
    return (f'<test-results total="{total}" errors="0" failures="{failures}" not-run="{not_run}" inconclusive="0" '
            f'ignored="0" skipped="{not_run - invalid}" invalid="{invalid}"/>')


def test_a_green_run_sums_every_suite(tmp_path):
    rc, out = summary(tmp_path, {"py.xml": junit(10), "cs.xml": nunit(5)})
    assert rc == 0 and out.splitlines()[-1] == "15 passed, 0 failed"


def test_skips_are_named_on_the_last_line(tmp_path):
    rc, out = summary(tmp_path, {"py.xml": junit(10, skipped=2), "cs.xml": nunit(5, not_run=1)})
    assert rc == 0 and out.splitlines()[-1] == "13 passed, 0 failed, 3 skipped (py 2, cs 1)"


def test_a_suite_whose_every_test_skipped_fails(tmp_path):
    rc, out = summary(tmp_path, {"py.xml": junit(4, skipped=4), "cs.xml": nunit(5)})
    assert rc == 1 and "py       no test passed" in out and out.splitlines()[-1].startswith("5 passed, 1 failed")


def test_nunit_invalid_tests_are_failures(tmp_path):
    rc, out = summary(tmp_path, {"cs.xml": nunit(5, not_run=2, invalid=2)})
    assert rc == 1 and out.splitlines()[-1] == "5 passed, 2 failed"


def test_a_missing_or_empty_result_fails(tmp_path):
    rc, out = summary(tmp_path, {"py.xml": junit(0)})
    assert rc == 1 and "did not report (no tests ran)" in out
    (tmp_path / "cs.xml").unlink(missing_ok=True)
    out = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path), "cs=cs.xml"], capture_output=True, text=True)
    assert out.returncode == 1 and "no result file" in out.stdout
