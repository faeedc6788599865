"""``--error-file FILE [--error-file ...] --error-kind angle|time``: measured TE as the error.

Shared by ``gearmj analytic``, ``gearmj mc`` and ``gearmj runup`` (docs/measured.md).  Angle
records (single-flank tests, ``angle_deg,te_m``) are named after their gears; time records
(``time_s,te_m``) after their meshes, or anything for a one-mesh model.
"""

from __future__ import annotations

import argparse

import numpy as np

from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.measured import ErrorKind, read_angle_record
from gearmj.analytic.excitation.measuredtime import read_time_record, welch_estimate
from gearmj.analytic.lptv.measuredlines import LptvAngleResponse
from gearmj.analytic.lptv.response import DEFAULT_RTOL

from gearmj.cli.model_option import source_from
from gearmj.cli.options import params_from
from gearmj.io.output import dumps, format_table
from gearmj.sim.measured import MeasuredConfig, measured_prediction, measured_runup

__all__ = ["add_error_file_options", "error_files_requested", "config_from",
           "analytic_measured", "measured_spectrum", "measured_facts", "mc_measured",
           "runup_measured"]

_SPECTRUM_OPTIONS = ("error_sd", "psd_level", "psd_file", "band", "psd_reading")


def add_error_file_options(p: argparse.ArgumentParser) -> None:
    """``--error-file``, ``--error-kind`` and ``--welch-segment`` (one argument group)."""
    g = p.add_argument_group("measured transmission error (docs/measured.md)")
    g.add_argument("--error-file", action="append", default=None, metavar="FILE.csv",
                   help="a measured TE record; repeat for several gears (angle) or meshes "
                        "(time); replaces --error-sd/--psd-level/--psd-file")
    g.add_argument("--error-kind", choices=[k.value for k in ErrorKind], default=None,
                   help="angle: single-flank test, CSV angle_deg,te_m over whole revolutions, "
                        "one file per gear named after it (gear1.csv); time: CSV time_s,te_m, "
                        "uniformly sampled (required with --error-file)")
    g.add_argument("--welch-segment", type=int, default=None, metavar="N",
                   help="time records: samples per Welch segment, Hann, half overlap "
                        "(default: the power of two nearest N/8, about 15 segments)")


def error_files_requested(args: argparse.Namespace) -> bool:
    """Whether ``--error-file`` was given; refuses its companions without it.

    Raises
    ------
    InputError
        For ``--error-kind`` or ``--welch-segment`` without ``--error-file``.
    """
    if getattr(args, "error_file", None):
        return True
    for name in ("error_kind", "welch_segment"):
        if getattr(args, name, None) is not None:
            raise InputError(f"--{name.replace('_', '-')} needs --error-file FILE")
    return False


def _given(args: argparse.Namespace, names) -> list[str]:
    return ["--" + n.replace("_", "-") for n in names if getattr(args, n, None) is not None]


def config_from(args: argparse.Namespace, *, speed_rpm: float | None = None) -> MeasuredConfig:
    """The :class:`MeasuredConfig` of the options; refuses the stationary spectrum options.

    Raises
    ------
    InputError
        For a missing ``--error-kind``, a spectrum option beside ``--error-file``, or a
        Welch segment with angle records.
    """
    if args.error_kind is None:
        raise InputError("--error-file needs --error-kind angle|time")
    clash = _given(args, _SPECTRUM_OPTIONS)
    if clash:
        raise InputError(f"{', '.join(clash)}: give either a measured record (--error-file) "
                         "or an error spectrum, not both")
    kind = ErrorKind(args.error_kind)
    if kind is ErrorKind.ANGLE and args.welch_segment is not None:
        raise InputError("--welch-segment applies to --error-kind time only")
    speed = speed_rpm if speed_rpm is not None else getattr(args, "speed_rpm", 1800.0)
    return MeasuredConfig(kind, speed_rpm=float(speed), welch_segment=args.welch_segment,
                          mesh_stiffness=getattr(args, "mesh_stiffness", None),
                          rtol=getattr(args, "rtol", None) or DEFAULT_RTOL)


def _refuse_loaded(args: argparse.Namespace, what: str) -> None:
    loaded = [f for f, v in (("--load-torque", getattr(args, "load_torque", None)),
                             ("--backlash", getattr(args, "backlash", None))) if v is not None]
    if getattr(args, "input_torque", 0.0) not in (0.0, None):
        loaded.append("--input-torque")
    if loaded:
        raise InputError(f"{', '.join(loaded)}: {what} with measured records takes no "
                         "static load or backlash (the mesh stiffness may vary)")


