#!/usr/bin/env python3
"""Sums every suite's results into one line: `N passed, N failed[, N skipped (suite N, ...)]`.

Reads what each runner wrote under build/test-results/: JUnit XML (gtest, pytest), NUnit 2.5 XML
(nunit-console) and cargo's text log. A suite that was expected but left no result, or in which no
test passed (all skipped), counts as one failure, so a crashed build or a suite that skipped itself
can never look green; NUnit's invalid tests (a test it could not run as written) are failures; the
last line names every suite with skips. Exits 1 when anything failed. Standard library only.
"""
from __future__ import annotations

import re
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path


@dataclass
class Counts:
    passed: int = 0
    failed: int = 0
    skipped: int = 0

    def __iadd__(self, other: "Counts") -> "Counts":
        self.passed += other.passed
        self.failed += other.failed
        self.skipped += other.skipped
        return self

    def line(self) -> str:
        text = f"{self.passed} passed, {self.failed} failed"
        return text + (f", {self.skipped} skipped" if self.skipped else "")


def junit(path: Path) -> Counts:
    """gtest and pytest JUnit XML: sum over <testsuite> elements (root may be <testsuites>)."""
    root = ET.parse(path).getroot()
    suites = [root] if root.tag == "testsuite" else root.iter("testsuite")
    c = Counts()
    for s in suites:
        tests = int(s.get("tests", 0))
        failed = int(s.get("failures", 0)) + int(s.get("errors", 0))
        skipped = int(s.get("skipped", 0)) + int(s.get("disabled", 0))
        c += Counts(tests - failed - skipped, failed, skipped)
    return c


def nunit(path: Path) -> Counts:
    """NUnit 2.5 XML written by nunit-console 2.6: attributes on <test-results>."""
    r = ET.parse(path).getroot()
    total, invalid, inconclusive = (int(r.get(k, 0)) for k in ("total", "invalid", "inconclusive"))
    ran_and_failed = int(r.get("failures", 0)) + int(r.get("errors", 0))
    skipped = max(0, int(r.get("not-run", 0)) - invalid) + inconclusive   # not-run includes the invalid ones
    return Counts(total - ran_and_failed - inconclusive, ran_and_failed + invalid, skipped)


CARGO_RESULT = re.compile(r"test result: \w+\. (\d+) passed; (\d+) failed; (\d+) ignored")


def cargo(path: Path) -> Counts:
    """cargo test's text output: one `test result:` line per test binary."""
    c = Counts()
    for m in CARGO_RESULT.finditer(path.read_text(errors="replace")):
        c += Counts(int(m[1]), int(m[2]), int(m[3]))
    return c




def read(path: Path) -> Counts:
    if path.is_dir():  # one XML per test binary (gtest's GTEST_OUTPUT=xml:DIR/)
        c = Counts()
        for f in sorted(path.glob("*.xml")):
            c += read(f)
        return c
    if path.suffix == ".log":
        return cargo(path)
    root_tag = ET.parse(path).getroot().tag
    return nunit(path) if root_tag == "test-results" else junit(path)


def main(argv: list[str]) -> int:
    if len(argv) < 2:
        print("usage: test_summary.py RESULTS_DIR SUITE=FILE...", file=sys.stderr)
        return 2
    results = Path(argv[0])
    total = Counts()
    with_skips = []
    for spec in argv[1:]:
        suite, _, name = spec.partition("=")
        path = results / name
        try:
            c = read(path)
            if c.passed + c.failed + c.skipped == 0:
                raise ValueError("no tests ran")
        except (OSError, ET.ParseError, ValueError) as e:
            reason = "no result file" if isinstance(e, FileNotFoundError) else str(e)
            print(f"  {suite:<8} did not report ({reason}): counted as 1 failed")
            c = Counts(failed=1)
        else:
            print(f"  {suite:<8} {c.line()}")
            if c.passed == 0 and c.failed == 0:
                print(f"  {suite:<8} no test passed: counted as 1 failed")
                c.failed = 1
        if c.skipped:
            with_skips.append(f"{suite} {c.skipped}")
        total += c
    print(total.line() + (f" ({', '.join(with_skips)})" if with_skips else ""))
    return 1 if total.failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
