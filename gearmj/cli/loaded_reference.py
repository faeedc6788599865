"""The LPTV reference of a loaded Monte Carlo: every output's SD, bias and ``z``, any model.

``gearmj mc`` with a time-varying mesh, torques or backlash compares its rollouts with the LPTV
method of the same case (:func:`gearmj.cli.loaded_setup.loaded_case`, the packaged pair's and
a train's alike): :func:`reference_keys` adds, for every DOF and every bearing and mesh force,
the LPTV ``sd``, the predicted integrator bias and the ``z`` of the MC's SD against it, and
each mesh's stiffness and static force.  The bias of the ``z`` is the prediction over the
run's kept window (:func:`gearmj.sim.periodicbias.predict_loaded_bias` with ``kept``) plus the
random part's window share (:func:`window_share`) and its sampling share: the random
variance on the run's own sample grid against its cycle mean
(:func:`gearmj.sim.samplingbias.sampled_random_variance`; a mesh force jumps where a
piecewise-constant stiffness switches).
"""

from __future__ import annotations

__all__ = ["ROUNDOFF_SCATTER", "interval_dof", "reference_keys", "sampling_keys", "sd_z",
           "window_share"]


#: relative scatter between rollouts below which they count as one orbit (round-off)
ROUNDOFF_SCATTER = 1e-9


def sd_z(value: float, ci95: tuple[float, float], reference: float, bias: float, *,
         dof: float, level: float = 0.95) -> float:
    """Normal-scaled ``z`` of an SD against ``reference`` widened by its predicted relative
    variance bias.

    The SD's interval is the square root of a Student-t interval of the variance,
    ``V +- q s`` with ``q = t_dof^-1((1 + level) / 2)`` (the control-variate estimate's
    ``R - 2`` degrees of freedom, the plain one's ``R - 1``).  The variance interval is
    rebuilt from the SD bounds (``lo^2, hi^2``; where the lower bound was cut at 0, from
    ``value^2`` and ``hi^2``), the reference becomes the variance ``reference^2 (1 + bias)``
    the integrator is predicted to give, and ``t = (V - reference^2 (1 + bias)) / s`` goes
    to the standard-normal score of the same tail probability
    (:func:`gearmj.sim.stats.t_normal_score`).  So ``|z| > 2.576`` has probability 1 % for
    any rollout count, and ``|z| <= 1.96`` exactly when the widened reference lies inside
    the 95 % interval.

    NaN without an interval (a single rollout), for an estimate cut at 0 with its lower
    bound, and where the rollouts do not scatter beyond round-off (no random error: every
    rollout is the same orbit, so a ``z`` would divide a deterministic difference by
    round-off).

    Parameters
    ----------
    value : float
        The MC's SD [SI].
    ci95 : tuple of float
        Its interval at ``level`` [SI] (``None`` bounds: no interval).
    reference : float
        The reference SD [SI].
    bias : float
        Predicted relative bias of the MC's variance [dimensionless].
    dof : float
        Degrees of freedom of the variance interval's t law.
    level : float
        Coverage of ``ci95``.

    Returns
    -------
    float
        The normal score, or NaN (above).
    """
    from gearmj.sim.stats import t_interval_score

    if ci95 is None or ci95[0] is None or ci95[1] is None or not dof > 0:
        return float("nan")  # one rollout: no interval
    lo, hi = float(ci95[0]), float(ci95[1])
    if lo > 0.0:
        v, v_lo = 0.5 * (lo * lo + hi * hi), lo * lo
    elif value > 0.0:  # the lower bound was cut at 0: V - q s < 0
        v = value * value
        v_lo = 2.0 * v - hi * hi
    else:
        return float("nan")
    ref = reference * reference * max(1.0 + bias, 0.0)
    # the SD's relative spread is half the variance's
    if not hi * hi - v > 2.0 * ROUNDOFF_SCATTER * max(v, ref):
        return float("nan")
    return t_interval_score(v, v_lo, hi * hi, ref, dof, level=level)


def interval_dof(data: dict) -> tuple[float, float]:
    """Degrees of freedom of a loaded run's SD intervals: ``(DOFs, forces)``.

    The DOFs' interval is the control-variate regression's (``R - 2``, the JSON's
    ``control_variate.degrees_of_freedom``) where the run reports it, else Student's t over
    the rollouts (``R - 1``); the forces' is always the latter.
    """
    plain = float(data["rollouts"] - 1)
    cv = data.get("control_variate")
    if data.get("sd_method") == "control variate" and cv:
        return float(cv["degrees_of_freedom"]), plain
    return plain, plain


def window_share(run, bias) -> dict[str, float]:
    """Per DOF, the relative shift of the run's expected variance by its finite window's
    random part: a window's variance about its own mean misses the slow random motion.

    The exact expectation of each rollout's control (the constant-stiffness response's
    window variance, :mod:`gearmj.sim.control_variate`) against its stationary value (the
    random variance of ``bias``), weighted by the random share of the variance.  Empty
    without controls or a prediction.
    """
    if bias is None or getattr(run, "control_expected", None) is None:
        return {}
    out = {}
    for i, d in enumerate(run.dofs):
        j = bias.dofs.index(d)
        v_r, v_p = float(bias.random_variance[j]), float(bias.periodic_variance[j])
        if v_r > 0:
            m = float(run.control_expected[:, i].mean())
            out[d] = (m / v_r - 1.0) * v_r / (v_r + v_p)
    return out


