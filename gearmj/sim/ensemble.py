"""Monte Carlo ensemble of MuJoCo rollouts driven by random manufacturing errors.

Each rollout ``i`` gets its own random stream (``SeedSequence(seed).spawn``), draws one error
realisation (:mod:`gearmj.sim.signals`), and is integrated by ``mujoco.rollout.rollout`` with
the generalised force ``-(k_t e + c_t e') J`` in ``qfrc_applied`` at every step
(``control_spec = mjSTATE_QFRC_APPLIED``); the error is sampled at the step midpoint.  Time
is advanced in chunks that continue from the last state, and the statistics stream
(:mod:`gearmj.sim.stats`), so memory does not grow with the simulated duration.

Start-up (:class:`Start`): by default every rollout starts on the *stationary state of its
own realisation* (the exact steady-state displacement and velocity of the linear model for
that sum of lines, :func:`gearmj.sim.steady.steady_state`), so there is no start-up transient
to simulate and throw away; the default ``transient_s`` is then 0.  The only mismatch left is
the integrator's own error (relative 1e-4 or less at the default step), whose decay is
negligible in a mean square.  With ``Start.REST`` the rollout starts at rest in the static
equilibrium and the default transient is the time for the slowest mode's free response to
decay by 1e3 (0.137 s for Table 1).  Either way the statistics cover
``[transient, duration]``.

The error is simulated at an SD near 1 um and the response scaled back by the same power
of two (:func:`gearmj.sim.guards.amplitude_scale`; exact for the linear model), so a large input
cannot trip MuJoCo's divergence check.  The step is checked against the predicted integrator
bias of the band (:mod:`gearmj.sim.bias`, :attr:`MonteCarloConfig.bias_bound`).

Structure: :func:`plan_ensemble` checks the inputs of any model (the packaged pair's
parameters or a train's description, :func:`gearmj.sim.strategies.compiled_linear`) and
resolves them into a picklable :class:`gearmj.sim.plan.EnsemblePlan`; :func:`gearmj.sim.kernel.simulate_group` simulates a
block of rollouts of a plan; an executor (:mod:`gearmj.sim.runner`: in process by default, or
any other that implements its protocol, such as Dask's) runs the blocks and
:func:`gearmj.sim.runner.run_plans` joins them in rollout order.  :func:`run_ensemble` is that
chain for one plan.  In process, rollouts run in groups of ``group`` at a time on ``threads``
MjData.  A run interrupted by Ctrl-C keeps the groups already finished.  Divergence (MuJoCo's
warnings, its silent reset of time, or non-finite states) raises :class:`SimulationDiverged`;
no numbers are returned from a diverged run.

The types a caller passes and gets (:class:`MonteCarloConfig`, :class:`Start`,
:class:`MonteCarloRun`) are defined below this module (:mod:`gearmj.sim.config`,
:mod:`gearmj.sim.plan`) and exported here with it.
"""


from __future__ import annotations

import dataclasses

import numpy as np

from gearmj.analytic.description.params import GearParams
from gearmj.analytic.description.schema import Train
from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.spectra import ErrorSpectrum
from gearmj.analytic.lti.assembly import force_outputs
from gearmj.analytic.lti.outputs import OutputMap

from gearmj.sim.config import MonteCarloConfig, Progress, Start, window
from gearmj.sim.guards import SimulationDiverged, amplitude_scale, check_bias
from gearmj.sim.integrator import default_transient_s, implicit_damping, stability_limit_s
from gearmj.sim.plan import EnsemblePlan, ForceModel, MonteCarloRun
from gearmj.sim.runner import Executor, run_plans
from gearmj.sim.streams import realisation
from gearmj.sim.strategies import compiled_linear

__all__ = ["MonteCarloConfig", "MonteCarloRun", "SimulationDiverged", "Start", "run_ensemble",
           "resolve_start", "check_signal_grid", "plan_ensemble", "window", "realisation",
           "Progress"]


