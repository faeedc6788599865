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
part; ``None`` where it cannot be predicted); :func:`gearmj.sim.loadedstep.loaded_timestep` picks the largest step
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

The run is the one loaded plan of any model (:func:`gearmj.sim.loadedmeshes.plan_loaded_meshes`,
the pair's and a train's alike) and the shared kernel (:func:`gearmj.sim.kernel.simulate_group`).
This module is its front-end for an operating point of the packaged pair given as a
:class:`LoadedConfig` (:func:`resolve_point`, :func:`plan_loaded`, :func:`run_loaded`); the
outcome is a :class:`LoadedRun` (:mod:`gearmj.sim.runs`), which reports that operating point.
"""


from __future__ import annotations

import numpy as np

from gearmj.analytic.description.operating import drive_of, operating_point
from gearmj.analytic.description.params import GearParams
from gearmj.analytic.description.schema import as_train
from gearmj.analytic.excitation.spectra import ErrorSpectrum
from gearmj.analytic.lti.outputs import OutputMap

from gearmj.model.template import GearModel
from gearmj.sim.config import LoadedConfig, MonteCarloConfig, Progress, mesh_damping_for_ratio
from gearmj.sim.loadedmeshes import plan_loaded_meshes, static_equilibrium
from gearmj.sim.periodicbias import LoadedBias
from gearmj.sim.plan import EnsemblePlan
from gearmj.sim.runner import Executor, run_plans
from gearmj.sim.runs import LoadedRun

__all__ = ["LoadedConfig", "LoadedRun", "run_loaded", "plan_loaded", "resolve_point",
           "static_equilibrium"]


def resolve_point(loaded_config: LoadedConfig, params: GearParams | None = None
                  ) -> tuple[GearParams, dict]:
    """The packaged pair at an operating point: its parameters and the loaded plan's inputs.

    ``k_t`` of ``params`` (Table 1 by default) becomes the stiffness's cycle mean, and
    ``c_t`` the damping of ``mesh_damping_ratio`` when that is set.  The inputs of
    :func:`gearmj.sim.loadedmeshes.plan_loaded_meshes` come from the operating point of the
    pair's one-mesh train (:func:`~gearmj.analytic.description.schema.as_train`,
    :func:`~gearmj.analytic.description.operating.operating_point`), as for any train: the
    mesh frequency ``rpm / 60 N1`` (order 1), the static load ``M1`` on ``theta_m`` and
    ``-M2`` on ``theta_b`` (``M2`` balanced through ``R_b2 / R_b1`` unless given), the input
    DOF ``theta_m``, the stiffness and the gap.
    """
    lc = loaded_config
    p0 = params if params is not None else GearParams()
    k_mean = lc.stiffness.mean_n_per_m
    c_t = (p0.c_t if lc.mesh_damping_ratio is None
           else mesh_damping_for_ratio(p0, k_mean, lc.mesh_damping_ratio))
    p = p0.replace(k_t=k_mean, c_t=c_t)
    train = as_train(p)
    op = operating_point(drive_of(train), speed_rpm=lc.speed_rpm,
                         input_torque_nm=lc.input_torque_nm, load_torque_nm=lc.load_torque_nm)
    F = np.zeros(len(train.dofs))
    F[train.dofs.index(op.input_dof)] = op.input_torque_nm
    F[train.dofs.index(op.load_dof)] = -op.load_torque_nm
    return p, dict(stiffness=(lc.stiffness,), f_base_hz=op.f_base_hz, orders=op.orders, force=F,
                   input_dof=op.input_dof, load_torque_nm=op.load_torque_nm,
                   backlash_m=(lc.backlash_m,))


def plan_loaded(spectrum: ErrorSpectrum, mc_config: MonteCarloConfig,
                loaded_config: LoadedConfig, *, params: GearParams | None = None,
                control_variate: bool = True,
                integrator_bias: LoadedBias | None = None,
                outputs: OutputMap | None = None) -> EnsemblePlan:
    """The loaded plan of the packaged pair at ``loaded_config`` (:func:`resolve_point` into
    :func:`gearmj.sim.loadedmeshes.plan_loaded_meshes`).

    ``integrator_bias``, when given, is the prediction already made for this step (by the
    step choice).  ``outputs`` (the bearing and mesh forces of the model at the stiffness
    mean, :func:`gearmj.analytic.lti.outputs.pair_force_outputs`) stream beside the DOFs.

    Raises
    ------
    InputError
        As :func:`gearmj.sim.loadedmeshes.plan_loaded_meshes`.
    """
    p, inputs = resolve_point(loaded_config, params)
    return plan_loaded_meshes(p, [spectrum], mc_config, **inputs, outputs=outputs,
                              control_variate=control_variate, integrator_bias=integrator_bias,
                              point=loaded_config)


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
