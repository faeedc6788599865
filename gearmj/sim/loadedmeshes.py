"""The one loaded Monte Carlo plan: any model, any number of meshes, each at its own frequency.

The model is a train described by :class:`gearmj.analytic.description.schema.Train`, or the
packaged pair (its :class:`gearmj.analytic.description.params.GearParams`, compiled from its
own MJCF with Eq. 11's DOF names): the pair is the one-mesh model that
``examples/paper_pair.toml`` describes, and both go through :func:`plan_loaded_meshes`.  The
model turns at one input speed; mesh ``m`` meshes ``orders[m]`` times per common period
``1 / f_base``:

* the model has every mesh at its stiffness's cycle mean, plus one affine actuator per mesh
  tendon that carries ``k_m(t) - k_mean_m`` inside every integrator stage
  (:func:`gearmj.sim.strategies.compiled_loaded`); each step holds every stiffness at its
  exact mean over the step;
* ``qfrc_applied`` carries the static load and the sum of every mesh's error force
  ``-(k_m e_m + c_m e_m') J_m``, each mesh drawing from its own stream
  (:func:`gearmj.sim.streams.mesh_signals`);
* a mesh with a periodic error (a geometry mesh's static TE, ``errors``) adds it to its
  random error in every rollout (:mod:`gearmj.sim.periodicerror`), in the force, the
  outputs and the predicted bias alike;
* a mesh with a gap ``backlash_m`` takes the piecewise force through ``mjcb_passive``
  (:class:`gearmj.sim.backlash.BacklashMeshes`); then every mesh goes that way;
* every rollout starts at rest in the static equilibrium of the mean stiffnesses (under the
  load and the mean force of each periodic error; :func:`static_equilibrium`);
* the plan's predicted integrator bias is that of every DOF's variance over the exact
  discrete periodic orbit of the common period (:func:`gearmj.sim.periodicbias.predict_loaded_bias`
  with ``orders``), what a step choice bounds; :func:`plan_bias` gives it for the outputs
  too, over the whole orbit or over the run's kept window;
* the control variate is the constant-stiffness response of the same errors of all meshes
  (:mod:`gearmj.sim.control_variate`);
* the outputs (bearing and mesh forces) follow each mesh's own force law at the state's time
  (:class:`gearmj.sim.streams.LoadedOutputStream`).

:func:`plan_loaded_meshes` resolves and checks the inputs into an
:class:`gearmj.sim.plan.EnsemblePlan`; :func:`gearmj.sim.runs.loaded_run` joins its groups
into a :class:`gearmj.sim.runs.LoadedRun`.  :func:`gearmj.sim.loaded.plan_loaded` is the same
plan from an operating point given as a :class:`gearmj.sim.config.LoadedConfig` of the pair.
"""


from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gearmj.analytic.description.params import GearParams
from gearmj.analytic.description.schema import Train
from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.spectra import ErrorSpectrum
from gearmj.analytic.lptv.mesherror import MeshError
from gearmj.analytic.lptv.meshstiffness import MeshStiffness
from gearmj.analytic.lti.outputs import OutputMap
from gearmj.analytic.lti.system import LinearSystem

from gearmj.model.template import Integrator
from gearmj.sim.config import LoadedConfig, MonteCarloConfig, Start, window
from gearmj.sim.integrator import default_transient_s, implicit_damping, stability_limit_s
from gearmj.sim.periodicbias import MIN_STEPS_PER_CYCLE, LoadedBias, predict_loaded_bias
from gearmj.sim.periodicerror import check_periodic_errors
from gearmj.sim.plan import EnsemblePlan, ForceModel, LoadedSetup
from gearmj.sim.strategies import compiled_loaded

__all__ = ["plan_loaded_meshes", "plan_bias", "predict_plan_bias", "peak_system", "one_spectrum",
           "static_equilibrium", "LoadedModel"]

#: what a loaded plan simulates: a train's description, or the packaged pair's parameters
LoadedModel = Train | GearParams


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


def peak_system(system: LinearSystem, stiffness: Sequence[MeshStiffness]) -> LinearSystem:
    """``system`` with every mesh at its peak stiffness (the integrator's stability limit)."""
    kmax = np.array([s.max_n_per_m for s in stiffness])
    K = system.K + np.einsum("m,mi,mj->ij", kmax - system.mesh_k, system.mesh_J,
                             system.mesh_J)
    return LinearSystem(system.dofs, system.M, system.C, K, system.mesh_J, kmax,
                        system.mesh_c, system.mesh_names)


def one_spectrum(spectra: Sequence[ErrorSpectrum]) -> ErrorSpectrum | None:
    """The spectrum shared by every mesh (the same object), else ``None``."""
    first = spectra[0]
    return first if all(s is first for s in spectra) else None