def resolve_start(config: MonteCarloConfig, gm, system, *,
                  model_name: str = "this model") -> tuple[MonteCarloConfig, float]:
    """Check the step against the stability limit; resolve the start and the transient.

    Parameters
    ----------
    config : MonteCarloConfig
        The requested configuration.
    gm : GearModel or gearmj.model.spec.TrainModel
        The compiled model (its integrator maps give the limit).
    system : LinearSystem
        Its extracted system (the slowest mode gives the default transient of a rest start).
    model_name : str
        How messages name the model.

    Returns
    -------
    config : MonteCarloConfig
        ``config`` with ``transient_s`` and ``start`` resolved.
    stability_limit_s : float
        The integrator's stability limit for this model [s].

    Raises
    ------
    InputError
        For a step beyond the limit (unless ``check_stability`` is off), or a transient that
        is not shorter than the duration.
    """
    limit = stability_limit_s(gm, system, config.integrator)
    if config.check_stability and config.timestep_s > limit:
        raise InputError(f"--timestep {config.timestep_s:g} s exceeds the stability limit "
                         f"{limit:.4g} s of {config.integrator.value} for {model_name}")
    if config.transient_s is not None:
        transient = float(config.transient_s)
    elif config.start_mode is Start.STATIONARY:
        transient = 0.0
    else:
        transient = default_transient_s(system)
    if transient >= config.duration_s:
        raise InputError(f"--duration {config.duration_s:g} s must exceed the transient "
                         f"{transient:.4g} s")
    return dataclasses.replace(config, transient_s=transient, start=config.start_mode), limit


def check_signal_grid(config: MonteCarloConfig, spectra, names=None) -> None:
    """Refuse a signal period that is too short for a band, or too many samples per period.

    Parameters
    ----------
    config : MonteCarloConfig
        The resolved configuration (its ``period_s`` and ``timestep_s``).
    spectra : sequence of ErrorSpectrum
        The excitation of each mesh (anything with ``band_rad_s``).
    names : sequence of str, optional
        Mesh names that messages put first (one per spectrum).

    Raises
    ------
    InputError
        When a band holds fewer than 4 lines of ``1 / T_p`` Hz, or one signal period needs
        more than 2^26 samples.
    """
    dt = config.timestep_s
    for i, spec in enumerate(spectra):
        lo_w, hi_w = spec.band_rad_s
        lines = (hi_w - lo_w) / (2 * np.pi) * config.period_s
        if lines < 4:
            where = f"{names[i]}: " if names is not None else ""
            raise InputError(f"{where}signal period {config.period_s:g} s resolves only "
                             f"{lines:.2g} lines of 1/T_p Hz in the error band: use a longer "
                             "--duration")
    if config.period_s / dt > 2 ** 26:
        raise InputError(f"--timestep {dt:g} s with a {config.period_s:g} s signal period needs "
                         f"{config.period_s / dt:.3g} samples per rollout: raise the timestep")


def _mesh_excitations(excitation, n_mesh: int, source: str) -> tuple:
    """The excitation of every mesh; ``()`` for one that draws all meshes at once."""
    drawn = getattr(excitation, "n_mesh", None)  # a production gearbox feeds its own meshes
    if drawn is not None and drawn != n_mesh:
        raise InputError(f"the production model has {drawn} meshes, the model {n_mesh}")
    if isinstance(excitation, ErrorSpectrum) or hasattr(excitation, "error_signal"):
        if n_mesh == 1:
            return (excitation,)
        if not hasattr(excitation, "mesh_error_signals"):
            raise InputError(f"1 error spectrum for the {n_mesh} meshes of {source}")
        return ()  # one draw a rollout feeds every mesh (a production gearbox)
    spectra = tuple(excitation)
    if len(spectra) != n_mesh:
        raise InputError(f"{len(spectra)} error spectra for the {n_mesh} meshes of {source}")
    if not all(isinstance(s, ErrorSpectrum) for s in spectra) and n_mesh > 1:
        raise InputError(f"one error spectrum per mesh of {source}: a line excitation "
                         "drives every mesh at once")
    return spectra


