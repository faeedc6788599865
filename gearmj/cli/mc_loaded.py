"""``gearmj mc`` with a time-varying mesh, torques or backlash: the loaded run, any model.

The packaged pair and a ``--train`` description take one path.  The case (stiffness per mesh,
operating point, static load, error spectra, and the periodic error of a geometry mesh's
static TE) is the one ``gearmj analytic`` builds (:func:`gearmj.cli.loaded_setup.loaded_case`),
and every input of the run comes from it: the run is the one loaded plan,
:func:`gearmj.sim.loadedmeshes.plan_loaded_meshes`, of the pair's parameters or of the train.
The packaged pair's JSON also reports its operating point as the options gave it (a
:class:`LoadedConfig`).  The step is ``--timestep`` or the largest common period
/ N whose predicted bias stays within ``--bias-bound``
(:func:`gearmj.sim.loadedstep.loaded_model_step`); a ``--timestep`` must keep it there too.

Every DOF and every bearing and mesh force comes with its SD, interval, predicted integrator
bias and a ``z`` against the LPTV ``sd`` of the same case (:mod:`gearmj.cli.loaded_reference`;
without backlash: the LPTV method has no gap, so under backlash the reference is the linear
mesh's and says so).  ``integrator_bias`` is the prediction over the whole discrete orbit,
``integrator_bias_window`` what the kept window adds to it; the ``z`` takes their sum.
"""

from __future__ import annotations

import argparse
import sys
import warnings

from gearmj.analytic.description.schema import as_train
from gearmj.analytic.errors import InputError
from gearmj.analytic.lptv.response import lptv_response

from gearmj.cli.loaded_reference import reference_keys
from gearmj.cli.loaded_setup import loaded_case
from gearmj.cli.mcrun import ensemble_config, integrator_from, keep_and_write
from gearmj.cli.scheduler import executor_from
from gearmj.io.output import check_writable_dir, dof_unit, dumps, format_table
from gearmj.sim.config import LoadedConfig
from gearmj.sim.integrator import DEFAULT_TIMESTEP_S
from gearmj.sim.loadedmeshes import (one_spectrum, plan_bias, plan_loaded_meshes,
                                     predict_plan_bias)
from gearmj.sim.loadedstep import loaded_model_step
from gearmj.sim.results import summarise

__all__ = ["mc_loaded", "loaded_inputs"]


def loaded_inputs(args: argparse.Namespace):
    """The model, spectra, plan inputs, given operating point and LPTV case of the options.

    Returns ``(model, spectra, inputs, point, case)``: the description as built (the train
    or the packaged pair's parameters, every mesh at its cycle mean), one error spectrum per
    mesh, the keyword inputs of :func:`gearmj.sim.loadedmeshes.plan_loaded_meshes`
    (stiffness, frequencies, load, gaps, periodic errors), the packaged pair's
    :class:`LoadedConfig` (``None`` for a train; the pair's JSON reports its operating point
    as given) and the :class:`gearmj.cli.loaded_setup.LoadedCase` of the LPTV reference.
    Every input comes from that one case, for any model.

    Raises
    ------
    InputError
        For bad or unused options.
    """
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
    model, op, train = case.choice.description, case.op, case.choice.train
    backlash = tuple(m.backlash_m if m.backlash_m is not None else args.backlash
                     for m in as_train(model).meshes)
    inputs = dict(stiffness=case.stiffness, f_base_hz=op.f_base_hz, orders=op.orders,
                  force=case.force, input_dof=op.input_dof, load_torque_nm=op.load_torque_nm,
                  backlash_m=backlash, errors=case.errors)
    point = None if train is not None else LoadedConfig(
        case.stiffness[0], speed_rpm=args.speed_rpm, input_torque_nm=args.input_torque,
        load_torque_nm=args.load_torque, backlash_m=args.backlash)
    return model, case.spectra, inputs, point, case


def _step_choice(model, spectrum, integrator, inputs, *, bound: float,
                 max_timestep_s: float = DEFAULT_TIMESTEP_S):
    """:func:`gearmj.sim.loadedstep.loaded_model_step` of the plan's inputs."""
    return loaded_model_step(model, spectrum, integrator, stiffness=inputs["stiffness"],
                             f_base_hz=inputs["f_base_hz"], force=inputs["force"],
                             orders=inputs["orders"], errors=inputs["errors"], bound=bound,
                             max_timestep_s=max_timestep_s)


