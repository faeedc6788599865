"""The exact law of a train's stationary Monte Carlo mean squares (several meshes, one grid).

Every mesh of a rollout puts its lines on the first mesh's grid ``(k + u) dw``
(:func:`gearmj.sim.streams.mesh_realisations`), so a rollout's mean square of a linear output
over whole periods is ``sum_k lam_k chi2_2`` with ``lam_k = sum_m |G_m(w_k)|^2 S_m(w_k) dw``
(:func:`gearmj.sim.intervals.mesh_line_weights`).  Checked without an integrator, as
``tests/test_intervals.py`` checks the pair: the two-stage train's response to each rollout's
lines of both meshes is sampled on the state grid by one inverse FFT (sum-frequency and
cross-mesh terms included), for two different spectra whose bands differ (0-200 Hz white,
0-300 Hz coloured).  The CLI test then runs the whole path through MuJoCo.

Tolerances: sums over ``n`` independent rollouts are taken as normal (3.5 of their own
standard deviations, from the law's cumulants); a coverage over ``T`` ensembles has the
binomial standard deviation ``sqrt(0.95 x 0.05 / T)``.  Seeds are fixed.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from gearmj.analytic.description.files import load_train
from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.spectra import band_limited_white, from_table
from gearmj.analytic.lti.assembly import train_force_outputs, train_system
from gearmj.analytic.lti.meansquare import mean_square
from gearmj.analytic.lti.outputs import output_frequency_response, output_mean_square
from gearmj.cli.main import main
from gearmj.sim import intervals as iv
from gearmj.sim.ensemble import MonteCarloConfig, realisation
from gearmj.sim.meshforces import mesh_seed_sequences
from gearmj.sim.signals import synthesise
from gearmj.sim.streams import mesh_realisations

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
WHITE = band_limited_white(0.0, 200.0, sd_m=1e-6)
COLOURED = from_table([0.0, 50.0, 120.0, 300.0], [0.0, 4e-15, 6e-15, 1e-15])
SPECTRA = (WHITE, COLOURED)
DT_S, DURATION_S = 1e-4, 0.2          # 2000 samples a rollout, 60 bins (5 Hz) up to 300 Hz
ROLLOUTS, TRIALS, SEED = 4, 400, 20261218
N = int(round(DURATION_S / DT_S))


@pytest.fixture(scope="module")
def train_case():
    """The two-stage system, its outputs (every DOF, then every force), each mesh's FRF of
    them and their exact mean squares."""
    train = load_train(EXAMPLES / "two_stage.toml")
    system = train_system(train)
    forces = train_force_outputs(train, system)
    modal = [iv.modal_frf(system.for_mesh(m)) for m in range(2)]

    def frf(m):
        def both(w):   # the forces from the modal H, as output_frequency_response forms them
            H, iw = modal[m](w), 1j * w[:, None]
            G = (H @ forces.Dx.T + iw * (H @ forces.Dv.T) + forces.De[:, m][None, :]
                 + iw * forces.Ded[:, m][None, :])
            return np.concatenate([H, G], axis=1)
        return both

    w = np.linspace(1.0, 2000.0, 7)
    for m in range(2):   # a mesh force cancels k e at low frequency: round-off of k e
        np.testing.assert_allclose(frf(m)(w)[:, system.n:],
                                   output_frequency_response(system, forces, w, mesh=m),
                                   rtol=1e-9, atol=1e-12 * np.abs(forces.De).max())
    exact = np.concatenate([mean_square(system, SPECTRA).mean_square,
                            output_mean_square(system, forces, SPECTRA).mean_square])
    names = tuple(system.dofs) + tuple(forces.names)
    return names, [frf(0), frf(1)], exact


def _rollout(frfs, seed: int, index: int):
    """One rollout drawn as the train's Monte Carlo draws it: its exact sampled mean square of
    every output, the line-sum closed form, that sum without the cross-mesh terms, and the
    law's weights (K, nout)."""
    sigs = mesh_realisations(SPECTRA, seed=seed, index=index, timestep_s=DT_S,
                             period_s=DURATION_S)
    u, dw = sigs[0].shift, sigs[0].dw_rad_s
    spec, apart = None, 0.0
    for frf, sig in zip(frfs, sigs):
        k = np.rint(sig.line_omega_rad_s / dw - u).astype(int)
        c = frf(sig.line_omega_rad_s) * sig.line_amplitude_m[:, None]
        spec = np.zeros((N, c.shape[1]), complex) if spec is None else spec
        np.add.at(spec, k % N, c)
        apart = apart + (np.abs(c) ** 2).sum(axis=0) / 2
    t = (np.arange(N) + 1) * DT_S          # state j holds time (j + 1) dt
    z = np.roll(np.fft.ifft(spec, axis=0) * N, -1, axis=0)
    y = np.real(z * np.exp(1j * u * dw * t)[:, None])
    lam = iv.mesh_line_weights(sigs, SPECTRA, frfs)
    return np.mean(y * y, axis=0), (np.abs(spec) ** 2).sum(axis=0) / 2, apart, lam


