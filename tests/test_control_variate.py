"""The control variate of the loaded Monte Carlo (issue 12, item 6).

The estimator's algebra is tested on synthetic numbers (identities that hold exactly); the
control's closed forms against direct evaluation of the same lines; its known mean against
many cheap draws of the error (no simulation) with a tolerance from their standard error;
and the whole chain against the LPTV analytic SD with a fixed seed, the interval widened by
the simulation's measured bias as in ``tests/test_lptv_mc.py``.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from gearmj.analytic.errors import InputError
from gearmj.analytic.lptv.response import lptv_response
from gearmj.analytic.lptv.model import pair_load
from gearmj.analytic.lptv.meshstiffness import MeshStiffness, mesh_frequency_hz
from gearmj.analytic.description.params import GearParams
from gearmj.analytic.excitation.spectra import band_limited_white
from gearmj.analytic.lti.meansquare import mean_square
from gearmj.analytic.lti.system import eq11_system
from gearmj.cli.main import main
from gearmj.sim.control_variate import regression_estimate, window_average, window_control
from gearmj.sim.runner import InProcessExecutor
from gearmj.sim.loaded import LoadedConfig, run_loaded
from gearmj.sim.loadedstep import loaded_timestep
from gearmj.model.template import Integrator
from gearmj.sim.ensemble import MonteCarloConfig
from gearmj.sim.signals import synthesise
from gearmj.sim.steady import line_response

P = GearParams()
RECT = MeshStiffness.rectangular(P)
LOADED = LoadedConfig(RECT, speed_rpm=1800.0, input_torque_nm=200.0)
#: margin on the SD for what the reference leaves out: the window term is the
#: constant-stiffness one (the loaded random part's differs by the modulation), and the
#: predicted integrator bias leaves out the modulation of the random part
BIAS = 2e-4


def test_window_average_closed_form_equals_direct_mean():
    nu = np.array([0.0, 1e-9, 3.7, 1234.5, -800.0])
    t0, dt, n = 0.137, 1e-5, 997
    t = t0 + dt * np.arange(n)
    direct = np.exp(1j * np.outer(nu, t)).mean(axis=1)
    assert np.allclose(window_average(nu, t0, dt, n), direct, rtol=0, atol=1e-12)


def test_control_equals_direct_variance_of_the_line_response():
    spec = band_limited_white(0.0, 200.0, sd_m=1e-6)
    system = eq11_system(P)
    sig = synthesise(spec, timestep_s=1e-5, period_s=0.2, rng=np.random.default_rng(4))
    t0, dt, n = 0.05 + 1e-5, 1e-5, 15000
    x, m = window_control(system, [sig], [spec], t0, dt, n)
    y = line_response(system, sig, t0 + dt * np.arange(n))
    assert np.allclose(x, y.var(axis=0), rtol=1e-9, atol=0)
    assert np.all(m > 0)


def test_control_mean_is_its_expectation_over_draws():
    """``E[X - m] = 0``: 3000 draws of a short signal, within 4.5 standard errors.

    ``m`` is the exact mean given the line grid; the draws also vary the grid.  Seeded, so
    the test gives the same numbers on every run (measured z = 0.21-0.22 for every DOF).
    """
    spec = band_limited_white(0.0, 100.0, sd_m=1e-6)
    system = eq11_system(P)
    rng = np.random.default_rng(12)
    d = []
    for _ in range(3000):
        sig = synthesise(spec, timestep_s=1e-4, period_s=0.1, rng=rng)
        x, m = window_control(system, [sig], [spec], 0.01, 1e-4, 400)
        d.append((x - m) / m)
    d = np.array(d)
    z = d.mean(axis=0) / (d.std(axis=0, ddof=1) / np.sqrt(d.shape[0]))
    assert np.all(np.abs(z) < 4.5), z


def test_zero_mean_sample_control_gives_the_plain_estimate():
    y = np.array([3.0, 1.0, 4.0, 1.5, 5.0, 9.0])
    z = np.array([-1.0, 1.0, -2.0, 2.0, 0.5, -0.5])  # sample mean exactly 0
    f = regression_estimate(y, z)
    assert f.variance.value == f.variance_plain.value == y.mean()


def test_exactly_linear_response_leaves_no_residual():
    z = np.array([-0.3, 0.1, 0.7, -1.2, 0.4, 0.2, 0.05])
    f = regression_estimate(2.5 + 4.0 * z, z)
    assert f.variance.value == pytest.approx(2.5, rel=1e-14)
    assert f.variance.half_width < 1e-13 and f.rho == pytest.approx(1.0, rel=1e-14)


def test_independent_control_changes_little():
    """An independent control buys nothing: the interval stays about as wide.

    Seeded draw of 400 pairs; the expected reduction is ``(R-2)/(R-1) / (1 - rho^2)``-ish,
    here measured 0.997, and the estimate moves by beta * mean(z), 0.008 of the half-width.
    """
    rng = np.random.default_rng(5)
    y, z = rng.normal(10.0, 1.0, 400), rng.normal(0.0, 1.0, 400)
    f = regression_estimate(y, z)
    assert 0.95 < f.variance_reduction < 1.05
    assert abs(f.variance.value - f.variance_plain.value) < 0.1 * f.variance_plain.half_width


def test_estimator_refuses_too_few_rollouts():
    with pytest.raises(InputError, match="at least 3"):
        regression_estimate(np.ones(2), np.zeros(2))
    with pytest.raises(InputError, match="must be equal"):
        regression_estimate(np.ones(4), np.zeros(3))


def _run(**kw):
    cfg = dict(rollouts=4, duration_s=0.12, transient_s=0.1, seed=9, threads=1)
    cfg.update(kw.pop("cfg", {}))
    return run_loaded(band_limited_white(0.0, 200.0, sd_m=2.5e-6), MonteCarloConfig(**cfg),
                      LOADED, **kw)


def test_controls_identical_for_threads_chunks_and_groups():
    ref = _run()
    for cfg, ex in (({"threads": 2, "chunk_steps": 1700}, None),
                    ({"group": 1, "chunk_steps": 999}, InProcessExecutor(1)),
                    ({"group": 3, "threads": 2}, None)):
        got = _run(cfg=cfg, executor=ex)
        assert np.array_equal(ref.control_variance, got.control_variance)
        assert np.array_equal(ref.control_expected, got.control_expected)
        assert json.dumps(ref.to_json()["control_variate"]) == \
            json.dumps(got.to_json()["control_variate"])


def test_no_control_variate_gives_the_plain_figure():
    on, off = _run(), _run(control_variate=False)
    assert off.control_variance is None and off.to_json()["control_variate"] is None
    a, b = on.to_json(), off.to_json()
    assert a["sd_plain"] == b["sd_plain"] == b["sd"] and b["sd_method"] == "plain"
    assert a["sd_method"] == "control variate" and a["sd"] != b["sd"]


def test_controlled_interval_covers_analytic_and_is_much_narrower():
    """6 rollouts x 0.3 s at 2.5 um, seed 7 (about 2 s).

    What the controlled figure estimates is the expected variance of a rollout's kept window
    about its own mean, not the stationary variance: removing the window mean lowers the
    random part by ``mean(m_i) / V_lti - 1`` (the controls' exact means against the
    constant-stiffness stationary mean square), -5.2e-3 for the rotations here (their slow
    80.7 Hz mode against a 0.16 s window) and +1e-3 for y1.  With the step-mean stiffness the
    controls of the rotations correlate to rho = 1.0000, so their intervals (+-1.05e-3 of the
    SD) see that term; the reference takes it, and each DOF's predicted integrator bias.
    Measured (SD relative to the analytic): y1 -9.1e-4 [-4.2e-3, +2.4e-3]; theta_m -2.1e-3
    [-3.2e-3, -1.1e-3] against a reference of -2.6e-3.
    """
    spec = band_limited_white(0.0, 200.0, sd_m=2.5e-6)
    system = eq11_system(P)
    an = lptv_response(system, [RECT], [spec], f_mesh_hz=mesh_frequency_hz(1800, P.N1),
                       force=pair_load(system, 200.0, 200.0 * P.R_b2 / P.R_b1))
    run = run_loaded(spec, MonteCarloConfig(rollouts=6, duration_s=0.3, seed=7, threads=2),
                     LOADED)
    window = run.control_expected.mean(axis=0) - mean_square(system, spec).mean_square
    target = np.sqrt((an.sd ** 2 + window) * (1.0 + run.integrator_bias.relative))
    cv = run.controlled()
    for i, d in enumerate(run.dofs):
        sd, plain = cv[d].sd, cv[d].sd_plain
        assert sd.lo * (1 - BIAS) <= target[i] <= sd.hi * (1 + BIAS), d
        assert sd.half_width < plain.half_width / 3, d
    assert cv["y1"].rho > 0.99


def test_cli_json_side_by_side_and_flag(capsys):
    base = ["mc", "--mesh-stiffness", "rectangular", "--speed-rpm", "1800", "--input-torque",
            "200", "--error-sd", "1e-6", "--band", "0", "200", "--rollouts", "3",
            "--duration", "0.12", "--transient", "0.1", "--threads", "1", "--json", "--quiet"]
    assert main(base) == 0
    js = json.loads(capsys.readouterr().out)
    cv = js["control_variate"]
    assert js["sd_method"] == "control variate" and cv["degrees_of_freedom"] == 1
    assert set(cv["rho"]) == set(js["sd"]) == set(js["sd_plain"])
    assert cv["sd_plain"] == js["sd_plain"] and cv["sd"] == js["sd"]
    assert main(base + ["--no-control-variate"]) == 0
    js = json.loads(capsys.readouterr().out)
    assert js["control_variate"] is None and js["sd"] == js["sd_plain"]
    assert main(["mc", "--error-sd", "1e-6", "--band", "0", "200", "--rollouts", "2",
                 "--duration", "0.1", "--no-control-variate"]) == 2
    assert "loaded runs only" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize("sd_um", [1.0, 2.5])
def test_done_when_analytic_inside_controlled_interval_of_one_percent(sd_um):
    """Issue 12's done-when with the control variate: 8 rollouts x 0.6 s, seed 11.

    The plain estimate needed 24 and 128 rollouts of 0.6 s for this (tests/test_lptv_mc.py).
    At gearmj mc's default step.  The reference is the analytic SD moved by the window term
    and y1's predicted bias (see the test above): so narrow an interval sees both.  Measured
    y1: 1 um: analytic 2.93260 um, reference 2.93161, controlled 2.93149 [2.93103, 2.93196];
    2.5 um: analytic 3.54449 um, reference 3.54281, controlled 3.54287 [3.54167, 3.54408].
    The analytic figure itself lies outside both intervals.
    """
    spec = band_limited_white(0.0, 200.0, sd_m=sd_um * 1e-6)
    system = eq11_system(P)
    a = lptv_response(system, [RECT], [spec], f_mesh_hz=mesh_frequency_hz(1800, P.N1),
                      force=pair_load(system, 200.0, 200.0 * P.R_b2 / P.R_b1)).sd[0]
    dt = loaded_timestep(spec, LOADED, Integrator.RK4).timestep_s  # gearmj mc's default step
    run = run_loaded(spec, MonteCarloConfig(rollouts=8, duration_s=0.6, seed=11, threads=2,
                                            timestep_s=dt), LOADED)
    window = run.control_expected.mean(axis=0)[0] - mean_square(system, spec).mean_square[0]
    target = np.sqrt((a ** 2 + window) * (1.0 + run.integrator_bias.relative[0]))
    fig = run.controlled()["y1"].sd
    assert fig.half_width / fig.value <= 0.01
    assert fig.lo * (1 - BIAS) <= target <= fig.hi * (1 + BIAS)


def test_interval_has_its_coverage_in_the_linear_normal_model():
    """With ``Y = a + b Z + normal noise`` the R - 2 interval is exact: 95 % coverage.

    4000 seeded ensembles of only 5 rollouts each; the standard error of the observed
    coverage is 0.0034, so 0.935-0.965 is a 4.4-sigma band (measured 0.9508).  The same
    draws with ``t_{R-1} s / sqrt(R)``, which ignores the slope's uncertainty and the lost
    degree of freedom, covered 0.87.
    """
    rng = np.random.default_rng(2)
    hits = 0
    for _ in range(4000):
        z = rng.standard_normal(5)
        f = regression_estimate(1.0 + 2.0 * z + 0.1 * rng.standard_normal(5), z).variance
        hits += f.lo <= 1.0 <= f.hi
    assert 0.935 < hits / 4000 < 0.965
