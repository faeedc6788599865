"""Loaded gear pair with time-varying mesh stiffness and optional backlash (the MuJoCo side).

Equations (Eqs. 3-10 with ``k_t`` replaced by ``k(t)``; DOFs in Eq. 11 order)::

    M x'' + C x' + K x = F_static - (k(t) - k_mean) delta J - (k(t) e + c_t e') J
    delta = J . x,   F_static = [0, 0, 0, 0, M1, -M2]

``K`` and ``C`` hold the cycle-mean stiffness ``k_mean`` and ``c_t`` (the compiled model's
mesh tendon).  ``k(t) = MeshStiffness.k_of_time(t, f_mesh)`` with ``f_mesh = rpm / 60 N1``.

Linear path (no backlash): ``mujoco.rollout.rollout`` with ``control_spec = mjSTATE_CTRL |
mjSTATE_QFRC_APPLIED``.  Each step's control vector is ``[ctrl (nu), qfrc_applied (nv)]``
(the order of the mjtState bits; ``tests/test_loaded.py`` checks it against ``mj_step``).
``ctrl`` of actuator ``mesh_stiffness_variation`` is ``k - k_mean`` (force ``-delta ctrl`` on
the mesh tendon, re-evaluated in every RK4 stage); ``qfrc_applied`` carries the torques and
the error force.  ``k`` is held at its exact mean over the step (a switch inside the step
counts by the time on each side of it); ``e`` and ``e'`` are sampled at the step midpoint.

Integrator bias.  Every plan carries the predicted bias of each DOF's variance at its step
(:func:`gearmj.sim.periodicbias.predict_loaded_bias`: the exact periodic orbit of the
integrator's map against the exact periodic response, plus the linear guard for the random
part; ``None`` where it cannot be predicted, :func:`gearmj.sim.loadedstep.loaded_bias`
says why); :func:`gearmj.sim.loadedstep.loaded_timestep` picks the largest step
``T_mesh / N`` that keeps it within a bound.  For backlash the prediction is that of the
mesh in contact.

Loaded flank.  A positive input torque ``M1`` turns ``theta_m`` and ``theta_1`` positive; Eq. 5
then balances ``k_p (theta_m - theta_1) = M1`` with ``R_b1 F_k``, so the mesh force
``F_k = k (delta + e)`` is positive and the static ``delta = M1 / (R_b1 k_mean) > 0`` (8.36 um
at 200 N.m).  The *drive flank* is therefore in contact while ``d = delta + e > 0``;
``contact_loss_fraction`` is the share of kept samples (all rollouts) with ``d <= 0``.  With
backlash ``B`` the gap is ``-B <= d <= 0`` and the back flank touches for ``d < -B``.  Negative
input torques are refused so that this convention always names the loaded flank.

Start.  Each rollout starts at rest in the static equilibrium of the mean stiffness
(``Start.REST`` whatever ``mc_config.start`` says; the default transient is the slowest
mode's decay by 1e3, 0.137 s for Table 1).  ``K``
is singular (rigid rotation ``phi``), so ``K x = F_static - M phi a`` is solved on the
complement of ``phi`` (bordered system, ``phi . x = 0``, i.e. ``x = K^+ (...)``), where
``a = phi.F / phi.M phi`` is the rigid acceleration: zero for balanced torques (default
``M2 = M1 R_b2 / R_b1``, ERRATA #11).  Unbalanced torques warn; the train then accelerates
uniformly at ``(M1 - M2 R_b1/R_b2) / (I_m + I1 + (I2 + I_b)(R_b1/R_b2)^2)`` on ``theta_m``.

Backlash path: the mesh is not affine in ``d`` any more.  The mesh tendon's stiffness and
damping are zeroed in a model copy and the whole piecewise mesh force is added to
``qfrc_passive`` by ``mjcb_passive``, which MuJoCo calls in each of the four RK4 stages with
that stage's state (``k``, ``e``, ``e'`` held at the step midpoint as above).  The callback is
global: it is installed for each group of rollouts only, restored afterwards, and forwards
other MjData to the previous callback.  Backlash groups take a process-wide lock
(:mod:`gearmj.sim.kernel`), so only separate processes (Dask workers) run them in parallel.

The run itself is :func:`plan_loaded` (checks, static solution) and the shared kernel
(:func:`gearmj.sim.kernel.simulate_group`); :func:`run_loaded` chains them through
:func:`gearmj.sim.runner.run_plans`.  The operating point (:class:`LoadedConfig`,
:mod:`gearmj.sim.config`) and the outcome (:class:`LoadedRun`, :mod:`gearmj.sim.runs`) are
defined below this module and exported here with it.
"""


from __future__ import annotations

import dataclasses
import warnings

import numpy as np
from numpy.typing import NDArray

from gearmj.analytic.description.params import GearParams
from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.spectra import ErrorSpectrum
from gearmj.analytic.lptv.meshstiffness import mesh_frequency_hz
from gearmj.analytic.lti.outputs import OutputMap
from gearmj.analytic.lti.system import LinearSystem

