"""``log L(s)`` with the small weights as one power series, against extended precision."""

from __future__ import annotations

import numpy as np
import pytest

from gearmj.analytic.population import gchisq, laplace
from gearmj.analytic.population.laplace import log_laplace, log_laplace_direct


def _forms(n_forms: int = 12, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Forms shaped like a production batch's: a run of 60 chi2(2) weights and one of 200
    chi2(1) weights, each descending over eleven decades, normalised to mean 1."""
    rng = np.random.default_rng(seed)
    nu = np.r_[np.full(60, 2.0), np.full(200, 1.0)]
    lam = np.concatenate([np.sort(10.0 ** rng.uniform(-13, -1, (n_forms, 60)))[:, ::-1],
                          np.sort(10.0 ** rng.uniform(-13, -0.5, (n_forms, 200)))[:, ::-1]],
                         axis=1)
    return lam / (lam @ nu)[:, None], nu


def _reference(lam, nu, s):
    z = 1 + 2 * lam.astype(np.longdouble)[:, None, :] * s.astype(np.clongdouble)[:, :, None]
    return -0.5 * np.sum(np.log(z) * nu.astype(np.longdouble), axis=-1)


def _nodes(kind: str, n_forms: int) -> np.ndarray:
    if kind == "talbot":       # the contour of gchisq's CDF at x = 0.3 and 3 (mean 1)
        r = 2.0 * 24 / (5.0 * np.where(np.arange(n_forms) % 2, 0.3, 3.0))
        return (r[:, None] * gchisq._SHAPE).astype(complex)
    u = (np.arange(300) + 0.5) * 0.8                # Gil-Pelaez midpoints
    return -1j * np.broadcast_to(u, (n_forms, u.size))


@pytest.mark.parametrize("kind", ["talbot", "gil-pelaez"])
def test_series_is_as_exact_as_the_products(kind):
    """Both routes against the sum of logarithms in extended precision: the series adds
    nothing measurable to the products' own round-off (a few logarithms of up to ~60 each,
    summed in double precision: a few 1e-14 of L)."""
    lam, nu = _forms()
    s = _nodes(kind, lam.shape[0])
    ref = _reference(lam, nu, s)
    err = {f.__name__: float(np.max(np.abs(np.expm1((f(lam, nu, s) - ref).astype(complex)))))
           for f in (log_laplace, log_laplace_direct)}
    assert err["log_laplace"] < 1e-13, err
    assert err["log_laplace"] < 2 * err["log_laplace_direct"] + 1e-15, err


def test_the_series_carries_the_small_weights(monkeypatch):
    """On these forms most weights go into the series: the products see under half."""
    lam, nu = _forms()
    s = _nodes("talbot", lam.shape[0])
    widths = []
    direct = laplace.log_laplace_direct

    def spy(l, n, x):
        widths.append(l.shape[-1])
        return direct(l, n, x)

    monkeypatch.setattr(laplace, "log_laplace_direct", spy)
    log_laplace(lam, nu, s)
    assert widths and widths[0] < nu.size / 2, widths


def test_unsorted_or_other_layouts_multiply_every_factor():
    lam, nu = _forms()
    s = _nodes("talbot", lam.shape[0])
    shuffled = lam[:, ::-1].copy()                       # ascending runs: no series
    nu_r = nu[::-1].copy()
    assert np.array_equal(log_laplace(shuffled, nu, s), log_laplace_direct(shuffled, nu, s))
    assert np.array_equal(log_laplace(lam[:, ::-1], nu_r, s), log_laplace_direct(lam[:, ::-1], nu_r, s))


def test_quantiles_stay_within_their_stated_accuracy(monkeypatch):
    """Quantiles through the series against the same Newton iteration on the products
    alone: both stop at |F - p| <= 1e-12, so they agree to the root tolerance (gchisq
    states 1e-9 relative)."""
    from gearmj.analytic.population import gilpelaez

    lam, nu = _forms(n_forms=20, seed=5)
    p = np.array([0.5, 0.95])
    fast = gchisq.quantile(lam[:, None, :], nu, p)
    monkeypatch.setattr(gchisq, "_log_laplace", log_laplace_direct)
    monkeypatch.setattr(gilpelaez, "log_laplace", log_laplace_direct)
    slow = gchisq.quantile(lam[:, None, :], nu, p)
    assert np.allclose(fast, slow, rtol=1e-9, atol=0)


@pytest.mark.parametrize("kind", ["talbot", "gil-pelaez", "real"])
def test_products_are_exact_to_round_off(kind):
    """The products alone (groups of eight; at complex nodes one logarithm per node after
    exact power-of-2 scalings, at real nodes no square roots) against extended precision:
    within a few 1e-14 of L, as a sum of a few hundred logarithms would be."""
    lam, nu = _forms()
    if kind == "real":                                 # E sqrt's nodes, t = exp(y)
        s = np.broadcast_to(np.exp(np.arange(-6.0, 8.0, 0.75)), (lam.shape[0], 19))
    else:
        s = _nodes(kind, lam.shape[0])
    ref = _reference(lam, nu, s)
    got = log_laplace_direct(lam, nu, s)
    assert np.iscomplexobj(got) == (kind != "real")
    assert np.max(np.abs(np.expm1((got - ref).astype(complex)))) < 1e-13


def test_products_of_many_groups_take_a_logarithm_each():
    """Past 512 groups of eight a node's groups are not multiplied together (their product
    could underflow): 4800 weights, still exact to round-off (one rounding per factor and
    product, at most ``W eps`` in ``log L``: 5e-13; ``log L`` reaches 1e3 on this contour)."""
    rng = np.random.default_rng(8)
    nu = np.r_[np.full(800, 2.0), np.full(4000, 1.0)]
    lam = np.sort(rng.uniform(0.0, 1.0, (2, nu.size)) ** 4, axis=1)[:, ::-1]
    lam = lam / (lam @ nu)[:, None]
    s = _nodes("talbot", 2)
    assert (800 // 8 + 4000 // 8) > laplace._MAX_GROUPS
    ref = _reference(lam, nu, s)
    err = np.abs(np.expm1((log_laplace_direct(lam, nu, s) - ref).astype(complex)))
    assert np.max(err) < nu.size * np.finfo(float).eps
