from pathlib import Path

import vrprop
from vrprop import cli

REPO = Path(__file__).resolve().parents[2]


def test_version_is_the_top_level_version_file():
    assert vrprop.__version__ == (REPO / "VERSION").read_text().strip()


def test_cli_reports_the_version(capsys):
    try:
        cli.main(["--version"])
    except SystemExit as e:
        assert e.code == 0
    assert capsys.readouterr().out.strip() == f"vrprop {vrprop.__version__}"
