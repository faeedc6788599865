"""Control variate for the loaded Monte Carlo: the mean-stiffness model's exact response.

What is estimated.  The loaded response is the periodic motion under the load (static
transmission error) plus a random part driven by the error.  The figure a loaded run reports
is the SD of each DOF about the rollout's own mean: per rollout ``Y_i`` is the variance of the
kept samples about their mean, and the ensemble figure is ``sqrt(E[Y])``.  The periodic part
is the same in every rollout (``k(t)`` starts at the same phase), so nearly all of the scatter
of ``Y_i`` comes from the random part.

The control.  For the same rollout, ``X_i`` is the same statistic (variance about the mean of
the same kept samples ``t_m = t_0 + m dt``) of the *exact* steady response of the
constant-stiffness model (``k_mean``, same ``c_t``) to the same error lines
``e = Re sum_k A_k exp(i w_k t)``.  With ``c_k = H(w_k) A_k`` and the discrete window average
``a(v) = mean_m exp(i v t_m) = exp(i v t_c) sin(n v dt / 2) / (n sin(v dt / 2))``::

    mean  = Re sum_k c_k a(w_k)
    msq   = 1/2 Re sum_{k,l} (c_k conj(c_l) a(w_k - w_l) + c_k c_l a(w_k + w_l))
    X     = msq - mean^2

Its mean is known exactly.  Given the rollout's line grid (the random shift ``u``), the
amplitudes are independent complex Gaussians with ``E|A_k|^2 = 4 S(w_k) dw`` and
``E A_k^2 = 0``, so::

    m_i = E[X_i | u_i] = 1/2 sum_k E|A_k|^2 |H(w_k)|^2 (1 - |a(w_k)|^2)

(the ``|a|^2`` term is the window-mean removal).  The control used is ``Z_i = X_i - m_i``,
whose mean is exactly zero, unconditionally too.

The estimator (regression estimator, conditional on the controls).  With ``R`` rollouts,
``b = S_zy / S_zz``::

    Y_cv = mean(Y) - b mean(Z)
    s^2  = sum_i (Y_i - mean(Y) - b (Z_i - mean(Z)))^2 / (R - 2)
    Var(Y_cv) = s^2 (1 / R + mean(Z)^2 / S_zz)

This is the variance of a least-squares line's prediction at ``Z = 0``; the estimated slope
costs one degree of freedom, so the 95 % interval is ``Y_cv +- t_{R-2} sqrt(Var)``.  It is exact
when ``Y`` given ``Z`` is linear with normal residuals, and otherwise correct to first order in
``1/R``; the bias of ``Y_cv`` from the estimated slope is ``O(1/R)`` as well.  The SD interval
is the square root of the variance interval.  ``variance_reduction`` is the plain estimate's
squared standard error ``s_Y^2 / R`` over ``Var(Y_cv)``: the factor by which the plain estimate
would need more rollouts for the same interval.  ``rho`` is the sample correlation of ``Y`` and
``Z``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from gearmj.analytic.errors import InputError
from gearmj.analytic.lti.frf import frequency_response
from gearmj.analytic.excitation.spectra import ErrorSpectrum
from gearmj.analytic.lti.system import LinearSystem

from gearmj.io.output import jsonable
from gearmj.sim.signals import ErrorSignal
from gearmj.sim.stats import EnsembleFigure

__all__ = ["control_json", "window_average", "window_control", "ControlledFigure", "regression_estimate",
           "METHOD"]

METHOD = ("regression estimator on the window variance about each rollout's mean; control: "
          "the same statistic of the exact constant-stiffness steady response to the same "
          "error lines, minus its exact conditional mean; Student t with R - 2 degrees of "
          "freedom")


def window_average(nu_rad_s: NDArray, t0_s: float, timestep_s: float, n: int) -> NDArray:
    """``mean_m exp(i nu t_m)`` over ``t_m = t0 + m dt``, ``m = 0 .. n-1`` (closed form).

    Parameters
    ----------
    nu_rad_s : ndarray
        Angular frequencies [rad/s], any shape.
    t0_s : float
        First sample time [s].
    timestep_s : float
        Sample spacing [s].
    n : int
        Number of samples (>= 1).
    """
    nu = np.asarray(nu_rad_s, float)
    th = 0.5 * nu * timestep_s
    s = np.sin(th)
    small = np.abs(s) < 1e-300
    ratio = np.where(small, 1.0, np.sin(n * th) / (n * np.where(small, 1.0, s)))
    t_c = t0_s + 0.5 * (n - 1) * timestep_s
    return np.exp(1j * nu * t_c) * ratio


def _window_variance(w: NDArray, c: NDArray, a1: NDArray, t0_s: float, timestep_s: float,
                     n: int) -> NDArray:
    """Window variance about the window mean of ``sum_k Re(c_k exp(i w_k t))`` per DOF.

    ``c`` has shape (K, ndof) (complex line amplitudes of every DOF), ``a1`` is
    ``window_average(w, ...)``; the square's window mean takes the difference and sum
    frequencies of every pair of lines.
    """
    dminus = window_average(w[:, None] - w[None, :], t0_s, timestep_s, n)
    dplus = window_average(w[:, None] + w[None, :], t0_s, timestep_s, n)
    mean = np.real(a1 @ c)
    msq = 0.5 * np.real(np.einsum("kj,kl,lj->j", c, dminus, np.conj(c))
                        + np.einsum("kj,kl,lj->j", c, dplus, c))
    return msq - mean ** 2


def window_control(system: LinearSystem, signals: Sequence[ErrorSignal],
                   spectra: Sequence[ErrorSpectrum], t0_s: float, timestep_s: float,
                   n: int) -> tuple[NDArray, NDArray]:
    """The control of one rollout: ``X`` and its exact conditional mean ``m``, per DOF, for
    any number of meshes (independent errors).

    The constant-stiffness response is the sum of every mesh's lines through that mesh's
    transfer function, so ``X`` is the window variance about the window mean of all lines
    together (the cross terms between meshes included); its expectation given the line grids
    adds the meshes' own expectations, since lines of independent phase do not correlate.

    Parameters
    ----------
    system : LinearSystem
        The constant-stiffness model (mean stiffness, the run's ``c_t``) with
        ``len(signals)`` meshes.
    signals : sequence of ErrorSignal
        The rollout's error lines of each mesh (``system.mesh_names`` order).
    spectra : sequence of ErrorSpectrum
        The spectrum each mesh's lines were drawn from (two-sided per rad/s).
    t0_s : float
        Time of the first kept sample [s].
    timestep_s : float
        Sample spacing [s].
    n : int
        Kept samples.

    Returns
    -------
    X, m : ndarray, shape (ndof,)
        Window variance of the steady response [SI^2] and its expectation given the
        rollout's line grids.
    """
    ws, cs, ms = [], [], []
    for i, (sig, spec) in enumerate(zip(signals, spectra)):
        w = sig.line_omega_rad_s
        if w.size == 0:
            continue
        H = frequency_response(system.for_mesh(i), w).H
        a1 = window_average(w, t0_s, timestep_s, n)
        power = 4.0 * np.asarray(spec.S(w), float) * sig.dw_rad_s
        ms.append(0.5 * ((power * (1.0 - np.abs(a1) ** 2))[:, None] * np.abs(H) ** 2).sum(0))
        ws.append(w)
        cs.append(H * sig.line_amplitude_m[:, None])
    if not ws:
        zero = np.zeros(system.n)
        return zero, zero.copy()
    w, c = np.concatenate(ws), np.concatenate(cs)
    a1 = window_average(w, t0_s, timestep_s, n)
    return _window_variance(w, c, a1, t0_s, timestep_s, n), np.sum(ms, axis=0)


@dataclasses.dataclass(frozen=True)
class ControlledFigure:
    """The controlled and the plain estimate of one DOF's window variance.

    Attributes
    ----------
    variance : EnsembleFigure
        Controlled estimate of ``E[Y]`` with its 95 % interval [SI^2].
    variance_plain : EnsembleFigure
        The plain mean of ``Y`` with its Student-t interval (``R - 1`` degrees of freedom).
    rho : float
        Sample correlation of ``Y`` and the control (nan when either is constant).
    beta : float
        Regression slope ``S_zy / S_zz``.
    variance_reduction : float
        Plain squared standard error over the controlled one.
    dof : int
        Degrees of freedom of the controlled interval, ``R - 2``.
    """

    variance: EnsembleFigure
    variance_plain: EnsembleFigure
    rho: float
    beta: float
    variance_reduction: float
    dof: int

    @property
    def sd(self) -> EnsembleFigure:
        """Controlled SD with the square roots of the variance bounds."""
        return _root(self.variance)

    @property
    def sd_plain(self) -> EnsembleFigure:
        """Plain SD with the square roots of the variance bounds."""
        return _root(self.variance_plain)


def _root(f: EnsembleFigure) -> EnsembleFigure:
    return EnsembleFigure(float(np.sqrt(max(f.value, 0.0))), float(np.sqrt(max(f.lo, 0.0))),
                          float(np.sqrt(max(f.hi, 0.0))))


def regression_estimate(y: NDArray, z: NDArray, *, level: float = 0.95) -> ControlledFigure:
    """Regression (control-variate) estimate of ``E[y]`` with a control ``z`` of mean zero.

    Parameters
    ----------
    y : ndarray, shape (R,)
        Per-rollout statistic.
    z : ndarray, shape (R,)
        Per-rollout control with exactly known mean 0.
    level : float
        Interval coverage.

    Returns
    -------
    ControlledFigure
        See the module docstring for the formulas.

    Raises
    ------
    InputError
        With fewer than 3 rollouts (the slope and the residual variance need two degrees of
        freedom), or arrays of different shapes.
    """
    from scipy import stats as _st

    y, z = np.asarray(y, float), np.asarray(z, float)
    if y.ndim != 1 or y.shape != z.shape:
        raise InputError(f"control variate: y {y.shape} and z {z.shape} must be equal 1-D")
    R = y.size
    if R < 3:
        raise InputError(f"control variate needs at least 3 rollouts, got {R}; use "
                         "--no-control-variate")
    ybar, zbar = y.mean(), z.mean()
    dy, dz = y - ybar, z - zbar
    szz, syy, szy = dz @ dz, dy @ dy, dz @ dy
    beta = szy / szz if szz > 0 else 0.0
    est = ybar - beta * zbar
    resid = dy - beta * dz
    s2 = (resid @ resid) / (R - 2)
    var_cv = s2 * (1.0 / R + (zbar * zbar / szz if szz > 0 else 0.0))
    var_plain = syy / (R - 1) / R
    q2, q1 = _st.t.ppf(0.5 + level / 2, R - 2), _st.t.ppf(0.5 + level / 2, R - 1)
    h2, h1 = q2 * np.sqrt(var_cv), q1 * np.sqrt(var_plain)
    rho = szy / np.sqrt(szz * syy) if szz > 0 and syy > 0 else float("nan")
    red = var_plain / var_cv if var_cv > 0 else float("inf")
    return ControlledFigure(EnsembleFigure(float(est), float(est - h2), float(est + h2)),
                            EnsembleFigure(float(ybar), float(ybar - h1), float(ybar + h1)),
                            float(rho), float(beta), float(red), R - 2)


def control_json(cv: dict[str, ControlledFigure] | None, dofs: tuple[str, ...], completed: int,
                 control_expected: NDArray | None, base: dict) -> dict:
    """``sd``/``sd_ci95`` controlled where ``cv`` is given, the plain ones of ``base`` beside.

    Parameters
    ----------
    cv : dict of str to ControlledFigure or None
        Per DOF, the controlled estimate; ``None``: the plain figure stands.
    dofs : tuple of str
        DOF names.
    completed : int
        Rollouts in the estimate.
    control_expected : ndarray, shape (R, ndof) or None
        Each rollout's exact control mean [m^2, rad^2].
    base : dict
        The plain JSON (its ``sd`` and ``sd_ci95``).
    """
    out = {"sd_plain": base["sd"], "sd_plain_ci95": base["sd_ci95"],
           "sd_method": "plain", "control_variate": None}
    if cv is None:
        return out
    per = lambda f: {d: f(c) for d, c in cv.items()}  # noqa: E731
    out.update({
        "sd": per(lambda c: c.sd.value), "sd_ci95": per(lambda c: [c.sd.lo, c.sd.hi]),
        "sd_method": "control variate",
        "control_variate": jsonable({
            "rho": per(lambda c: c.rho), "beta": per(lambda c: c.beta),
            "variance_reduction": per(lambda c: c.variance_reduction),
            "rollouts_equivalent": per(lambda c: c.variance_reduction * completed),
            "degrees_of_freedom": completed - 2,
            "sd": per(lambda c: c.sd.value),
            "sd_ci95": per(lambda c: [c.sd.lo, c.sd.hi]),
            "sd_plain": base["sd"], "sd_plain_ci95": base["sd_ci95"],
            "control_mean_variance": dict(zip(dofs, control_expected.mean(0))),
            "quantity": "variance of the kept samples about each rollout's own mean "
                        "(periodic and random parts together); sd is its square root",
            "method": METHOD})})
    return out