@pytest.fixture(scope="module")
def draws(train_case):
    """TRIALS x ROLLOUTS rollouts: sampled mean squares (T, R, nout) and weights."""
    _, frfs, _ = train_case
    X, lams = [], []
    for trial in range(TRIALS):
        rows = [_rollout(frfs, SEED + trial, r) for r in range(ROLLOUTS)]
        X.append([row[0] for row in rows])
        lams.append([row[3] for row in rows])
    return np.array(X), lams


def test_meshes_share_the_first_meshs_grid_and_keep_their_own_amplitudes():
    """Mesh 0 draws exactly as ``synthesise`` does from its stream; mesh 1 takes its shift
    and draws only its amplitudes from its own stream."""
    sigs = mesh_realisations(SPECTRA, seed=3, index=2, timestep_s=DT_S, period_s=DURATION_S)
    seqs = mesh_seed_sequences(3, 2, 2)
    first = synthesise(WHITE, timestep_s=DT_S, period_s=DURATION_S,
                       rng=np.random.default_rng(seqs[0]))
    assert np.array_equal(sigs[0].line_amplitude_m, first.line_amplitude_m)
    assert sigs[1].shift == sigs[0].shift == first.shift
    z = np.random.default_rng(seqs[1]).standard_normal((sigs[1].line_omega_rad_s.size, 2))
    w = sigs[1].line_omega_rad_s
    amp = np.sqrt(2.0 * COLOURED.S(w) * sigs[1].dw_rad_s) * (z[:, 0] + 1j * z[:, 1])
    assert np.array_equal(sigs[1].line_amplitude_m, amp)
    other = synthesise(COLOURED, timestep_s=DT_S, period_s=DURATION_S,
                       rng=np.random.default_rng(1), shift=(first.shift + 0.5) % 1.0)
    with pytest.raises(ValueError, match="one grid"):
        iv.mesh_line_weights((sigs[0], other), SPECTRA, [lambda w: w[:, None]] * 2)
    for bad in (1.0, -0.1, float("nan")):
        with pytest.raises(InputError, match="outside"):
            synthesise(COLOURED, timestep_s=DT_S, period_s=DURATION_S,
                       rng=np.random.default_rng(1), shift=bad)


def test_pair_stream_is_todays_draw_bit_for_bit():
    """The pair (and a one-mesh train) still draw ``u`` first, then the amplitudes, from the
    rollout's own stream: rebuilt here from the stream itself."""
    cfg = MonteCarloConfig(rollouts=3, duration_s=DURATION_S, timestep_s=DT_S, seed=9)
    for i in range(3):
        rng = np.random.default_rng(np.random.SeedSequence(9).spawn(i + 1)[i])
        u = rng.uniform()
        sig = realisation(WHITE, cfg, i)
        z = rng.standard_normal((sig.line_omega_rad_s.size, 2))
        w = (np.arange(sig.line_omega_rad_s.size) + u) * sig.dw_rad_s
        amp = np.sqrt(2.0 * WHITE.S(w) * sig.dw_rad_s) * (z[:, 0] + 1j * z[:, 1])
        assert sig.shift == u and np.array_equal(sig.line_omega_rad_s, w)
        assert np.array_equal(sig.line_amplitude_m, amp)
        (one,) = mesh_realisations((WHITE,), seed=9, index=i, timestep_s=DT_S,
                                   period_s=DURATION_S)
        assert np.array_equal(one.period_e, sig.period_e)


