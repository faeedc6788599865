"""``gearmj runup --mesh-stiffness ...``: the LPTV response against speed, on the pair or a train.

The branch of ``gearmj runup`` for a time-varying mesh (see :mod:`gearmj.cli.cmd_runup`).  The
system, the load and the error spectra are built as ``gearmj analytic`` builds them
(:mod:`gearmj.cli.loaded_setup`), so a run-up point is the figure ``gearmj analytic`` prints at
that speed.
"""

from __future__ import annotations

import argparse
import csv
import io

from gearmj.analytic.errors import InputError
from gearmj.analytic.lptv.response import DEFAULT_RTOL
from gearmj.analytic.lptv.runup import LptvRunUp, lptv_runup
from gearmj.analytic.population.runup import speed_grid

from gearmj.cli.loaded_setup import loaded_case
from gearmj.cli.options import add_operating_options
from gearmj.io.output import atomic_write_text, dumps, format_table

__all__ = ["LPTV_DEFAULTS", "add_lptv_options", "runup_lptv"]

#: options of the time-varying-mesh run-up and their defaults (``None`` in the parser);
#: ``workers`` is filled in from the CPU count
LPTV_DEFAULTS = {"mesh_stiffness": "constant", "input_torque": 0.0, "load_torque": None,
                 "rtol": DEFAULT_RTOL, "workers": None, "contact_ratio": None,
                 "stiffness_phase": None, "input": None, "load": None}


def add_lptv_options(p: argparse.ArgumentParser) -> None:
    """``--mesh-stiffness``, the torques, ``--rtol`` and ``--workers`` (defaults ``None``)."""
    g = p.add_argument_group("time-varying mesh (LPTV method, docs/lptv.md)")
    g.add_argument("--mesh-stiffness", default=None, metavar="constant|rectangular|geometry|table:FILE",
                   help="mesh stiffness over a mesh cycle (default constant; geometry: k_eff "
                        "of the gears' teeth at each mesh's static torque, --train)")
    g.add_argument("--input-torque", type=float, default=None, help="motor torque M1 [N m] (0)")
    g.add_argument("--load-torque", type=float, default=None,
                   help="load torque [N m] (default: balances the input torque through the "
                        "speed ratio; the pair's M1 R_b2 / R_b1)")
    g.add_argument("--rtol", type=float, default=None,
                   help="relative accuracy of the harmonic truncation (default 1e-4)")
    g.add_argument("--workers", type=int, default=None,
                   help="threads over the speeds (default: the CPU count, at most 8); the "
                        "figures do not depend on it")
    add_operating_options(g)


def _csv(result: LptvRunUp) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["speed_rpm", "mesh_frequency_hz", "floquet_multiplier_max", "stable",
                "harmonics",
                *(f"{k}_{d}" for d in result.dofs for k in ("sd", "periodic_sd", "random_rms"))])
    for i, s in enumerate(result.speed_rpm):
        ok = bool(result.stable[i])
        cells = [repr(float(s)), repr(float(result.mesh_frequency_hz[i])),
                 repr(float(result.floquet_multiplier_max[i])), int(ok),
                 int(result.harmonics[i]) if ok else ""]
        for j in range(len(result.dofs)):
            cells += [repr(float(a[i, j])) if ok else ""
                      for a in (result.sd, result.periodic_sd, result.random_rms)]
        w.writerow(cells)
    return buf.getvalue()


