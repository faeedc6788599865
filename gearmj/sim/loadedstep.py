"""The timestep of a loaded run: the largest ``T / N`` whose predicted bias meets a bound.

The prediction is :func:`gearmj.sim.periodicbias.predict_loaded_bias`.
:func:`choose_loaded_timestep` searches the step for any model and meshes (the one step
choice); :func:`loaded_model_step` resolves a loaded model (the system at the stiffness means,
its stability limit at the peak stiffnesses and its implicit damping) into it, and
:func:`loaded_timestep` does so for an operating point of the packaged pair given as a
:class:`gearmj.sim.config.LoadedConfig` (:func:`gearmj.sim.loaded.resolve_point`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gearmj.analytic.description.params import GearParams
from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.spectra import ErrorSpectrum
from gearmj.analytic.lptv.meshstiffness import MeshStiffness
from gearmj.analytic.lti.system import LinearSystem

from gearmj.model.template import Integrator
from gearmj.sim.bias import DEFAULT_BIAS_BOUND, TimestepChoice
from gearmj.sim.config import LoadedConfig
from gearmj.sim.integrator import DEFAULT_TIMESTEP_S, implicit_damping, stability_limit_s
from gearmj.sim.loaded import resolve_point
from gearmj.sim.loadedmeshes import LoadedModel, peak_system
from gearmj.sim.periodicbias import (MIN_STEPS_PER_CYCLE, LoadedBias, periodic_reference,
                                     predict_loaded_bias)
from gearmj.sim.strategies import compiled_loaded

__all__ = ["loaded_timestep", "loaded_model_step", "choose_loaded_timestep"]


def loaded_model_step(model: LoadedModel, spectrum: ErrorSpectrum | None,
                      integrator: Integrator, *, stiffness: Sequence[MeshStiffness],
                      f_base_hz: float, force: ArrayLike, orders: Sequence[int] | None = None,
                      errors=None, bound: float = DEFAULT_BIAS_BOUND,
                      max_timestep_s: float = DEFAULT_TIMESTEP_S) -> TimestepChoice:
    """The largest step ``T / N`` whose predicted loaded-run bias meets ``bound`` on ``model``.

    The model (a train, or the packaged pair's parameters, with every mesh at its cycle
    mean, as :func:`gearmj.sim.loadedmeshes.plan_loaded_meshes` takes it) gives the system,
    the stability limit at the peak stiffnesses and the implicit damping of
    :func:`choose_loaded_timestep`; the other arguments are that function's.

    Raises
    ------
    InputError
        As :func:`choose_loaded_timestep`.
    """
    tm, system, _ = compiled_loaded(model, max_timestep_s, integrator, False)
    return choose_loaded_timestep(
        system, stiffness, f_base_hz, force, spectrum, integrator,
        max_timestep_s=max_timestep_s, bound=bound,
        stability_limit_s=stability_limit_s(tm, peak_system(system, stiffness), integrator),
        implicit_damping=implicit_damping(tm, system, integrator), orders=orders,
        errors=errors)


def loaded_timestep(spectrum: ErrorSpectrum | None, loaded_config: LoadedConfig,
                    integrator: Integrator, *, params: GearParams | None = None,
                    bound: float = DEFAULT_BIAS_BOUND,
                    max_timestep_s: float = DEFAULT_TIMESTEP_S) -> TimestepChoice:
    """The largest step ``T_mesh / N`` whose predicted loaded-run bias meets ``bound``, for
    the packaged pair at ``loaded_config`` (:func:`loaded_model_step`).

    Parameters
    ----------
    spectrum : ErrorSpectrum or None
        Error PSD (two-sided per rad/s); ``None``: no error.
    loaded_config : LoadedConfig
        Stiffness, speed, torques (mesh damping as :func:`gearmj.sim.loaded.resolve_point`
        resolves it).
    integrator : Integrator
        MuJoCo integrator.
    params : GearParams, optional
        Parameters to start from (Table 1 by default).
    bound : float
        Bound on every DOF's ``|relative bias|`` of the variance [-].
    max_timestep_s : float
        Largest step considered [s]; the stability limit at the peak stiffness caps it too.

    Raises
    ------
    InputError
        No step meets the bound (:func:`choose_loaded_timestep`), or the bias cannot be
        predicted at all.
    """
    p, inputs = resolve_point(loaded_config, params)
    return loaded_model_step(p, spectrum, integrator, stiffness=inputs["stiffness"],
                             f_base_hz=inputs["f_base_hz"], force=inputs["force"],
                             orders=inputs["orders"], bound=bound,
                             max_timestep_s=max_timestep_s)


def choose_loaded_timestep(system: LinearSystem, stiffness: Sequence[MeshStiffness],
                           f_mesh_hz: float, force: ArrayLike, spectrum: ErrorSpectrum | None,
                           integrator: Integrator, *, max_timestep_s: float,
                           bound: float = DEFAULT_BIAS_BOUND,
                           stability_limit_s: float = np.inf,
                           implicit_damping: NDArray | None = None,
                           max_steps_per_cycle: int = 20_000,
                           orders: Sequence[int] | None = None,
                           errors=None) -> TimestepChoice:
    """Largest step ``T / N`` (whole ``N``, ``T`` the common period) meeting ``bound`` on every DOF.

    ``f_mesh_hz`` is the fundamental of the common period and mesh ``m`` turns ``orders[m]``
    times in it (default 1 each, the pair's one mesh); every candidate step is a whole
    fraction of the common period, so the run's sequence of step stiffnesses repeats and its
    discrete orbit exists.  The fastest mesh must get :data:`MIN_STEPS_PER_CYCLE` steps.

    ``N`` starts at the fewest steps per cycle that keep the step within ``max_timestep_s``
    and the stability limit (a mesh period shorter than :data:`MIN_STEPS_PER_CYCLE` steps of
    ``max_timestep_s`` is refused, as :func:`gearmj.sim.loadedmeshes.plan_loaded_meshes` refuses
    it), grows by a quarter at a time until
    the bound holds, then is bisected back between the last step that failed and the first
    that held (the bias is not monotone in ``N``; every step returned was checked).  With a
    constant or still mesh the step is ``max_timestep_s / k`` as for the linear guard.
    ``errors`` (one periodic mesh error or None per mesh) enter every prediction as they
    enter the run (:func:`gearmj.sim.periodicbias.predict_loaded_bias`).

    Raises
    ------
    InputError
        A bad bound, a mesh period shorter than :data:`MIN_STEPS_PER_CYCLE` steps of
        ``max_timestep_s``, or no ``N`` up to ``max_steps_per_cycle`` meets the bound.
    """
    if not (np.isfinite(bound) and bound > 0):
        raise InputError(f"--bias-bound {bound!r}: must be > 0")
    stiff = tuple(stiffness)
    orders = tuple(int(o) for o in orders) if orders is not None else (1,) * len(stiff)
    fastest = max(orders)
    varies = f_mesh_hz > 0 and (any(float(np.ptp(s.k_n_per_m)) > 0 for s in stiff)
                                or any(e is not None for e in (errors or ())))
    h_max = min(max_timestep_s, stability_limit_s)
    if not varies:
        cands = lambda k: max_timestep_s / k  # noqa: E731
        k0 = max(1, math.ceil(max_timestep_s / h_max * (1 - 1e-12)))
    else:
        T = 1.0 / f_mesh_hz
        if T / fastest < MIN_STEPS_PER_CYCLE * max_timestep_s * (1 - 1e-12):
            raise InputError(f"mesh frequency {f_mesh_hz * fastest:g} Hz needs at least "
                             f"{MIN_STEPS_PER_CYCLE} steps per mesh cycle of the "
                             f"{max_timestep_s:g} s default step: give --timestep T_mesh / N "
                             f"<= {T / fastest / MIN_STEPS_PER_CYCLE:.3g} s yourself")
        cands = lambda k: T / k  # noqa: E731
        k0 = max(MIN_STEPS_PER_CYCLE * fastest, math.ceil(T / h_max * (1 - 1e-12)))
        if T / k0 > h_max * (1 + 1e-12):
            k0 += 1
    reference = None
    if varies:
        reference = periodic_reference(system, stiff, f_mesh_hz, np.asarray(force, float),
                                       orders=None if fastest == 1 else orders,
                                       errors=errors)
    cache: dict[int, LoadedBias] = {}

    def ok(k: int) -> bool:
        if k not in cache:
            cache[k] = predict_loaded_bias(system, stiff, f_mesh_hz, force, spectrum,
                                           integrator, cands(k),
                                           implicit_damping=implicit_damping,
                                           reference=reference, orders=orders,
                                           errors=errors)
        return cache[k].worst <= bound

    k, bad = k0, None
    while not ok(k):
        if k >= max_steps_per_cycle * fastest:
            b = cache[k]
            raise InputError(f"no timestep down to {cands(k):.3g} s keeps the predicted "
                             f"{integrator.value} bias of the loaded run within {bound:g} "
                             f"({b.worst_dof}: {b.worst:.2g})")
        bad, k = k, min(max(k + 1, math.ceil(1.25 * k)), max_steps_per_cycle * fastest)
    good = k
    while bad is not None and good - bad > 1:
        mid = (good + bad) // 2
        good, bad = (mid, bad) if ok(mid) else (good, mid)
    return TimestepChoice(cands(good), cache[good], float(bound))