def plan_ensemble(excitation, config: MonteCarloConfig, *,
                  model: GearParams | Train | None = None,
                  outputs: OutputMap | None = None) -> EnsemblePlan:
    """Check the inputs of the linear-error force model and resolve them into a picklable plan.

    The one planner of a stationary or production Monte Carlo, for any model: the packaged
    pair is the one-mesh case, a train's description any number of meshes.  Mesh ``m`` of
    rollout ``i`` draws from its own stream (:func:`gearmj.sim.meshforces.mesh_seed_sequences`;
    with one mesh the rollout's own, ``SeedSequence(seed).spawn(R)[i]``).

    Parameters
    ----------
    excitation : ErrorSpectrum, sequence of ErrorSpectrum, or a line excitation
        One error PSD per mesh (two-sided per rad/s), in the model's mesh order; a single
        PSD for a one-mesh model; or an excitation that draws each rollout's signal itself
        (``error_signal``: a production gearbox, :class:`gearmj.sim.linesignal.ProductionExcitation`,
        or a measured record), which for several meshes must draw them all at once
        (``mesh_error_signals`` and ``n_mesh``).
    config : MonteCarloConfig
        Ensemble size, duration, integrator, threads and seed.
    model : GearParams or Train, optional
        The packaged pair's parameters (Table 1 by default) or a train's description.
    outputs : OutputMap, optional
        Outputs streamed beside the DOFs [N]; default for PSDs: every bearing and mesh force
        (:func:`gearmj.analytic.lti.assembly.force_outputs`); for a line excitation none.

    Returns
    -------
    EnsemblePlan
        The model description, the resolved configuration, the excitation of every mesh
        (divided by the plan's ``amplitude``), the predicted integrator bias and the outputs.

    Raises
    ------
    InputError
        For a timestep beyond the stability limit, a predicted bias above
        ``config.bias_bound``, a transient not shorter than the duration, too few lines in a
        band, too many samples, too short a window, or an excitation count that is not the
        number of meshes.
    TypeError
        For a ``model`` that is neither :class:`GearParams` nor :class:`Train` (a compiled
        model: pass its ``params``).
    """
    description = model if model is not None else GearParams()
    if not isinstance(description, (GearParams, Train)):
        raise TypeError(f"model must be the pair's GearParams or a Train, not "
                        f"{type(description).__name__}")
    source = description.source if isinstance(description, Train) else "this model"
    gm, system = compiled_linear(description, config.timestep_s, config.integrator)
    meshes = _mesh_excitations(excitation, system.n_mesh, source)
    cfg, limit = resolve_start(config, gm, system, model_name=source)
    dt = cfg.timestep_s
    n_steps = int(round(cfg.duration_s / dt))
    is_psd = bool(meshes) and all(isinstance(s, ErrorSpectrum) for s in meshes)
    check_signal_grid(cfg, meshes or (excitation,),
                      system.mesh_names if system.n_mesh > 1 else None)
    # PSDs are rescaled and their integrator bias predicted; a line excitation makes its own
    # signals and carries no PSD to predict from
    bias = check_bias(system, meshes, cfg.integrator, dt, bound=cfg.bias_bound,
                      stability_limit=limit,
                      implicit=implicit_damping(gm, system, cfg.integrator)) if is_psd else None
    first_kept, block = window(cfg, n_steps)
    if n_steps - first_kept < 16:
        raise InputError(f"--duration {cfg.duration_s:g} s leaves {n_steps - first_kept} "
                         f"steps after the transient {cfg.transient_s:g} s; at least 16 are needed")
    amplitude = amplitude_scale(max(meshes, key=lambda s: s.variance_m2)) if is_psd else 1.0
    simulated = tuple(s.scaled(amplitude ** -2) if amplitude != 1.0 else s for s in meshes)
    if outputs is None and is_psd:  # the forces re-sample a PSD's lines at the state times
        outputs = force_outputs(description, system)
    return EnsemblePlan(simulated[0] if simulated else excitation, cfg, description,
                        ForceModel.LINEAR_ERROR, system.dofs, n_steps, first_kept, block,
                        amplitude=amplitude, integrator_bias=bias, mesh_spectra=simulated,
                        outputs=outputs)


def run_ensemble(excitation, config: MonteCarloConfig, *,
                 model: GearParams | Train | None = None, progress: Progress | None = None,
                 executor: Executor | None = None) -> MonteCarloRun:
    """Plan (:func:`plan_ensemble`) and run the linear-error Monte Carlo of any model.

    Parameters
    ----------
    excitation : ErrorSpectrum, sequence of ErrorSpectrum, or a line excitation
        As for :func:`plan_ensemble`.
    config : MonteCarloConfig
        Ensemble size, duration, integrator, threads and seed.
    model : GearParams or Train, optional
        The packaged pair's parameters (Table 1 by default) or a train's description.
    progress : callable, optional
        Called as ``progress(done_steps, total_steps)`` as the work advances.
    executor : gearmj.sim.runner.Executor, optional
        Where the rollouts run (default: :class:`gearmj.sim.runner.InProcessExecutor`, in
        this process on ``config.threads``); the numbers do not depend on it.

    Returns
    -------
    MonteCarloRun
        With ``forces`` and ``force_stats`` for the plan's outputs.

    Raises
    ------
    InputError
        For inputs refused by :func:`plan_ensemble`.
    SimulationDiverged
        When a rollout diverges.
    """
    plan = plan_ensemble(excitation, config, model=model)
    return run_plans([plan], executor=executor, progress=progress)[0]