def _announce(choice, integrator, bound: float, orders) -> None:
    """Say on stderr which step was chosen, unless it is the 10 us default itself."""
    if choice.timestep_s == DEFAULT_TIMESTEP_S:
        return
    b = choice.bias
    per = b.orbit_steps // b.orbit_cycles if b.orbit_cycles else 0
    period = "mesh period" if tuple(orders) == (1,) else "common period"
    where = f" ({per} steps per {period})" if per else ""
    print(f"gearmj: timestep {choice.timestep_s:.4g} s{where} chosen so that the predicted "
          f"{integrator.value} bias of the loaded run stays within {bound:g} on every DOF "
          f"(largest: {b.worst_dof} {b.relative[b.dofs.index(b.worst_dof)]:+.2g})",
          file=sys.stderr)


def _check_given_step(plan, model, spectra, inputs, bound: float) -> None:
    """A ``--timestep`` must keep the predicted bias of every DOF within ``bound``.

    Meshes with different spectra have no prediction (said on stderr, the run goes on); with
    one spectrum a step without a whole orbit in reach is refused with the predictor's
    reason, and one above the bound with the step that would do.
    """
    cfg, b = plan.config, plan.integrator_bias
    shared = one_spectrum(spectra)
    if shared is None:
        print("gearmj mc: the integrator bias of this step is not predicted (the meshes have "
              "different spectra)", file=sys.stderr)
        return
    if b is not None and b.worst <= bound:
        return
    if b is None:  # not predicted: say why (no whole orbit of steps within reach)
        b = predict_plan_bias(plan, outputs=False)
        if b.worst <= bound:
            return
    try:
        need = _step_choice(model, shared, cfg.integrator, inputs, bound=bound,
                            max_timestep_s=cfg.timestep_s)
        advice = f"use --timestep {need.timestep_s:.6g} s or omit --timestep"
    except InputError:
        advice = "no smaller step does; use another integrator"
    raise InputError(
        f"--timestep {cfg.timestep_s:g} s: the predicted {cfg.integrator.value} bias of "
        f"the loaded {b.worst_dof} variance is {b.relative[b.dofs.index(b.worst_dof)]:+.2g}, "
        f"above the bound {bound:g}; {advice} (or raise --bias-bound)")


def mc_loaded(args: argparse.Namespace, bar_for) -> int:
    """Run the loaded Monte Carlo of ``--train`` or of the packaged pair; ``bar_for(config)``
    makes the progress bar.

    Raises
    ------
    InputError
        For bad or unused options, a step whose predicted bias exceeds ``--bias-bound`` (or
        is not predicted for one spectrum), or a run input the plan refuses.
    """
    from gearmj.sim.runner import run_plans

    model, spectra, inputs, point, case = loaded_inputs(args)
    integrator = integrator_from(args)
    chosen = None  # the step choice, whose prediction the plan reuses
    timestep = args.timestep
    if timestep is None:
        shared = one_spectrum(spectra)
        if shared is None:
            raise InputError("the meshes have different error spectra, for which the loaded "
                             "bias (and so the step) is not predicted: give --timestep")
        chosen = _step_choice(model, shared, integrator, inputs, bound=args.bias_bound)
        _announce(chosen, integrator, args.bias_bound, inputs["orders"])
        timestep = chosen.timestep_s
    config = ensemble_config(args, timestep_s=timestep, integrator=integrator)
    if args.out:
        check_writable_dir(args.out)  # fail now, not after the ensemble
    with warnings.catch_warnings():  # the case's notice has said it (bodies, balance)
        warnings.filterwarnings("ignore", "the torques are not balanced", RuntimeWarning)
        plan = plan_loaded_meshes(model, spectra, config, **inputs, outputs=case.outputs,
                                  control_variate=args.control_variate,
                                  integrator_bias=None if chosen is None else chosen.bias,
                                  point=point)
    if chosen is None:
        _check_given_step(plan, model, spectra, inputs, args.bias_bound)
    with executor_from(args) as executor:
        run = run_plans([plan], executor=executor, progress=bar_for(config))[0]
    keep_and_write(run, summarise(run), requested=config.rollouts, out_dir=args.out)
    data = run.to_json()
    data.update(_reference(data, run, case, plan))  # after the run: a diverged run fails first
    if point is None:
        data.update({"backlash_m": dict(zip(run.mesh_names, inputs["backlash_m"])),
                     "train": model.source})
    data["timestep_s"] = timestep
    if args.json:
        print(dumps(data))
    else:
        _print(data, run, case)
    return 130 if run.interrupted else 0