def plan_loaded_meshes(model: LoadedModel, spectra: Sequence[ErrorSpectrum],
                       mc_config: MonteCarloConfig, *, stiffness: Sequence[MeshStiffness],
                       f_base_hz: float, orders: Sequence[int], force: ArrayLike,
                       input_dof: str, load_torque_nm: float,
                       backlash_m: Sequence[float | None],
                       outputs: OutputMap | None = None, control_variate: bool = True,
                       integrator_bias: LoadedBias | None = None,
                       errors: Sequence[MeshError | None] | None = None,
                       point: LoadedConfig | None = None) -> EnsemblePlan:
    """Check a loaded run of ``model`` and resolve it into a plan for :func:`gearmj.sim.kernel.simulate_group`.

    Parameters
    ----------
    model : Train or GearParams
        The description with every mesh's stiffness at its stiffness's cycle mean: a train
        (``stiffness_n_m`` of each mesh), or the packaged pair (``k_t``; ``c_t`` its mesh
        damping), compiled from its own MJCF.
    spectra : sequence of ErrorSpectrum
        Each mesh's error PSD (two-sided per rad/s; a zero level: no error), or an excitation
        that draws its own signal (``error_signal``, one mesh).
    mc_config : MonteCarloConfig
        Rollouts, duration, transient, timestep, integrator, threads, seed, chunking.
    stiffness : sequence of MeshStiffness
        Each mesh's ``k(t)``.
    f_base_hz : float
        Fundamental of the common period [Hz] (> 0).
    orders : sequence of int
        Stiffness cycles of each mesh per common period.
    force : array_like, shape (n,)
        Static load on the DOFs [N, N m].
    input_dof : str
        DOF whose rigid acceleration is measured (the input body's rotation).
    load_torque_nm : float
        Torque on the load body [N m] (reported).
    backlash_m : sequence of (float or None)
        Each mesh's gap [m] (``None``: no gap).
    outputs : OutputMap, optional
        Bearing and mesh forces streamed beside the DOFs.
    control_variate : bool
        Compute each rollout's control.
    integrator_bias : LoadedBias, optional
        The prediction already made for this step (by the step choice; otherwise computed
        here): every DOF's variance over the whole discrete orbit.
    errors : sequence of (MeshError or None), optional
        Each mesh's periodic error [m] over its stiffness cycle (e.g. the equivalent error of
        a geometry mesh's static TE, :meth:`GeometryMesh.mesh_error`), added to its random
        error; default none.
    point : LoadedConfig, optional
        The operating point these inputs were resolved from, when it was given as one
        (:func:`gearmj.sim.loaded.plan_loaded`); the run then reports it
        (:meth:`gearmj.sim.runs.LoadedRun.to_json`).

    Raises
    ------
    InputError
        For backlash with an implicit integrator, a step beyond the stability limit at the
        peak stiffnesses, a transient not shorter than the duration, or fewer than
        :data:`gearmj.sim.periodicbias.MIN_STEPS_PER_CYCLE` steps per cycle of the fastest mesh,
        or periodic errors that are not one per mesh.
    """
    cfg = mc_config
    tm, system, _ = compiled_loaded(model, cfg.timestep_s, cfg.integrator, False)
    n_mesh = system.n_mesh
    errors = check_periodic_errors(errors, n_mesh)
    stiffness, orders = tuple(stiffness), tuple(int(o) for o in orders)
    backlash_m = tuple(None if b is None else float(b) for b in backlash_m)
    if not len(stiffness) == len(orders) == len(backlash_m) == len(spectra) == n_mesh:
        raise ValueError("one stiffness, order, gap and spectrum per mesh")
    for b, name in zip(backlash_m, system.mesh_names):
        if b is not None and not (np.isfinite(b) and b >= 0):
            raise InputError(f"backlash_m {b!r} of mesh {name}: must be a number >= 0")
    gapped = any(b is not None for b in backlash_m)
    if gapped and cfg.integrator not in (Integrator.RK4, Integrator.EULER):
        raise InputError("--backlash needs --integrator RK4 or Euler (explicit mesh force)")
    limit = stability_limit_s(tm, peak_system(system, stiffness), cfg.integrator)
    if cfg.check_stability and cfg.timestep_s > limit:
        raise InputError(f"--timestep {cfg.timestep_s:g} s exceeds the stability limit "
                         f"{limit:.4g} s of {cfg.integrator.value} at the peak mesh stiffness")
    # always a rest start: the steady state of a parametrically excited train is not known in
    # closed form, so the default transient is the slowest mode's decay (mean stiffness); the
    # poles do not depend on which mesh drives: any one-mesh view has them all
    transient = (default_transient_s(system.for_mesh(0)) if cfg.transient_s is None
                 else cfg.transient_s)
    if transient >= cfg.duration_s:
        raise InputError(f"--duration {cfg.duration_s:g} s must exceed the transient "
                         f"{transient:.4g} s")
    cfg = dataclasses.replace(cfg, transient_s=float(transient), start=Start.REST)
    f_mesh = tuple(f_base_hz * o for o in orders)
    fastest = max(f_mesh)
    if fastest * cfg.timestep_s > 1.0 / MIN_STEPS_PER_CYCLE:
        raise InputError(f"mesh frequency {fastest:g} Hz needs at least {MIN_STEPS_PER_CYCLE} "
                         f"steps per mesh cycle; --timestep must be <= "
                         f"{1.0 / (MIN_STEPS_PER_CYCLE * fastest):.3g} s")
    F = np.asarray(force, float)
    x0, acc = static_equilibrium(system, F)
    if errors:  # start where the errors' mean forces -k_mean e_mean J hold the mesh as well
        e_mean = np.array([0.0 if e is None else e.fourier_coefficients(0)[0].real
                           for e in errors])
        x0 = static_equilibrium(system, F - (system.mesh_k * e_mean) @ system.mesh_J)[0]
    i_in = system.dofs.index(input_dof)
    if np.any(acc != 0.0):
        warnings.warn(f"the torques are not balanced through the ratios: the train "
                      f"accelerates at {acc[i_in]:.4g} rad/s^2 ({input_dof})", RuntimeWarning,
                      stacklevel=2)
    n_steps = int(round(cfg.duration_s / cfg.timestep_s))
    first_kept, block = window(cfg, n_steps)
    setup = LoadedSetup(point, F, x0, float(system.mesh_J[0] @ x0), f_mesh[0],
                        float(load_torque_nm), float(acc[i_in]),
                        control_variate=bool(control_variate), stiffness=stiffness,
                        mesh_frequencies_hz=f_mesh, backlash_m=backlash_m, input_dof=input_dof,
                        mesh_errors=errors, orders=orders, base_frequency_hz=float(f_base_hz),
                        mesh_names=tuple(system.mesh_names))
    bias = integrator_bias
    if bias is not None and bias.timestep_s != cfg.timestep_s:
        raise ValueError(f"integrator_bias is for {bias.timestep_s:g} s, the step is "
                         f"{cfg.timestep_s:g} s")
    shared = one_spectrum(spectra)
    if bias is None and shared is not None:
        try:
            bias = predict_loaded_bias(system, stiffness, f_base_hz, F, shared, cfg.integrator,
                                       cfg.timestep_s, orders=orders,
                                       implicit_damping=implicit_damping(tm, system,
                                                                         cfg.integrator),
                                       errors=errors)
        except InputError:  # no whole orbit of steps within reach: nothing to predict from
            bias = None
    return EnsemblePlan(spectra[0], cfg, model,
                        ForceModel.BACKLASH if gapped else ForceModel.TIME_VARYING,
                        system.dofs, n_steps, first_kept, block, setup, integrator_bias=bias,
                        mesh_spectra=tuple(spectra), outputs=outputs)


