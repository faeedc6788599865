"""The CDF and density of a generalised chi-square by the Gil-Pelaez integral on the real line.

:mod:`.gchisq` uses this rule for concentrated laws (effective degrees of freedom above 24),
where its characteristic function decays fast and the Talbot contour loses accuracy.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gearmj.analytic.errors import InputError
from gearmj.analytic.population.laplace import log_laplace

__all__ = ["GilPelaez"]

_GP_TOL = 2e-12     # truncation bound of the Gil-Pelaez sum (absolute, in probability)
_GP_MAX_TERMS = 1 << 20
_BLOCK = 1 << 18    # complex elements of a work array (4 MiB)


def _chernoff_point(lam: NDArray, nu: NDArray, tol: float) -> NDArray:
    """A point ``t`` with ``P(Q > t) <= tol`` for each form ``lam (C, W)`` (Chernoff bound).

    ``P(Q > t) <= exp(-s t) E exp(s Q)`` for any ``0 < s < 1 / (2 max lam)``; the least ``t``
    over a grid of ``s`` is taken (any ``s`` gives a valid bound).
    """
    theta = 1.0 - np.geomspace(1e-3, 0.95, 32)
    s = theta[None, :] / (2.0 * lam.max(axis=1))[:, None]                    # (C, G)
    log_mgf = -0.5 * np.einsum("cgw,w->cg", np.log1p(-2.0 * lam[:, None, :] * s[:, :, None]), nu)
    return np.min((log_mgf - np.log(tol)) / s, axis=1)


def _log_phi(lam: NDArray, nu: NDArray, u: NDArray) -> NDArray:
    """``log phi(u)`` for forms ``lam (C, W)`` at ``u (C, n)``, in blocks of bounded size."""
    out = np.empty(u.shape, complex)
    rows = max(1, _BLOCK // (u.shape[1] * lam.shape[1]))
    for i in range(0, u.shape[0], rows):
        sl = slice(i, i + rows)
        out[sl] = log_laplace(lam[sl], nu, -1j * u[sl])          # phi(u) = L(-i u)
    return out


#: the term counts tried for each form, in segments (most forms stop in the first two)
_TERM_GRID = (np.arange(16, 128, 8), np.arange(128, 513, 32), 2 ** np.arange(10, 21))


def _terms(lam: NDArray, nu: NDArray, du: NDArray, sd: NDArray) -> NDArray:
    """The least count of :data:`_TERM_GRID` at which each form's two truncation bounds of
    :class:`GilPelaez` are met, shape (C,).

    The bounds need only ``|phi|`` at the last term, ``U = (K - 1/2) du``: ``log |phi(U)| =
    -1/4 sum nu log(1 + 4 lam^2 U^2)``, real, so the count is chosen before any term is
    computed.

    Raises
    ------
    InputError
        When a form would need more than 2^20 terms (a form too wide for this rule).
    """
    out = np.zeros(lam.shape[0], int)
    todo = np.arange(lam.shape[0])
    for grid in _TERM_GRID:
        k = grid - 0.5
        met = np.empty((todo.size, grid.size), bool)
        rows = max(1, _BLOCK // (grid.size * lam.shape[1]))
        for i in range(0, todo.size, rows):
            sel = todo[i:i + rows]
            a = 4.0 * lam[sel, None, :] ** 2 * (k[None, :, None] * du[sel, None, None]) ** 2
            m = 0.5 * (a / (1.0 + a)) @ nu                               # (A, G)
            amp = np.exp(-0.25 * np.log1p(a) @ nu)                       # |phi(U)|
            with np.errstate(divide="ignore"):
                bound_pdf = np.where(m > 1.0, du[sel, None] * amp * k / (np.pi * (m - 1.0)),
                                     np.inf)
            met[i:i + rows] = (amp / (np.pi * m) < _GP_TOL) & (bound_pdf * sd[sel, None] < _GP_TOL)
        found = met.any(axis=1)
        out[todo[found]] = grid[np.argmax(met[found], axis=1)]
        todo = todo[~found]
        if todo.size == 0:
            return out
    raise InputError("generalised chi-square: the form is too wide for the "
                     f"Gil-Pelaez rule ({_GP_MAX_TERMS} terms)")


class GilPelaez:
    """CDF and density of ``Q = sum lam chi2(nu)`` by the Gil-Pelaez integral on the real line.

    ``F(x) = 1/2 - (1/pi) int_0^inf Im(phi(u) exp(-i u x)) / u du`` with ``phi(u) = prod
    (1 - 2 i lam u)^(-nu / 2)``, summed by the midpoint rule ``u_k = (k + 1/2) du``, ``du =
    2 pi / L`` (Davies, Appl. Statist. 29 (1980) 323-333).  Two errors, both bounded:

    * aliasing: the rule returns ``F`` plus alternating copies shifted by multiples of
      ``L``, so for ``0 <= x <= L`` its error is below ``P(Q > L)``.  ``L`` is the larger of
      ``x_max`` and a Chernoff point with ``P(Q > L) <= 2e-12``.
    * truncation: ``|phi|`` falls at least like ``u^-m`` beyond ``U``, ``m = sum (nu / 2) 4
      lam^2 U^2 / (1 + 4 lam^2 U^2)``, so the terms left out sum to less than ``|phi(U)| /
      (pi m)`` (CDF) and ``du |phi(U)| (U / du) / (pi (m - 1))`` (density); each form takes the
      least count of a fixed grid (16, 24, ... 120, then steps of 32 to 512, then powers
      of 2) at which the first is below ``2e-12`` and the second below ``2e-12 / sd``.

    Total: the CDF is within 4e-12 of the exact one, plus the round-off of the sum (a few
    1e-16 times the number of terms).  The number of terms grows as the law widens: a few
    hundred for a nearly normal law, but ~1e12 for an exponential, so :func:`cdf` uses this
    rule only for concentrated forms (effective dof ``2 E^2 / Var`` above 24), where the
    Talbot contour loses accuracy.

    Parameters
    ----------
    lam : ndarray, shape (C, W)
        Weights of ``C`` forms (any unit; zero weights allowed).
    nu : ndarray, shape (W,)
        Degrees of freedom.
    x_max : ndarray, shape (C,)
        Largest argument each form is evaluated at (same unit as ``lam``).

    Raises
    ------
    InputError
        When a form would need more than 2^20 terms (a form too wide for this rule).
    """

    def __init__(self, lam: NDArray, nu: NDArray, x_max: NDArray) -> None:
        lam = np.atleast_2d(np.asarray(lam, float))
        self.mean = lam @ nu
        self.sd = np.sqrt(2.0 * (lam ** 2) @ nu)
        #: the alias period [unit of lam]: the rule is valid for 0 <= x <= span
        self.span = np.maximum(np.asarray(x_max, float), _chernoff_point(lam, nu, _GP_TOL))
        self.du = 2.0 * np.pi / self.span
        terms = _terms(lam, nu, self.du, self.sd)
        self.k = np.arange(int(terms.max()) if terms.size else int(_TERM_GRID[0][0])) + 0.5
        logphi = np.full((lam.shape[0], self.k.size), -np.inf + 0j)   # beyond a form's terms: 0
        for n in np.unique(terms):          # the forms that need n terms, together
            rows = np.flatnonzero(terms == n)
            logphi[rows, :n] = _log_phi(lam[rows], nu, self.k[None, :n] * self.du[rows, None])
        self.phi = np.exp(logphi)                                       # (C, K)

    def _sum(self, x: ArrayLike, weights: NDArray) -> NDArray:
        """``sum_k weights_k exp(-i u_k x)`` at ``x`` of shape (C,) or (C, P)."""
        x = np.asarray(x, float)
        xc = x.reshape(self.phi.shape[0], -1)
        out = np.empty(xc.shape, complex)
        rows = max(1, _BLOCK // (xc.shape[1] * self.k.size))
        for i in range(0, xc.shape[0], rows):
            sl = slice(i, i + rows)
            e = np.exp(-1j * (self.k[None, None, :] * self.du[sl, None, None]) * xc[sl, :, None])
            out[sl] = np.einsum("ck,cpk->cp", weights[sl], e)
        return out.reshape(x.shape)

    def cdf(self, x: ArrayLike) -> NDArray:
        """``P(Q <= x)`` at ``x`` of shape (C,) or (C, P) (0 below 0; beyond ``span``, where
        ``P(Q > span) <= 2e-12``, the value at ``span``)."""
        x = np.asarray(x, float)
        span = self.span.reshape((-1,) + (1,) * (x.ndim - 1))
        f = np.clip(0.5 - self._sum(np.clip(x, 0.0, span), self.phi / (np.pi * self.k)).imag,
                    0.0, 1.0)
        return np.where(x > 0, f, 0.0)

    def pdf(self, x: ArrayLike) -> NDArray:
        """Density of ``Q`` at ``x`` of shape (C,) or (C, P) (``x <= x_max``)."""
        x = np.asarray(x, float)
        du = self.du.reshape((-1,) + (1,) * (x.ndim - 1))
        return np.maximum(du / np.pi * self._sum(x, self.phi).real, 0.0)
