"""Accuracy of the generalised chi-square law ``Q = sum lam chi2(nu)`` (CDF, density, quantile).

References: closed forms (chi-square for equal weights; the exponential sum for distinct
weights on 2 dof) and an independent adaptive quadrature of Imhof's real-line integral.
The stated accuracy is 1e-10 absolute in the CDF and 1e-9 relative in the quantiles.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate, stats

from gearmj.analytic.population import gchisq

CDF_TOL = 1e-10
Q_TOL = 1e-9


def imhof_cdf(lam, nu, x):
    """``P(Q <= x)`` by Imhof's integral, adaptive quadrature on log-spaced pieces."""
    lam, nu = np.asarray(lam, float), np.asarray(nu, float)

    def f(u):
        th = 0.5 * np.sum(nu * np.arctan(lam * u)) - 0.5 * x * u
        return np.sin(th) / u * np.exp(-0.25 * np.sum(nu * np.log1p((lam * u) ** 2)))

    sd = np.sqrt(2.0 * np.sum(nu * lam ** 2))
    edges = np.concatenate([[0.0], np.geomspace(1e-3 / sd, 1e4 / lam.min(), 300)])
    total = sum(integrate.quad(f, a, b, limit=200, epsabs=1e-15, epsrel=1e-13)[0]
                for a, b in zip(edges[:-1], edges[1:]))
    return 0.5 - total / np.pi


@pytest.mark.parametrize("k", [1, 2, 12, 24, 25, 50, 400, 3000])
def test_equal_weights_are_chi_square(k):
    """Equal weights: a scaled chi-square, from a wide law (k = 1) to a nearly normal one."""
    lam, nu = np.full(k, 0.7 / k), np.ones(k)
    p = np.array([1e-6, 0.025, 0.5, 0.95, 0.999999])
    x = 0.7 / k * stats.chi2.ppf(p, k)
    assert np.abs(gchisq.cdf(lam, nu, x) - p).max() < CDF_TOL
    pq = np.array([0.01, 0.05, 0.5, 0.95, 0.99])
    q = gchisq.quantile(lam, nu, pq)
    assert np.abs(q / (0.7 / k * stats.chi2.ppf(pq, k)) - 1).max() < Q_TOL
    xd = 0.7 / k * stats.chi2.ppf(np.array([0.05, 0.5, 0.95]), k)
    dens = stats.chi2.pdf(xd * k / 0.7, k) * k / 0.7
    assert gchisq.pdf(lam, nu, xd) == pytest.approx(dens, rel=1e-8)


@pytest.mark.parametrize("n", [2, 5, 12])
def test_distinct_weights_on_two_dof_are_exponential_sums(n):
    """``P(Q > x) = sum_j a_j^(n-1) exp(-x / a_j) / prod_{i != j} (a_j - a_i)``, ``a = 2 lam``."""
    lam = 0.3 * 1.6 ** -np.arange(n)
    a = 2 * lam
    c = np.array([a[j] ** (n - 1) / np.prod(np.delete(a[j] - a, j)) for j in range(n)])
    x = np.linspace(0.02, 6.0, 25)
    sf = np.exp(-x[:, None] / a[None, :]) @ c
    assert np.abs(gchisq.sf(lam, np.full(n, 2.0), x) - sf).max() < CDF_TOL