def _reference(data: dict, run, case, plan) -> dict:
    """The LPTV reference keys (:func:`gearmj.cli.loaded_reference.reference_keys`) and the
    predicted bias of every output: over the whole orbit (``integrator_bias``; the DOFs' as
    the run gives them) and the kept window's part of it (``integrator_bias_window``); the
    ``z`` takes their sum."""
    op = case.op
    ref = lptv_response(case.choice.system, case.stiffness, case.spectra,
                        f_mesh_hz=op.f_base_hz, force=case.force, orders=op.orders,
                        outputs=case.outputs, errors=case.errors)
    whole, window = plan_bias(plan, kept=False), plan_bias(plan, kept=True)
    out = reference_keys(data, run, case, ref, window, gapped=plan.loaded.has_backlash)
    outputs = list(run.dofs) + list(run.forces)
    dofs_bias = data.get("integrator_bias") or {}
    if whole is not None and window is not None:
        out["integrator_bias"] = {**dofs_bias, **{
            o: float(v) for o, v in zip(whole.dofs, whole.relative) if o not in dofs_bias}}
        out["integrator_bias_window"] = {
            o: float(w - v) for o, v, w in zip(whole.dofs, whole.relative, window.relative)}
    else:
        out["integrator_bias"] = {o: dofs_bias.get(o) for o in outputs}
        out["integrator_bias_window"] = None
    out["integrator_bias_window_note"] = (
        "the kept window's part of the predicted bias (the periodic orbit over the kept "
        "steps, each output at its sample's own time and so on the run's side of a "
        "switch, against the whole orbit's); z_sd takes integrator_bias plus this")
    out["integrator_bias_note"] = (
        "predicted relative bias of each variance over the whole discrete periodic orbit "
        "against the exact periodic response, plus the linear guard for the random part of "
        "the DOFs (0 for the forces' random part)")
    out["operating_point"] = op.describe()
    return out


def _print(data: dict, run, case) -> None:
    """The tables: every DOF's figures with its control variate, then every output against
    the LPTV reference."""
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
    loss = data["contact_loss_fraction"]
    loss = loss if isinstance(loss, dict) else {m: loss for m in run.mesh_names}
    stiff = ", ".join(f"{m} {s.stiffness[i].describe()['kind']} at "
                      f"{s.mesh_frequencies_hz[i]:g} Hz"
                      for s in (run.setup,) for i, m in enumerate(run.mesh_names))
    print(f"\n{data.get('train', 'packaged pair')}: {run.completed} rollouts x {run.n_steps} "
          f"steps, {data['integrator']} dt={data['timestep_s']:g} s; mesh stiffness: {stiff}; "
          "contact-loss fraction " + ", ".join(f"{m} {v:.4g}" for m, v in loss.items())
          + f"; {run.steps_per_second:,.0f} steps/s")
    sd = {**data["sd"], **data.get("force_sd", {})}
    bias, window = data.get("integrator_bias") or {}, data.get("integrator_bias_window") or {}
    nan = float("nan")
    rows = [[o, dof_unit(o) if o in run.dofs else "N", sd[o], data["lptv_sd"][o],
             nan if bias.get(o) is None else bias[o], window.get(o, nan),
             data["z_sd"].get(o, nan)] for o in (*run.dofs, *run.forces)]
    print()
    print(format_table(["output", "unit", "sd", "LPTV sd", "bias", "window bias", "z(sd)"],
                       rows))
    print(f"\nreference: {data['lptv_reference']}")
