"""Monte Carlo of a gear train with several meshes: the plan and the integrator bias.

:func:`plan_train` resolves a :class:`gearmj.analytic.description.schema.Train`, one error
spectrum per mesh and a :class:`gearmj.sim.config.MonteCarloConfig` into an
:class:`gearmj.sim.plan.EnsemblePlan` whose model is the train's *description* (picklable);
the worker compiles it (:func:`gearmj.sim.strategies.compiled_train`) and
:func:`gearmj.sim.kernel.simulate_group` runs it with the linear force strategy.
:func:`run_train_ensemble` plans and runs it (:func:`gearmj.sim.runner.run_plans`).

* Each mesh ``m`` of rollout ``i`` draws its error from its own stream
  (:func:`gearmj.sim.meshforces.mesh_seed_sequences`); with one mesh that is the rollout's own
  stream, so a one-mesh train draws exactly the pair's numbers
  (:func:`gearmj.sim.streams.mesh_realisations`).  All meshes take the first mesh's line
  shift, so their lines share one grid and the run's mean squares have the exact law of
  :func:`gearmj.sim.intervals.stationary_forms` (one spectrum per mesh).
* The errors of all meshes enter ``qfrc_applied`` as one summed force
  (:func:`gearmj.sim.meshforces.error_qfrc`).
* A stationary start is the steady state of the sum over meshes
  (:func:`gearmj.sim.streams.stationary_state`).
* The plan's outputs (bearing and mesh forces, :mod:`gearmj.analytic.lti.outputs`) are
  evaluated at every kept state from ``qpos``, ``qvel`` and the errors at the state's time
  (:class:`gearmj.sim.streams.OutputStream`).

Integrator bias: when every mesh has the same spectrum, :func:`gearmj.sim.bias.predict_bias`
serves the whole train (it sums independent meshes).  With different spectra each mesh's
bias is predicted on its own one-mesh system and the relative biases are combined with the
weights of each mesh's exact mean square (:func:`train_bias`).  Input rescaling: one common
power of two (:func:`gearmj.sim.guards.amplitude_scale` of the mesh with the largest error
variance) divides every mesh's error, which is exact for the linear model.
"""


from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from gearmj.analytic.description.schema import Train
from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.spectra import ErrorSpectrum
from gearmj.analytic.lti.assembly import train_force_outputs
from gearmj.analytic.lti.meansquare import mean_square
from gearmj.analytic.lti.outputs import OutputMap
from gearmj.analytic.lti.system import LinearSystem

from gearmj.model.template import Integrator
from gearmj.sim.bias import IntegratorBias, RigidModeInseparable, predict_bias
from gearmj.sim.config import MonteCarloConfig, Progress, window
from gearmj.sim.ensemble import check_signal_grid, resolve_start
from gearmj.sim.guards import amplitude_scale, check_bias
from gearmj.sim.integrator import implicit_damping
from gearmj.sim.plan import EnsemblePlan, ForceModel, MonteCarloRun
from gearmj.sim.runner import Executor, run_plans
from gearmj.sim.strategies import compiled_train

__all__ = ["train_bias", "plan_train", "run_train_ensemble"]


def _same(spectra: Sequence[ErrorSpectrum]) -> bool:
    return all(s is spectra[0] for s in spectra)


def train_bias(system: LinearSystem, spectra: Sequence[ErrorSpectrum], integrator: Integrator,
               timestep_s: float, *, implicit: NDArray, stability_limit: float,
               bound: float | None) -> IntegratorBias | None:
    """Predicted relative bias of every DOF's mean square for one spectrum per mesh.

    One spectrum for all meshes: :func:`gearmj.sim.guards.check_bias` on the whole train (with
    its advice when refused).  Different spectra: each mesh on its own, combined as
    ``sum_m ms_m (1 + b_m) / sum_m ms_m - 1`` with ``ms_m`` the exact mean square that
    mesh causes.

    Raises
    ------
    InputError
        When the combined bias of some DOF exceeds ``bound``.
    """
    if _same(spectra):
        return check_bias(system, spectra[0], integrator, timestep_s, bound=bound,
                          implicit=implicit, stability_limit=stability_limit)
    if timestep_s > stability_limit:
        return None
    exact, drift = np.zeros(system.n), np.zeros(system.n)
    for m, spec in enumerate(spectra):
        if spec.band_rad_s[1] >= np.pi / timestep_s:
            return None  # refused by the signal synthesis
        one = system.for_mesh(m)
        try:
            b = predict_bias(one, spec, integrator, timestep_s, implicit_damping=implicit)
        except RigidModeInseparable:
            continue
        ms = mean_square(one, spec).mean_square
        exact += ms
        drift += ms * b.relative
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(exact > 0, drift / exact, 0.0)
    bias = IntegratorBias(integrator, timestep_s, system.dofs, rel, float("nan"))
    if bound is not None and bias.worst > bound:
        raise InputError(f"--timestep {timestep_s:g} s: the predicted {integrator.value} bias "
                         f"of the {bias.worst_dof} mean square is "
                         f"{rel[system.dofs.index(bias.worst_dof)]:+.2g}, above the bound "
                         f"{bound:g}; use a smaller --timestep (or raise --bias-bound)")
    return bias


