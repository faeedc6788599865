"""The loaded Monte Carlo's forces on its own sample grid (:mod:`gearmj.sim.samplingbias`).

Two checks.  First, the grid values of the closed form (:func:`cycle_power` at a run's
phases, with the side of each switch that the run's stiffness law takes) against a brute
force: the rotating steady state of a few error lines stepped by matrix exponentials from
one grid point or switch to the next, its fixed point solved over the period.  Second, the
README's loaded command at small settings: every output's ``z_sd`` within the 99 % limit
(before this module F_mesh read -17.5 at 4 x 0.3 s).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.linalg as sla
from scipy import stats as sps

from gearmj.analytic.lptv.levelpower import cycle_power, segment_form
from gearmj.analytic.lptv.response import build_model
from gearmj.cli.loaded_setup import loaded_case
from gearmj.cli.main import build_parser, main
from gearmj.sim.samplingbias import _levels, sample_phases

README = ["--mesh-stiffness", "rectangular", "--speed-rpm", "1800", "--input-torque", "200",
          "--error-sd", "2.5e-6", "--band", "0", "200"]
H = 9.995002498750625e-06  # the README run's step: 115 steps per mesh period


@pytest.fixture(scope="module")
def pair_form():
    args = build_parser().parse_args(["mc", *README, "--rollouts", "2", "--duration", "0.1"])
    case = loaded_case(args, speed_rpm=1800.0, command="mc")
    model = build_model(case.choice.system, case.stiffness, case.op.f_base_hz, None,
                        outputs=case.outputs)
    return case, model, segment_form(model)


def _brute(model, form, mesh: int, w: float, phase: np.ndarray, k: np.ndarray):
    """|y|^2 at ``phase`` (on the level whose stiffnesses are ``k``) of the rotating steady
    state, by matrix exponentials between every switch and grid point."""
    T = model.period_s
    start, width, kk = model.segments()
    n2 = model.A0.shape[0]
    cuts = np.unique(np.r_[start, phase, 1.0])

    def level_at(x):  # the level that holds (x, next cut)
        return int(np.searchsorted(start, x, side="right") - 1)

    pieces = []  # (exp(A tau), particular solution) from each cut to the next
    for a, b in zip(cuts[:-1], cuts[1:]):
        lv = level_at(a)
        A = model.state_matrix(kk[lv]) - 1j * w * np.eye(n2)
        d = -(kk[lv][mesh] + 1j * w * model.mesh_c[mesh])
        pieces.append((sla.expm(A * (b - a) * T), -np.linalg.solve(A, model.B[mesh] * d)))

    def run(z):  # once round the period, the states at the cuts
        out = [z]
        for E, zp in pieces:
            z = E @ (z - zp) + zp
            out.append(z)
        return out

    Phi = np.eye(n2, dtype=complex)
    for E, _ in pieces:
        Phi = E @ Phi
    g = run(np.zeros(n2, complex))[-1]
    z0 = np.linalg.solve(np.eye(n2) - Phi, g)  # the rotating state is periodic
    states = dict(zip(np.r_[cuts[:-1], 1.0], run(z0)))
    vals = []
    for ph, kv in zip(phase, k):
        z = states[ph] if ph > 0 else states[1.0]
        d = -(kv[mesh] + 1j * w * model.mesh_c[mesh])
        y = model.output_rows(kv) @ z + d * model.feed[:, mesh]
        vals.append(np.abs(y) ** 2)
    return np.array(vals)


def test_grid_values_equal_a_brute_force_steady_state(pair_form):
    case, model, form = pair_form
    f = case.op.f_base_hz
    # phases and switch sides exactly as a run of this step reads them (2 periods kept)
    phase, k, count = sample_phases(case.stiffness, [f], H, 115, 1, (13698, 13698 + 230))
    assert count.sum() == 230
    levels = _levels(form, phase, k)
    assert levels is not None
    for w in (2 * np.pi * 37.0, 2 * np.pi * 151.0):
        _, at = cycle_power(form, 0, [w], phases=phase, levels=levels)
        ref = _brute(model, form, 0, w, phase, k)
        np.testing.assert_allclose(at[0], ref, rtol=1e-7, atol=1e-12 * ref.max())


def test_a_sample_on_a_switch_takes_the_run_side(pair_form):
    """Phase 0 is a switch (high to low at the period's end); the run's (j + 1) h f rounds
    to either side, and the grid value there is the side's force, not the other's."""
    case, model, form = pair_form
    phase, k, count = sample_phases(case.stiffness, [case.op.f_base_hz], H, 115, 1,
                                    (0, 30015))
    at0 = np.flatnonzero(phase == 0.0)
    assert len(at0) == 2  # both sides occur in this run
    levels = _levels(form, phase[at0], k[at0])
    _, at = cycle_power(form, 0, [2 * np.pi * 90.0], phases=phase[at0], levels=levels)
    f_mesh = model.dofs.index("F_mesh")
    assert abs(at[0, 0, f_mesh] - at[0, 1, f_mesh]) > 0.1 * at[0, :, f_mesh].max()
    # the DOFs are continuous across the switch
    np.testing.assert_allclose(at[0, 0, :6], at[0, 1, :6], rtol=1e-9)


@pytest.fixture(scope="module")
def readme_small(tmp_path_factory):
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["mc", *README, "--rollouts", "4", "--duration", "0.6", "--json"])
    assert code == 0
    return json.loads(buf.getvalue())


def test_readme_every_output_z_within_its_99_limit(readme_small):
    d = readme_small
    limit = sps.norm.ppf(0.995)
    assert set(d["z_sd"]) == set(d["dofs"]) | set(d["forces"])
    bad = {o: z for o, z in d["z_sd"].items() if not abs(z) < limit}
    assert not bad, bad
    samp = d["sampling_bias_random"]
    assert set(samp) == set(d["z_sd"])
    # the random part of F_mesh is about 0.1 % of its variance: its grid shift is small
    assert abs(samp["F_mesh"]) < 1e-4
    assert "sampling_bias_random" in d["z_sd_note"]


def test_readme_z_is_the_normal_score_of_the_variance_t_statistic(readme_small):
    """Every output's ``z_sd`` rebuilt from the JSON alone with scipy's own laws: the
    variance interval (the square of ``sd_ci95``) is Student t with the note's degrees of
    freedom (R - 2 = 2 for the controlled DOFs, R - 1 = 3 for the forces), its t statistic
    of the LPTV variance widened by every bias key, and the normal quantile of its CDF."""
    d = readme_small
    assert d["sd_method"] == "control variate" and d["rollouts"] == 4
    assert "2 degrees of freedom for the DOFs, 3 for the forces" in d["z_sd_note"]
    sd, ci = {**d["sd"], **d["force_sd"]}, {**d["sd_ci95"], **d["force_sd_ci95"]}
    for o, z in d["z_sd"].items():
        nu = 2 if o in d["dofs"] else 3
        bias = (d["integrator_bias"][o] + d["integrator_bias_window"].get(o, 0.0)
                + (d["window_bias_random"] or {}).get(o, 0.0) + d["sampling_bias_random"][o])
        lo, hi = ci[o][0] ** 2, ci[o][1] ** 2
        assert ci[o][0] > 0, o  # the interval's lower bound is not cut here
        s = (hi - lo) / (2.0 * sps.t.ppf(0.975, nu))
        t = (0.5 * (lo + hi) - d["lptv_sd"][o] ** 2 * (1.0 + bias)) / s
        assert z == pytest.approx(float(sps.norm.ppf(sps.t.cdf(t, nu))), rel=1e-9, abs=1e-12), o
        assert 0.5 * (lo + hi) == pytest.approx(sd[o] ** 2, rel=1e-12), o


def test_the_run_own_random_orbit_agrees_with_the_sampled_lptv_variance(pair_form):
    """The random part exactly as the run computes it (step maps, midpoint errors, its grid:
    :mod:`gearmj.sim.randomorbit`) against the continuous LPTV random variance on the same
    grid (:mod:`gearmj.sim.samplingbias`): the two differ by the integrator's error alone,
    which for the DOFs the linear guard at the mean stiffness predicts
    (:func:`gearmj.sim.bias.predict_bias`); the grid route is what the reference adds."""
    from gearmj.model.template import Integrator
    from gearmj.sim.bias import predict_bias
    from gearmj.sim.integrator import default_transient_s
    from gearmj.sim.periodicbias import step_average
    from gearmj.sim.randomorbit import discrete_random_variance
    from gearmj.sim.samplingbias import sampled_random_variance

    case, model, form = pair_form
    f, system = case.op.f_base_hz, case.choice.system
    kept = (13698, 13698 + 5 * 115 + 17)  # not a whole number of orbits
    kbar = step_average(case.stiffness[0], np.arange(115) * H, H, f)[:, None]
    j = np.arange(*kept)
    kt = case.stiffness[0].k_of_time((j + 1) * H, f)
    key, cnt = np.unique(np.column_stack([j % 115, kt]), axis=0, return_counts=True)
    samples = [(int(k[0]), k[1:], c / cnt.sum()) for k, c in zip(key, cnt)]
    disc = discrete_random_variance(system, kbar, case.spectra, Integrator.RK4, H,
                                    implicit_damping=None, samples=samples,
                                    outputs=case.outputs,
                                    strip_rad_s=np.log(1e3) / default_transient_s(system))
    grid = sampled_random_variance(system, case.stiffness, case.spectra, f_base_hz=f,
                                   timestep_s=H, kept=kept, p=115, q=1,
                                   outputs=case.outputs)
    guard = predict_bias(system, case.spectra[0], Integrator.RK4, H).relative
    n = system.n
    rel = disc / grid.grid - 1.0
    # the DOFs: the linear guard's bias, to a tenth of its largest value (1.1e-5; they
    # agree to 6e-6: what the stiffness modulation moves to higher frequencies, where the
    # step errs more, is that small a share of the random response)
    np.testing.assert_allclose(rel[:n], guard, atol=0.1 * np.abs(guard).max())
    # the forces' random part: within 2 % (its share of F_mesh's variance is ~1e-3, so
    # its effect on the total, < 2e-5, is a fifth of the README run's interval)
    assert np.all(np.abs(rel[n:]) < 2e-2), rel[n:]
    assert grid.cycle[-1] / (grid.cycle[-1] + 629.58 ** 2) < 2e-3
