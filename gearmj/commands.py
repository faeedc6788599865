"""Sub-command bodies of the CLI: each calls the library and prints its result."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from analytic.modes import modes
from analytic.params import GearParams

from .extract import extract_system
from .model import build_model
from .output import dumps, format_table

__all__ = ["register", "dispatch"]

ParamsFrom = Callable[[argparse.Namespace], GearParams]


def register(sub, param_options) -> None:
    """Add the sub-commands that live outside the core pair (analytic, mc, ...)."""
    return None


def _cmd_matrices(args: argparse.Namespace, params: GearParams) -> int:
    system = extract_system(build_model(params))
    if args.json:
        print(dumps(system.to_json()))
        return 0
    for name in ("M", "C", "K"):
        mat = getattr(system, name)
        print(f"{name} (SI, rows/cols {', '.join(system.dofs)})")
        print(format_table(["dof", *system.dofs],
                           [[d, *map(float, row)] for d, row in zip(system.dofs, mat)]))
        print()
    print(format_table(["dof", "J"], [[d, float(v)] for d, v in zip(system.dofs, system.J)]))
    return 0


def _cmd_modes(args: argparse.Namespace, params: GearParams) -> int:
    result = modes(extract_system(build_model(params)))
    if args.json:
        print(dumps(result.to_json()))
        return 0
    rows = [[i + 1, float(f), float(z), float(fd)] for i, (f, z, fd) in enumerate(zip(
        result.natural_frequencies_hz, result.damping_ratios, result.damped_frequencies_hz))]
    print(format_table(["mode", "f_n [Hz]", "zeta [-]", "f_d [Hz]"], rows))
    print()
    print("mass-normalised mode shapes (columns = modes)")
    print(format_table(["dof", *[str(i + 1) for i in range(len(rows))]],
                       [[d, *map(float, row)] for d, row in zip(result.dofs, result.mode_shapes)]))
    return 0


_COMMANDS = {"matrices": _cmd_matrices, "modes": _cmd_modes}


def dispatch(args: argparse.Namespace, params_from: ParamsFrom) -> int:
    """Run the sub-command named by ``args.command``."""
    params = params_from(args)
    return _COMMANDS[args.command](args, params)
