"""Stationary Gaussian realisations of the manufacturing error ``e(t)`` and its rate.

Construction (one rollout)
--------------------------
The spectrum is split into bins ``[k dw, (k+1) dw)`` with ``dw = 2 pi / (N dt)`` (``N dt`` is
the *signal period* ``T_p``).  Each bin that touches the band carries one line at the
frequency ``w_k = (k + u) dw``, where ``u ~ U(0, 1)`` is drawn once per rollout, with a
circular complex Gaussian amplitude ``A_k``, ``E|A_k|^2 = 4 S(w_k) dw``:

    e(t) = Re sum_k A_k exp(i w_k t),     e'(t) = Re sum_k i w_k A_k exp(i w_k t).

Properties that the tests check:

* ``e`` is Gaussian and stationary (circular amplitudes), with no DC term (``w_k > 0``).
* Averaged over ``u``, ``sum_k f(w_k) dw = integral f dw`` exactly for any ``f``: the ensemble
  variance is exactly ``integral S`` and the ensemble mean square of a linear response is
  exactly Eq. 17, with no quadrature bias from the line spacing.
* The amplitudes are random, not only the phases: a random-phase signal has a deterministic
  variance and would make the Monte Carlo interval look tighter than it is.
* ``e'`` is exact (frequency domain), not a finite difference.

Several meshes (:func:`gearmj.sim.streams.mesh_realisations`): the first mesh draws ``u`` as
above and every other mesh is given it (``shift=``), drawing only its own amplitudes, so all
meshes of a rollout put their lines on one grid ``(k + u) dw``.  Averaged over ``u`` each
mesh's grid is still uniform, so the properties above hold mesh by mesh, and the amplitudes
of different meshes stay independent.

Evaluation: ``sum_k A_k exp(i k dw t)`` is periodic in ``T_p`` and is computed for all ``N``
sample times of one period by a single inverse FFT; the factor ``exp(i u dw t)`` is applied
per sample.  Memory is therefore ``O(N)`` per live rollout, independent of the simulated
duration.  Samples are taken at ``t_n = (n + offset) dt``; ``offset = 1/2`` is the step
midpoint that the Monte Carlo loop uses.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.spectra import ErrorSpectrum

__all__ = ["ErrorSignal", "synthesise", "period_samples"]


def period_samples(timestep_s: float, period_s: float) -> int:
    """Samples per signal period, ``N = round(T_p / dt)`` (even, >= 2)."""
    n = int(round(period_s / timestep_s))
    return max(2, n + (n % 2))


@dataclasses.dataclass(frozen=True, eq=False)
class ErrorSignal:
    """One realisation, evaluable on the sample grid ``t_n = (n + offset) dt``.

    Attributes
    ----------
    timestep_s : float
        Sample spacing ``dt`` [s].
    offset : float
        Sample position within a step, in steps (1/2 = step midpoint).
    shift : float
        Frequency offset ``u`` of the lines, in bins.
    dw_rad_s : float
        Bin width [rad/s].
    period_e : ndarray of complex, shape (N,)
        ``sum_k A_k exp(i k dw t_n)`` over one period [m].
    period_edot : ndarray of complex, shape (N,)
        ``sum_k i w_k A_k exp(i k dw t_n)`` over one period [m/s].
    line_omega_rad_s : ndarray, shape (K,)
        Line frequencies [rad/s].
    line_amplitude_m : ndarray of complex, shape (K,)
        Line amplitudes ``A_k`` [m].
    """

    timestep_s: float
    offset: float
    shift: float
    dw_rad_s: float
    period_e: NDArray[np.complex128]
    period_edot: NDArray[np.complex128]
    line_omega_rad_s: NDArray[np.float64]
    line_amplitude_m: NDArray[np.complex128]

    def sample(self, start: int, count: int) -> tuple[NDArray, NDArray]:
        """``e`` [m] and ``e'`` [m/s] at samples ``start .. start + count - 1``."""
        n = np.arange(start, start + count)
        t = (n + self.offset) * self.timestep_s
        rot = np.exp(1j * self.shift * self.dw_rad_s * t)
        idx = n % self.period_e.size
        return (np.real(rot * self.period_e[idx]), np.real(rot * self.period_edot[idx]))

    def at_times(self, t_s: NDArray) -> tuple[NDArray, NDArray]:
        """Direct sum of the lines at arbitrary times (slow; for tests and references)."""
        ph = np.exp(1j * np.outer(np.asarray(t_s, float), self.line_omega_rad_s))
        a = self.line_amplitude_m
        return np.real(ph @ a), np.real(ph @ (1j * self.line_omega_rad_s * a))


def synthesise(spectrum: ErrorSpectrum, *, timestep_s: float, period_s: float,
               rng: np.random.Generator, offset: float = 0.5,
               shift: float | None = None) -> ErrorSignal:
    """Draw one realisation of the error for ``spectrum``.

    Parameters
    ----------
    spectrum : ErrorSpectrum
        Two-sided PSD per rad/s (see :mod:`gearmj.analytic.excitation.spectra`).
    timestep_s : float
        Sample spacing [s] (the simulation timestep).
    period_s : float
        Signal period ``T_p`` [s]; the line spacing is ``1 / T_p`` Hz.
    rng : numpy.random.Generator
        The rollout's own stream.
    offset : float
        Position of the samples within a step (0.5 = midpoint).
    shift : float, optional
        The line offset ``u`` in bins, ``0 <= u < 1``, when another signal of the same rollout
        has drawn it (a train's meshes share one line grid); ``rng`` then draws only the
        amplitudes.  By default ``u`` is the first number drawn from ``rng``.

    Raises
    ------
    InputError
        For a band above the Nyquist frequency, or ``shift`` outside ``[0, 1)``.
    """
    n = period_samples(timestep_s, period_s)
    dw = 2 * np.pi / (n * timestep_s)
    lo, hi = spectrum.band_rad_s
    if hi >= np.pi / timestep_s:
        raise InputError(f"error band up to {hi / 2 / np.pi:g} Hz exceeds the Nyquist "
                         f"frequency {0.5 / timestep_s:g} Hz of the timestep")
    k = np.arange(int(np.floor(lo / dw)), int(np.ceil(hi / dw)))
    if shift is None:
        u = rng.uniform()
    elif 0.0 <= shift < 1.0:
        u = float(shift)
    else:
        raise InputError(f"line shift {shift!r} is outside [0, 1) bins")
    z = rng.standard_normal((k.size, 2))
    w = (k + u) * dw
    amp = np.sqrt(2.0 * spectrum.S(w) * dw) * (z[:, 0] + 1j * z[:, 1])
    spec = np.zeros(n, complex)
    base = amp * np.exp(1j * k * dw * offset * timestep_s)
    np.add.at(spec, k % n, base)
    spec_dot = np.zeros(n, complex)
    np.add.at(spec_dot, k % n, 1j * w * base)
    period_e = np.fft.ifft(spec) * n
    period_edot = np.fft.ifft(spec_dot) * n
    return ErrorSignal(timestep_s, offset, u, dw, period_e, period_edot, w, amp)
