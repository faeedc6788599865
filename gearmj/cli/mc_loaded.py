"""``gearmj mc`` with a time-varying mesh, torques or backlash: the loaded run.

On a ``--train`` description the case (stiffness per mesh, operating point, static load, error
spectra, and the periodic error of a geometry mesh's static TE) is the one ``gearmj analytic``
builds (:func:`gearmj.cli.loaded_setup.loaded_case`); the run is
:func:`gearmj.sim.loadedmeshes.plan_loaded_meshes`.  Every DOF and every bearing and mesh force
comes with its SD, interval, predicted integrator bias and a ``z`` against the LPTV ``sd`` of
the same case (without backlash: the LPTV method has no gap, so under backlash the reference
is the linear mesh's and says so).

On the packaged pair the run is :func:`gearmj.sim.loaded.plan_loaded` of the options'
:class:`~gearmj.sim.loaded.LoadedConfig` (the same ensemble figures as the pair's train,
``examples/paper_pair.toml``, to the bit), with the control-variate SD of every DOF; a
``--timestep`` must keep the predicted bias within ``--bias-bound``.  Its bearing and mesh
forces stream beside the DOFs, and the LPTV reference of the same case is the train's
(:mod:`gearmj.cli.loaded_reference`): the ``z`` of every output takes the bias predicted over
the kept window, which the pair reports as its whole-orbit ``integrator_bias`` plus
``integrator_bias_window``.
"""

from __future__ import annotations

import argparse
import sys


from gearmj.analytic.errors import InputError
from gearmj.analytic.lptv.response import lptv_response

from gearmj.cli.error_file import error_files_requested
from gearmj.cli.loaded_reference import reference_keys
from gearmj.cli.loaded_setup import loaded_case
from gearmj.cli.mcrun import ensemble_config, integrator_from, keep_and_write, packaged_inputs
from gearmj.cli.scheduler import executor_from
from gearmj.io.output import check_writable_dir, dof_unit, dumps, format_table
from gearmj.model.template import Integrator
from gearmj.sim.bias import DEFAULT_BIAS_BOUND
from gearmj.sim.integrator import DEFAULT_TIMESTEP_S, implicit_damping, stability_limit_s
from gearmj.sim.loadedmeshes import one_spectrum, peak_system, plan_loaded_meshes
from gearmj.sim.loadedstep import choose_loaded_timestep
from gearmj.sim.results import summarise
from gearmj.sim.strategies import compiled_loaded_train

__all__ = ["mc_loaded", "auto_loaded_timestep"]


def _timestep(args, case, spectra, integrator: Integrator) -> float:
    """``--timestep``, or the largest common period / N within ``--bias-bound``."""
    if args.timestep is not None:
        return float(args.timestep)
    shared = one_spectrum(spectra)
    if shared is None:
        raise InputError("the meshes have different error spectra, for which the loaded "
                         "bias (and so the step) is not predicted: give --timestep")
    bound = DEFAULT_BIAS_BOUND if args.bias_bound is None else args.bias_bound
    op = case.op
    tm, system = compiled_loaded_train(case.choice.train, DEFAULT_TIMESTEP_S, integrator,
                                       False)
    choice = choose_loaded_timestep(
        system, case.stiffness, op.f_base_hz, case.force, shared, integrator,
        max_timestep_s=DEFAULT_TIMESTEP_S,
        bound=bound,
        stability_limit_s=stability_limit_s(tm, peak_system(system, case.stiffness),
                                            integrator),
        implicit_damping=implicit_damping(tm, system, integrator), orders=op.orders,
        errors=case.errors)
    b = choice.bias
    print(f"gearmj: timestep {choice.timestep_s:.6g} s (common period / "
          f"{round(1.0 / (op.f_base_hz * choice.timestep_s))}) chosen so that the predicted "
          f"{integrator.value} bias of the loaded run stays within {bound:g} on "
          f"every DOF (largest: {b.worst_dof} {b.relative[b.dofs.index(b.worst_dof)]:+.2g})",
          file=sys.stderr)
    return choice.timestep_s


def mc_loaded(args: argparse.Namespace, bar_for) -> int:
    """Run the loaded Monte Carlo of ``--train`` or of the packaged pair; ``bar_for(config)``
    makes the progress bar.

    Raises
    ------
    InputError
        For bad or unused options, a step whose predicted bias exceeds ``--bias-bound``, or
        a run input the plan refuses.
    """
    if args.train is not None:
        return _loaded_described(args, bar_for)
    return _loaded_packaged(args, bar_for)


