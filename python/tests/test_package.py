from pathlib import Path

import pytest

import vrprop
from vrprop import cli

REPO = Path(__file__).resolve().parents[2]


def test_version_is_the_top_level_version_file():
    assert vrprop.__version__ == (REPO / "VERSION").read_text().strip()


def test_cli_reports_the_version(capsys):
    with pytest.raises(SystemExit) as exited:
        cli.main(["--version"])
    assert exited.value.code == 0
    assert capsys.readouterr().out.strip() == f"vrprop {vrprop.__version__}"
