"""``gearmj mc``: the Monte Carlo ensemble on MuJoCo, compared with the analytic figure.

The options choose the analysis (:mod:`gearmj.cli.contract_table` lists each one's options):

* measured error records (``--error-file``): :mod:`gearmj.cli.error_file`;
* ``--error-model production``, one gearbox a rollout: :mod:`gearmj.cli.mc_batch`;
* a loaded or time-varying mesh (``--mesh-stiffness``, torques, backlash, or a ``--train``
  mesh with a stiffness model or backlash of its own): :mod:`gearmj.cli.mc_loaded`;
* else the stationary error model, here, one function for every model: every DOF and force
  with its 95 % interval and a ``z`` against the analytic mean square, on the packaged pair
  or a ``--train`` description (each mesh with its own error spectrum: the description's
  keys, else the command line's).
"""

from __future__ import annotations

import argparse
import sys

from gearmj.analytic.errors import InputError
from gearmj.analytic.lti.meansquare import mean_square
from gearmj.analytic.lti.outputs import output_mean_square

from gearmj.cli.error_file import (add_error_file_options, error_files_requested, mc_measured,
                                   measured_facts, measured_spectrum)
from gearmj.cli.loaded_setup import any_own_stiffness
from gearmj.cli.mcrun import (_announcing, auto_timestep, ensemble_config, integrator_from,
                              keep_and_write, wall_time_notice)
from gearmj.cli.model_option import add_train_option, model_from, spectra_from
from gearmj.cli.options import (add_error_options, add_loaded_options, add_param_options,
                                loaded_requested)
from gearmj.cli.production_options import ERROR_MODELS, add_production_options
from gearmj.cli.scheduler import add_scheduler_options, executor_from
from gearmj.io.output import check_writable_dir, dof_unit, dumps, format_table
from gearmj.io.progress import ProgressBar
from gearmj.model.template import Integrator
from gearmj.sim.bias import DEFAULT_BIAS_BOUND
from gearmj.sim.ensemble import Start, run_ensemble
from gearmj.sim.integrator import DEFAULT_TIMESTEP_S
from gearmj.sim.intervals import stationary_forms
from gearmj.sim.results import summarise
from gearmj.sim.strategies import compiled_linear

__all__ = ["register"]


def register(sub) -> None:
    """Add ``gearmj mc``."""
    p = sub.add_parser("mc",
                       help="Monte Carlo check of 'analytic': MuJoCo simulations, intervals, "
                            "z-scores",
                       description="An ensemble of MuJoCo simulations driven by random error "
                                   "realisations; every figure with its 95 % interval and a "
                                   "z-score against the analytic value.")
    add_param_options(p)
    add_train_option(p)
    add_error_options(p, required=False)
    p.add_argument("--rollouts", type=int, required=True, help="number of rollouts (>= 1)")
    p.add_argument("--duration", type=float, default=None,
                   help="simulated time per rollout, transient included [s] (stationary model)")
    p.add_argument("--transient", type=float, default=None,
                   help="discarded start [s] (default: 0 for a stationary start, the slowest "
                        "mode's decay by 1e3 for a start at rest)")
    p.add_argument("--timestep", type=float, default=None,
                   help="integrator step [s] (default: the largest 10 us / k whose predicted "
                        "integrator bias is within --bias-bound for this error band; with a "
                        "time-varying mesh, the largest mesh period / N that keeps the loaded "
                        "run's predicted bias within it, said on stderr)")
    p.add_argument("--bias-bound", type=float, default=None, metavar="B",
                   help="largest predicted integrator bias allowed, as a fraction of any "
                        f"DOF's mean square (of its variance in a loaded run; default "
                        f"{DEFAULT_BIAS_BOUND:g}; stationary and loaded runs)")
    p.add_argument("--start", choices=[s.value for s in Start], default=None,
                   help="initial state: 'stationary' (exact steady state of each rollout's "
                        "own error; default for RK4 and Euler) or 'rest' (static equilibrium, "
                        "the slowest mode's decay discarded; default for the implicit ones)")
    p.add_argument("--integrator", default=Integrator.RK4.value,
                   help="Euler, RK4, implicit or implicitfast (default RK4)")
    p.add_argument("--threads", type=int, default=None, help="threads (default: all cores)")
    p.add_argument("--seed", type=int, default=0, help="root seed (>= 0)")
    p.add_argument("--chunk", type=int, default=5000, help="steps per rollout call")
    p.add_argument("--out", metavar="DIR", help="write mc_result.json and mc_result.npz")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_scheduler_options(p)
    add_loaded_options(p, "loaded model, pair or --train (time-varying mesh stiffness, "
                          "torques, backlash; analytic counterpart without backlash: gearmj "
                          "analytic)",
                       backlash=True)
    p.add_argument("--no-control-variate", dest="control_variate", action="store_false",
                   help="loaded runs: report the plain ensemble SD only (default: the "
                        "control-variate estimate, with the plain one beside it)")
    g = p.add_argument_group("error model")
    g.add_argument("--error-model", choices=ERROR_MODELS, default="stationary",
                   help="stationary (the paper's band-limited error, default) or production "
                        "(every rollout a different gearbox, at --speed-rpm, default 1800)")
    g.add_argument("--periods", type=int, default=1,
                   help="production: windows simulated (default 1): common periods of all "
                        "lines when one lasts at most 20 s, else periods of the slowest mesh")
    add_production_options(p)
    add_error_file_options(p)
    p.set_defaults(run=_mc)