def analytic_measured(args: argparse.Namespace) -> int:
    """``gearmj analytic --error-file ...``: the table or JSON of every output."""
    _refuse_loaded(args, "gearmj analytic")
    cfg = config_from(args)
    result = measured_prediction(source_from(args), args.error_file, cfg)
    data = result.to_json()
    if cfg.kind is ErrorKind.TIME:
        if args.json:
            print(dumps(data))
            return 0
        rows = [[n, u, float(np.sqrt(m)), float(m), float(lo), float(hi), float(nu)]
                for n, u, m, lo, hi, nu in zip(result.names, result.units, result.mean_square,
                                               *result.interval, result.dof)]
        print(format_table(["output", "unit", "RMS", "mean square", f"lo{cfg.level:.0%}",
                            f"hi{cfg.level:.0%}", "dof"], rows))
        for w in data["welch"]:
            print(f"\nWelch: {w['segments']} Hann segments of {w['segment']} samples "
                  f"({w['resolution_hz']:.4g} Hz), {w['bin_dof']:.1f} degrees of freedom a bin")
        return 0
    data["speed_rpm"] = cfg.speed_rpm
    if args.json:
        print(dumps(data))
        return 0
    if data.get("method") == "lptv":
        rows = [[d, float(np.sqrt(t)), float(lm), float(rm), float(lo), float(hi),
                 float(rec)] for d, t, lm, rm, lo, hi, rec in
                zip(result.dofs, result.mean_square, result.lines.mean_square,
                    result.residual_mean_square, *result.residual_interval,
                    result.record.mean_square)]
        print(format_table(["dof", "RMS", "lines ms", "residual ms", f"res lo{cfg.level:.0%}",
                            f"res hi{cfg.level:.0%}", "record ms"], rows))
        print(f"\nangle records of {', '.join(result.gears)} at {cfg.speed_rpm:g} rpm through "
              f"the {args.mesh_stiffness} mesh (LPTV): N = {result.lines.harmonics} harmonics, "
              f"largest Floquet multiplier {result.lines.floquet_multiplier_max:.4f}")
        return 0
    rows = [[n, u, float(np.sqrt(t)), float(lm), float(rm), float(lo), float(hi), float(rec)]
            for n, u, t, lm, rm, lo, hi, rec in
            zip(result.names, result.units, result.mean_square, result.lines_mean_square,
                result.residual_mean_square, *result.residual_interval, result.record_mean_square)]
    print(format_table(["output", "unit", "RMS", "lines ms", "residual ms", f"res lo{cfg.level:.0%}",
                        f"res hi{cfg.level:.0%}", "record ms"], rows))
    print(f"\nangle records of {', '.join(result.gears)} at {cfg.speed_rpm:g} rpm: lines at the "
          "shaft orders (exact) plus the residual as a random error")
    for m in result.mesh_lines:
        print(f"\nmesh harmonics of {m['gear']} ({m['teeth']} teeth):")
        print(format_table(["order", "frequency [Hz]", "TE amplitude [m]", "SD [m]"],
                           [[o, f, a, s] for o, f, a, s in
                            zip(m["order"], m["frequency_hz"], m["amplitude_m"], m["sd_m"])][:6]))
        if len(m["order"]) > 6:
            print(f"({len(m['order']) - 6} more in --json)")
    return 0


def measured_spectrum(args: argparse.Namespace):
    """A time record's Welch PSD as the error spectrum of the stationary Monte Carlo."""
    cfg = config_from(args)
    if cfg.kind is not ErrorKind.TIME:
        raise InputError("measured_spectrum takes a time record")
    if len(args.error_file) != 1:
        raise InputError("the pair's Monte Carlo takes one time record (one mesh)")
    est = welch_estimate(read_time_record(args.error_file[0]), segment=cfg.welch_segment)
    return est.spectrum()


def measured_facts(args: argparse.Namespace) -> dict:
    """What the stationary Monte Carlo's JSON adds for a time record: file and Welch settings."""
    cfg = config_from(args)
    est = welch_estimate(read_time_record(args.error_file[0]), segment=cfg.welch_segment)
    return {"error_kind": cfg.kind.value, "error_file": list(args.error_file),
            "welch": {"segment": est.segment, "overlap": est.overlap, "segments": est.segments,
                      "window": "hann", "bin_dof": est.dof,
                      "resolution_hz": float(est.f_hz[1] - est.f_hz[0])}}


