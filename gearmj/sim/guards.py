"""Guards of a Monte Carlo run: the bias check, the input rescaling, MuJoCo's warnings.

* :func:`check_bias` refuses a timestep whose predicted integrator bias
  (:mod:`gearmj.sim.bias`) is above the bound, for one error spectrum per mesh of any model
  (one spectrum for all: naming the step that would do).
* :func:`amplitude_scale` is the power of two by which a linear run divides its input, so
  that a large error never trips MuJoCo's divergence check.
* :class:`MujocoWarnings` keeps MuJoCo's warnings off stderr and ``MUJOCO_LOG.TXT`` during
  a run and reads the run's own warnings from its own data, and :func:`check_warnings`
  turns a divergence into :class:`SimulationDiverged` with a one-line diagnosis.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence

import mujoco
import numpy as np
from numpy.typing import NDArray

from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.spectra import ErrorSpectrum
from gearmj.analytic.lti.meansquare import mean_square
from gearmj.analytic.lti.system import LinearSystem

from gearmj.sim.bias import IntegratorBias, RigidModeInseparable, choose_timestep, predict_bias
from gearmj.model.template import Integrator

__all__ = ["SimulationDiverged", "MujocoWarnings", "check_warnings", "amplitude_scale",
           "check_bias", "LINEAR_HINT"]

_BAD = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
        mujoco.mjtWarning.mjWARN_BADQPOS)


class SimulationDiverged(RuntimeError):
    """A rollout became unstable or MuJoCo reset it (the message is one line)."""


class _Hook:
    """The one process-wide hook that keeps MuJoCo's warning texts off stderr and out of
    ``MUJOCO_LOG.TXT`` while any run is active.

    MuJoCo has a single warning hook for the whole process, called from the rollout's worker
    threads, and its text does not say which ``MjData`` it came from: the hook therefore
    keeps no texts at all.  Each run reads its own warnings from its own ``MjData``
    (:meth:`MujocoWarnings.record`).  The first run to start installs the hook, the last to
    stop puts the previous one back.
    """

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.users = 0
        self.previous = None

    @staticmethod
    def swallow(text: str) -> None:
        """Drop a warning text (its run reads the warning from its own data)."""


_HOOK = _Hook()

#: MuJoCo's words for the warnings that mean a divergence
_WHAT = {mujoco.mjtWarning.mjWARN_BADQACC: "QACC", mujoco.mjtWarning.mjWARN_BADQVEL: "QVEL",
         mujoco.mjtWarning.mjWARN_BADQPOS: "QPOS"}


class MujocoWarnings:
    """One run's MuJoCo warnings; :meth:`start` and :meth:`stop` bracket the run.

    While any run is active MuJoCo's texts are neither printed nor logged (one process-wide
    hook).  A run's :attr:`messages` come from its own ``MjData`` warning counters
    (:meth:`record`), never from the shared hook, so runs that overlap in one process (two
    threads) each see only their own warnings.
    """

    def __init__(self) -> None:
        self._active = False
        self._messages: list[str] = []

    @property
    def messages(self) -> list[str]:
        """This run's divergence warnings recorded so far, in MuJoCo's words."""
        return list(self._messages)

    def record(self, datas: list[mujoco.MjData]) -> list[str]:
        """Record the divergence warnings that ``datas`` (this run's) carry; return the new.

        The text is MuJoCo's own sentence, built from the data's warning type and its
        ``lastinfo`` (the DOF); MuJoCo resets a diverged state, so the time is not known.
        """
        new = []
        for d in datas:
            for w in _BAD:
                if d.warning[w].number:
                    new.append(f"Nan, Inf or huge value in {_WHAT[w]} at DOF "
                               f"{d.warning[w].lastinfo}. The simulation is unstable")
        new = [t for t in new if t not in self._messages]
        self._messages.extend(new)
        return new

    def start(self) -> "MujocoWarnings":
        with _HOOK.lock:
            if _HOOK.users == 0:
                _HOOK.previous = mujoco.get_mju_user_warning()
                mujoco.set_mju_user_warning(_HOOK.swallow)
            _HOOK.users += 1
            self._active = True
        return self

    def stop(self) -> None:
        with _HOOK.lock:
            if not self._active:
                return
            self._active = False
            _HOOK.users -= 1
            if _HOOK.users == 0:
                mujoco.set_mju_user_warning(_HOOK.previous)
                _HOOK.previous = None


#: why a linear run can still diverge: its input is rescaled (amplitude_scale)
LINEAR_HINT = ("the timestep is beyond the stability limit of this model (the size of the "
                "error cannot cause this: linear runs are rescaled)")


def check_warnings(datas: list[mujoco.MjData], seen: MujocoWarnings | None = None, *,
                    hint: str = LINEAR_HINT) -> None:
    """Raise :class:`SimulationDiverged` if any of ``datas`` carries a divergence warning.

    The message quotes the first such warning of these datas (recorded in ``seen`` when
    given), so it describes this run only.
    """
    texts = (seen if seen is not None else MujocoWarnings()).record(datas)
    if texts:
        raise SimulationDiverged(f"MuJoCo stopped the simulation ({texts[0]}): {hint}")


def amplitude_scale(spectrum: ErrorSpectrum, *, reference_sd_m: float = 1e-6) -> float:
    """Power of two ``a`` that brings the error SD to within a factor 1.5 of ``reference_sd_m``.

    The model is linear, so the ensemble simulates the error divided by ``a`` and multiplies
    every response figure back by ``a`` (``a^2`` for squares).  Scaling by a power of two is
    exact in binary floating point, so the numbers are the same as an unscaled run's, but
    MuJoCo never sees accelerations above its divergence threshold (1e10) merely because
    the input is large (an error SD of metres), nor underflows on a tiny one.
    """
    var = spectrum.variance_m2
    if not (np.isfinite(var) and var > 0):
        return 1.0
    return float(2.0 ** round(0.5 * np.log2(var) - np.log2(reference_sd_m)))


def check_bias(system: LinearSystem, spectra: "ErrorSpectrum | Sequence[ErrorSpectrum]",
               integrator: Integrator, timestep_s: float, *, bound: float | None,
               implicit: NDArray, stability_limit: float) -> IntegratorBias | None:
    """Predicted integrator bias at ``timestep_s``, refused above ``bound`` (``None``: never).

    Parameters
    ----------
    system : LinearSystem
        The model's matrices (any number of meshes).
    spectra : ErrorSpectrum or sequence of ErrorSpectrum
        The error PSD of every mesh (two-sided per rad/s), or one PSD that every mesh takes.
        One PSD for all meshes: :func:`gearmj.sim.bias.predict_bias` on the whole system
        (it sums independent meshes), with the largest step that meets the bound named when
        refused.  Different PSDs: each mesh's relative bias on its own one-mesh system,
        combined as ``sum_m ms_m (1 + b_m) / sum_m ms_m - 1`` with ``ms_m`` the exact mean
        square [m^2 or rad^2] that mesh causes (a mesh whose slowest mode barely moves at
        this step adds no bias).
    integrator : Integrator
    timestep_s : float
        The step [s].
    bound : float or None
        Largest allowed ``|relative bias|`` of any DOF's mean square; ``None``: no check.
    implicit : ndarray
        The implicit-damping matrix of the integrator (:func:`gearmj.sim.integrator.implicit_damping`).
    stability_limit : float
        The integrator's stability limit [s].

    Returns
    -------
    IntegratorBias or None
        ``None`` for a step beyond the stability limit or a band's Nyquist limit (refused
        elsewhere, or a study of divergence: nothing to predict).

    Raises
    ------
    InputError
        The bias exceeds the bound; with one PSD the message names the largest step
        ``timestep / k`` that meets it.
    """
    if isinstance(spectra, ErrorSpectrum):
        spectra = (spectra,)
    spectra = tuple(spectra)
    dt = timestep_s
    if dt > stability_limit or any(s.band_rad_s[1] >= np.pi / dt for s in spectra):
        return None  # refused elsewhere, or a study of divergence
    if any(s is not spectra[0] for s in spectra):
        return _combined_bias(system, spectra, integrator, dt, bound=bound, implicit=implicit)
    spectrum = spectra[0]
    try:
        bias = predict_bias(system, spectrum, integrator, dt, implicit_damping=implicit)
    except RigidModeInseparable:
        return None  # a step so small that even the slowest mode barely moves: no bias
    if bound is None or bias.worst <= bound:
        return bias
    name = integrator.value
    try:
        need = choose_timestep(system, spectrum, integrator, max_timestep_s=dt,
                               bound=bound, stability_limit_s=stability_limit,
                               implicit_damping=implicit).timestep_s
        advice = f"use --timestep {need:.3g} s or smaller"
    except InputError:
        advice = "no step down to 1/4096 of it does; use another integrator"
    raise InputError(
        f"--timestep {dt:g} s: the predicted {name} bias of the {bias.worst_dof} mean "
        f"square is {bias.relative[bias.dofs.index(bias.worst_dof)]:+.2g}, above the bound "
        f"{bound:g} for this error band; {advice} (or raise --bias-bound)")


def _combined_bias(system: LinearSystem, spectra: tuple[ErrorSpectrum, ...],
                   integrator: Integrator, dt: float, *, bound: float | None,
                   implicit: NDArray) -> IntegratorBias:
    """Each mesh's bias on its own, weighted by the exact mean square it causes."""
    exact, drift = np.zeros(system.n), np.zeros(system.n)
    for m, spec in enumerate(spectra):
        one = system.for_mesh(m)
        try:
            b = predict_bias(one, spec, integrator, dt, implicit_damping=implicit)
        except RigidModeInseparable:
            continue
        ms = mean_square(one, spec).mean_square
        exact += ms
        drift += ms * b.relative
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(exact > 0, drift / exact, 0.0)
    bias = IntegratorBias(integrator, dt, system.dofs, rel, float("nan"))
    if bound is not None and bias.worst > bound:
        raise InputError(f"--timestep {dt:g} s: the predicted {integrator.value} bias "
                         f"of the {bias.worst_dof} mean square is "
                         f"{rel[system.dofs.index(bias.worst_dof)]:+.2g}, above the bound "
                         f"{bound:g}; use a smaller --timestep (or raise --bias-bound)")
    return bias
