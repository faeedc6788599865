"""Integrator bias of a loaded run, from the exact periodic orbit of the integrator's map.

A loaded run with no error is deterministic: after its transient it settles on the periodic
orbit of the integrator's one-step map, and its SD is that orbit's SD.  Each step ``j`` holds
every mesh stiffness at its average over the step (:func:`step_average`), so the step is a
linear map of the state ``z = [x, v]`` with constant matrices::

    z_{j+1} = P_j z_j + Q_j F_static,

``P_j, Q_j`` the one-step map (:func:`gearmj.sim.bias.map_increment`) of the system with
``K + sum_m (kbar_{m,j} - k_mean_m) J_m J_m^T``.  When ``p`` steps last exactly ``q`` mesh
periods (:func:`orbit_period`), the sequence of maps repeats after ``p`` steps, and the
discrete periodic orbit is the fixed point of their product::

    z_0 = (I - P_{p-1} ... P_0)^{-1} g,   g = the orbit of p steps started from 0.

Its variance over the ``p`` states against the variance of the exact continuous periodic
response (:func:`gearmj.analytic.lptv.response.lptv_response`: closed form for levels,
harmonic balance for a table) is the bias of the periodic part, with no truncation of any
harmonic: every line the stiffness puts on every mode is in the product.

The free rotation is a double eigenvalue 1 of every ``P_j`` that neither the mesh nor the
balanced load excites; the orbit is computed on the quotient by it (coordinates along the
M-orthogonal complement of the rigid mode), which is what the analytic side reports.  The
maps and their fixed point are :func:`gearmj.sim.periodicorbit.orbit_variance`.

Several meshes at their own frequencies (a train) share the common period ``1 / f_base``;
mesh ``m`` turns ``orders[m]`` times in it, and the orbit is over whole common periods.  Two
optional refinements serve a run's own figures: ``kept`` takes the variance over the run's
kept states of the orbit (a window of no whole number of common periods differs from the
orbit's variance, by a percent for a 56 ms common period in a 0.2 s window), and ``outputs``
adds the bearing and mesh forces, each by its mesh's force law at the state's time (over a
run's window, the sample's own time: :func:`gearmj.sim.periodicorbit.orbit_variance`).

A periodic mesh error ``e_m`` (a loaded static TE's equivalent error,
:mod:`gearmj.sim.periodicerror`) adds ``-(kbar_{m,j} e_m + c_m e_m') J_m`` to the load of step
``j``, sampled at the step's midpoint as the run samples it; the reference then is the exact
periodic response to load and error together.

With a random error the variance adds a random part.  Its bias is the linear guard's
(:func:`gearmj.sim.bias.predict_bias`, at the mean stiffness) and its weight the
constant-stiffness mean square; the two biases are combined in proportion to the two
variances.  The modulation of the random response by the stiffness is left out of that
part (it is a small share of the random variance at the loads of Table 1).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from fractions import Fraction

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.spectra import ErrorSpectrum
from gearmj.analytic.lptv.meshstiffness import MeshStiffness
from gearmj.analytic.lptv.response import lptv_response
from gearmj.analytic.lti.meansquare import mean_square
from gearmj.analytic.lti.outputs import OutputMap, output_mean_square
from gearmj.analytic.lti.system import LinearSystem

from gearmj.model.template import Integrator
from gearmj.sim.bias import IntegratorBias, RigidModeInseparable, predict_bias
from gearmj.sim.periodicerror import check_periodic_errors
from gearmj.sim.periodicorbit import orbit_variance

__all__ = ["LoadedBias", "step_average", "orbit_period", "predict_loaded_bias",
           "periodic_reference", "MAX_ORBIT_STEPS", "MIN_STEPS_PER_CYCLE"]

#: largest orbit (steps) that :func:`orbit_period` accepts
MAX_ORBIT_STEPS = 200_000
#: fewest steps per mesh cycle a loaded run takes
MIN_STEPS_PER_CYCLE = 20
#: accuracies asked in turn of the harmonic balance of a table's continuous reference (on
#: the SD); the first one reached is kept and reported as the reference's error
REFERENCE_RTOLS = (1e-7, 1e-6, 1e-5, 1e-4)
_MATCH = 1e-9  # |p h - q T| allowed, as a fraction of h


@dataclasses.dataclass(frozen=True, eq=False)
class LoadedBias(IntegratorBias):
    """Predicted relative bias of every DOF's variance in a loaded run.

    ``relative`` (the combined figure) and the fields of :class:`IntegratorBias` mean what
    they mean there, for the variance about the mean; ``quadrature_error`` is the
    reference's own error estimate (0 for the closed form of piecewise-constant stiffness).

    Attributes
    ----------
    periodic_relative : ndarray, shape (ndof,)
        Bias of the variance of the periodic response to the load [-].
    random_relative : ndarray, shape (ndof,)
        Bias of the variance of the random response to the error [-] (0 without error).
    periodic_variance : ndarray, shape (ndof,)
        Exact variance of the periodic part [m^2, rad^2].
    random_variance : ndarray, shape (ndof,)
        Mean square of the random part at the mean stiffness [m^2, rad^2].
    orbit_steps, orbit_cycles : int
        The discrete orbit: ``orbit_steps`` steps last ``orbit_cycles`` mesh periods.
    step_relative : ndarray or None
        Where ``relative`` is that of a run's kept window: the combined bias over the whole
        orbit, i.e. of the step alone.
    """

    periodic_relative: NDArray[np.float64]
    random_relative: NDArray[np.float64]
    periodic_variance: NDArray[np.float64]
    random_variance: NDArray[np.float64]
    orbit_steps: int
    orbit_cycles: int
    step_relative: NDArray[np.float64] | None = None

    def step_worst(self, names: Sequence[str] | None = None) -> float:
        """Largest ``|bias|`` of the step itself over ``names`` (default: all), i.e. over the
        whole orbit, without the finite window's share where ``relative`` includes it: what
        a step choice bounds."""
        r = self.relative if self.step_relative is None else self.step_relative
        pick = [self.dofs.index(n) for n in names] if names is not None else slice(None)
        return float(np.abs(np.asarray(r)[pick]).max())

    def to_json(self) -> dict:
        """The parts of the prediction, per DOF."""
        per = lambda a: dict(zip(self.dofs, map(float, a)))  # noqa: E731
        return {"combined": per(self.relative), "periodic": per(self.periodic_relative),
                "random": per(self.random_relative),
                "periodic_variance": per(self.periodic_variance),
                "random_variance": per(self.random_variance),
                "orbit_steps": self.orbit_steps, "orbit_mesh_periods": self.orbit_cycles,
                "reference_error": self.quadrature_error,
                "method": "exact periodic orbit of the integrator's one-step map against the "
                          "exact periodic response; random part: the linear guard at the "
                          "mean stiffness"}


def _cycle_integral(stiffness: MeshStiffness, phase: NDArray) -> NDArray:
    """``integral_0^phase k`` over one cycle, ``phase`` in ``[0, 1]`` [N/m x cycle]."""
    x, k = stiffness.phase, stiffness.k_n_per_m
    if stiffness.is_piecewise_constant:
        edges = np.append(x, 1.0)
        cum = np.concatenate([[0.0], np.cumsum(np.diff(edges) * k)])
        i = np.clip(np.searchsorted(edges, phase, side="right") - 1, 0, k.size - 1)
        return cum[i] + k[i] * (phase - edges[i])
    # periodic piecewise linear through the nodes, extended by one node on each side;
    # the antiderivative runs from xs[0] <= 0 and is shifted to vanish at phase 0
    xs = np.concatenate([[x[-1] - 1.0], x, [x[0] + 1.0]])
    ks = np.concatenate([[k[-1]], k, [k[0]]])
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (ks[1:] + ks[:-1]) * np.diff(xs))])

    def prim(ph: NDArray) -> NDArray:
        i = np.clip(np.searchsorted(xs, ph, side="right") - 1, 0, xs.size - 2)
        d = ph - xs[i]
        slope = (ks[i + 1] - ks[i]) / (xs[i + 1] - xs[i])
        return cum[i] + ks[i] * d + 0.5 * slope * d * d

    return prim(np.asarray(phase, float)) - prim(np.zeros(1))[0]


def step_average(stiffness: MeshStiffness, start_s: ArrayLike, timestep_s: float,
                 f_mesh_hz: float) -> NDArray[np.float64]:
    """Mean of ``k(t)`` over each step ``[t, t + h]`` [N/m], exact for levels and tables.

    Parameters
    ----------
    stiffness : MeshStiffness
        The mesh stiffness over one cycle.
    start_s : array_like
        Start time of each step [s].
    timestep_s : float
        Step ``h`` [s].
    f_mesh_hz : float
        Mesh frequency [Hz]; at 0 the stiffness stays at its value at phase 0.  The model's
        phase at ``t = 0`` (``stiffness.offset_cycles``) is honoured.
    """
    t = np.asarray(start_s, float)
    if float(np.ptp(stiffness.k_n_per_m)) == 0.0:  # constant: exactly its value
        return np.full(t.shape, stiffness.k_n_per_m[0])
    if f_mesh_hz == 0.0:
        return stiffness.k_of_phase(np.zeros_like(t))
    p0, p1 = t * f_mesh_hz, (t + timestep_s) * f_mesh_hz
    if stiffness.offset_cycles:  # the model's own phase at t = 0
        p0, p1 = p0 + stiffness.offset_cycles, p1 + stiffness.offset_cycles
    n0, n1 = np.floor(p0), np.floor(p1)
    r0, r1 = p0 - n0, p1 - n1
    whole = (n1 - n0) * stiffness.mean_n_per_m
    area = whole + _cycle_integral(stiffness, r1) - _cycle_integral(stiffness, r0)
    return area / (p1 - p0)


def orbit_period(timestep_s: float, f_mesh_hz: float) -> tuple[int, int]:
    """Smallest ``(p, q)`` with ``p`` steps lasting ``q`` mesh periods (to 1e-9 relative).

    Raises
    ------
    InputError
        If no ``p <= MAX_ORBIT_STEPS`` does.
    """
    ratio = 1.0 / (f_mesh_hz * timestep_s)  # steps per mesh period
    for q_max in (1, 10, 100, 1000, 10_000):
        fr = Fraction(ratio).limit_denominator(q_max)
        p, q = fr.numerator, fr.denominator
        if p <= MAX_ORBIT_STEPS and abs(p - q * ratio) <= _MATCH * max(p, 1) + 1e-12:
            return int(p), int(q)
    raise InputError(f"--timestep {timestep_s:g} s: no whole number of steps up to "
                     f"{MAX_ORBIT_STEPS} lasts a whole number of mesh periods "
                     f"({ratio:.9g} steps each), so the run's bias cannot be predicted; use "
                     f"a step that divides the mesh period, e.g. "
                     f"{1.0 / (f_mesh_hz * math.ceil(ratio)):.6g} s")


def periodic_reference(system: LinearSystem, stiffness: Sequence[MeshStiffness],
                       f_mesh_hz: float, force: NDArray, *,
                       orders: Sequence[int] | None = None,
                       outputs: OutputMap | None = None, errors=None):
    """The exact periodic response to the load and the periodic mesh ``errors`` (one
    :class:`~gearmj.analytic.lptv.mesherror.MeshError` or None per mesh; default none),
    as accurate as it converges.

    Closed form for levels; for a table the harmonic balance at the first of
    :data:`REFERENCE_RTOLS` that it reaches (``periodic.error_estimate`` says which).

    Raises
    ------
    InputError
        If even the last accuracy is not reached, or the analytic side refuses the inputs.
    """
    last = None
    for rtol in REFERENCE_RTOLS:
        try:
            return lptv_response(system, stiffness, None, f_mesh_hz=f_mesh_hz, force=force,
                                 rtol=rtol, orders=orders, outputs=outputs,
                                 errors=errors or None)
        except InputError as exc:
            if "harmonic balance" not in str(exc):
                raise
            last = exc
    raise last


def predict_loaded_bias(system: LinearSystem, stiffness: Sequence[MeshStiffness],
                        f_mesh_hz: float, force: ArrayLike, spectrum: ErrorSpectrum | None,
                        integrator: Integrator, timestep_s: float, *,
                        implicit_damping: NDArray | None = None,
                        reference=None, orders: Sequence[int] | None = None,
                        kept: tuple[int, int] | None = None,
                        outputs: OutputMap | None = None, errors=None) -> LoadedBias:
    """Predicted relative bias of every DOF's variance in a loaded run (module notes).

    Parameters
    ----------
    system : LinearSystem
        The simulated model with every mesh at its cycle-mean stiffness.
    stiffness : sequence of MeshStiffness
        ``k_m(t)`` of each mesh (``system.mesh_names`` order).
    f_mesh_hz : float
        Fundamental of the meshes' common period [Hz] (>= 0); mesh ``m`` turns at
        ``orders[m] f_mesh_hz``.
    force : array_like, shape (n,)
        Static load ``F_static`` [N, N m].
    spectrum : ErrorSpectrum or None
        Error PSD of every mesh (two-sided per rad/s); ``None`` or zero: no random part.
    integrator : Integrator
        MuJoCo integrator.
    timestep_s : float
        Step [s].
    implicit_damping : ndarray, optional
        As for :func:`gearmj.sim.bias.one_step_map` (required for Euler).
    reference : LptvResult, optional
        The exact periodic response at this operating point (computed when not given).
    orders : sequence of int, optional
        Stiffness cycles of each mesh per common period (default 1 each: one frequency).
    kept : (int, int), optional
        The run's kept states ``first, stop``: the periodic part's bias is then that of
        this window of the discrete orbit (a window of no whole number of common periods
        included) against the exact variance.  Default: the whole orbit.
    outputs : OutputMap, optional
        Outputs (bearing and mesh forces) predicted after the DOFs (``dofs`` then lists
        them too).  Their periodic part is predicted as the DOFs'; their random part's bias
        is not (0 is reported for it; the random part's weight is its exact mean square).
    errors : sequence of (MeshError or None), optional
        Each mesh's periodic error (a loaded static TE's equivalent error), in the run and
        in the reference (default none).

    Raises
    ------
    InputError
        For a step that lasts no whole number of steps per whole mesh periods
        (:func:`orbit_period`), or inputs the analytic side refuses.
    """
    h = float(timestep_s)
    F = np.asarray(force, float)
    n = system.n
    stiff = tuple(stiffness)
    orders = tuple(int(o) for o in orders) if orders is not None else (1,) * len(stiff)
    errors = check_periodic_errors(errors, len(stiff))
    varies = f_mesh_hz > 0 and (bool(errors) or
                                any(float(np.ptp(s.k_n_per_m)) > 0 for s in stiff))
    n_all = n + (len(outputs.names) if outputs is not None else 0)
    b_p, v_p, ref_err, p, q = np.zeros(n_all), np.zeros(n_all), 0.0, 1, 0
    b_orbit = np.zeros(n_all)
    if varies:
        p, q = orbit_period(h, f_mesh_hz)
        if reference is None:
            reference = periodic_reference(system, stiff, f_mesh_hz, F,
                                           orders=None if set(orders) == {1} else orders,
                                           outputs=outputs, errors=errors)
        v_p = reference.periodic_sd ** 2
        if outputs is not None:
            v_p = np.concatenate([v_p, reference.force_periodic_sd ** 2])
        ref_err = float(reference.periodic.error_estimate)
        start = np.arange(p) * h
        kbar = np.stack([step_average(s, start, h, f_mesh_hz * o)
                         for s, o in zip(stiff, orders)], axis=1)
        v_d = orbit_variance(system, stiff, kbar, f_mesh_hz, F, integrator, h,
                             implicit_damping, orders, kept, outputs, errors)
        with np.errstate(divide="ignore", invalid="ignore"):
            if kept is not None:
                v_orbit, v_d = v_d
                b_orbit = np.where(v_p > 0, v_orbit / v_p - 1.0, 0.0)
            b_p = np.where(v_p > 0, v_d / v_p - 1.0, 0.0)
    b_r, v_r = np.zeros(n_all), np.zeros(n_all)
    if spectrum is not None and not isinstance(spectrum, ErrorSpectrum):
        raise InputError("the random part's integrator bias is predicted for an error PSD "
                         "only")
    if spectrum is not None and spectrum.variance_m2 > 0:
        held = system
        if not varies:  # a still mesh keeps the stiffness of phase 0
            kk = np.array([s.k_of_phase(0.0) if f_mesh_hz == 0 else s.mean_n_per_m
                           for s in stiff], float).reshape(-1)
            K = system.K + np.einsum("m,mi,mj->ij", kk - system.mesh_k, system.mesh_J,
                                     system.mesh_J)
            held = LinearSystem(system.dofs, system.M, system.C, K, system.mesh_J, kk,
                                system.mesh_c, system.mesh_names)
        try:
            b_r[:n] = predict_bias(held, spectrum, integrator, h,
                                   implicit_damping=implicit_damping).relative
        except RigidModeInseparable:
            pass  # so small a step that the slowest mode barely moves: 0
        v_r[:n] = np.asarray(mean_square(held, spectrum).mean_square, float) \
            if held.n_mesh == 1 else _sum_meshes(held, spectrum)
        if outputs is not None:
            v_r[n:] = output_mean_square(held, outputs, spectrum).mean_square
    total = v_p + v_r
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(total > 0, (b_p * v_p + b_r * v_r) / total, 0.0)
        step_only = np.where(total > 0, (b_orbit * v_p + b_r * v_r) / total, 0.0)
    names = tuple(system.dofs) + (tuple(outputs.names) if outputs is not None else ())
    return LoadedBias(integrator, h, names, rel, ref_err, b_p, b_r, v_p, v_r, int(p), int(q),
                      step_relative=step_only if kept is not None else None)


def _sum_meshes(system: LinearSystem, spectrum: ErrorSpectrum) -> NDArray:
    """Mean square of independent errors with one spectrum on every mesh."""
    return np.sum([mean_square(system.for_mesh(m), spectrum).mean_square
                   for m in range(system.n_mesh)], axis=0)