@pytest.mark.parametrize("W,decay", [(40, 0.3), (150, 0.02), (150, 0.2), (2000, 0.002)])
def test_against_imhof_quadrature(W, decay):
    """Spread (few effective dof) and concentrated forms, mixed 2- and 1-dof runs."""
    rng = np.random.default_rng(7)
    lam = np.exp(-decay * np.arange(W)) * rng.uniform(0.5, 1.5, W)
    nu = np.where(np.arange(W) < W // 2, 2.0, 1.0)
    m, sd = lam @ nu, np.sqrt(2 * (lam ** 2) @ nu)
    x = m + sd * np.array([-2.5, -1.0, 0.0, 1.0, 3.0])
    x = x[x > 0]
    ref = np.array([imhof_cdf(lam, nu, v) for v in x])
    assert np.abs(gchisq.cdf(lam, nu, x) - ref).max() < CDF_TOL
    p = np.array([0.05, 0.5, 0.95])
    q = gchisq.quantile(lam, nu, p)
    assert np.abs(np.array([imhof_cdf(lam, nu, v) for v in q]) - p).max() < CDF_TOL


def test_concentrated_batch_quantiles_round_trip():
    """A batch of concentrated forms (effective dof 50 to 5000): the quantiles invert the CDF
    and sit where the normal approximation puts them (within its skew error)."""
    rng = np.random.default_rng(11)
    lam = np.stack([rng.uniform(0.5, 1.5, 3000) * (np.arange(3000) < k)
                    for k in (50, 300, 3000)])
    nu = np.full(3000, 2.0)
    p = np.array([0.025, 0.5, 0.95, 0.975])
    q = gchisq.quantile(lam[:, None, :], nu, p)                     # (3, 4)
    F = gchisq.cdf(lam[:, None, :], nu, q)
    assert np.abs(F - p).max() < CDF_TOL
    m, sd = lam @ nu, np.sqrt(2 * (lam ** 2) @ nu)
    z = (q - m[:, None]) / sd[:, None]
    assert np.abs(z - stats.norm.ppf(p)).max() < 0.35


def test_cdf_is_monotone_and_bounded():
    """A wide law (routed to the Talbot contour) and a concentrated one (real line)."""
    rng = np.random.default_rng(5)
    for lam in (rng.exponential(size=30) ** 3, rng.uniform(0.5, 1.5, 800)):
        nu = np.full(lam.size, 2.0)
        m, sd = lam @ nu, np.sqrt(2 * (lam ** 2) @ nu)
        x = np.linspace(max(m - 6 * sd, 1e-9 * m), m + 12 * sd, 400)
        F = gchisq.cdf(lam, nu, x)
        assert np.all(np.diff(F) >= -1e-12) and F.min() >= 0 and F.max() <= 1


def test_deep_left_tail_keeps_its_small_x_limit():
    """``P(Q <= x) ~ x^(N/2) / (Gamma(N/2 + 1) prod (2 lam)^(nu/2))`` for tiny ``x``."""
    import math

    lam, nu = np.array([2e-12, 5e-13]), np.array([2.0, 2.0])
    for x in (1e-30, 1e-60):
        limit = x ** 2 / (math.gamma(3.0) * np.prod(2 * lam))
        assert gchisq.cdf(lam, nu, np.array([x]))[0] == pytest.approx(limit, rel=1e-6)
        assert gchisq.sf(lam, nu, np.array([x]))[0] == 1.0


def _gp_bounds(lam, nu, du, sd, terms):
    """The two truncation bounds of the Gil-Pelaez rule after ``terms`` terms (per form)."""
    U = (np.asarray(terms) - 0.5) * du
    a = 4.0 * lam ** 2 * U[:, None] ** 2
    m = 0.5 * (a / (1.0 + a)) @ nu
    amp = np.exp(-0.25 * np.log1p(a) @ nu)
    return amp / (np.pi * m), du * amp * (U / du) / (np.pi * (m - 1.0)) * sd


def test_gil_pelaez_takes_the_least_term_count_that_its_bounds_allow():
    """Concentrated forms of 400 weights: each form's count is the least of the grid at which
    both bounds are below 2e-12, and the terms left out move the CDF by less than that (a
    sum of four times the terms agrees within 4e-12, the rule's stated total)."""
    from gearmj.analytic.population import gilpelaez

    rng = np.random.default_rng(2)
    nu = np.full(400, 1.0)
    lam = np.stack([np.sort(rng.uniform(0.05, 1.0, 400) ** p)[::-1] for p in (1, 3, 6)])
    lam /= (lam @ nu)[:, None]
    law = gilpelaez.GilPelaez(lam, nu, np.ones(3))
    terms = np.count_nonzero(law.phi, axis=1)
    grid = np.concatenate(gilpelaez._TERM_GRID)
    cdf_b, pdf_b = _gp_bounds(lam, nu, law.du, law.sd, terms)
    assert np.all(cdf_b < 2e-12) and np.all(pdf_b < 2e-12)
    prev = np.array([grid[grid < n].max() for n in terms])
    cdf_p, pdf_p = _gp_bounds(lam, nu, law.du, law.sd, prev)
    assert np.all((cdf_p >= 2e-12) | (pdf_p >= 2e-12))
    # the same rule summed to four times the terms, written out here
    x = law.mean[:, None] + law.sd[:, None] * np.linspace(-4, 4, 9)[None, :]
    k = np.arange(4 * terms.max()) + 0.5
    u = k[None, :] * law.du[:, None]
    phi = np.exp(-0.5 * np.log(1.0 - 2j * lam[:, None, :] * u[:, :, None]) @ nu)
    long = 0.5 - np.einsum("ck,cpk->cp", phi / (np.pi * k),
                           np.exp(-1j * u[:, None, :] * x[:, :, None])).imag
    assert np.max(np.abs(law.cdf(x) - long)) < 4e-12


def test_a_form_too_wide_for_the_real_line_is_refused():
    """One exponential weight would need ~1e12 terms: refused, not truncated."""
    from gearmj.analytic.errors import InputError
    from gearmj.analytic.population import gilpelaez

    with pytest.raises(InputError, match="too wide"):
        gilpelaez.GilPelaez(np.array([[1.0]]), np.array([2.0]), np.array([1.0]))