def _loaded_described(args: argparse.Namespace, bar_for) -> int:
    """The loaded Monte Carlo of ``--train``; ``bar_for(config)`` makes the progress bar.

    Raises
    ------
    InputError
        For bad or unused options, a step whose predicted bias exceeds ``--bias-bound``, or
        a run input the plan refuses.
    """
    from gearmj.sim.runner import run_plans

    if args.error_model != "stationary" or args.quality_class is not None:
        raise InputError("the loaded Monte Carlo takes the stationary error model (no "
                         "--error-model production, no --class)")
    if args.duration is None:
        raise InputError("--duration SECONDS is required for the stationary error model")
    if getattr(args, "periods", 1) != 1:
        raise InputError(f"--periods {args.periods}: applies to --error-model production only")
    case = loaded_case(args, speed_rpm=args.speed_rpm, command="mc")
    if case.spectra is None:
        raise InputError("give the error: --error-sd (0 for none), --psd-level or --psd-file")
    train, op = case.choice.train, case.op
    backlash = tuple(m.backlash_m if m.backlash_m is not None else args.backlash
                     for m in train.meshes)
    integrator = integrator_from(args)
    timestep = _timestep(args, case, case.spectra, integrator)
    config = ensemble_config(args, timestep_s=timestep, integrator=integrator)
    if args.out:
        check_writable_dir(args.out)
    plan = plan_loaded_meshes(
        train, case.spectra, config, stiffness=case.stiffness, f_base_hz=op.f_base_hz,
        orders=op.orders, force=case.force, input_dof=op.input_dof,
        load_torque_nm=op.load_torque_nm, backlash_m=backlash, outputs=case.outputs,
        control_variate=args.control_variate, errors=case.errors)
    b = plan.integrator_bias
    if b is None:
        print("gearmj mc: the integrator bias of this step is not predicted (no whole orbit "
              "of steps over the common period within reach, or meshes with different "
              "spectra)", file=sys.stderr)
    elif args.timestep is not None and b.step_worst(plan.dofs) > args.bias_bound:
        raise InputError(f"--timestep {timestep:g} s: the predicted {integrator.value} bias "
                         f"of a loaded DOF's variance is {b.step_worst(plan.dofs):.2g}, above "
                         f"the bound {args.bias_bound:g}; omit --timestep (or raise --bias-bound)")
    with executor_from(args) as executor:
        run = run_plans([plan], executor=executor, progress=bar_for(config))[0]
    # the reference after the run: a run that diverges fails before this (costly) solution
    ref = lptv_response(case.choice.system, case.stiffness, case.spectra,
                        f_mesh_hz=op.f_base_hz, force=case.force, orders=op.orders,
                        outputs=case.outputs, errors=case.errors)
    keep_and_write(run, summarise(run), requested=config.rollouts, out_dir=args.out)
    data = run.to_json()
    data.update(reference_keys(data, run, case, ref, b,
                               gapped=any(x is not None for x in backlash)))
    bias = dict(zip(b.dofs, map(float, b.relative))) if b is not None else {}
    outputs = list(run.dofs) + list(run.forces)
    sd = {**data["sd"], **data.get("force_sd", {})}
    ci = {**data["sd_ci95"], **data.get("force_sd_ci95", {})}
    lptv_sd = data["lptv_sd"]
    data.update({
        "integrator_bias": {o: bias.get(o) for o in outputs},
        "integrator_bias_note": ("predicted relative bias of each variance: the exact "
                                 "discrete periodic orbit over the kept window against the "
                                 "exact periodic response, plus the linear guard for the "
                                 "random part of the DOFs (0 for the forces' random part)"),
        "backlash_m": dict(zip(train.mesh_names, backlash)),
        "operating_point": op.describe(), "train": train.source,
        "timestep_s": timestep})
    if args.json:
        print(dumps(data))
        return 130 if run.interrupted else 0
    rows = [[o, dof_unit(o) if o in run.dofs else "N", sd[o], ci[o][0], ci[o][1], lptv_sd[o],
             bias.get(o, float("nan")), data["z_sd"].get(o, float("nan"))] for o in outputs]
    print(format_table(["output", "unit", "sd", "sd lo95", "sd hi95", "LPTV sd", "bias",
                        "z(sd)"], rows))
    print(f"\n{train.source}: {run.completed} rollouts x {run.n_steps} steps, "
          f"{integrator.value} dt={timestep:g} s, sd: {data['sd_method']}; "
          f"{run.steps_per_second:,.0f} steps/s")
    return 130 if run.interrupted else 0