def test_sampled_sequences_equal_the_one_grid_line_sum(train_case):
    """Each rollout's sampled mean square equals ``sum_k |sum_m G_m A_mk|^2 / 2`` within 0.1
    of one rollout's SD (the neglected sum-frequency terms; measured up to 0.03), while
    leaving out the cross-mesh terms would miss by far more (measured 0.4-0.5)."""
    _, frfs, _ = train_case
    for r in range(3):
        X, closed, apart, lam = _rollout(frfs, 5, r)
        sd = 2.0 * np.sqrt((lam ** 2).sum(axis=0))     # one rollout's SD under the law
        assert np.all(np.abs(X - closed) < 0.1 * sd), np.abs(X - closed) / sd
        assert np.max(np.abs(X - apart) / sd) > 0.2


def test_law_mean_and_variance_match_the_sampled_sequences(train_case, draws):
    """Over all 1600 rollouts the sampled mean squares have the law's mean ``2 sum lam`` and
    variance ``4 sum lam^2``: the summed deviations within 3.5 SD, from the law's cumulants
    (``k2 = 4 sum lam^2``, ``k4 = 96 sum lam^4`` for 2 dof weights, so
    ``Var (X - E)^2 = k4 + 2 k2^2``).  The law's mean averaged over the rollouts' shifts
    equals the exact mean square within 3.5 SD of its own scatter (unbiased over ``u``).
    Measured: mean deviations -1.65 .. -0.83 SD, variance deviations -1.43 .. -0.72 SD (the
    outputs of one rollout are correlated), shift-averaged mean within 7e-5 of exact."""
    names, _, exact = train_case
    X, lams = draws
    X = X.reshape(-1, len(names))
    lam = [l for row in lams for l in row]
    E = np.array([2.0 * l.sum(axis=0) for l in lam])
    k2 = np.array([4.0 * (l ** 2).sum(axis=0) for l in lam])
    k4 = np.array([96.0 * (l ** 4).sum(axis=0) for l in lam])
    z_mean = (X - E).sum(axis=0) / np.sqrt(k2.sum(axis=0))
    z_var = (((X - E) ** 2).sum(axis=0) - k2.sum(axis=0)) / np.sqrt((k4 + 2 * k2 ** 2).sum(0))
    assert np.all(np.abs(z_mean) < 3.5), dict(zip(names, z_mean))
    assert np.all(np.abs(z_var) < 3.5), dict(zip(names, z_var))
    se = E.std(axis=0, ddof=1) / np.sqrt(E.shape[0])
    assert np.all(np.abs(E.mean(axis=0) - exact) < 3.5 * se + 1e-9 * exact)


def test_interval_covers_95_percent_for_two_meshes(train_case, draws):
    """Over 400 ensembles of 4 rollouts x 0.2 s the exact 95 % interval covers the exact mean
    square in 93-97 % of them (binomial SD 0.0109 at 400 trials: 95 % +- 1.8 SD), for a
    bearing, the slowest rotation, the fastest and the second mesh's force.  On theta_motor
    (about 11 effective dof per rollout) Student's t on the same draws misses low more often
    than high.  Measured: 95.25-96.25 % on all 16 outputs; t on theta_motor 21 low and 7 high
    misses (y_g1: 28 and 7)."""
    names, _, exact = train_case
    X, lams = draws
    checked = ("y_g1", "theta_motor", "theta_g2", "F_mesh_1")
    cols = [names.index(n) for n in checked]
    cover = np.zeros(len(cols))
    m = names.index("theta_motor")
    q = stats.t.ppf(0.975, ROLLOUTS - 1)
    t_low = t_high = 0
    for trial in range(TRIALS):
        forms = iv.rollout_forms(checked, lambda r: lams[trial][r][:, cols], ROLLOUTS)
        z = iv.pivot_z(forms, X[trial][:, cols].mean(axis=0), exact[cols])
        cover += np.abs(z) <= stats.norm.ppf(0.975)
        x = X[trial][:, m]
        t = (x.mean() - exact[m]) / (x.std(ddof=1) / np.sqrt(ROLLOUTS))
        t_low, t_high = t_low + (t < -q), t_high + (t > q)
    coverage = cover / TRIALS
    assert np.all((coverage >= 0.93) & (coverage <= 0.97)), dict(zip(checked, coverage))
    assert t_low > 2 * t_high, (t_low, t_high)


