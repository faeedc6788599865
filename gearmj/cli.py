"""``gearmj`` command line: parse, call the library, print a table or ``--json``.

Bad input (anything raising :class:`analytic.errors.InputError`, or an argparse error)
prints one line on stderr and exits with status 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from analytic.errors import InputError
from analytic.params import GearParams

from . import commands

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2, no usage dump
        raise InputError(message)


def _param_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", dest="assignments", action="append", default=[],
                   metavar="NAME=VALUE", help="override one parameter (SI units); repeatable")
    p.add_argument("--params", dest="params_file", metavar="FILE.toml",
                   help="flat TOML table of parameter overrides (SI units)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="gearmj", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, helptext in (("matrices", "M, C, K and J extracted from the MJCF model"),
                           ("modes", "natural frequencies, damping ratios, mode shapes")):
        _param_options(sub.add_parser(name, help=helptext))
    commands.register(sub, _param_options)
    return parser


def params_from(args: argparse.Namespace) -> GearParams:
    """Parameters from ``--params`` then ``--set``."""
    return GearParams.from_sources(toml_file=args.params_file, assignments=args.assignments)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``gearmj`` console script; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
        return commands.dispatch(args, params_from)
    except InputError as exc:
        print(f"gearmj: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. piped into `head`
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print("gearmj: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