def plan_train(train: Train, spectra: Sequence[ErrorSpectrum], config: MonteCarloConfig,
               *, outputs: OutputMap | None = None) -> EnsemblePlan:
    """Check the inputs and resolve a train's ensemble into a picklable plan.

    Parameters
    ----------
    train : Train
        The validated description.
    spectra : sequence of ErrorSpectrum
        One error PSD per mesh (two-sided per rad/s), e.g. from
        :func:`gearmj.analytic.lti.assembly.mesh_spectra`.
    config : MonteCarloConfig
        Ensemble size, duration, integrator, threads and seed.
    outputs : OutputMap, optional
        Outputs streamed beside the DOFs (default: every bearing force and mesh force,
        :func:`gearmj.analytic.lti.assembly.train_force_outputs`).

    Returns
    -------
    EnsemblePlan

    Raises
    ------
    InputError
        As :func:`gearmj.sim.ensemble.plan_ensemble`, or a spectrum count that is not the
        number of meshes.
    """
    spectra = tuple(spectra)
    if len(spectra) != len(train.meshes) or not spectra:
        raise InputError(f"{len(spectra)} error spectra for the {len(train.meshes)} meshes "
                         f"of {train.source}")
    tm, system = compiled_train(train, config.timestep_s, config.integrator)
    cfg, limit = resolve_start(config, tm, system, model_name=train.source)
    dt = cfg.timestep_s
    n_steps = int(round(cfg.duration_s / dt))
    check_signal_grid(cfg, spectra, train.mesh_names)
    bias = train_bias(system, spectra, cfg.integrator, dt, bound=cfg.bias_bound,
                      stability_limit=limit,
                      implicit=implicit_damping(tm, system, cfg.integrator))
    first_kept, block = window(cfg, n_steps)
    if n_steps - first_kept < 16:
        raise InputError(f"--duration {cfg.duration_s:g} s leaves {n_steps - first_kept} "
                         f"steps after the transient {cfg.transient_s:g} s; at least 16 are needed")
    amplitude = amplitude_scale(max(spectra, key=lambda s: s.variance_m2))
    simulated = tuple(s.scaled(amplitude ** -2) if amplitude != 1.0 else s for s in spectra)
    if outputs is None:
        outputs = train_force_outputs(train, system)
    return EnsemblePlan(simulated[0], cfg, None, ForceModel.LINEAR_ERROR, system.dofs,
                        n_steps, first_kept, block, amplitude=amplitude, integrator_bias=bias,
                        train=train, mesh_spectra=simulated, outputs=outputs)


def run_train_ensemble(train: Train, spectra: Sequence[ErrorSpectrum], config: MonteCarloConfig,
                       *, progress: Progress | None = None,
                       executor: Executor | None = None) -> MonteCarloRun:
    """Plan and run a train's ensemble (:func:`plan_train`, :func:`gearmj.sim.runner.run_plans`).

    ``progress`` is called as ``progress(done_steps, total_steps)``; ``executor`` says where the
    rollouts run (default: :class:`gearmj.sim.runner.InProcessExecutor`).

    Returns
    -------
    MonteCarloRun
        With ``forces`` and ``force_stats`` for the plan's outputs.

    Raises
    ------
    InputError
        For inputs refused by :func:`plan_train`.
    SimulationDiverged
        When a rollout diverges.
    """
    return run_plans([plan_train(train, spectra, config)], executor=executor,
                     progress=progress)[0]