def test_stationary_forms_of_a_train_run_are_the_one_grid_weights(train_case):
    """A two-rollout train run: :func:`stationary_forms` with one spectrum per mesh is
    :func:`rollout_forms` of the one-grid weights (DOFs and forces, each mesh's FRF by the
    direct solve), and a spectrum count other than the mesh count is refused."""
    from gearmj.analytic.lti.frf import frequency_response
    from gearmj.sim.ensemble import run_ensemble

    train = load_train(EXAMPLES / "two_stage.toml")
    system = train_system(train)
    forces = train_force_outputs(train, system)
    cfg = MonteCarloConfig(rollouts=2, duration_s=0.1, transient_s=0.0, seed=4)
    run = run_ensemble(SPECTRA, cfg, model=train)
    got = iv.stationary_forms(system, SPECTRA, run, outputs=forces)
    assert got.reason == "" and got.dofs is not None and got.forces is not None

    def weights(r):
        sigs = mesh_realisations(SPECTRA, seed=cfg.seed, index=r,
                                 timestep_s=run.config.timestep_s, period_s=cfg.period_s)
        return iv.mesh_line_weights(sigs, SPECTRA, [
            lambda w, m=m: np.concatenate(
                [frequency_response(system, w, mesh=m).H,
                 output_frequency_response(system, forces, w, mesh=m)], axis=1)
            for m in range(2)])

    want = iv.rollout_forms(tuple(system.dofs) + forces.names, weights, 2)
    n = system.n
    for forms, rows in ((got.dofs, slice(0, n)), (got.forces, slice(n, None))):
        # the run's DOF weights come from the modal FRF, these from the direct solve
        np.testing.assert_allclose(forms.lam, iv.rollout_forms(
            forms.names, lambda r: weights(r)[:, rows], 2).lam, rtol=1e-6)
        np.testing.assert_allclose(forms.effective_dof, want.effective_dof[rows], rtol=1e-6)
    for bad in ((WHITE,), WHITE):
        with pytest.raises(InputError, match="meshes"):
            iv.stationary_forms(system, bad, run, outputs=forces)


def test_two_stage_cli_reports_the_exact_law_within_99_percent(capsys):
    """``gearmj mc --train two_stage.toml`` (4 x 0.2 s, seed 7): quadratic-form intervals and
    z for every DOF and force, each z within the two-sided 99 % limit 2.576 (measured: up to
    1.53), inside its interval exactly when ``|z| <= 1.96``, and no skew warning."""
    rc = main(["mc", "--train", str(EXAMPLES / "two_stage.toml"), "--error-sd", "1e-6",
               "--band", "0", "200", "--rollouts", "4", "--duration", "0.2", "--seed", "7",
               "--json", "--quiet"])
    data = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert data["ci_method"] == {
        "mean": "student_t", "force_mean": "student_t", "psd": "student_t", "rms": "quadratic_form", "sd": "quadratic_form",
        "z_mean_square": "quadratic_form", "force_rms": "quadratic_form",
        "force_sd": "quadratic_form", "z_force_mean_square": "quadratic_form"}
    assert data["interval_warnings"] == []
    z = {**data["z_mean_square"], **data["z_force_mean_square"]}
    assert len(z) == 16 and all(abs(v) <= stats.norm.ppf(0.995) for v in z.values()), z
    bias = data["integrator_bias"]
    for group, rms, exact in (("rms_ci95", "rms", "analytic_rms"),
                              ("force_rms_ci95", "force_rms", "analytic_force_rms")):
        for name, (lo, hi) in data[group].items():
            target = data[exact][name] * np.sqrt(1.0 + (bias.get(name, 0.0)
                                                        if rms == "rms" else 0.0))
            assert lo < data[rms][name] < hi
            assert (lo <= target <= hi) == (abs(z[name]) <= stats.norm.ppf(0.975))
