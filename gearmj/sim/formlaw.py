"""CDF and quantiles of a generalised chi-square ``Q = sum lam chi2(nu)`` on the real line.

The laws behind the exact intervals of :mod:`gearmj.sim.intervals`: each output's ``Q`` is set
up once (:class:`QuadraticFormLaw`) and then costs one short sum per CDF value; a table of
outputs builds each law when first asked for (:class:`QuadraticFormLaws`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from gearmj.analytic.population.gchisq import GilPelaez

__all__ = ["QuadraticFormLaw", "QuadraticFormLaws"]


class QuadraticFormLaws:
    """``laws[i]``: the :class:`QuadraticFormLaw` of output ``i``, built when first asked for.

    Parameters
    ----------
    lam : ndarray, shape (nout, W)
        Each output's weights.
    nu : ndarray, shape (W,)
        Degrees of freedom of each column, shared by the outputs.
    """

    def __init__(self, lam: NDArray, nu: NDArray) -> None:
        self._lam, self._nu, self._built = lam, nu, {}

    def __getitem__(self, i: int) -> "QuadraticFormLaw":
        if i not in self._built:
            self._built[i] = QuadraticFormLaw(self._lam[i], self._nu)
        return self._built[i]

    def __len__(self) -> int:
        return self._lam.shape[0]

    def __iter__(self):
        return (self[i] for i in range(len(self)))


class QuadraticFormLaw:
    """CDF and quantiles of one ``Q = sum lam chi2(nu)`` on the real line.

    The Gil-Pelaez midpoint rule of :class:`gearmj.analytic.population.gchisq.GilPelaez`
    (within 4e-12 of the exact CDF for ``0 <= x <= mean + 40 sd``), set up once so that
    every ``x`` then costs one short sum.  Unlike a Talbot contour it stays accurate when the
    form is concentrated (many degrees of freedom) and its CDF is nearly a step.

    Parameters
    ----------
    lam : ndarray, shape (W,)
        Weights, in the unit of ``Q`` (zero weights are dropped).
    nu : ndarray, shape (W,)
        Degrees of freedom of each weight.
    """

    def __init__(self, lam: NDArray, nu: NDArray) -> None:
        keep = lam > 0
        lam, nu = np.asarray(lam[keep], float), np.asarray(nu[keep], float)
        self.mean = float(lam @ nu)
        self.sd = float(np.sqrt(2.0 * (lam ** 2) @ nu))
        # valid up to the top of the quantile bracket (and beyond, to its Chernoff point)
        self._gp = GilPelaez(lam[None, :], nu, np.array([self.mean + 40.0 * self.sd]))
        self._quantiles: dict[float, float] = {}   # each p solved once (mean square, RMS, SD)

    def cdf(self, x: float) -> float:
        """``P(Q <= x)``."""
        return float(self._gp.cdf(np.array([float(x)]))[0])

    def quantile(self, p: float) -> float:
        """The ``p``-quantile (Brent's method on :meth:`cdf`)."""
        from scipy.optimize import brentq

        if p not in self._quantiles:
            lo, hi = max(self.mean - 8.0 * self.sd, 0.0), self.mean + 39.0 * self.sd
            self._quantiles[p] = brentq(lambda x: self.cdf(x) - p, lo, hi,
                                        xtol=1e-13 * self.mean, rtol=1e-12)
        return self._quantiles[p]
