"""``gearmj`` command line: parse, call the library, print a table or ``--json``.

Bad input (anything raising :class:`gearmj.analytic.errors.InputError`, or an argparse error),
an unwritable output and a diverged simulation print one line on stderr and exit with status
2.  Before any work, every option written is checked against the table of what the selected
analysis uses (:mod:`gearmj.cli.contract`).  ``gearmj`` alone prints the short help and exits with status 2.
"""

from __future__ import annotations

import argparse
import re
import sys
import warnings
from collections.abc import Sequence

from gearmj.analytic.errors import InputError
from gearmj.io.output import OutputError

__all__ = ["main", "build_parser"]


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        # let "-1e-6" reach the value check (it is a number, not an option)
        self._negative_number_matcher = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")

    def error(self, message: str) -> None:  # one line, exit 2, no usage dump
        raise InputError(message)


DESCRIPTION = """\
How much does a gear pair vibrate because its teeth are not perfect?

gearmj answers this for the 6-DOF gear pair of "Study of gear pair vibration caused by
random manufacturing errors".  Give it the statistics of the tooth error (a standard
deviation over a frequency band, or a measured PSD table) and it returns the RMS
vibration of every degree of freedom: bearing displacements y1, y2 [m] and rotations
theta_1, theta_2, theta_m, theta_b [rad].

Start with 'gearmj analytic' (exact, instant).  'gearmj mc' checks it with a Monte Carlo
ensemble of MuJoCo simulations; the other commands sweep a parameter, relate vibration to
ISO 1328 quality classes, show the model, or build the full validation report.  All
values are SI (m, s, kg, rad); PSD tables are one-sided per Hz.
"""

EPILOG = """\
examples:
  gearmj analytic --error-sd 1e-6 --band 0 200
      RMS of every DOF for a 1 um error, white over 0-200 Hz
  gearmj mc --error-sd 1e-6 --band 0 200 --rollouts 8 --duration 0.5
      the same case by Monte Carlo, with 95 % intervals and z-scores against the above
  gearmj sweep --error-sd 1e-6 --band 0 200 --param k_t --start 1e8 --stop 1e9 --num 50 --log
      how the RMS changes with the mesh stiffness

'gearmj COMMAND --help' lists the options of a command.
"""


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser (sub-commands register themselves)."""
    from gearmj.cli import (cmd_analytic, cmd_build, cmd_import, cmd_linear, cmd_mc, cmd_mesh,
                            cmd_quality, cmd_report, cmd_runup, cmd_sweep)

    parser = _Parser(prog="gearmj", description=DESCRIPTION, epilog=EPILOG,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", title="commands",
                                parser_class=_Parser)
    for module in (cmd_analytic, cmd_sweep, cmd_mc, cmd_quality, cmd_runup, cmd_report,
                   cmd_linear, cmd_build, cmd_import, cmd_mesh):
        module.register(sub)
    return parser


def short_help(parser: argparse.ArgumentParser) -> str:
    """Usage, the list of commands and where to read more (what a bare ``gearmj`` prints)."""
    lines = [parser.format_usage().rstrip(), "", DESCRIPTION.splitlines()[0], "", "commands:"]
    for action in parser._subparsers._group_actions:  # the one sub-command action
        for choice in action._choices_actions:
            lines.append(f"  {choice.dest:<10} {choice.help}")
    lines += ["", "'gearmj --help' explains more and shows examples;",
              "'gearmj COMMAND --help' lists a command's options."]
    return "\n".join(lines)


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A library warning on stderr as ``gearmj: warning: ...`` (no file name, no source)."""
    print(f"gearmj: warning: {message}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``gearmj`` console script; returns the exit status."""
    try:
        parser = build_parser()
        argv = sys.argv[1:] if argv is None else list(argv)
        args = parser.parse_args(argv)
        if args.command is None:
            print(short_help(parser), file=sys.stderr)
            return 2
        from gearmj.cli.contract import enforce
        from gearmj.cli.contract_table import CONDITIONS, TABLE

        enforce(parser, argv, args, TABLE, CONDITIONS)  # an option the analysis does not use is refused
        with warnings.catch_warnings():  # the library's warnings as one line each, no source
            warnings.showwarning = _one_line_warning
            return int(args.run(args))
    except InputError as exc:
        print(f"gearmj: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. piped into `head`
        sys.stderr.close()
        return 0
    except OutputError as exc:  # an --out or --csv path that cannot be written
        print(f"gearmj: error: cannot write {exc.target}: {exc.reason}", file=sys.stderr)
        return 2
    except OSError as exc:  # every write goes through OutputError, so this is a read
        where = f" {exc.filename}" if getattr(exc, "filename", None) else ""
        print(f"gearmj: error: cannot read{where}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("gearmj: interrupted", file=sys.stderr)
        return 130
    except RuntimeError as exc:
        # a diverged simulation is a one-line diagnosis, not a traceback; the class is looked
        # up only if the Monte Carlo module was loaded (the CLI does not import MuJoCo early)
        guards = sys.modules.get("gearmj.sim.guards")
        if guards is not None and isinstance(exc, guards.SimulationDiverged):
            print(f"gearmj: error: {exc}", file=sys.stderr)
            return 2
        raise


if __name__ == "__main__":
    sys.exit(main())
