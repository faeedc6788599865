"""Intervals for ensemble mean squares that keep their coverage for short rollouts.

Why Student's t fails
---------------------
A rollout's time-averaged square ``X_r`` of a slowly decaying output has few effective
degrees of freedom, so its distribution is skewed to the right.  With a few rollouts the
sample mean is then usually a little low *and* the sample spread, which grows with the
values drawn, is usually small at the same time: Student's t interval misses low more often
than its level says (measured: 5.3 % low misses against 1.3 % high for 8 rollouts of 0.5 s on
theta_m, instead of 2.5 % each).

The exact distribution of a rollout
-----------------------------------
A realisation (:mod:`gearmj.sim.signals`) is a sum of lines ``A_k exp(i w_k t)`` with
``w_k = (k + u) dw`` and independent circular Gaussian ``A_k``, ``E |A_k|^2 = 4 S(w_k) dw``.
Over a window of whole signal periods the difference frequencies ``w_k - w_l`` are multiples
of ``dw``, so the lines are orthogonal and the time average of the square of a linear
output ``y`` with FRF ``G`` is

    X_r = sum_k |G(w_k)|^2 |A_k|^2 / 2 = sum_k lam_rk chi2_2,   lam_rk = |G(w_rk)|^2 S(w_rk) dw,

a generalised chi-square (the law of :mod:`gearmj.analytic.population.gchisq`, whose
CDF is evaluated here on the real line: :mod:`gearmj.sim.formlaw`).  Neglected: the
sum-frequency terms ``Re A_k A_l exp(i (w_k + w_l) t)``, which have zero mean, are
uncorrelated with the sum above and are of relative size ``1 / (2 pi (k + l))``; the coverage
test simulates the sampled sequences exactly (FFT), terms included.

Several meshes.  Every mesh of a rollout puts its lines on the first mesh's grid
(:func:`gearmj.sim.streams.mesh_realisations`) with its own independent amplitudes
``A_mk``, so line ``k`` of an output carries ``sum_m G_m(w_k) A_mk``, again circular
Gaussian, and

    X_r = sum_k |sum_m G_m(w_k) A_mk|^2 / 2 = sum_k lam_rk chi2_2,
    lam_rk = sum_m |G_m(w_rk)|^2 S_m(w_rk) dw

(:func:`mesh_line_weights`; bins that only some meshes' bands touch take only those).
Averaged over ``u`` each mesh's grid is uniform and the cross terms between meshes have
zero mean, so the ensemble mean square stays exactly the analytic one.

The pivot
---------
The ensemble mean ``M = (1/R) sum_r X_r`` is then ``gchisq(lam / R, 2)``.  If the response
spectrum has the model's shape with an unknown level, ``M / E M`` has that law scaled to
mean one, ``Q``, whatever the level: ``[M / q_0.975, M / q_0.025]`` covers ``E M`` with
probability 0.95 exactly.  Only the shape of ``|G|^2 S`` enters, from the analytic model, not
its level; the z score reported beside it is the normal quantile of ``P(Q <= M / m)`` for the
value ``m`` under test, so ``|z| <= 1.96`` exactly when ``m`` is inside the 95 % interval.

Per rollout the ``top`` largest weights are kept exactly and the rest are lumped into one
chi-square with the same mean and variance (Satterthwaite); the rest carry a few per cent of
the variance, where the central limit theorem already holds.

Elsewhere (windows not of whole periods, loaded runs, interrupted runs) Student's t is used,
with a warning when its skew error is not small: see :func:`gearmj.sim.stats.t_skew_warning`.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
from collections.abc import Sequence
from typing import Callable

import numpy as np
from numpy.typing import NDArray

from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.spectra import ErrorSpectrum
from gearmj.analytic.lti.frf import frequency_response, pole_residue_of
from gearmj.analytic.lti.outputs import OutputMap, output_frequency_response
from gearmj.analytic.lti.system import LinearSystem
from gearmj.sim.formlaw import QuadraticFormLaw, QuadraticFormLaws
from gearmj.sim.plan import MonteCarloRun
from gearmj.sim.signals import ErrorSignal, period_samples
from gearmj.sim.streams import mesh_realisations, realisation

__all__ = ["IntervalMethod", "RolloutForms", "RunForms", "rollout_forms", "stationary_forms",
           "mesh_line_weights", "modal_frf", "whole_periods",
           "pivot_interval", "pivot_z", "scale_pivot"]

class IntervalMethod(enum.Enum):
    """How an ensemble figure's interval was made (the JSON's ``ci_method`` values)."""

    STUDENT_T = "student_t"
    QUADRATIC_FORM = "quadratic_form"


@dataclasses.dataclass(frozen=True, eq=False)
class RolloutForms:
    """The law of the ensemble mean square of every output, as a generalised chi-square.

    Attributes
    ----------
    names : tuple of str
        Output names (columns of the run's statistics).
    lam : ndarray, shape (nout, W)
        Weights of ``Q`` (the ensemble mean square over its expectation; mean 1).
    nu : ndarray, shape (W,)
        Degrees of freedom of each weight (2 for a line, the lump's last).
    effective_dof : ndarray, shape (nout,)
        ``2 E^2 / Var`` of one rollout's mean square, averaged over rollouts.
    """

    names: tuple[str, ...]
    lam: NDArray[np.float64]
    nu: NDArray[np.float64]
    effective_dof: NDArray[np.float64]

    @functools.cached_property
    def laws(self) -> QuadraticFormLaws:
        """The CDF of each output's ``Q``, built on first use (``laws[i]``)."""
        return QuadraticFormLaws(self.lam, self.nu)


def _lump(lam: NDArray, top: int) -> tuple[NDArray, NDArray, NDArray]:
    """Largest ``top`` weights of each row of ``lam`` (nout, K), and each row's remainder's
    sum and sum of squares."""
    k = min(top, lam.shape[1])
    part = np.partition(lam, lam.shape[1] - k, axis=1)
    big = part[:, lam.shape[1] - k:]
    rest = part[:, :lam.shape[1] - k]
    return big, rest.sum(axis=1), (rest ** 2).sum(axis=1)


def rollout_forms(names: tuple[str, ...],
                  line_weights: Callable[[int], NDArray[np.float64]], rollouts: int, *,
                  top: int = 64) -> RolloutForms:
    """Assemble the law of the ensemble mean square from each rollout's line weights.

    Parameters
    ----------
    names : tuple of str
        Output names.
    line_weights : callable
        ``line_weights(r)`` returns ``lam_rk = |G(w_rk)|^2 S(w_rk) dw`` of rollout ``r``,
        shape (K_r, nout) [SI^2], each weight carrying a chi-square with 2 dof.
    rollouts : int
        Number of rollouts ``R``.
    top : int
        Weights kept exactly per rollout.  On 8 rollouts of 0.5 s of the Table 1 pair (band
        0-12 kHz) the 95 % bounds with 64 agree with 1024 to 3e-5 (relative).
    """
    bigs, s1, s2, nus = [], 0.0, 0.0, []
    for r in range(rollouts):
        lam = np.asarray(line_weights(r), float).T  # (nout, K)
        e = 2.0 * lam.sum(axis=1)
        v = 4.0 * (lam ** 2).sum(axis=1)
        nus.append(2.0 * e ** 2 / np.where(v > 0, v, np.inf))
        big, a, b = _lump(lam, top)
        bigs.append(big)
        s1, s2 = s1 + a, s2 + b
    big = np.concatenate(bigs, axis=1)
    s1, s2 = np.broadcast_to(s1, (big.shape[0],)), np.broadcast_to(s2, (big.shape[0],))
    # the remainder: one chi-square with the same mean (2 s1) and variance (4 s2)
    lam_l = np.where(s1 > 0, s2 / np.where(s1 > 0, s1, 1.0), 0.0)
    nu_l = np.where(s2 > 0, 2.0 * s1 ** 2 / np.where(s2 > 0, s2, 1.0), 1.0)
    # each output's lump in a column of its own (zero weight for the other outputs)
    lump = np.diag(lam_l)
    lam = np.concatenate([big, lump], axis=1)
    nu = np.concatenate([np.full(big.shape[1], 2.0), nu_l])
    lam = lam / (lam @ nu)[:, None]
    return RolloutForms(tuple(names), lam, nu, np.mean(nus, axis=0))


def modal_frf(system: LinearSystem) -> Callable[[NDArray], NDArray[np.complex128]]:
    """``w -> H(w)`` (shape (nw, ndof)) of a one-mesh system, by its pole-residue form.

    The eigen-decomposition is done once, so each call costs ``O(nw x poles)``; when the
    eigenvectors are ill-conditioned (cond > 1e8) the direct solve of
    :func:`gearmj.analytic.lti.frf.frequency_response` is used instead.
    """
    pr = pole_residue_of(system)
    if not pr.condition[0] < 1e8:
        return lambda w: frequency_response(system, w).H
    lam, g, d = pr.poles[0], pr.residues[0], pr.direct[0]

    gr, gi = np.ascontiguousarray(g.T.real), np.ascontiguousarray(g.T.imag)

    def frf(w: NDArray) -> NDArray[np.complex128]:
        a = 1.0 / (1j * np.asarray(w, float)[:, None] - lam[None, :])
        ar, ai = a.real.copy(), a.imag.copy()   # four real products: much faster than one
        return d[None, :] + (ar @ gr - ai @ gi) + 1j * (ar @ gi + ai @ gr)  # complex one

    return frf


def whole_periods(run: MonteCarloRun) -> bool:
    """True when every rollout's kept window is a whole number of signal periods."""
    cfg = run.config
    n = period_samples(cfg.timestep_s, cfg.period_s)
    return run.stats.samples % n == 0


@dataclasses.dataclass(frozen=True, eq=False)
class RunForms:
    """The quadratic-form laws of a run's DOFs and forces, or why there are none.

    Attributes
    ----------
    dofs, forces : RolloutForms or None
        Laws of the ensemble mean squares (``None`` where the quadratic form does not apply).
    reason : str
        Why it does not apply (empty when it does).
    """

    dofs: RolloutForms | None
    forces: RolloutForms | None
    reason: str


def mesh_line_weights(signals: Sequence[ErrorSignal], spectra: Sequence[ErrorSpectrum],
                      responses: Sequence[Callable[[NDArray], NDArray]]) -> NDArray[np.float64]:
    """The weights of one rollout's mean square when every mesh's lines share one grid.

    Mesh ``m``'s lines sit at ``w_k = (k + u) dw`` with the same ``u`` and ``dw`` for every
    mesh (:func:`gearmj.sim.streams.mesh_realisations`), so an output's line ``k`` carries
    ``sum_m G_m(w_k) A_mk``: circular Gaussian (independent meshes) with
    ``E |.|^2 = 4 sum_m |G_m(w_k)|^2 S_m(w_k) dw``.  Its time-averaged square over whole
    periods is one chi-square with 2 dof of weight ``lam_k = sum_m |G_m(w_k)|^2 S_m(w_k) dw``.

    Parameters
    ----------
    signals : sequence of ErrorSignal
        The rollout's signal of every mesh (one shift and one bin width for all).
    spectra : sequence of ErrorSpectrum
        The spectrum each signal was drawn from (two-sided per rad/s).
    responses : sequence of callable
        ``responses[m](w)``: the FRF of every output to mesh ``m``'s error, shape (nw, nout)
        [unit per m].

    Returns
    -------
    ndarray, shape (K, nout)
        ``lam_k`` of every bin that holds a line of some mesh [unit^2], by increasing ``k``.

    Raises
    ------
    ValueError
        When the signals do not share one line grid (their lines would not be orthogonal),
        or none has a line.
    """
    u, dw = signals[0].shift, signals[0].dw_rad_s
    if any(s.shift != u or s.dw_rad_s != dw for s in signals):
        raise ValueError("the meshes' lines are not on one grid (different shifts or bins)")
    ks = [np.rint(s.line_omega_rad_s / dw - u).astype(np.int64) for s in signals]
    bins = np.unique(np.concatenate(ks))
    lam = None
    for k, sig, spec, frf in zip(ks, signals, spectra, responses):
        w = sig.line_omega_rad_s
        if w.size == 0:
            continue
        part = np.abs(frf(w)) ** 2 * (spec.S(w) * dw)[:, None]
        if lam is None:
            lam = np.zeros((bins.size, part.shape[1]))
        lam[np.searchsorted(bins, k)] += part   # a mesh holds each bin once
    if lam is None:
        raise ValueError("no mesh has a line in its band")
    return lam


def stationary_forms(system: LinearSystem,
                     spectrum: ErrorSpectrum | Sequence[ErrorSpectrum], run: MonteCarloRun, *,
                     outputs: OutputMap | None = None) -> RunForms:
    """The laws of the ensemble mean squares of a stationary run's DOFs and forces.

    Parameters
    ----------
    system : LinearSystem
        The model the run simulated (its DOFs include the run's, by name), any mesh count.
    spectrum : ErrorSpectrum or sequence of ErrorSpectrum
        The error spectrum the pair's run drew its realisations from
        (:func:`gearmj.sim.streams.realisation`), or one spectrum per mesh for a train's run
        (:func:`gearmj.sim.streams.mesh_realisations`, every mesh on the first mesh's grid).
    run : MonteCarloRun
        The finished run (its configuration and seed regenerate each rollout's line grid).
    outputs : OutputMap, optional
        The force outputs streamed beside the DOFs (``run.forces``, same order).

    Returns
    -------
    RunForms

    Raises
    ------
    InputError
        When the number of spectra is not the model's number of meshes.
    """
    if run.interrupted or run.completed != run.config.rollouts:
        return RunForms(None, None, "the run was interrupted")
    if not whole_periods(run):
        return RunForms(None, None, "the kept window is not a whole number of signal periods: "
                        f"{run.stats.samples} samples, period {run.config.period_s:g} s")
    cfg = run.config
    if isinstance(spectrum, Sequence):
        spectra = tuple(spectrum)
        if len(spectra) != system.n_mesh:
            raise InputError(f"{len(spectra)} error spectra for a model with "
                             f"{system.n_mesh} meshes")

        def signals(r: int) -> tuple[ErrorSignal, ...]:
            return mesh_realisations(spectra, seed=cfg.seed, index=r,
                                     timestep_s=cfg.timestep_s, period_s=cfg.period_s)
    else:
        if system.n_mesh != 1:
            raise InputError(f"one error spectrum for a model with {system.n_mesh} meshes: "
                             "give one per mesh")
        spectra = (spectrum,)

        def signals(r: int) -> tuple[ErrorSignal, ...]:
            return (realisation(spectrum, cfg, r),)

    cols = [system.dofs.index(d) for d in run.dofs]
    meshes = range(system.n_mesh)
    dof_frf = [_columns(modal_frf(system.for_mesh(m)), cols) for m in meshes]
    force_frf = [functools.partial(output_frequency_response, system, outputs, mesh=m)
                 for m in meshes]
    cache: dict[int, tuple[ErrorSignal, ...]] = {}

    def drawn(r: int) -> tuple[ErrorSignal, ...]:
        if r not in cache:
            cache.clear()
            cache[r] = signals(r)
        return cache[r]

    def weights(responses) -> Callable[[int], NDArray]:
        if len(spectra) == 1:   # the pair's weights, line by line as drawn
            def one(r: int) -> NDArray:
                (sig,) = drawn(r)
                w = sig.line_omega_rad_s
                return np.abs(responses[0](w)) ** 2 * (spectra[0].S(w) * sig.dw_rad_s)[:, None]
            return one
        return lambda r: mesh_line_weights(drawn(r), spectra, responses)

    R = run.completed
    dof = rollout_forms(run.dofs, weights(dof_frf), R)
    force = None
    if outputs is not None and run.forces and tuple(outputs.names) == tuple(run.forces):
        force = rollout_forms(tuple(outputs.names), weights(force_frf), R)
    return RunForms(dof, force, "")


def _columns(frf: Callable[[NDArray], NDArray], cols: list[int]) -> Callable[[NDArray], NDArray]:
    """``w -> frf(w)[:, cols]``."""
    return lambda w: frf(w)[:, cols]


def pivot_interval(forms: RolloutForms, value: NDArray, *,
                   level: float = 0.95) -> tuple[NDArray, NDArray]:
    """Exact interval of the expected mean square from the observed ensemble mean square.

    Parameters
    ----------
    forms : RolloutForms
        The law of the ensemble mean square over its expectation.
    value : ndarray, shape (nout,)
        Observed ensemble mean squares [SI^2].
    level : float
        Coverage probability.

    Returns
    -------
    lo, hi : ndarray, shape (nout,)
        ``value / q_hi`` and ``value / q_lo`` [SI^2].
    """
    a = 0.5 * (1.0 - level)
    v = np.asarray(value, float)
    laws = forms.laws
    q_hi = np.array([law.quantile(1.0 - a) for law in laws])
    q_lo = np.array([law.quantile(a) for law in laws])
    return v / q_hi, v / q_lo


def pivot_z(forms: RolloutForms, value: NDArray, expected: NDArray) -> NDArray:
    """``Phi^-1(P(Q <= value / expected))`` per output: a z score with exact coverage.

    ``|z| <= Phi^-1(0.975)`` exactly when ``expected`` lies inside :func:`pivot_interval`.
    """
    from scipy import stats as _st  # imported here: scipy.stats is slow to import

    x = np.asarray(value, float) / np.asarray(expected, float)
    p = np.array([law.cdf(float(xi)) for law, xi in zip(forms.laws, x)])
    return _st.norm.ppf(np.clip(p, 1e-300, 1.0 - 1e-16))


def scale_pivot(lam: NDArray, nu: NDArray, mean_squares: NDArray, *,
                level: float = 0.95) -> tuple[float, float, float]:
    """Exact interval for the scale ``s`` of i.i.d. samples ``s Q0``, ``Q0 = sum lam chi2(nu)``.

    The sum of ``n`` independent copies of ``Q0`` is ``sum lam chi2(n nu)``, so the sample
    mean ``M`` over ``E Q0`` has a known law ``Q`` with mean 1 for any ``s``, and
    ``[M / (E Q0 q_hi), M / (E Q0 q_lo)]`` covers ``s`` with probability ``level``.

    Parameters
    ----------
    lam, nu : ndarray, shape (W,)
        Weights [SI^2] and degrees of freedom of one sample's law at ``s = 1``.
    mean_squares : ndarray, shape (n,)
        The samples [SI^2].
    level : float
        Coverage probability.

    Returns
    -------
    s_lo, s_hi : float
        The interval of the scale (1 is the law as given).
    z : float
        ``Phi^-1(P(Q <= M / E Q0))``: the exact score of ``s = 1``.
    """
    from scipy import stats as _st  # imported here: scipy.stats is slow to import

    x = np.asarray(mean_squares, float)
    lam, nu = np.asarray(lam, float), np.asarray(nu, float)
    e0 = float(lam @ nu)
    law = QuadraticFormLaw(lam / (x.size * e0), nu * x.size)
    a = 0.5 * (1.0 - level)
    ratio = float(x.mean()) / e0
    return (ratio / law.quantile(1.0 - a), ratio / law.quantile(a),
            float(_st.norm.ppf(np.clip(law.cdf(ratio), 1e-300, 1.0 - 1e-16))))
