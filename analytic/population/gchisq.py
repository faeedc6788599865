"""Exact distribution of a non-negative quadratic form ``Q = sum_j lam_j chi2(nu_j)``.

``Q`` is a weighted sum of independent central chi-square variables (weights ``lam_j >= 0``,
degrees of freedom ``nu_j``): the *generalised chi-square* of a Gaussian quadratic form.
Its Laplace transform is known in closed form,

    L(s) = E exp(-s Q) = prod_j (1 + 2 lam_j s)^(-nu_j / 2),

with all singularities on the negative real axis.  The CDF is the inverse Laplace transform
of ``L(s) / s`` and the density that of ``L(s)``.  Two inversions are used, chosen per
form by its effective degrees of freedom ``nu_eff = 2 (E Q)^2 / Var Q``:

* ``nu_eff <= 24`` (wide laws: few weights or a few dominant ones): Talbot's method (the
  fixed-Talbot rule of Abate and Valko, Int. J. Numer. Meth. Eng. 60 (2004) 979-993), a
  trapezoid rule on a contour wrapped round the negative real axis, with ``N = 24`` nodes.
  Its error falls like ``10^(-0.6 N)`` for a smooth law, but the contour cannot resolve a
  law that is nearly a shifted step: measured on chi-square laws against scipy, the CDF
  error is 1e-13 at 12 dof, 8e-12 at 24, 3e-9 at 40 and 0.5 at 200.
* ``nu_eff > 24`` (concentrated laws): the Gil-Pelaez integral on the real line by the
  midpoint rule of :class:`GilPelaez`, with rigorous aliasing and truncation bounds (4e-12
  in probability); there the characteristic function decays fast, so few hundred to a few
  thousand terms suffice.

Stated accuracy: the CDF within 1e-10 absolute (measured: below 1e-13 against closed forms
and against adaptive quadrature of Imhof's integral, from 1 to 3000 weights), quantiles
within 1e-9 relative (root taken to ``|F - p| <= 1e-12``).  Far in the left tail of a wide
law the Talbot route also keeps its relative accuracy (``F ~ x^(N/2)``, tested to
``x = 1e-60`` of the mean); the real-line route's accuracy there is absolute only.

``E sqrt(Q)`` uses ``sqrt(q) = (1 / (2 sqrt(pi))) int_0^inf (1 - exp(-t q)) t^(-3/2) dt``, so
``E sqrt(Q) = (1 / (2 sqrt(pi))) int_0^inf (1 - L(t)) t^(-3/2) dt``, integrated by the
trapezoid rule in ``log t`` (the integrand is analytic in a strip round the real axis, so
the rule converges geometrically in ``1 / h``).

All functions broadcast over leading "case" axes: ``lam`` has shape ``(..., W)``, ``nu``
shape ``(W,)``; zero weights are allowed and change nothing.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from gearmj.analytic.errors import InputError
from gearmj.analytic.population.gilpelaez import GilPelaez
from gearmj.analytic.population.laplace import log_laplace as _log_laplace
from gearmj.analytic.population.laplace import log_laplace_direct

__all__ = ["GilPelaez", "mean", "variance", "cdf", "sf", "pdf", "quantile", "mean_sqrt"]

_N = 24
_K = np.arange(1, _N)
_TH = _K * np.pi / _N
_COT = 1.0 / np.tan(_TH)
_SHAPE = _TH * (_COT + 1j)                        # s_k / r
_SIGMA = _TH + (_TH * _COT - 1.0) * _COT
_NU_TALBOT = 24.0   # effective dof up to which the Talbot contour is used
_P_TOL = 1e-12   # quantiles: stop when |F(x) - p| is below this
_MAX_STEPS = 60  # Newton / bisection steps per contour
_SMALL_T_RHO = 1e-3   # E sqrt: nodes with every 2 lam t below this use the series of log L
_SMALL_T_TERMS = 5    # its terms: the rest is below 1.7e-16 of the first


def _check(lam: ArrayLike, nu: ArrayLike) -> tuple[NDArray, NDArray]:
    lam = np.asarray(lam, float)
    nu = np.asarray(nu, float)
    if lam.shape[-1:] != nu.shape or np.any(lam < 0) or not np.all(np.isfinite(lam)):
        raise InputError("generalised chi-square weights must be finite, >= 0, one per dof")
    if np.any(nu <= 0):
        raise InputError("degrees of freedom must be > 0")
    return lam, nu


def mean(lam: ArrayLike, nu: ArrayLike) -> NDArray:
    """``E Q = sum nu lam``."""
    lam, nu = _check(lam, nu)
    return lam @ nu


def variance(lam: ArrayLike, nu: ArrayLike) -> NDArray:
    """``Var Q = 2 sum nu lam^2``."""
    lam, nu = _check(lam, nu)
    return 2.0 * (lam ** 2) @ nu


class _Contour:
    """Talbot contour designed for ``design`` (shape (...)), with ``log L`` on its nodes."""

    def __init__(self, lam: NDArray, nu: NDArray, design: NDArray) -> None:
        self.r = 2.0 * _N / (5.0 * design)
        self.s = self.r[..., None] * _SHAPE
        # the contour's nodes and its real point r in one evaluation of log L
        logl = _log_laplace(lam, nu, np.concatenate([self.s, self.r[..., None]], axis=-1)
                            .astype(complex))
        # log of L(s) / s (the CDF's transform), once for every point it is inverted at
        self.logl = logl[..., :-1] - np.log(self.s)
        self.logl0 = logl[..., -1].real - np.log(self.r)

    def cdf_pdf(self, x: NDArray) -> tuple[NDArray, NDArray]:
        """CDF and density of the normalised form at ``x``, from one exponential per node
        (the density's terms are the CDF's times ``s``)."""
        terms = np.exp(x[..., None] * self.s + self.logl) * (1.0 + 1j * _SIGMA)
        end = 0.5 * np.exp(self.r * x + self.logl0)
        scale = self.r / _N
        return (scale * (end + terms.real.sum(axis=-1)),
                scale * (end * self.r + (terms * self.s).real.sum(axis=-1)))

    def invert(self, x: NDArray, *, density: bool) -> NDArray:
        """CDF (``density=False``) or density of the normalised form at ``x``."""
        return self.cdf_pdf(x)[1 if density else 0]


def _talbot(lam: NDArray, nu: NDArray, x: NDArray, design: NDArray, *, density: bool) -> NDArray:
    """Fixed Talbot inversion at ``x`` on the contour designed for ``design`` (same shape)."""
    return _Contour(lam, nu, design).invert(x, density=density)


def _normalise(lam: ArrayLike, nu: ArrayLike, x: ArrayLike) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    lam, nu = _check(lam, nu)
    mu = lam @ nu
    if np.any(mu <= 0):
        raise InputError("the quadratic form is identically zero")
    x = np.asarray(x, float)
    shape = np.broadcast_shapes(mu.shape, x.shape)
    lam_n = np.broadcast_to((lam / mu[..., None]), shape + lam.shape[-1:])
    return lam_n, nu, np.broadcast_to(x, shape) / np.broadcast_to(mu, shape), np.broadcast_to(mu, shape)


def _invert(lam_n: NDArray, nu: NDArray, xn: NDArray, *, density: bool) -> NDArray:
    """CDF or density of the normalised forms (mean 1) at ``xn > 0`` (same leading shape)."""
    shape = xn.shape
    lam_f = np.ascontiguousarray(lam_n).reshape(-1, nu.size)
    x_f = np.ascontiguousarray(xn).ravel()
    out = np.empty(x_f.size)
    gp = 1.0 / ((lam_f ** 2) @ nu) > _NU_TALBOT   # effective dof 2 E^2 / Var, E = 1
    if np.any(~gp):
        t = ~gp
        out[t] = _talbot(lam_f[t], nu, x_f[t], x_f[t], density=density)
    if np.any(gp):
        law = GilPelaez(lam_f[gp], nu, x_f[gp])
        out[gp] = law.pdf(x_f[gp]) if density else law.cdf(x_f[gp])
    return out.reshape(shape)


def cdf(lam: ArrayLike, nu: ArrayLike, x: ArrayLike) -> NDArray:
    """``P(Q <= x)`` (0 for ``x <= 0``), within 1e-11 of the exact value.

    Raises
    ------
    InputError
        For negative or non-finite weights, degrees of freedom <= 0, or an all-zero form.
    """
    lam_n, nu, xn, _ = _normalise(lam, nu, x)
    pos = xn > 0
    xs = np.where(pos, xn, 1.0)
    return np.where(pos, np.clip(_invert(lam_n, nu, xs, density=False), 0.0, 1.0), 0.0)


def sf(lam: ArrayLike, nu: ArrayLike, x: ArrayLike) -> NDArray:
    """``P(Q > x)`` (raises as :func:`cdf`)."""
    return 1.0 - cdf(lam, nu, x)


def pdf(lam: ArrayLike, nu: ArrayLike, x: ArrayLike) -> NDArray:
    """Density of ``Q`` at ``x > 0`` [1 / unit of ``x``] (raises as :func:`cdf`)."""
    lam_n, nu, xn, mu = _normalise(lam, nu, x)
    pos = xn > 0
    xs = np.where(pos, xn, 1.0)
    return np.where(pos, np.maximum(_invert(lam_n, nu, xs, density=True), 0.0) / mu, 0.0)


def _newton(F_f, x: NDArray, p: NDArray) -> tuple[NDArray, NDArray]:
    """Safeguarded Newton for ``F(x) = p`` from ``x``; ``F_f(x)`` returns ``(F, f)``.

    Returns the roots and a mask of the cases that met ``|F - p| <= 1e-12``.
    """
    lo, hi = np.zeros_like(x), np.full_like(x, np.inf)
    done = np.zeros(x.size, bool)
    for _ in range(_MAX_STEPS):
        F, f = F_f(x)
        done = np.abs(F - p) <= _P_TOL
        if np.all(done):
            break
        below = F < p
        lo = np.where(below, np.maximum(lo, x), lo)
        hi = np.where(below, hi, np.minimum(hi, x))
        with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
            step = x - (F - p) / np.maximum(f, 1e-300)
        bisect = np.where(np.isfinite(hi), 0.5 * (lo + hi), 2.0 * x)
        x = np.where(done, x, np.where((step > lo) & (step < hi), step, bisect))
    return x, done


def _quantile_talbot(lam_f: NDArray, nu: NDArray, p_f: NDArray, x: NDArray) -> NDArray:
    todo = np.arange(x.size)
    for _ in range(4):   # a case is redone on a contour designed at its answer if it moved far
        design = x[todo].copy()
        contour = _Contour(lam_f[todo], nu, design)
        xs, done = _newton(contour.cdf_pdf, design, p_f[todo])
        x[todo] = xs
        # round-off grows as exp(0.4 N x / design): redo the cases that moved > 30 % or have
        # not converged
        todo = todo[(np.abs(xs - design) > 0.3 * design) | ~done]
        if todo.size == 0:
            break
    return x


def quantile(lam: ArrayLike, nu: ArrayLike, p: ArrayLike) -> NDArray:
    """The ``p``-quantile of ``Q`` (``0 < p < 1``), by safeguarded Newton on the CDF.

    The root is taken to ``|F(x) - p| <= 1e-12``, so the quantile is within ``~1e-11 / f(x)``
    of the exact one (``f`` the density): about 1e-10 relative in the central range.

    Raises
    ------
    InputError
        For ``p`` outside (0, 1), or weights refused by :func:`cdf`.
    """
    p = np.asarray(p, float)
    if np.any(~(p > 0) | ~(p < 1)):
        raise InputError(f"probability {p!r} must lie strictly between 0 and 1")
    lam_n, nu, pn, mu = _normalise(lam, nu, p)
    pn = pn * mu  # undo the scaling _normalise applied to its third argument
    from scipy.special import gammaincinv  # the gamma law's quantile; scipy.stats is slow to import

    shape = pn.shape
    lam_f = np.ascontiguousarray(lam_n).reshape(-1, nu.size)
    p_f = np.ascontiguousarray(pn).ravel()
    var = 2.0 * (lam_f ** 2) @ nu
    x = np.maximum(gammaincinv(1.0 / var, p_f) * var, 1e-300)   # moment-matched gamma
    gp = 2.0 / var > _NU_TALBOT
    if np.any(~gp):
        t = ~gp
        x[t] = _quantile_talbot(lam_f[t], nu, p_f[t], x[t])
    if np.any(gp):
        # the gamma start is within a fraction of an SD here; the rule holds up to its span
        law = GilPelaez(lam_f[gp], nu, np.ones(int(gp.sum())))
        cap = law.span
        x[gp], _ = _newton(lambda z: (law.cdf(np.minimum(z, cap)), law.pdf(np.minimum(z, cap))),
                           np.minimum(x[gp], cap), p_f[gp])
    return x.reshape(shape) * mu


def mean_sqrt(lam: ArrayLike, nu: ArrayLike, *, h: float = 0.75, span: float = 30.0) -> NDArray:
    """``E sqrt(Q)`` (exact integral, trapezoid rule in ``log t``).

    Parameters
    ----------
    lam, nu : array_like
        Weights (..., W) and degrees of freedom (W,).
    h : float
        Step in ``log t``.  The integrand is analytic for ``|Im log t| < pi / 2`` at least,
        so the error decays like ``exp(-pi^2 / h)``; on the Table 1 run-up weights ``h =
        0.75`` is within 4e-8 (relative) of ``h = 0.25`` (0.5: 4e-9), on the two-stage
        reducer's within 1.0e-8 (0.5: 1.9e-12).  The left nodes, where every ``2 lam t``
        is below 1e-3, take ``log L`` from its power series (:func:`_log_laplace_small`),
        which keeps its relative accuracy there; a product of factors ``1 + 2 lam t``
        rounded near 1 would not (it put 7 % errors on the leftmost nodes, 1e-8 of the
        result on the reducer).
    span : float
        Half-range of ``log t`` (``Q`` scaled to mean 1); the rule's terms beyond it are
        summed in closed form from the small- and large-``t`` limits.
    """
    lam_n, nu, _, mu = _normalise(lam, nu, 1.0)
    y = np.arange(-span, span + h / 2, h)
    t = np.exp(y)
    one_minus = np.ones(lam_n.shape[:-1] + t.shape)      # 1 - L(t) on every node
    # the left nodes, where every 2 lam t <= _SMALL_T_RHO, by the power series of log L
    top = float(np.max(lam_n)) if lam_n.size else 0.0
    n_small = (int(np.searchsorted(t, _SMALL_T_RHO / (2.0 * top), side="right")) if top > 0
               else t.size)
    # beyond n_use, L(t) < exp(-40) for every form: 1 - L is 1 there in double precision
    n_use = max(n_small, _nodes_below_underflow(lam_n, nu, t, n_small))
    one_minus[..., :n_small] = -np.expm1(_log_laplace_small(lam_n, nu, t[:n_small]))
    # the direct products on the rest
    logl = log_laplace_direct(lam_n, nu, np.broadcast_to(t[n_small:n_use],
                                                         lam_n.shape[:-1] + (n_use - n_small,)))
    one_minus[..., n_small:n_use] = -np.expm1(logl)
    body = h * np.sum(one_minus * np.exp(-0.5 * y), axis=-1)
    # the infinite trapezoid sum beyond the ends, from the limits 1 - L(t) ~ t (mean 1)
    # below and ~ 1 - L(t_end) above: two geometric series
    q = np.exp(-0.5 * h)
    geo = h * q / (1.0 - q)
    last = one_minus[..., -1]
    tails = geo * (np.exp(0.5 * y[0]) + np.exp(-0.5 * y[-1]) * last)
    return (body + tails) / (2.0 * np.sqrt(np.pi)) * np.sqrt(mu)


def _log_laplace_small(lam: NDArray, nu: NDArray, t: NDArray) -> NDArray:
    """``log L(t)`` at real nodes ``t`` (n,) where every ``x = 2 lam t <= _SMALL_T_RHO``.

    ``log L = -1/2 sum nu log(1 + x)`` is summed as ``-1/2 sum_p (-1)^(p+1) (2 t)^p M_p / p``
    with ``M_p = sum nu lam^p``, ``p <= _SMALL_T_TERMS``.  The terms left out are at most
    ``rho^P / ((P + 1) (1 - rho))`` of the first (``rho = 1e-3``, ``P = 5``: 1.7e-16), so the
    value keeps its relative accuracy where ``log L`` is tiny (``t`` far below ``1 / lam``),
    as a product of factors ``1 + x`` rounded to ``1 + eps`` would not.
    """
    p = np.arange(1, _SMALL_T_TERMS + 1)
    M = np.empty(lam.shape[:-1] + p.shape)                                # (..., P)
    power = lam
    for i in range(p.size):
        M[..., i] = power @ nu
        power = power * lam
    coef = M * ((-1.0) ** (p + 1) / p)
    x = (2.0 * t)[:, None] ** p[None, :]                                   # (n, P)
    return -0.5 * coef @ x.T


def _nodes_below_underflow(lam: NDArray, nu: NDArray, t: NDArray, start: int = 0) -> int:
    """How many of the ascending nodes ``t`` have ``L(t) >= exp(-40)`` for some form (the
    nodes before ``start`` are not looked at: at least ``start`` is returned, and 1 when no
    node is looked at or needed).

    Beyond them ``1 - L(t)`` is 1 in double precision (``expm1(-40)`` rounds to -1, as does
    ``1 - exp(-40)`` to 1), so :func:`mean_sqrt` needs no product there.  ``-log L(t) = 1/2
    sum nu log(1 + 2 lam t)`` is a sum of non-negative terms, increasing in ``t``; the terms
    of each form's 16 largest weights alone bound it from below.
    """
    t = t[start:]
    if t.size == 0:
        return max(start, 1)
    top = min(nu.size, 16)
    idx = np.argpartition(-lam, top - 1, axis=-1)[..., :top]
    big = np.take_along_axis(lam, idx, axis=-1)
    bound = 0.5 * np.sum(nu[idx][..., None, :] * np.log1p(2.0 * big[..., None, :] * t[:, None]),
                         axis=-1)                                          # (..., n)
    need = np.any(bound.reshape(-1, t.size) <= 40.0, axis=0)
    return start + int(np.flatnonzero(need)[-1]) + 1 if need.any() else max(start, 1)
