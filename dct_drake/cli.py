"""Command-line front end: ``dct-drake``."""

import argparse
import sys

from dct_drake import __version__


def _make_parser():
    parser = argparse.ArgumentParser(
        prog="dct-drake",
        description="Constrained servo tracking of moving targets on Drake.",
    )
    parser.add_argument("--version", action="version", version=f"dct-drake {__version__}")
    parser.add_subparsers(dest="command", metavar="COMMAND")
    return parser


def main(argv=None):
    parser = _make_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