def _summary(result: LptvRunUp) -> list[str]:
    lines = []
    if not result.random:
        lines.append("no error option: the periodic response to the load alone (static "
                     "transmission error); random rms is 0")
    if result.unstable_ranges_rpm:
        ranges = ", ".join(f"{a:g}-{b:g} rpm" if a != b else f"{a:g} rpm"
                           for a, b in result.unstable_ranges_rpm)
        worst = float(result.floquet_multiplier_max[~result.stable].max())
        lines.append(f"parametric instability at {ranges}: the largest Floquet multiplier is "
                     f">= 1 there (up to {worst:.6g}), so there is no stationary response and "
                     f"no figures are given")
    else:
        lines.append(f"stable at every speed: largest Floquet multiplier "
                     f"{float(result.floquet_multiplier_max.max()):.4f}")
    for c in result.crossings:
        lines.append(f"crossing: {c.harmonic} x f_mesh = {c.natural_frequency_hz:.1f} Hz at "
                     f"{c.speed_rpm:.1f} rpm")
    lines.append(f"{result.speed_rpm.size} speeds in {result.elapsed_s:.2f} s")
    return lines


def runup_lptv(args: argparse.Namespace) -> int:
    """The time-varying-mesh branch of ``gearmj runup`` (defaults already filled in)."""
    lo, hi = args.speed_rpm
    speeds = speed_grid(lo, hi, args.num)  # speeds > 0, --num >= 1
    if not lo < hi:
        raise InputError(f"--speed-rpm {lo:g} {hi:g}: the second speed must be above the first")
    case = loaded_case(args, speed_rpm=float(speeds[0]), command="runup")
    op, system = case.op, case.choice.system
    dof = args.dof if args.dof is not None else system.dofs[0]
    names = (*system.dofs, *case.outputs.names)
    if dof not in names:
        raise InputError(f"unknown DOF or output {dof!r}; choose from {', '.join(names)}")
    per_rev = op.f_base_hz / (op.speed_rpm / 60.0)  # common-period cycles per input revolution
    result = lptv_runup(system, case.stiffness, case.spectra, speeds, teeth=per_rev,
                        force=case.force, rtol=args.rtol, workers=args.workers,
                        orders=op.orders, outputs=case.outputs, errors=case.errors)
    if args.csv:
        atomic_write_text(args.csv, _csv(result))
    if args.json:
        extra = {"mesh_stiffness": case.stiffness[0].describe(),
                 "input_torque_nm": op.input_torque_nm, "load_torque_nm": op.load_torque_nm,
                 "operating_point": op.describe(), "rtol": args.rtol,
                 "meshes": case.meshes_json()}
        if case.spectra is not None and len({id(s) for s in case.spectra}) == 1:
            extra.update(error_variance_m2=case.spectra[0].variance_m2,
                         band_hz=list(case.spectra[0].band_hz))
        print(dumps({**result.to_json(), **extra}))
        return 0
    j = result.dofs.index(dof)
    marks: dict[int, list[str]] = {}
    for c in result.crossings:   # mark the grid speed nearest each crossing
        i = int(abs(result.speed_rpm - c.speed_rpm).argmin())
        marks.setdefault(i, []).append(f"{c.harmonic}x {c.mesh} = "
                                       f"{c.natural_frequency_hz:.0f} Hz")
    rows = []
    for i, s in enumerate(result.speed_rpm):
        ok = bool(result.stable[i])
        nums = ([float(result.sd[i, j]), float(result.periodic_sd[i, j]),
                 float(result.random_rms[i, j]), int(result.harmonics[i])] if ok
                else ["-", "-", "-", "-"])
        note = [] if ok else ["UNSTABLE"]
        rows.append([float(s), float(result.mesh_frequency_hz[i]),
                     float(result.floquet_multiplier_max[i]), *nums,
                     "; ".join(note + marks.get(i, []))])
    models = ", ".join(f"{k.name} {k.model}" for k in case.keys)
    print(f"{models}; {op.input_torque_nm:g} N m on {op.input_body}, "
          f"{op.load_torque_nm:g} N m on {op.load_body}")
    print(format_table(["speed [rpm]", "mesh [Hz]", "Floquet max", f"sd {dof}",
                        f"periodic sd {dof}", f"random rms {dof}", "N", "note"], rows))
    print("\n" + "\n".join(_summary(result)))
    return 0
