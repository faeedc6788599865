"""The loaded MC's ``z`` of an SD against the LPTV reference: a normal-scaled score read from
its interval's own Student-t law (:func:`gearmj.sim.stats.t_normal_score`)."""

import math

import numpy as np
import pytest
import scipy.stats as sps

from gearmj.cli.loaded_reference import interval_dof, sd_z
from gearmj.sim.control_variate import regression_estimate
from gearmj.sim.stats import ensemble, t_interval_score, t_normal_score

Z95 = float(sps.norm.ppf(0.975))
Z99 = float(sps.norm.ppf(0.995))


@pytest.mark.parametrize("dof", [1, 2, 3, 10, 200])
def test_the_score_has_the_tail_probability_of_its_t(dof):
    t = np.array([-40.0, -6.0, -1.5, -0.2, 0.0, 0.3, 2.0, 9.0, 40.0])
    z = t_normal_score(t, dof)
    np.testing.assert_allclose(sps.norm.sf(np.abs(z)), sps.t.sf(np.abs(t), dof), rtol=1e-10)
    np.testing.assert_array_equal(np.sign(z), np.sign(t))
    np.testing.assert_array_equal(t_normal_score(-t, dof), -z)
    assert np.all(np.abs(z) <= np.abs(t))  # t's tails are the heavier


def test_the_score_of_the_closing_note_example_and_of_many_dof():
    # |t_2| = 22: two-sided p = 0.0021, a normal's 3.08 (the old reading said |z| = 10)
    assert t_normal_score(22.0, 2) == pytest.approx(3.0815, abs=1e-4)
    assert 2 * sps.norm.sf(t_normal_score(22.0, 2)) == pytest.approx(0.0020597, rel=1e-4)
    # many degrees of freedom: t is normal, the score is t itself
    assert t_normal_score(2.5, 1e8) == pytest.approx(2.5, rel=1e-6)
    # a tail beyond double precision stays finite (the JSON allows no infinity)
    assert math.isfinite(t_normal_score(1e4, 1e6)) and math.isnan(t_normal_score(math.nan, 2))
    with pytest.raises(ValueError):
        t_normal_score(1.0, 0)


@pytest.mark.parametrize("dof", [1, 2, 6])
def test_the_interval_bounds_score_196(dof):
    """``|z| = 1.96`` exactly where the value under test is a bound of the 95 % interval."""
    q = sps.t.ppf(0.975, dof)
    v, s = 5.0, 0.3
    lo, hi = v - q * s, v + q * s
    assert t_interval_score(v, lo, hi, lo, dof) == pytest.approx(Z95, rel=1e-12)
    assert t_interval_score(v, lo, hi, hi, dof) == pytest.approx(-Z95, rel=1e-12)
    assert t_interval_score(v, lo, hi, v - 2 * s, dof) == pytest.approx(
        float(sps.norm.isf(sps.t.sf(2.0, dof))), rel=1e-12)
    assert math.isnan(t_interval_score(v, v, v, 4.0, dof))


@pytest.mark.parametrize("dof", [2, 5])
def test_sd_z_is_the_variance_t_statistic_against_the_widened_reference(dof):
    """The SD interval is the root of a variance interval ``V +- q s``; the ``z`` is that
    interval's t statistic of ``reference^2 (1 + bias)``, normal-scaled."""
    q = sps.t.ppf(0.975, dof)
    V, s = 4.0, 0.05
    ci = (math.sqrt(V - q * s), math.sqrt(V + q * s))
    ref, bias = 1.97, 0.01   # variance 3.9197 (1.01)
    t = (V - ref * ref * (1 + bias)) / s
    assert sd_z(2.0, ci, ref, bias, dof=dof) == pytest.approx(t_normal_score(t, dof), rel=1e-9)
    # a reference on either bound of the SD interval scores -+1.96
    assert sd_z(2.0, ci, ci[1], 0.0, dof=dof) == pytest.approx(-Z95, rel=1e-9)
    assert sd_z(2.0, ci, ci[0], 0.0, dof=dof) == pytest.approx(Z95, rel=1e-9)


