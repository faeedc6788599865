"""Coverage of the Monte Carlo mean-square intervals for short rollouts of slow outputs.

The interval procedure is tested without an integrator: rollouts drawn as the Monte Carlo
draws them, their response to the Table 1 pair's lines computed exactly (for the check of
the orthogonal-line law, sampled on the state grid by one inverse FFT, sum-frequency terms
included), so many seeds are cheap.  The seed-5 command then checks the whole path through
MuJoCo, and the production check's interval gets its own coverage test.

Tolerances: with ``T`` trials at a true coverage of 0.95 the observed coverage has the
binomial standard deviation ``sqrt(0.95 x 0.05 / T)``, stated with each test.  The seeds
are fixed.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from gearmj.analytic.description.params import GearParams
from gearmj.analytic.excitation.spectra import band_limited_white
from gearmj.analytic.lti.meansquare import mean_square
from gearmj.analytic.lti.system import eq11_system
from gearmj.model.template import Integrator
from gearmj.sim import intervals as iv
from gearmj.sim.formlaw import QuadraticFormLaw
from gearmj.sim.ensemble import MonteCarloConfig, realisation

SPEC = band_limited_white(0.0, 12000.0, sd_m=1e-6)
ROTATIONS = ("theta_1", "theta_2", "theta_m", "theta_b")
R, DURATION_S, DT_S = 8, 0.5, 4e-5   # 12.5 kHz Nyquist: above the 12 kHz band
TRIALS, MASTER_SEED = 1100, 20261217


@pytest.fixture(scope="module")
def pair():
    system = eq11_system(GearParams())
    return system, iv.modal_frf(system), mean_square(system, SPEC).rms ** 2


def gil_pelaez_cdf(lam, nu, x: float) -> float:
    """``P(sum lam chi2(nu) <= x)`` by adaptive quadrature of the Gil-Pelaez integral, in
    unit pieces of ``u`` until the integrand's envelope is below 1e-16."""
    from scipy.integrate import quad

    keep = lam > 0
    lam, nu = lam[keep], nu[keep]

    def f(u):
        return np.imag(np.exp(-0.5 * np.log(1 - 2j * u * lam) @ nu - 1j * u * x)) / u

    total, a = 0.0, 0.0
    while np.exp(-0.25 * np.log1p(4 * a * a * lam * lam) @ nu) / max(a, 1e-300) > 1e-16:
        total += quad(f, a, a + 1.0, epsabs=1e-15, epsrel=1e-13, limit=200)[0]
        a += 1.0
    return 0.5 - total / np.pi


def _trial(system, frf, seed: int, cols=None):
    """Per-rollout exact sampled mean squares (R, len(cols)) of the DOFs ``cols`` (default
    all) and the trial's forms (all DOFs)."""
    cols = list(range(system.n)) if cols is None else list(cols)
    cfg = MonteCarloConfig(rollouts=R, duration_s=DURATION_S, transient_s=0.0,
                           timestep_s=DT_S, integrator=Integrator.RK4, seed=seed)
    n = int(round(DURATION_S / DT_S))
    X, weights = [], []
    for r in range(R):
        sig = realisation(SPEC, cfg, r)
        H = frf(sig.line_omega_rad_s)
        weights.append(np.abs(H) ** 2 * (SPEC.S(sig.line_omega_rad_s) * sig.dw_rad_s)[:, None])
        k = np.rint(sig.line_omega_rad_s / sig.dw_rad_s - sig.shift).astype(int)
        spec = np.zeros((n, len(cols)), complex)
        np.add.at(spec, k % n, H[:, cols] * sig.line_amplitude_m[:, None])
        t = (np.arange(n) + 1) * DT_S          # state j holds time (j + 1) dt
        z = np.roll(np.fft.ifft(spec, axis=0) * n, -1, axis=0)
        y = np.real(z * np.exp(1j * sig.shift * sig.dw_rad_s * t)[:, None])
        X.append(np.mean(y * y, axis=0))
    forms = iv.rollout_forms(system.dofs, lambda r: weights[r], R)
    return np.array(X), forms


