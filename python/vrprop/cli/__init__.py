"""The `vrprop` command line: one entry point, one subcommand per job."""
from __future__ import annotations

import argparse
import logging
import sys

from .. import __version__
from . import calibrate, evaluate, listen, props, record, report, segment, synth, train

SUBCOMMANDS = {"listen": listen, "props": props, "synth": synth, "train": train, "eval": evaluate, "segment": segment,
               "report": report, "record": record, "replay": record, "calibrate": calibrate}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="vrprop", description="VRProp SDK tools.")
    parser.add_argument("--version", action="version", version=f"vrprop {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in dict.fromkeys(SUBCOMMANDS.values()):   # a module may add several subcommands (record, replay)
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    logging.basicConfig(level=logging.WARNING, format="%(name)s: %(message)s")
    return SUBCOMMANDS[args.command].run(args)


if __name__ == "__main__":
    sys.exit(main())