def test_sd_z_with_the_lower_bound_cut_at_zero():
    """``V - q s < 0`` shows as ``lo = 0``; the interval is rebuilt from ``value^2, hi^2``."""
    dof, V, s = 2, 1.0, 0.4
    q = sps.t.ppf(0.975, dof)
    assert V - q * s < 0
    ci = (0.0, math.sqrt(V + q * s))
    assert sd_z(1.0, ci, 0.9, 0.0, dof=dof) == pytest.approx(
        t_normal_score((V - 0.81) / s, dof), rel=1e-9)
    assert math.isnan(sd_z(0.0, (0.0, 0.5), 0.9, 0.0, dof=dof))  # estimate cut at 0 too


def test_no_z_without_scatter_beyond_round_off():
    """Rollouts without a random error are one orbit: their spread is round-off, and a z
    would divide a deterministic difference by it (it came out 5.9e14)."""
    v = 3.0e3
    assert math.isnan(sd_z(v, (v * (1 - 1e-15), v * (1 + 1e-15)), 2.9e3, 0.0, dof=3))
    assert math.isnan(sd_z(v, (v, v), 2.9e3, 0.0, dof=3))
    assert math.isnan(sd_z(v, (None, None), 2.9e3, 0.0, dof=3))
    assert math.isnan(sd_z(v, (v * 0.99, v * 1.01), 2.9e3, 0.0, dof=0))
    assert not math.isnan(sd_z(v, (v * 0.99, v * 1.01), 2.9e3, 0.0, dof=3))


def test_the_degrees_of_freedom_of_a_loaded_run_json():
    cv = {"rollouts": 8, "sd_method": "control variate",
          "control_variate": {"degrees_of_freedom": 6}}
    assert interval_dof(cv) == (6.0, 7.0)
    assert interval_dof({"rollouts": 8, "sd_method": "plain", "control_variate": None}) == (
        7.0, 7.0)


#: synthetic ensembles per case of the tail-frequency check
CASES = 6000
#: the acceptance band of the count of |z| > 2.576 among them: the central 99.99 % of
#: Binomial(CASES, 0.01), so an exact score misses it with probability 1e-4
BAND = tuple(int(b) for b in sps.binom.interval(0.9999, CASES, 0.01))


def _old_z(value, ci, reference):
    """The former reading: SD standard error ``(hi - lo) / (2 x 1.96)`` whatever the law."""
    return (value - reference) / ((ci[1] - ci[0]) / (2.0 * Z95))


@pytest.mark.parametrize("kind", ["control variate, R = 4", "plain, R = 4"])
def test_few_rollouts_exceed_the_99_limit_1_percent_of_the_time(kind):
    """Seeded synthetic runs with a known truth: per-rollout variances ``Y = a + Z + eps``
    with a control ``Z`` of mean 0 and normal ``eps`` (the regression interval's t law with
    R - 2 degrees of freedom is then exact), or ``Y = a + eps`` for the plain t interval
    (R - 1).  The fraction of ``|z| > 2.576`` must lie in the Binomial band of 1 %; the
    former reading of the interval lands far above it (heavy t tails read as normal)."""
    rng = np.random.default_rng(20261217)
    a, R = 1.0, 4
    new = old = 0
    for _ in range(CASES):
        eps = 0.05 * rng.standard_normal(R)
        if kind.startswith("control"):
            z = rng.standard_normal(R)
            fig = regression_estimate(a + 0.3 * z + eps, z).sd
            dof = R - 2
        else:
            fig = ensemble((a + eps)[:, None], root=True)[0]
            dof = R - 1
        ci = (fig.lo, fig.hi)
        new += abs(sd_z(fig.value, ci, math.sqrt(a), 0.0, dof=dof)) > Z99
        old += abs(_old_z(fig.value, ci, math.sqrt(a))) > Z99
    assert BAND[0] <= new <= BAND[1], (new, BAND)
    assert old > BAND[1], (old, BAND)