def mc_measured(args: argparse.Namespace, bar) -> int:
    """``gearmj mc --error-file ... --error-kind angle``: the records injected as measured."""
    from gearmj.model.template import Integrator, build_model
    from gearmj.cli.scheduler import executor_from
    from gearmj.io.output import check_writable_dir, write_json_into
    from gearmj.sim.integrator import DEFAULT_TIMESTEP_S
    from gearmj.sim.runner import run_plans
    from gearmj.sim.measuredsignal import MeasuredExcitation, measured_check, plan_measured

    _refuse_loaded(args, "gearmj mc")
    cfg = config_from(args)

    clash = _given(args, ("train", "transient", "start", "quality_class"))
    if args.error_model != "stationary" or args.periods != 1:
        clash.append("--error-model/--periods")
    if args.bias_bound is not None:  # None until the stationary branch fills the default
        clash.append("--bias-bound")
    if not args.control_variate:
        clash.append("--no-control-variate")
    if clash:
        raise InputError(f"{', '.join(clash)}: do not apply to gearmj mc with angle records "
                         "(a random start into the records' period, stationary)")
    if args.duration is None:
        raise InputError("--duration SECONDS is required: each rollout's window")
    try:
        integrator = Integrator.parse(args.integrator)
    except ValueError as exc:
        raise InputError(str(exc)) from None
    if integrator in (Integrator.IMPLICIT, Integrator.IMPLICITFAST):
        raise InputError(f"--integrator {integrator.value}: the rollouts start on the records' "
                         "steady state, which the implicit integrators let drift; use RK4 or Euler")
    if args.out:
        check_writable_dir(args.out)
    from gearmj.analytic.excitation.production import pair_gears

    params = params_from(args)
    gears = pair_gears(params)
    records = tuple(read_angle_record(p) for p in args.error_file)
    exc = MeasuredExcitation(records, gears, cfg.speed_rpm)
    stiffness = None
    if cfg.varying:
        from gearmj.analytic.lptv.meshstiffness import parse_stiffness

        stiffness = parse_stiffness(args.mesh_stiffness, params)
    gm = build_model(params)
    plan = plan_measured(exc, gm, rollouts=args.rollouts, duration_s=args.duration,
                         seed=args.seed, max_timestep_s=args.timestep or DEFAULT_TIMESTEP_S,
                         threads=args.threads, chunk_steps=args.chunk, integrator=integrator,
                         stiffness=stiffness)
    with executor_from(args) as executor:
        run = run_plans([plan], executor=executor, progress=bar)[0]
    check = measured_check(exc, gm, run, stiffness=stiffness)
    data = check.to_json()
    write_json_into(data, args.out, "mc_measured.json")
    if args.json:
        print(dumps(data))
        return 130 if check.run.interrupted else 0
    mean, lo, hi = check.interval()
    exact = check.exact_mean_square
    print(format_table(["dof", "exact ms", "mc ms", "mc lo99", "mc hi99", "agrees"],
                       [[d, float(exact[j]), float(mean[j]), float(lo[j]), float(hi[j]),
                         "yes" if lo[j] <= exact[j] <= hi[j] else "NO"]
                        for j, d in enumerate(check.dofs)]))
    print(f"\n{check.run.completed} rollouts x {check.run.n_steps} steps at {cfg.speed_rpm:g} rpm, "
          f"dt {data['timestep_s']:.6g} s, records' period {data['signal_period_s']:.6g} s, "
          f"{check.run.steps_per_second:,.0f} steps/s")
    return 130 if check.run.interrupted else 0


def runup_measured(args: argparse.Namespace, conflicting: list[str]) -> int:
    """``gearmj runup --error-file ... --error-kind angle``: RMS of every output against speed."""
    from gearmj.analytic.population.runup import speed_grid

    if conflicting or args.error_model is not None:
        flags = conflicting + (["--error-model"] if args.error_model is not None else [])
        raise InputError(f"{', '.join(flags)}: do not apply to a run-up with measured records")
    if args.error_kind == ErrorKind.TIME.value:
        raise InputError("--error-kind time: a time record holds one speed; a run-up needs "
                         "angle records (lines at the shaft orders move with the speed)")
    cfg = config_from(args, speed_rpm=float(args.speed_rpm[0]))
    speeds = speed_grid(args.speed_rpm[0], args.speed_rpm[1], args.num)
    results = measured_runup(source_from(args), args.error_file, cfg, speeds)
    names = getattr(results[0], "names", None) or results[0].dofs
    if args.dof is None:  # the run-up's default output: the first
        args.dof = names[0]
    if args.dof not in names:
        raise InputError(f"unknown output {args.dof!r}; choose from {', '.join(names)}")
    varying = isinstance(results[0], LptvAngleResponse)
    lines = np.sqrt([r.lines.mean_square if varying else r.lines_mean_square
                     for r in results])
    resid = np.sqrt([r.residual_mean_square for r in results])
    total = np.sqrt([r.mean_square for r in results])
    if args.csv:
        import csv
        import io

        from gearmj.io.output import atomic_write_text

        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["speed_rpm", *(f"{k}_{n}" for n in names
                                   for k in ("rms", "lines_rms", "residual_rms"))])
        for i, s in enumerate(speeds):
            w.writerow([repr(float(s)), *(repr(float(a[i, j])) for j in range(len(names))
                                          for a in (total, lines, resid))])
        atomic_write_text(args.csv, buf.getvalue())
    if args.json:
        print(dumps({"error_kind": "angle", "gears": list(results[0].gears),
                     "method": "lptv" if varying else "lti",
                     "mesh_stiffness": cfg.mesh_stiffness or (
                         list(results[0].stiffness) if varying else "constant"),
                     "speed_rpm": speeds, "outputs": list(names),
                     "rms": {n: total[:, j] for j, n in enumerate(names)},
                     "lines_rms": {n: lines[:, j] for j, n in enumerate(names)},
                     "residual_rms": {n: resid[:, j] for j, n in enumerate(names)}}))
        return 0
    j = names.index(args.dof)
    print(format_table(["speed [rpm]", f"rms {args.dof}", "lines rms", "residual rms"],
                       [[float(s), float(total[i, j]), float(lines[i, j]), float(resid[i, j])]
                        for i, s in enumerate(speeds)]))
    return 0
