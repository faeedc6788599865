"""``E sqrt(Q)`` of :mod:`gearmj.analytic.population.gchisq`: the power series of ``log L`` on
its left nodes, and the rule's accuracy on a form shaped as the two-stage reducer's.

The series keeps ``rho^P / ((P + 1) (1 - rho))`` = 1.7e-16 of its first term at most
(``rho = 1e-3``, ``P = 5``), so it matches a sum of ``log1p`` terms (each within an ulp) to a
few 1e-16 relative.  The trapezoid rule's stated accuracy is 4e-8 relative at ``h = 0.75``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from gearmj.analytic.population import gchisq

#: the series' truncation (1.7e-16) plus the round-off of a sum of a few hundred terms
SERIES_REL = 2e-15
#: the stated accuracy of E sqrt at h = 0.75 (gchisq.mean_sqrt)
RULE_REL = 4e-8


def _reducer_like_form() -> tuple[np.ndarray, np.ndarray]:
    """98 chi2(2) weights and 166 chi2(1) weights, decaying as the reducer's do (the top
    two carry ~half the mean, the 41st ~1e-3 of it)."""
    lam = np.r_[0.02 * 0.93 ** np.arange(98), 0.3 * 0.9 ** np.arange(166)]
    nu = np.r_[np.full(98, 2.0), np.full(166, 1.0)]
    return lam / (lam @ nu), nu


def test_the_left_series_keeps_its_relative_accuracy():
    lam, nu = _reducer_like_form()
    t = np.exp(np.arange(-30.0, -7.0, 0.75))
    t = t[2.0 * lam.max() * t <= gchisq._SMALL_T_RHO]
    assert t.size > 20
    exact = -0.5 * np.log1p(2.0 * lam[None, :] * t[:, None]) @ nu
    series = gchisq._log_laplace_small(lam[None, :], nu, t)[0]
    assert np.max(np.abs(series / exact - 1.0)) < SERIES_REL


def test_mean_sqrt_of_a_many_weight_form_converges_in_the_step():
    """h = 0.75 against h = 0.25 (a rule whose error falls as exp(-pi^2 / h): 1e-17 there)
    on a form of 264 weights, and against a wider span."""
    lam, nu = _reducer_like_form()
    forms = np.stack([lam, lam ** 2, np.sqrt(lam)])
    forms = forms / (forms @ nu)[:, None] * np.array([[1.0], [3e-6], [2e4]])   # any scale
    coarse = gchisq.mean_sqrt(forms, nu)
    fine = gchisq.mean_sqrt(forms, nu, h=0.25, span=45.0)
    assert np.all(np.abs(coarse / fine - 1.0) < RULE_REL)
    assert np.all(np.abs(gchisq.mean_sqrt(forms, nu, h=0.5) / fine - 1.0) < RULE_REL / 10)


@pytest.mark.parametrize("k", [2, 40, 300])
def test_mean_sqrt_of_chi_square_from_few_to_many_weights(k):
    """Equal weights: sqrt(Q) is a chi variable.  The rule's error grows as the law
    narrows (measured at h = 0.75: 1.5e-11 at k = 2, 1.7e-8 at 40, 1.4e-8 at 300; before
    the series nodes 3.7e-10, 2.3e-8 and 5.6e-8), within the stated 4e-8; at h = 0.25 it
    is round-off."""
    want = math.sqrt(0.5) * stats.chi.mean(k)
    assert gchisq.mean_sqrt(np.full(k, 0.5), np.ones(k)) == pytest.approx(want, rel=RULE_REL)
    assert gchisq.mean_sqrt(np.full(k, 0.5), np.ones(k), h=0.25) == pytest.approx(want, rel=1e-12)