def predict_plan_bias(plan: EnsemblePlan, *, kept: bool = False,
                      outputs: bool = True) -> LoadedBias:
    """The predicted bias of every DOF (and, with ``outputs``, every output) of a loaded plan
    whose meshes share one spectrum.

    With ``kept`` the periodic part is that of the run's kept window (steps ``first_kept``
    to ``n_steps``); without, that of the whole discrete orbit (the plan's own prediction).

    Raises
    ------
    InputError
        Why it cannot be predicted: meshes with different spectra, or no whole orbit of
        steps within reach (:func:`gearmj.sim.periodicbias.orbit_period`).
    """
    cfg, ls = plan.config, plan.loaded
    shared = one_spectrum(plan.spectra)
    if shared is None:
        raise InputError("the meshes have different error spectra, for which the loaded "
                         "bias is not predicted")
    tm, system, _ = compiled_loaded(plan.description, cfg.timestep_s, cfg.integrator, False)
    return predict_loaded_bias(
        system, list(ls.stiffness), ls.base_frequency_hz, ls.static_force, shared,
        cfg.integrator, cfg.timestep_s, orders=ls.orders,
        outputs=plan.outputs if outputs else None,
        kept=(plan.first_kept, plan.n_steps) if kept else None,
        implicit_damping=implicit_damping(tm, system, cfg.integrator),
        errors=ls.mesh_errors or None)


def plan_bias(plan: EnsemblePlan, *, kept: bool) -> LoadedBias | None:
    """:func:`predict_plan_bias` of every DOF and output, ``None`` where it cannot be
    predicted."""
    try:
        return predict_plan_bias(plan, kept=kept)
    except InputError:
        return None