from gearmj.model.template import GearModel, Integrator
from gearmj.sim.config import (LoadedConfig, MonteCarloConfig, Progress, Start,
                               mesh_damping_for_ratio, window)
from gearmj.sim.integrator import default_transient_s, implicit_damping, stability_limit_s
from gearmj.sim.periodicbias import LoadedBias, predict_loaded_bias
from gearmj.sim.plan import EnsemblePlan, ForceModel, LoadedSetup
from gearmj.sim.runner import Executor, run_plans
from gearmj.sim.runs import LoadedRun
from gearmj.sim.strategies import compiled_model

__all__ = ["LoadedConfig", "LoadedRun", "run_loaded", "plan_loaded", "static_equilibrium",
           "plan_bias"]


def static_equilibrium(system: LinearSystem, force: NDArray) -> tuple[NDArray, NDArray]:
    """Elastic deflection ``x`` (``phi . x = 0``) and rigid acceleration ``phi a`` for ``force``.

    Solves ``K x = F - M phi a`` with ``a = phi.F / (phi.M phi)`` through the bordered system
    ``[[K, phi], [phi^T, 0]]``; for ``F`` orthogonal to ``phi``, ``x = K^+ F``.
    """
    phi = system.rigid_mode()
    F = np.asarray(force, float)
    net = phi @ F
    if abs(net) <= 1e-12 * max(np.abs(F).max(), 1e-300):
        net = 0.0  # balanced up to round-off
    acc = phi * net / (phi @ system.M @ phi)
    n = system.n
    A = np.zeros((n + 1, n + 1))
    A[:n, :n], A[:n, n], A[n, :n] = system.K, phi, phi
    x = np.linalg.solve(A, np.append(F - system.M @ acc, 0.0))[:n]
    return x, acc


def plan_loaded(spectrum: ErrorSpectrum, mc_config: MonteCarloConfig,
                loaded_config: LoadedConfig, *, params: GearParams | None = None,
                control_variate: bool = True,
                integrator_bias: LoadedBias | None = None,
                outputs: OutputMap | None = None) -> EnsemblePlan:
    """Check the loaded-run inputs and resolve them into a plan for :func:`gearmj.sim.kernel.simulate_group`.

    ``k_t`` of ``params`` becomes the stiffness mean (and ``c_t`` the damping of
    ``mesh_damping_ratio`` when set); every rollout starts at rest in the static equilibrium.
    With ``control_variate`` each group also computes its rollouts' controls
    (:mod:`gearmj.sim.control_variate`).  ``integrator_bias``, when given, is the prediction
    already made for this step (by the step choice); otherwise it is computed here.
    ``outputs`` (the bearing and mesh forces of the model at the stiffness mean,
    :func:`gearmj.analytic.lti.outputs.pair_force_outputs`) stream beside the DOFs, each
    mesh force by its own law at the state's time (:class:`gearmj.sim.streams.LoadedOutputStream`).

    Raises
    ------
    InputError
        For backlash with an implicit integrator, a timestep beyond the stability limit at
        the peak stiffness, a transient not shorter than the duration, or fewer than 20
        steps per mesh cycle.
    """
    lc, cfg = loaded_config, mc_config
    if lc.backlash_m is not None and cfg.integrator not in (Integrator.RK4, Integrator.EULER):
        raise InputError("--backlash needs --integrator RK4 or Euler (explicit mesh force)")
    p0 = params if params is not None else GearParams()
    k_mean = lc.stiffness.mean_n_per_m
    c_t = (p0.c_t if lc.mesh_damping_ratio is None
           else mesh_damping_for_ratio(p0, k_mean, lc.mesh_damping_ratio))
    params = p0.replace(k_t=k_mean, c_t=c_t)
    gm, system = compiled_model(params, cfg.timestep_s, cfg.integrator, False)
    J = system.mesh_J[0]
    stiff = LinearSystem(system.dofs, system.M, system.C,
                         system.K + (lc.stiffness.max_n_per_m - k_mean) * np.outer(J, J),
                         J, lc.stiffness.max_n_per_m, c_t)
    limit = stability_limit_s(gm, stiff, cfg.integrator)
    if cfg.check_stability and cfg.timestep_s > limit:
        raise InputError(f"--timestep {cfg.timestep_s:g} s exceeds the stability limit "
                         f"{limit:.4g} s of {cfg.integrator.value} at the peak mesh stiffness")
    # always Start.REST: the steady state of a parametrically excited train is not known in
    # closed form, so the default transient is the slowest mode's decay (mean stiffness)
    transient = default_transient_s(system) if cfg.transient_s is None else cfg.transient_s
    if transient >= cfg.duration_s:
        raise InputError(f"--duration {cfg.duration_s:g} s must exceed the transient "
                         f"{transient:.4g} s")
    cfg = dataclasses.replace(cfg, transient_s=float(transient), start=Start.REST)
    f_mesh = mesh_frequency_hz(lc.speed_rpm, params.N1)
    if f_mesh * cfg.timestep_s > 0.05:  # k(t) is sampled once a step: keep >= 20 per cycle
        raise InputError(f"--speed-rpm {lc.speed_rpm:g}: mesh frequency {f_mesh:g} Hz needs "
                         f"at least 20 steps per mesh cycle; --timestep must be <= "
                         f"{0.05 / f_mesh:.3g} s")
    M2 = lc.load_torque(params)
    dofs = system.dofs
    F = np.zeros(system.n)
    F[dofs.index("theta_m")], F[dofs.index("theta_b")] = lc.input_torque_nm, -M2
    x0, acc = static_equilibrium(system, F)
    expected_acc = float(acc[dofs.index("theta_m")])
    if np.any(acc != 0.0):
        warnings.warn(f"torques M1 = {lc.input_torque_nm:g} N.m and M2 = {M2:g} N.m are not "
                      f"balanced through R_b2/R_b1: the drive train accelerates at "
                      f"{expected_acc:.4g} rad/s^2 (theta_m)", RuntimeWarning, stacklevel=3)
    n_steps = int(round(cfg.duration_s / cfg.timestep_s))
    first_kept, block = window(cfg, n_steps)
    force = ForceModel.BACKLASH if lc.backlash_m is not None else ForceModel.TIME_VARYING
    setup = LoadedSetup(lc, F, x0, float(J @ x0), f_mesh, M2, expected_acc,
                        control_variate=bool(control_variate))
    bias = integrator_bias
    if bias is not None and bias.timestep_s != cfg.timestep_s:
        raise ValueError(f"integrator_bias is for {bias.timestep_s:g} s, the step is "
                         f"{cfg.timestep_s:g} s")
    try:
        bias = bias or predict_loaded_bias(system, [lc.stiffness], f_mesh, F, spectrum, cfg.integrator,
                                   cfg.timestep_s,
                                   implicit_damping=implicit_damping(gm, system, cfg.integrator))
    except InputError:  # no whole orbit of steps within reach: nothing to predict from
        bias = None
    return EnsemblePlan(spectrum, cfg, params, force, dofs, n_steps, first_kept, block, setup,
                        integrator_bias=bias, outputs=outputs)