def _loaded(args: argparse.Namespace) -> bool:
    """Whether the options (or a ``--train`` mesh's own keys) ask for the loaded run."""
    if loaded_requested(args):
        return True
    return args.train is not None and (
        any_own_stiffness(args)
        or any(m.backlash_m is not None for m in model_from(args).train.meshes))


def _mc(args: argparse.Namespace) -> int:
    measured = error_files_requested(args)
    if measured and args.error_kind == "angle":
        return mc_measured(args, ProgressBar("gearmj mc", enabled=not args.quiet))
    if measured and (args.train is not None or args.error_model != "stationary"):
        raise InputError("--error-kind time drives the pair's stationary Monte Carlo only "
                         "(no --train, no --error-model production)")
    if args.error_model == "production":   # the pair or a train (--train)
        from gearmj.cli.mc_batch import mc_batch

        return mc_batch(args)
    if args.bias_bound is None:
        args.bias_bound = DEFAULT_BIAS_BOUND
    if args.quality_class is not None:
        raise InputError("--class needs --error-model production")

    def bar_for(config):
        return _announcing(ProgressBar("gearmj mc", enabled=not args.quiet),
                           wall_time_notice(config))

    if _loaded(args):
        from gearmj.cli.mc_loaded import mc_loaded

        return mc_loaded(args, bar_for)
    return _ensemble(args, measured, bar_for)


def _stationary_inputs(args: argparse.Namespace, measured: bool):
    """The description as built, its matrices, force outputs, one excitation per mesh and
    the integrator of the options, for any model: each mesh's own error keys, else the
    command line's (or a measured time record on the packaged pair)."""
    if args.duration is None:
        raise InputError("--duration SECONDS is required for the stationary error model")
    choice = model_from(args)
    spectra = (measured_spectrum(args),) if measured else spectra_from(args, choice)
    return choice.description, choice.system, choice.forces, spectra, integrator_from(args)


def _ensemble(args: argparse.Namespace, measured: bool, bar_for) -> int:
    """The stationary ensemble of any model: every DOF and bearing and mesh force with its
    interval and a ``z`` against the analytic mean square, from the exact law of the
    ensemble mean square (:func:`gearmj.sim.intervals.stationary_forms`, one spectrum per
    mesh).  The JSON names each mesh's error and, for a description, its file.

    Raises
    ------
    InputError
        For a bad description, options the model does not take, or refused run inputs.
    """
    model, system, force_map, spectra, integrator = _stationary_inputs(args, measured)
    excitation = spectra[0] if len(spectra) == 1 else spectra
    timestep = args.timestep
    if timestep is None:
        timestep = DEFAULT_TIMESTEP_S
        if all(s is spectra[0] for s in spectra):  # one spectrum: the bias step search
            gm, gm_system = compiled_linear(model, DEFAULT_TIMESTEP_S, integrator)
            timestep = auto_timestep(gm, gm_system, spectra[0], integrator,
                                     bound=args.bias_bound)
    config = ensemble_config(args, timestep_s=timestep, integrator=integrator)
    if args.out:
        check_writable_dir(args.out)  # fail now, not after the ensemble
    bar = bar_for(config)
    if not args.control_variate:
        raise InputError("--no-control-variate applies to loaded runs only (--mesh-stiffness, "
                         "--input-torque, --backlash)")
    analytic = mean_square(system, excitation)
    forces = output_mean_square(system, force_map, excitation)
    with executor_from(args) as executor:
        run = run_ensemble(excitation, config, model=model, progress=bar, executor=executor)
    result = summarise(run, analytic_rms=dict(zip(analytic.dofs, map(float, analytic.rms))),
                       analytic_force_rms=dict(zip(forces.names, map(float, forces.rms))),
                       forms=stationary_forms(system, excitation, run, outputs=force_map))
    for line in result.interval_warnings:
        print(f"gearmj: warning: {line}", file=sys.stderr)
    keep_and_write(run, result, requested=config.rollouts, out_dir=args.out)
    source = getattr(model, "source", None)
    if args.json:
        data = result.to_json()
        if measured:
            data.update(measured_facts(args))
        else:
            data["meshes"] = {m: {"error_variance_m2": s.variance_m2,
                                  "band_hz": list(s.band_hz)}
                              for m, s in zip(system.mesh_names, spectra)}
        if source is not None:
            data["train"] = source
        print(dumps(data))
        return 130 if run.interrupted else 0
    bias = run.integrator_bias.as_map() if run.integrator_bias is not None else {}
    z = result.z_scores() if run.completed > 1 else {}
    zf = result.force_z_scores() if run.completed > 1 else {}
    nan = float("nan")
    rows = [[d, dof_unit(d), result.mean[d].value, result.sd[d].value, result.rms[d].value,
             result.rms[d].lo, result.rms[d].hi, result.analytic_rms[d], bias.get(d, nan),
             z.get(d, nan)] for d in result.dofs]
    rows += [[f, "N", result.force_mean[f].value, result.force_sd[f].value,
              result.force_rms[f].value, result.force_rms[f].lo, result.force_rms[f].hi,
              result.analytic_force_rms[f], nan, zf.get(f, nan)] for f in result.forces]
    print(format_table(["output", "unit", "mean", "sd", "rms", "rms lo95", "rms hi95",
                        "analytic rms", "bias", "z(ms)"], rows))
    where = f"{source}: " if source is not None else ""
    print(f"\n{where}{run.completed} rollouts x {run.n_steps} steps, "
          f"{config.integrator.value} dt={config.timestep_s:g} s, transient "
          f"{run.config.transient_s:.4g} s, {run.steps_per_second:,.0f} steps/s")
    return 130 if run.interrupted else 0