def _loaded_packaged(args: argparse.Namespace, bar_for) -> int:
    """The loaded Monte Carlo of the packaged pair (``--params``, ``--set NAME=VALUE``)."""
    measured = error_files_requested(args)
    params, spectrum, integrator, gm = packaged_inputs(args, measured=measured)
    lc = _loaded_config(args, params)
    # the LPTV case of the same pair (the one a train's run takes); a measured record has no
    # PSD for it
    case = None if measured else loaded_case(args, speed_rpm=args.speed_rpm, command="mc")
    chosen = None  # the loaded step choice, whose prediction the plan reuses
    timestep = args.timestep
    if timestep is None:
        chosen = auto_loaded_timestep(spectrum, lc, integrator, params=params,
                                      bound=args.bias_bound)
        timestep = chosen.timestep_s
    config = ensemble_config(args, timestep_s=timestep, integrator=integrator)
    if args.out:
        check_writable_dir(args.out)  # fail now, not after the ensemble
    return _run_packaged(args, lc, spectrum, config, gm, bar_for(config), chosen=chosen,
                         case=case)


def _loaded_config(args, params):
    """The loaded operating point of the options (the packaged pair)."""
    from gearmj.analytic.lptv.meshstiffness import parse_stiffness
    from gearmj.sim.loaded import LoadedConfig

    return LoadedConfig(parse_stiffness(args.mesh_stiffness or "constant", params),
                        speed_rpm=args.speed_rpm, input_torque_nm=args.input_torque,
                        load_torque_nm=args.load_torque, backlash_m=args.backlash)


def auto_loaded_timestep(spectrum, lc, integrator: Integrator, *, params, bound: float):
    """The largest ``T_mesh / N`` within the stability limit whose predicted bias of the loaded
    run meets ``bound`` on every DOF (``10 us / k`` for a constant mesh), as a
    :class:`gearmj.sim.bias.TimestepChoice`; announced on stderr when it is not the 10 us
    default."""
    from gearmj.sim.loadedstep import loaded_timestep

    choice = loaded_timestep(spectrum, lc, integrator, params=params, bound=bound,
                             max_timestep_s=DEFAULT_TIMESTEP_S)
    b = choice.bias
    if choice.timestep_s == DEFAULT_TIMESTEP_S:
        return choice  # the default step itself: nothing to announce
    per = b.orbit_steps // b.orbit_cycles if b.orbit_cycles else 0
    where = f" ({per} steps per mesh period)" if per else ""
    print(f"gearmj: timestep {choice.timestep_s:.4g} s{where} chosen so that the predicted "
          f"{integrator.value} bias of the loaded run stays within {bound:g} on every DOF "
          f"(largest: {b.worst_dof} {b.relative[b.dofs.index(b.worst_dof)]:+.2g})",
          file=sys.stderr)
    return choice


def _checked_plan(args, lc, spectrum, config, gm, *, chosen, outputs=None):
    """The loaded plan; a step given with --timestep must meet --bias-bound (``chosen``: the
    step choice, ``None`` for a --timestep)."""
    from gearmj.sim.loaded import plan_loaded
    from gearmj.sim.loadedstep import loaded_bias, loaded_timestep

    plan = plan_loaded(spectrum, config, lc, params=gm.params,
                       control_variate=args.control_variate,
                       integrator_bias=chosen.bias if chosen is not None else None,
                       outputs=outputs)
    b = plan.integrator_bias
    if chosen is not None:
        return plan
    if b is None:  # not predicted: say why (e.g. no whole orbit, with a step that has one)
        b = loaded_bias(spectrum, lc, config.integrator, config.timestep_s, params=gm.params)
    if b.worst <= args.bias_bound:
        return plan
    try:
        need = loaded_timestep(spectrum, lc, config.integrator, params=gm.params,
                               bound=args.bias_bound, max_timestep_s=config.timestep_s)
        advice = f"use --timestep {need.timestep_s:.6g} s or omit --timestep"
    except InputError:
        advice = "no smaller step does; use another integrator"
    raise InputError(
        f"--timestep {config.timestep_s:g} s: the predicted {config.integrator.value} bias of "
        f"the loaded {b.worst_dof} variance is {b.relative[b.dofs.index(b.worst_dof)]:+.2g}, "
        f"above the bound {args.bias_bound:g}; {advice} (or raise --bias-bound)")


