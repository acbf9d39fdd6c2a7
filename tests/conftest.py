"""Shared fixtures for the cross-language end-to-end tests: where the built artefacts are."""
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BUILD = REPO / "build"


@pytest.fixture(scope="session")
def native_lib_dir() -> Path:
    d = BUILD / "native" / "lib"
    if not (d / "libvrprop.so").exists():
        pytest.fail(f"{d / 'libvrprop.so'} is missing: run `make build` first")
    return d