def plan_bias(plan: EnsemblePlan, *, kept: bool) -> LoadedBias | None:
    """The predicted bias of every DOF and output of a loaded plan of the one-mesh model.

    With ``kept`` the periodic part is that of the run's kept window (steps ``first_kept``
    to ``n_steps``), as :func:`gearmj.sim.loadedmeshes.plan_loaded_meshes` predicts it;
    without, that of the whole discrete orbit, as :func:`plan_loaded` does.  ``None`` where
    no whole orbit of steps is within reach.
    """
    cfg, ls = plan.config, plan.loaded
    gm, system = compiled_model(plan.params, cfg.timestep_s, cfg.integrator, False)
    try:
        return predict_loaded_bias(
            system, list(ls.stiffness), ls.mesh_frequency_hz, ls.static_force, plan.spectrum,
            cfg.integrator, cfg.timestep_s, outputs=plan.outputs,
            kept=(plan.first_kept, plan.n_steps) if kept else None,
            implicit_damping=implicit_damping(gm, system, cfg.integrator))
    except InputError:  # no whole orbit of steps within reach
        return None


def run_loaded(spectrum: ErrorSpectrum, mc_config: MonteCarloConfig,
               loaded_config: LoadedConfig, *, model: GearModel | None = None,
               progress: Progress | None = None, executor: Executor | None = None,
               control_variate: bool = True) -> LoadedRun:
    """Simulate the loaded pair with time-varying stiffness (and backlash) for ``spectrum``.

    Parameters
    ----------
    spectrum : ErrorSpectrum
        Error PSD (a zero level gives the error-free case).
    mc_config : MonteCarloConfig
        Rollouts, duration, transient, timestep, integrator, threads, seed, chunking.
    loaded_config : LoadedConfig
        Stiffness model, speed, torques, backlash, mesh damping.
    model : GearModel, optional
        Parameters to start from (Table 1 by default); ``k_t`` becomes the stiffness mean.
    progress : callable, optional
        ``progress(done_steps, total_steps)`` as the work advances.
    executor : gearmj.sim.runner.Executor, optional
        Where the rollouts run (default: :class:`gearmj.sim.runner.InProcessExecutor`).  Backlash runs take a
        process-wide lock, so only process workers run them in parallel.
    control_variate : bool
        Compute the per-rollout controls (:mod:`gearmj.sim.control_variate`); the JSON then
        gives the controlled SD beside the plain one.

    Raises
    ------
    InputError
        For inputs refused by :func:`plan_loaded`.
    SimulationDiverged
        When a rollout diverges.
    """
    plan = plan_loaded(spectrum, mc_config, loaded_config,
                       params=model.params if model is not None else None,
                       control_variate=control_variate)
    return run_plans([plan], executor=executor, progress=progress)[0]
