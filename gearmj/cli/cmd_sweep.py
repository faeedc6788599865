"""``gearmj sweep``: the analytic RMS over a range of one parameter of the model.

Without ``--train`` the parameter is a :class:`~gearmj.analytic.description.params.GearParams`
field of the packaged pair (``k_t``, ...); with ``--train FILE`` it is any numeric key of the
description, ``SECTION.WHICH.KEY`` (``gear.g1.bearing_stiffness_n_m``).  Either way every
bearing and mesh force is swept beside every DOF, through one kernel
(:func:`gearmj.analytic.lti.stacksweep.stack_mean_square`) and one output.
"""

from __future__ import annotations

import argparse
import csv
import io

from gearmj.analytic.description.params import FIELD_UNITS
from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.spectra import PsdReading
from gearmj.analytic.lti.stacksweep import train_sweep
from gearmj.analytic.lti.sweep import Spacing, sweep, sweep_values

from gearmj.cli.model_option import add_train_option, any_error_option
from gearmj.cli.options import add_error_options, add_param_options, params_from, spectrum_from
from gearmj.io.output import atomic_write_text, check_writable_file, dof_unit, dumps, table_lines

__all__ = ["register"]


def register(sub) -> None:
    """Add ``gearmj sweep``."""
    p = sub.add_parser("sweep", help="the analytic RMS over a range of one parameter")
    add_param_options(p)
    add_train_option(p)
    # not required: a train's meshes may carry their own error spectra
    add_error_options(p, required=False)
    p.add_argument("--param", required=True,
                   help="parameter to sweep: a GearParams name, or with --train a key "
                        "SECTION.WHICH.KEY such as gear.g1.bearing_stiffness_n_m")
    p.add_argument("--start", type=float, required=True, help="first value (SI)")
    p.add_argument("--stop", type=float, required=True, help="last value (SI)")
    p.add_argument("--num", type=int, required=True, help="number of points (>= 1)")
    p.add_argument("--log", action="store_true", help="logarithmic spacing")
    p.add_argument("--csv", metavar="FILE", help="also write the sweep as CSV")
    p.set_defaults(run=_sweep)


def _values(args: argparse.Namespace):
    return sweep_values(args.start, args.stop, args.num,
                        spacing=Spacing.LOG if args.log else Spacing.LINEAR)


def _write_csv(path: str, param: str, values, columns: dict) -> None:
    """The sweep as CSV: the parameter, then ``rms_<output>`` of each output (full precision)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([param, *(f"rms_{o}" for o in columns)])
    for k, v in enumerate(values):
        w.writerow([repr(float(v)), *(repr(float(col[k])) for col in columns.values())])
    atomic_write_text(path, buf.getvalue())


def _key_unit(param: str) -> str:
    """The unit of a description key, read off its name's suffix (``-`` when it has none)."""
    key = param.rsplit(".", 1)[-1]
    for suffix, unit in (("_n_m", "N/m"), ("_n_s_m", "N s/m"), ("_nm_rad", "N m/rad"),
                         ("_nms_rad", "N m s/rad"), ("_kg_m2", "kg m^2"), ("_kg", "kg"),
                         ("_deg", "deg"), ("_m", "m")):
        if key.endswith(suffix):
            return unit
    return "-"


def _sweep(args: argparse.Namespace) -> int:
    if args.csv:
        check_writable_file(args.csv)  # fail now, not after the sweep
    if args.train is not None:
        return _sweep_key(args)
    if not any_error_option(args):
        raise InputError("give one of --error-sd, --psd-level or --psd-file")
    params = params_from(args)
    spectrum = spectrum_from(args)
    result = sweep(params, args.param, _values(args), spectrum)
    return _emit(args, result, FIELD_UNITS[args.param])


def _sweep_key(args: argparse.Namespace) -> int:
    """The sweep of a description key ``--param`` of ``--train``, printed or written.

    Raises
    ------
    InputError
        For a bad file, key, range or spectrum, or ``--params`` with ``--train``.
    """
    if args.params_file is not None:
        raise InputError("--params sets the paper's pair; with --train use "
                         "--set SECTION.WHICH.KEY=VALUE")
    default = spectrum_from(args) if any_error_option(args) else None
    reading = PsdReading(args.psd_reading or PsdReading.TWO_SIDED.value)
    r = train_sweep(args.train, args.param, _values(args), default,
                    assignments=args.assignments, reading=reading)
    return _emit(args, r, _key_unit(r.param))


def _emit(args: argparse.Namespace, r, unit: str) -> int:
    """Print (table or ``--json``) and write (``--csv``) a sweep of any model: every DOF and
    every force, each point's RMS and mean square."""
    outputs = (*r.dofs, *r.forces)
    rms = [*r.rms.T, *r.force_rms.T]
    if args.csv:
        _write_csv(args.csv, r.param, r.values, dict(zip(outputs, rms)))
    if args.json:
        print(dumps({"param": r.param, "values": r.values, "dofs": list(r.dofs),
                     "forces": list(r.forces),
                     "rms": {d: r.rms[:, i] for i, d in enumerate(r.dofs)},
                     "mean_square": {d: r.mean_square[:, i] for i, d in enumerate(r.dofs)},
                     "force_rms": {f: r.force_rms[:, i] for i, f in enumerate(r.forces)},
                     "force_mean_square": {f: r.force_mean_square[:, i]
                                           for i, f in enumerate(r.forces)},
                     "n_quadrature": r.n_quadrature, "n_recomputed": r.n_recomputed,
                     "elapsed_s": r.elapsed_s}))
        return 0
    units = (*(dof_unit(d) for d in r.dofs), *("N",) * len(r.forces))
    header = [f"{r.param} [{unit}]", *(f"rms {o} [{u}]" for o, u in zip(outputs, units))]
    for line in table_lines(header, lambda: ([float(v), *(float(col[k]) for col in rms)]
                                             for k, v in enumerate(r.values))):
        print(line)
    print(f"\n{len(r.values)} points in {r.elapsed_s * 1e3:.2f} ms")
    return 0