@pytest.mark.parametrize("spread", [3.0, 0.3])
def test_law_cdf_agrees_with_adaptive_gil_pelaez(spread):
    """The law's midpoint-rule CDF and quantiles agree with adaptive quadrature of the same
    Gil-Pelaez integral, for a few-dof form and a concentrated one (400 weights)."""
    rng = np.random.default_rng(3)
    n = 40 if spread > 1 else 400
    lam = rng.exponential(size=n) ** spread
    nu = np.full(n, 2.0)
    law = QuadraticFormLaw(lam, nu)
    for p in (0.025, 0.5, 0.975):
        q = law.quantile(p)
        assert law.cdf(q) == pytest.approx(p, abs=1e-12)
        assert gil_pelaez_cdf(lam, nu, q) == pytest.approx(p, abs=1e-10)


def test_sequences_match_the_closed_form_window_average(pair):
    """The FFT sequences' mean squares equal the line sum to the size of the neglected
    sum-frequency terms (well below the rollout scatter)."""
    system, frf, _ = pair
    X, forms = _trial(system, frf, 5)
    cfg = MonteCarloConfig(rollouts=R, duration_s=DURATION_S, transient_s=0.0,
                           timestep_s=DT_S, integrator=Integrator.RK4, seed=5)
    for r in range(2):
        sig = realisation(SPEC, cfg, r)
        diag = (np.abs(frf(sig.line_omega_rad_s) * sig.line_amplitude_m[:, None]) ** 2).sum(0) / 2
        rel = np.abs(X[r] / diag - 1.0)
        cv = 1.0 / np.sqrt(forms.effective_dof / 2.0)   # one rollout's relative SD
        assert np.all(rel < 0.1 * cv), (rel, cv)


def test_seed5_case_is_inside_3p5_and_t_was_not(pair):
    """The 8 x 0.5 s case at seed 5: Student t puts theta_m at z = -4.6, the law at -2.0."""
    system, frf, ms = pair
    X, forms = _trial(system, frf, 5)
    z = iv.pivot_z(forms, X.mean(axis=0), ms)
    assert np.all(np.abs(z) <= 3.5), z
    m = system.dofs.index("theta_m")
    t = (X[:, m].mean() - ms[m]) / (X[:, m].std(ddof=1) / np.sqrt(R))
    assert t < -3.5   # the defect the law removes


@pytest.mark.slow
def test_interval_covers_95_percent_for_short_rollouts_of_the_rotations(pair):
    """Over 1100 ensembles of 8 rollouts x 0.5 s the 95 % interval covers the analytic mean
    square in 93-97 % of them for every rotation.

    Each rollout is drawn as :func:`gearmj.sim.signals.synthesise` draws it (a uniform line
    offset ``u`` and circular Gaussian amplitudes on the model's spectrum), its mean square
    taken as the orthogonal-line sum (which the sampled sequences match: see above).  At 1100
    trials the binomial SD of the coverage is 0.0066, so 93-97 % is +-3 of them.  Student's
    t on the same draws, for contrast, misses low on theta_m far more often than high.
    Measured: 94.8, 95.2, 95.4, 95.4 %; Student's t on theta_m 46 low and 20 high misses.
    """
    system, frf, ms = pair
    cols = [system.dofs.index(d) for d in ROTATIONS]
    rng = np.random.default_rng(MASTER_SEED)
    dw = 2 * np.pi / DURATION_S
    k = np.arange(0, int(np.ceil(SPEC.band_rad_s[1] / dw)))
    cover = np.zeros(len(cols))
    t_low = t_high = 0
    q = stats.t.ppf(0.975, R - 1)
    m = ROTATIONS.index("theta_m")
    for _ in range(TRIALS):
        weights, X = [], []
        for _ in range(R):
            w = (k + rng.uniform()) * dw
            lam = np.abs(frf(w)[:, cols]) ** 2 * (SPEC.S(w) * dw)[:, None]
            weights.append(lam)
            X.append(rng.chisquare(2.0, k.size) @ lam)
        X = np.array(X)
        forms = iv.rollout_forms(ROTATIONS, lambda r: weights[r], R)
        mbar = X.mean(axis=0)
        for j, c in enumerate(cols):
            p = forms.laws[j].cdf(mbar[j] / ms[c])
            cover[j] += 0.025 <= p <= 0.975
        t = (mbar[m] - ms[cols[m]]) / (X[:, m].std(ddof=1) / np.sqrt(R))
        t_low += t < -q
        t_high += t > q
    coverage = cover / TRIALS
    assert np.all((coverage >= 0.93) & (coverage <= 0.97)), dict(zip(ROTATIONS, coverage))
    assert t_low > 2 * t_high, (t_low, t_high)


