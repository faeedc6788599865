"""``gearmj runup``: vibration against driving speed (analytic), in one of two modes.

* ``--error-model production`` (the default when no option of the other mode is given;
  lines at the shaft orders): mean and P95 of every output's per-gearbox RMS, :mod:`gearmj.analytic.population.runup`.
* ``--mesh-stiffness constant|rectangular|table:FILE`` (or ``--error-model stationary``;
  time-varying mesh): the LPTV method at every speed, :mod:`gearmj.analytic.lptv.runup`.  The error is
  the stationary band-limited one of ``gearmj analytic``; without an error option the run-up
  gives the periodic response to the load alone (static transmission error).

An option of one mode given in the other is refused, never ignored: every mode-specific
option defaults to ``None`` in the parser, and the chosen branch fills in its own defaults.
"""

from __future__ import annotations

import argparse
import csv
import io
import os

from gearmj.analytic.errors import InputError
from gearmj.analytic.population.runup import RunUp, runup, speed_grid

from gearmj.cli.options import add_error_options, add_param_options
from gearmj.cli.runup_lptv import LPTV_DEFAULTS, add_lptv_options, runup_lptv
from gearmj.cli.model_option import add_train_option
from gearmj.io.output import atomic_write_text, check_writable_file, dumps, format_table
from gearmj.cli.production_options import (add_production_options, production_from,
                                           production_target)
from gearmj.cli.error_file import add_error_file_options, error_files_requested, runup_measured

__all__ = ["register"]

ERROR_MODELS = ("production", "stationary")
#: the error-spectrum options of the stationary mode (all default to None)
_ERROR_OPTIONS = ("error_sd", "psd_level", "psd_file", "band", "psd_reading")


def _production_defaults() -> dict:
    """Defaults of the production options, read from their own definition."""
    tmp = argparse.ArgumentParser(add_help=False)
    add_production_options(tmp)
    return vars(tmp.parse_args([]))


def register(sub) -> None:
    """Add ``gearmj runup``."""
    p = sub.add_parser("runup", help="vibration against speed: production lines (mean, P95) "
                                     "or a time-varying mesh (LPTV)")
    add_param_options(p)
    add_train_option(p)
    p.add_argument("--error-model", choices=ERROR_MODELS, default=None,
                   help="production (lines at the shaft orders; default) or "
                        "stationary (band-limited error with a time-varying mesh; "
                        "implied by --mesh-stiffness)")
    p.add_argument("--speed-rpm", nargs=2, type=float, required=True, metavar=("LO", "HI"),
                   help="driving-gear speed range [rpm]")
    p.add_argument("--num", type=int, required=True, help="number of speeds (>= 1)")
    p.add_argument("--csv", metavar="FILE", help="also write the run-up as CSV")
    p.add_argument("--dof", default=None,
                   help="output shown in the table (default: the first DOF, y1 for the pair; "
                        "also a force, e.g. F_bearing_g1); refused with --json, which gives "
                        "every output")
    add_production_options(p)
    add_lptv_options(p)
    add_error_options(p, required=False)
    add_error_file_options(p)
    # mode-specific options default to None so that the other mode can refuse them
    p.set_defaults(**{k: None for k in _production_defaults()})
    p.set_defaults(run=_runup)


def _flags(args: argparse.Namespace, names) -> list[str]:
    given = [k for k in names if getattr(args, k) is not None]
    return ["--class" if k == "quality_class" else "--" + k.replace("_", "-") for k in given]


def _runup(args: argparse.Namespace) -> int:
    if args.json and args.dof is not None:
        raise InputError(f"--dof {args.dof}: chooses the output of the printed table; --json "
                         "gives every output (drop one of the two)")
    if args.csv:
        check_writable_file(args.csv)  # fail now, not after the run-up
    if error_files_requested(args):
        # --mesh-stiffness and --rtol apply (the LPTV method); the rest belong to other modes
        others = [k for k in LPTV_DEFAULTS if k not in ("mesh_stiffness", "rtol")]
        return runup_measured(args, _flags(args, (*others, *_ERROR_OPTIONS,
                                                  *_production_defaults())))
    lptv_flags = _flags(args, (*LPTV_DEFAULTS, *_ERROR_OPTIONS))
    prod_flags = _flags(args, _production_defaults())
    mode = args.error_model or ("stationary" if lptv_flags else "production")
    if mode == "production":
        if lptv_flags:
            raise InputError(f"{', '.join(lptv_flags)}: option of the time-varying-mesh run-up "
                             "(--error-model stationary); --error-model production takes "
                             "--class and the production options")
        for k, v in _production_defaults().items():
            if getattr(args, k) is None:
                setattr(args, k, v)
        return _runup_production(args)
    if prod_flags:
        raise InputError(f"{', '.join(prod_flags)}: option of --error-model production; the "
                         "time-varying-mesh run-up takes --error-sd, --psd-level or --psd-file")
    for k, v in LPTV_DEFAULTS.items():
        if getattr(args, k) is None:
            setattr(args, k, v)
    if args.workers is None:
        args.workers = min(os.cpu_count() or 1, 8)
    return runup_lptv(args)


def _csv(result: RunUp) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["speed_rpm", "mesh_frequency_hz",
                *(f"{k}_{d}" for d in result.dofs for k in ("mean_rms", "p95_rms"))])
    for i, s in enumerate(result.speed_rpm):
        cells = [repr(float(s)), repr(float(result.mesh_frequency_hz[i]))]
        for j in range(len(result.dofs)):
            cells += [repr(float(result.mean_rms[i, j])), repr(float(result.p95_rms[i, j]))]
        w.writerow(cells)
    return buf.getvalue()


def _runup_production(args: argparse.Namespace) -> int:
    speeds = speed_grid(args.speed_rpm[0], args.speed_rpm[1], args.num)
    choice, gears = production_target(args)
    if args.quality_class is None and any(g.quality_class is None for g in gears):
        raise InputError("runup --error-model production needs --class A (1-11) for the gears "
                         "without an iso_class of their own")
    model = production_from(args, gears, args.quality_class)
    names = tuple(choice.system.dofs) + tuple(choice.forces.names)
    dof = args.dof or choice.system.dofs[0]
    if dof not in names:
        raise InputError(f"--dof {dof!r}: unknown output; choose from {', '.join(names)}")
    result = runup(model, choice.system, speeds, outputs=choice.forces)
    if args.csv:
        atomic_write_text(args.csv, _csv(result))
    if args.json:
        data = {"class": args.quality_class, **result.to_json()}
        data.update(choice.source_keys())
        print(dumps(data))
        return 0
    args.dof = dof
    j = result.dofs.index(args.dof)
    marks = {}
    for c in result.coincidences:   # mark the grid speed nearest each coincidence
        i = int(abs(result.speed_rpm - c.speed_rpm).argmin())
        marks.setdefault(i, []).append(f"{c.line} = {c.natural_frequency_hz:.0f} Hz")
    print(result.assumption)
    print(format_table(["speed [rpm]", "mesh [Hz]", f"mean rms {args.dof}", f"p95 rms {args.dof}",
                        "resonance"],
                       [[float(s), float(result.mesh_frequency_hz[i]), float(result.mean_rms[i, j]),
                         float(result.p95_rms[i, j]), "; ".join(marks.get(i, []))]
                        for i, s in enumerate(result.speed_rpm)]))
    return 0