def _run_packaged(args, lc, spectrum, config, gm, bar, *, chosen, case) -> int:
    """Run and print the packaged pair's loaded plan (:mod:`gearmj.sim.loaded`) against the
    LPTV method of ``case`` (``None``: a measured record, no reference)."""
    from gearmj.sim.loaded import plan_bias
    from gearmj.sim.runner import run_plans

    plan = _checked_plan(args, lc, spectrum, config, gm, chosen=chosen,
                         outputs=None if case is None else case.outputs)
    with executor_from(args) as executor:
        run = run_plans([plan], executor=executor, progress=bar)[0]
    base = run.as_monte_carlo_run()
    keep_and_write(base, summarise(base), requested=config.rollouts, out_dir=args.out)
    data = run.to_json()
    if case is not None:
        data.update(_packaged_reference(data, run, case, plan, plan_bias(plan, kept=False),
                                        plan_bias(plan, kept=True), lc))
    if args.json:
        print(dumps(data))
    else:
        cv = data["control_variate"]
        rows = [[d, dof_unit(d), data["mean"][d], data["sd"][d], data["sd_ci95"][d][0],
                 data["sd_ci95"][d][1]]
                + ([data["sd_plain"][d], cv["rho"][d], cv["variance_reduction"][d]] if cv else [])
                + [", ".join(f"{f:.0f}" for f in data["spectrum_peaks_hz"][d])]
                for d in run.dofs]
        header = (["dof", "unit", "mean", "sd", "sd lo95", "sd hi95"]
                  + (["sd plain", "rho", "var. red."] if cv else []) + ["PSD peaks [Hz]"])
        print(format_table(header, rows))
        print(f"\nsd: {data['sd_method']} estimate" + (
            f" (regression on the constant-stiffness response, t with "
            f"{cv['degrees_of_freedom']} degrees of freedom)" if cv else ""))
        print(f"\n{data['mesh_stiffness']['kind']} mesh stiffness; mesh frequency "
              f"{data['mesh_frequency_hz']:g} Hz; contact-loss fraction "
              f"{data['contact_loss_fraction']:.4g}; {data['steps_per_second']:,.0f} steps/s")
        if case is not None:
            _print_reference(data, run)
    return 130 if base.interrupted else 0


def _print_reference(data: dict, run) -> None:
    """Every output's SD against the LPTV reference (the pair's second table)."""
    sd = {**data["sd"], **data.get("force_sd", {})}
    bias, window = data.get("integrator_bias") or {}, data.get("integrator_bias_window") or {}
    nan = float("nan")
    rows = [[o, dof_unit(o) if o in run.dofs else "N", sd[o], data["lptv_sd"][o],
             bias.get(o, nan), window.get(o, nan), data["z_sd"].get(o, nan)]
            for o in (*run.dofs, *run.forces)]
    print()
    print(format_table(["output", "unit", "sd", "LPTV sd", "bias", "window bias", "z(sd)"],
                       rows))
    print(f"\nreference: {data['lptv_reference']}")


def _packaged_reference(data: dict, run, case, plan, whole, window, lc) -> dict:
    """The pair's LPTV reference keys (:func:`gearmj.cli.loaded_reference.reference_keys`) and
    its forces' bias; the pair's own ``integrator_bias`` of the DOFs stays the whole orbit's,
    and ``integrator_bias_window`` is what the kept window adds to it (the ``z`` uses both)."""
    op = case.op
    ref = lptv_response(case.choice.system, case.stiffness, case.spectra,
                        f_mesh_hz=op.f_base_hz, force=case.force, orders=op.orders,
                        outputs=case.outputs, errors=case.errors)
    out = reference_keys(data, run, case, ref, window, gapped=lc.backlash_m is not None)
    if whole is not None and window is not None:
        dofs_bias = data.get("integrator_bias") or {}
        out["integrator_bias"] = {**dofs_bias, **{
            o: float(v) for o, v in zip(whole.dofs, whole.relative) if o not in dofs_bias}}
        out["integrator_bias_window"] = {
            o: float(w - v) for o, v, w in zip(whole.dofs, whole.relative, window.relative)}
        out["integrator_bias_window_note"] = (
            "the kept window's part of the predicted bias (the periodic orbit over the kept "
            "steps, each output at its sample's own time and so on the run's side of a "
            "switch, against the whole orbit's); z_sd takes integrator_bias plus this")
    out["operating_point"] = op.describe()
    return out
