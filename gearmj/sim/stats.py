"""Streaming per-rollout statistics and ensemble confidence intervals.

Each rollout's response is consumed chunk by chunk.  Samples are grouped into fixed blocks
of ``B`` steps counted from the first sample kept (after the transient), so sums, and the
Welch segments (length ``2 B``, 50 % overlap, Hann window, mean removed per segment, as
``scipy.signal.welch`` does by default), do not depend on how the run was chunked: the same
seed gives bit-identical statistics for any chunk size and thread count.  Memory is
``O(rollouts x B)``, independent of the simulated duration.

Confidence intervals come from the spread *between independent rollouts*: each rollout
gives one time-averaged estimate (mean, mean square, variance), and :func:`t_interval` is
Student's t on those ``R`` values.  RMS and SD intervals are the square roots of the
mean-square and variance intervals (a monotone map keeps the coverage).  Mean squares of
short rollouts are skewed, which Student's t does not see: :mod:`gearmj.sim.intervals` has
the exact interval where the model allows it, and :func:`t_skew_warning` says when t's
skew error matters.

A ``z`` against such an interval is :func:`t_normal_score` of its t statistic: the standard
normal quantile of the same tail probability under Student's t with the interval's degrees of
freedom, so that ``|z| > 2.576`` happens 1 % of the time for any rollout count, and
``|z| <= 1.96`` exactly when the value under test lies inside the 95 % interval.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

__all__ = ["StreamStats", "RolloutStats", "EnsembleFigure", "ensemble", "t_interval",
           "t_normal_score", "t_interval_score", "t_skew_warning", "SKEW_TAIL_TOLERANCE"]

#: largest extra miss probability of one tail of Student's t (Edgeworth) that passes silently
SKEW_TAIL_TOLERANCE = 0.01


@dataclasses.dataclass(frozen=True, eq=False)
class RolloutStats:
    """Time averages of each rollout over the kept window.

    Attributes
    ----------
    mean, mean_square, variance : ndarray, shape (R, ndof)
        Per-rollout time averages (SI, SI^2, SI^2); variance is about the rollout's mean.
    samples : int
        Samples per rollout that entered the averages.
    psd_freq_hz : ndarray, shape (nf,)
        Welch frequencies [Hz].
    psd_m2_per_rad_s : ndarray, shape (R, nf, ndof)
        Per-rollout Welch estimate, two-sided per rad/s (see :mod:`gearmj.analytic.excitation.spectra`).
    psd_segments : int
        Welch segments averaged in each rollout.
    """

    mean: NDArray[np.float64]
    mean_square: NDArray[np.float64]
    variance: NDArray[np.float64]
    samples: int
    psd_freq_hz: NDArray[np.float64]
    psd_m2_per_rad_s: NDArray[np.float64]
    psd_segments: int

    def scaled(self, factor: float) -> "RolloutStats":
        """The statistics of the response times ``factor`` (squares times ``factor^2``)."""
        if factor == 1.0:
            return self
        f2 = factor * factor
        return dataclasses.replace(self, mean=self.mean * factor,
                                   mean_square=self.mean_square * f2,
                                   variance=self.variance * f2,
                                   psd_m2_per_rad_s=self.psd_m2_per_rad_s * f2)

    @classmethod
    def concatenate(cls, parts: "list[RolloutStats]") -> "RolloutStats":
        """Join the statistics of consecutive groups of rollouts (same window and PSD grid)."""
        first = parts[0]
        return cls(mean=np.concatenate([r.mean for r in parts]),
                   mean_square=np.concatenate([r.mean_square for r in parts]),
                   variance=np.concatenate([r.variance for r in parts]),
                   samples=first.samples, psd_freq_hz=first.psd_freq_hz,
                   psd_m2_per_rad_s=np.concatenate([r.psd_m2_per_rad_s for r in parts]),
                   psd_segments=first.psd_segments)


class StreamStats:
    """Accumulate block sums and Welch segments for ``R`` rollouts x ``ndof`` signals.

    Parameters
    ----------
    rollouts, ndof : int
        Shape of the ensemble.
    block : int
        Block length ``B`` in samples (Welch segment is ``2 B``).
    timestep_s : float
        Sample spacing [s].
    psd_max_hz : float
        Highest Welch frequency kept [Hz] (the PSD is stored per rollout for its interval,
        so this bounds the memory per rollout).
    """

    def __init__(self, rollouts: int, ndof: int, *, block: int, timestep_s: float,
                 psd_max_hz: float = 5000.0) -> None:
        self.block = int(block)
        self.dt = float(timestep_s)
        freq = np.fft.rfftfreq(2 * self.block, self.dt)
        self._nkeep = int(np.searchsorted(freq, psd_max_hz, side="right"))
        self._buf = np.zeros((rollouts, ndof, 0))
        self._prev: NDArray | None = None
        self._sum = np.zeros((rollouts, ndof))
        self._sum2 = np.zeros((rollouts, ndof))
        self._n = 0
        self._win = np.hanning(2 * self.block + 1)[:-1]  # periodic Hann, as scipy's "hann"
        self._psd = np.zeros((rollouts, self._nkeep, ndof))
        self._nseg = 0

    def push(self, y: NDArray) -> None:
        """Add samples ``y`` of shape (R, n, ndof), in time order.

        Internally time is the last, contiguous axis, so every reduction runs along one
        contiguous row per (rollout, DOF) and its rounding does not depend on ``R``.
        """
        y = np.ascontiguousarray(np.swapaxes(y, 1, 2))
        buf = np.concatenate([self._buf, y], axis=2) if self._buf.shape[2] else y
        nfull = buf.shape[2] // self.block
        for j in range(nfull):
            self._consume(buf[:, :, j * self.block:(j + 1) * self.block])
        self._buf = buf[:, :, nfull * self.block:].copy()

    def _consume(self, blk: NDArray) -> None:
        self._sum += blk.sum(axis=2)
        self._sum2 += (blk * blk).sum(axis=2)
        self._n += blk.shape[2]
        if self._prev is not None:
            seg = np.concatenate([self._prev, blk], axis=2)
            seg = seg - seg.mean(axis=2, keepdims=True)
            spec = np.fft.rfft(seg * self._win, axis=2)[:, :, :self._nkeep]
            self._psd += np.swapaxes(np.abs(spec) ** 2, 1, 2)
            self._nseg += 1
        self._prev = blk.copy()

    def finish(self) -> RolloutStats:
        """Close the stream (the last partial block joins the sums, not the PSD)."""
        tail = self._buf
        s, s2, n = self._sum + tail.sum(axis=2), self._sum2 + (tail * tail).sum(axis=2), \
            self._n + tail.shape[2]
        if n == 0:
            raise ValueError("no samples after the transient")
        mean, ms = s / n, s2 / n
        nper = 2 * self.block
        fs = 1.0 / self.dt
        # one-sided per Hz, as scipy.signal.welch(scaling="density"), then to two-sided/rad/s
        scale = 1.0 / (fs * np.sum(self._win ** 2))
        g = self._psd * scale / max(self._nseg, 1)
        freq = np.fft.rfftfreq(nper, self.dt)
        g[:, 1:] *= 2.0
        if self._nkeep == freq.size:  # the Nyquist bin, when kept, is not doubled
            g[:, -1] /= 2.0
        freq = freq[:self._nkeep]
        return RolloutStats(mean, ms, np.maximum(ms - mean ** 2, 0.0), n, freq,
                            g / (4 * np.pi), self._nseg)


@dataclasses.dataclass(frozen=True)
class EnsembleFigure:
    """An ensemble estimate with its 95 % interval (``nan`` interval for one rollout)."""

    value: float
    lo: float
    hi: float

    @property
    def half_width(self) -> float:
        """Half the interval width."""
        return 0.5 * (self.hi - self.lo)


def t_interval(samples: NDArray, *, level: float = 0.95) -> tuple[NDArray, NDArray, NDArray]:
    """Mean over axis 0 and its two-sided Student-t interval.

    Returns
    -------
    mean, lo, hi : ndarray
        ``lo``/``hi`` are ``nan`` when there is a single sample.
    """
    x = np.asarray(samples, float)
    r = x.shape[0]
    mean = x.mean(axis=0)
    if r < 2:
        nan = np.full_like(mean, np.nan)
        return mean, nan, nan
    from scipy import stats as _st  # imported here: scipy.stats costs ~0.4 s at start-up

    se = x.std(axis=0, ddof=1) / np.sqrt(r)
    q = _st.t.ppf(0.5 + level / 2, r - 1)
    return mean, mean - q * se, mean + q * se


def t_normal_score(t: float | NDArray, dof: float) -> float | NDArray:
    """Standard-normal score with the tail probability of a Student-t statistic.

    ``z = -sign(t) Phi^-1(F_nu(-|t|))``, computed from the lower tail so that a far tail
    keeps its digits: ``|t| = 22`` with 2 degrees of freedom, two-sided ``p = 0.0021``, is
    ``|z| = 3.08``.  A tail below ``1e-300`` is read as ``1e-300`` (``|z| = 37.0``, as
    :func:`gearmj.sim.intervals.pivot_z` caps it), so that the score stays finite.

    Parameters
    ----------
    t : float or ndarray
        Student-t statistic(s) [dimensionless]; NaN stays NaN.
    dof : float
        Degrees of freedom ``nu > 0`` of its law.

    Returns
    -------
    float or ndarray
        The normal score(s), the shape of ``t``.
    """
    from scipy import special as _sp  # the ufuncs: a score costs microseconds

    if not dof > 0:
        raise ValueError(f"degrees of freedom {dof!r}: must be > 0")
    x = np.asarray(t, float)
    tail = np.maximum(_sp.stdtr(dof, -np.abs(x)), 1e-300)  # P(T <= -|t|), no cancellation
    z = -np.sign(x) * _sp.ndtri(tail)
    return float(z) if z.ndim == 0 else z


def t_interval_score(value: float, lo: float, hi: float, expected: float, dof: float, *,
                     level: float = 0.95) -> float:
    """Normal score of ``expected`` against a Student-t interval ``value +- q s``.

    The interval's own law gives its standard error, ``s = (hi - lo) / (2 q)`` with
    ``q = t_nu^-1((1 + level) / 2)``; the statistic ``(value - expected) / s`` then goes
    through :func:`t_normal_score`.  ``|z| <= Phi^-1((1 + level) / 2)`` exactly when
    ``expected`` lies inside ``[lo, hi]``.

    Parameters
    ----------
    value : float
        The estimate, the interval's centre [any unit].
    lo, hi : float
        The interval's bounds [the unit of ``value``], ``hi > lo``.
    expected : float
        The value under test [the unit of ``value``].
    dof : float
        Degrees of freedom of the interval's t law.
    level : float
        The interval's coverage.

    Returns
    -------
    float
        The normal score; NaN for an empty interval.
    """
    from scipy import special as _sp

    q = float(_sp.stdtrit(dof, 0.5 + level / 2))
    s = (hi - lo) / (2.0 * q)
    if not s > 0:
        return float("nan")
    return float(t_normal_score((value - expected) / s, dof))


def ensemble(samples_ms: NDArray, *, root: bool) -> list[EnsembleFigure]:
    """Ensemble figures per column; with ``root`` the value and bounds are square roots."""
    m, lo, hi = t_interval(samples_ms)
    if root:
        m, lo, hi = np.sqrt(m), np.sqrt(np.maximum(lo, 0.0)), np.sqrt(np.maximum(hi, 0.0))
    return [EnsembleFigure(float(a), float(b), float(c)) for a, b, c in zip(m, lo, hi)]


def t_skew_warning(samples: NDArray, names: tuple[str, ...]) -> list[str]:
    """The columns whose Student-t interval is visibly skew-biased, each with its numbers.

    Treating each rollout's mean square as a scaled chi-square with the sample's effective
    dof ``nu = 2 mean^2 / var`` gives a skewness ``g = sqrt(8 / nu)``; the one-term
    Edgeworth expansion of Student's t then moves each 2.5 % tail by about
    ``(2 z^2 + 1) phi(z) g / (6 sqrt(R)) = 0.0845 g / sqrt(R)`` (``z = 1.96``).  A column is
    named when that exceeds :data:`SKEW_TAIL_TOLERANCE`.
    """
    x = np.asarray(samples, float)
    r = x.shape[0]
    if r < 2:
        return []
    m, v = x.mean(axis=0), x.var(axis=0, ddof=1)
    out = []
    for i, n in enumerate(names):
        if not (m[i] > 0 and v[i] > 0):
            continue
        nu = 2.0 * m[i] ** 2 / v[i]
        shift = 0.0845 * np.sqrt(8.0 / nu) / np.sqrt(r)
        if shift > SKEW_TAIL_TOLERANCE:
            out.append(f"{n} ({nu:.0f} effective dof per rollout: low-side miss up to "
                       f"{0.025 + shift:.3f})")
    return out