@pytest.mark.slow
def test_seed5_command_has_every_z_within_3p5(capsys):
    """``gearmj mc --error-sd 1e-6 --band 0 12000 --rollouts 8 --duration 0.5 --seed 5``:
    Student t gave theta_m z = -4.6; the quadratic-form scores are all within 3.5."""
    import json

    from gearmj.cli.main import main

    rc = main(["mc", "--error-sd", "1e-6", "--band", "0", "12000", "--rollouts", "8",
               "--duration", "0.5", "--seed", "5", "--json", "--quiet"])
    data = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert data["ci_method"]["z_mean_square"] == "quadratic_form"
    z = {**data["z_mean_square"], **data["z_force_mean_square"]}
    assert all(abs(v) <= 3.5 for v in z.values()), z
    for d, (lo, hi) in data["rms_ci95"].items():
        assert lo < data["rms"][d] < hi


PRODUCTION_TRIALS, PRODUCTION_GEARBOXES = 1000, 16


@pytest.mark.slow
def test_production_mean_interval_covers_95_percent():
    """The report's 16-gearbox check at 3000 rpm (class 7, y1): over 1000 seeds of 16
    gearboxes drawn from the exact law, the mean-RMS interval covers in 93-97 % (binomial
    SD 0.0069 at 1000 trials, so the band is +-2.9 of them)."""
    from gearmj.analytic.excitation.production import pair_gears, production_model
    from gearmj.analytic.population.distribution import population

    p = GearParams()
    pop = population(production_model(pair_gears(p), 7), eq11_system(p), [3000.0])
    j = pop.dofs.index("y1")
    keep = pop.lam[0, j] > 0
    lam, nu = pop.lam[0, j][keep], pop.nu[keep]
    exact = pop.mean_rms[0, j]
    rng = np.random.default_rng(MASTER_SEED)
    n = PRODUCTION_GEARBOXES
    cover = 0
    for _ in range(PRODUCTION_TRIALS):
        ms = (rng.chisquare(np.broadcast_to(nu, (n, nu.size))) * lam).sum(axis=1)
        s_lo, s_hi, z = iv.scale_pivot(lam, nu, ms)
        lo, hi = exact * np.sqrt(s_lo), exact * np.sqrt(s_hi)
        inside = lo <= exact <= hi
        assert inside == (abs(z) <= stats.norm.ppf(0.975))
        cover += inside
    assert 0.93 <= cover / PRODUCTION_TRIALS <= 0.97, cover


def test_skew_warning_names_only_skewed_outputs():
    """Where Student's t stays in use: a column with ~50 effective dof over 8 rollouts is
    named (predicted extra low-tail miss 0.012), one with ~2000 is not (0.002)."""
    from gearmj.sim.stats import t_skew_warning

    rng = np.random.default_rng(4)
    few = rng.chisquare(50, 8) / 50
    many = rng.chisquare(2000, 8) / 2000
    warn = t_skew_warning(np.stack([few, many], axis=1), ("theta_m", "y1"))
    assert len(warn) == 1 and warn[0].startswith("theta_m (") and "effective dof" in warn[0]