def sampling_keys(run, case, bias, lptv_sd: dict[str, float]) -> tuple[dict, str]:
    """The random part's sampling share of every output (``(grid - cycle) / LPTV variance``,
    :func:`gearmj.sim.samplingbias.sampling_share`) and a line saying how it was found.

    Empty, with the reason, without a random error, without a predicted orbit (its ``p``
    steps per ``q`` common periods fix the grid), or for a stiffness that is not piecewise
    constant (a table's continuous force: module notes of :mod:`gearmj.sim.samplingbias`).
    """
    from gearmj.sim.config import window
    from gearmj.sim.samplingbias import (MAX_GRID_PHASES, sampled_random_variance,
                                         sampling_share)

    spectra = case.spectra or ()
    if not any(s.variance_m2 > 0 for s in spectra):
        return {}, "no random error"
    if all(float(max(s.k_n_per_m) - min(s.k_n_per_m)) == 0.0 for s in case.stiffness):
        return ({o: 0.0 for o in lptv_sd},
                "0: constant mesh stiffness, a stationary random part (its mean on any grid "
                "is its mean)")
    if bias is None or not bias.orbit_cycles:
        return {}, "not predicted: no whole orbit of steps over the common period"
    cfg, op = run.config, case.op
    first, _ = window(cfg, run.n_steps)
    sampled = sampled_random_variance(
        case.choice.system, case.stiffness, spectra, f_base_hz=op.f_base_hz,
        timestep_s=cfg.timestep_s, kept=(first, run.n_steps), p=bias.orbit_steps,
        q=bias.orbit_cycles, orders=op.orders, outputs=case.outputs, errors=case.errors)
    if sampled is None and bias.orbit_steps > MAX_GRID_PHASES:
        return {}, (f"not computed: {bias.orbit_steps} grid phases per orbit, above "
                    f"{MAX_GRID_PHASES}")
    if sampled is None and not all(s.is_piecewise_constant for s in case.stiffness):
        return {}, ("not computed: a continuous (table or geometry) stiffness, whose "
                    "truncated random part has the same mean on the grid as over the cycle")
    if sampled is None:
        return {}, ("not computed: a level's eigenvectors are ill conditioned, or a sample's "
                    "stiffnesses match no level")
    share = sampling_share(sampled, {o: v * v for o, v in lptv_sd.items()})
    return share, (f"exact level-by-level random variance at the {sampled.grid_phases} "
                   f"phases of the sample grid, each weighted by its kept samples, against "
                   f"its cycle mean; relative to the LPTV variance")


def reference_keys(data: dict, run, case, ref, bias, *, gapped: bool) -> dict:
    """The reference keys of a loaded run's JSON ``data`` (``run.to_json()``).

    Parameters
    ----------
    data : dict
        The run's JSON (its ``sd``, ``sd_ci95``, ``force_sd`` and ``force_sd_ci95``).
    run : gearmj.sim.runs.LoadedRun
        The run (DOFs, forces, controls).
    case : LoadedCase
        The model's loaded case (meshes, stiffness, operating point).
    ref : LptvResponse
        The LPTV method of ``case``.
    bias : LoadedBias or None
        The predicted bias of every output over the run's kept window (None: not predicted).
    gapped : bool
        Whether a mesh has backlash (the LPTV method is then the linear mesh's).

    Returns
    -------
    dict
        ``lptv_sd``, ``lptv_reference``, ``window_bias_random``, ``sampling_bias_random``
        (with its note), ``z_sd`` (with its note), ``meshes``, ``dofs`` and ``forces``.
    """
    lptv_sd = {**dict(zip(ref.dofs, map(float, ref.sd))),
               **dict(zip(ref.force_names, map(float, ref.force_sd)))}
    relative = dict(zip(bias.dofs, map(float, bias.relative))) if bias is not None else {}
    window = window_share(run, bias)
    sampling, sampling_note = sampling_keys(run, case, bias, lptv_sd)
    sd = {**data["sd"], **data.get("force_sd", {})}
    ci = {**data["sd_ci95"], **data.get("force_sd_ci95", {})}
    outputs = list(run.dofs) + list(run.forces)
    dof_nu, force_nu = interval_dof(data)
    nu = {**{o: dof_nu for o in run.dofs}, **{o: force_nu for o in run.forces}}
    return {
        "lptv_sd": lptv_sd,
        "lptv_reference": ("LPTV method, linear mesh (no backlash)" if gapped
                           else "LPTV method"),
        "window_bias_random": window or None,
        "sampling_bias_random": sampling or None,
        "sampling_bias_random_note": sampling_note,
        "z_sd": {o: sd_z(sd[o], ci[o], lptv_sd[o], relative.get(o, 0.0) + window.get(o, 0.0)
                         + sampling.get(o, 0.0), dof=nu[o])
                 for o in outputs if o in sd and o in ci},
        "z_sd_note": (f"t = (MC variance - LPTV sd^2 (1 + bias + window_bias_random + "
                      f"sampling_bias_random)) / the standard error of the 95 % Student-t "
                      f"interval of the variance (the square of sd_ci95; {dof_nu:g} degrees "
                      f"of freedom for the DOFs, {force_nu:g} for the forces), reported as "
                      f"the standard-normal z of the same tail probability; bias: the "
                      f"prediction over the kept window"),
        "meshes": case.meshes_json(dict(zip(ref.force_names, map(float, ref.force_mean)))),
        "dofs": list(run.dofs), "forces": list(run.forces)}
