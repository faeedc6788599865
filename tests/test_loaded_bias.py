"""The loaded Monte Carlo against the exact periodic response, and its predicted bias.

With no error a loaded run is deterministic: after its transient it sits on the periodic
orbit of the integrator's map, whose variance :func:`gearmj.sim.periodicbias.predict_loaded_bias`
computes exactly.  The references are independent of MuJoCo: the exact continuous periodic
response of :mod:`gearmj.analytic.lptv` (closed form for the rectangular stiffness, harmonic
balance to 1e-7 for the table), and scipy's ``quad`` for the step averages.

Windows are whole orbits of the chosen step (``N`` steps = one mesh period), so the kept
samples hold every phase of the orbit equally.  What is left between the MC and the
prediction is the start: each rollout starts at rest in the static equilibrium, and the
default transient (the slowest mode's decay by 1e3) leaves a residue of that start in the
window.  Measured over the eight cases below with 0.06 s windows: at most 1.16e-4 of a
variance (theta_m, 600 rpm, rectangular), halving when the window doubles (the start's
decaying oscillation against the orbit averages out as 1 / window).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import quad

from gearmj.analytic.description.params import GearParams
from gearmj.analytic.excitation.spectra import band_limited_white
from gearmj.analytic.lptv.meshstiffness import MeshStiffness, StiffnessKind, mesh_frequency_hz
from gearmj.analytic.lptv.model import pair_load
from gearmj.analytic.lti.system import eq11_system
from gearmj.cli.main import main
from gearmj.model.template import Integrator
from gearmj.sim.bias import DEFAULT_BIAS_BOUND
from gearmj.sim.ensemble import MonteCarloConfig
from gearmj.sim.integrator import default_transient_s
from gearmj.sim.loaded import LoadedConfig, run_loaded
from gearmj.sim.loadedstep import loaded_timestep
from gearmj.sim.periodicbias import orbit_period, periodic_reference, step_average

P = GearParams()
RECT = MeshStiffness.rectangular(P)
#: a trapezoidal cycle: ramps of 0.08 cycle between a double- and a single-contact level
TABLE = MeshStiffness(StiffnessKind.TABLE, [0.0, 0.08, 0.5, 0.58], [4.5e8, 4.5e8, 2.6e8, 2.6e8])
NO_ERROR = band_limited_white(0.0, 200.0, sd_m=0.0)
M1 = 200.0
#: start residue allowed between the MC variance and the orbit's (0.06 s windows): measured
#: at most 1.16e-4 (module notes), so 2.5e-4 leaves a factor 2 for other machines' round-off
RESIDUE = 2.5e-4


def _exact(stiffness: MeshStiffness, rpm: float):
    system = eq11_system(P.replace(k_t=stiffness.mean_n_per_m))
    force = pair_load(system, M1, M1 * P.R_b2 / P.R_b1)
    return periodic_reference(system, [stiffness], mesh_frequency_hz(rpm, P.N1), force), system


def _run(stiffness, rpm, timestep_s, steps_per_orbit, *, transient_s=None, window_s=0.06):
    """One error-free rollout whose kept window is a whole number of orbits."""
    lc = LoadedConfig(stiffness, speed_rpm=rpm, input_torque_nm=M1)
    system = eq11_system(P.replace(k_t=stiffness.mean_n_per_m))
    tr = default_transient_s(system) if transient_s is None else transient_s
    first = math.ceil(tr / timestep_s)
    orbits = max(1, math.ceil(window_s / (steps_per_orbit * timestep_s)))
    # kept states are first - 1 .. n_steps - 1 (sim.config.window): orbits * p of them
    n_steps = first - 1 + orbits * steps_per_orbit
    cfg = MonteCarloConfig(rollouts=1, duration_s=n_steps * timestep_s,
                           transient_s=first * timestep_s, timestep_s=timestep_s, threads=1)
    run = run_loaded(NO_ERROR, cfg, lc, control_variate=False)
    assert run.stats.samples == orbits * steps_per_orbit
    return run


@pytest.mark.parametrize("stiffness", [RECT, TABLE], ids=["rectangular", "table"])
def test_step_average_is_the_exact_mean_over_the_step(stiffness):
    f, h = 870.0, 7.3e-6
    t0 = np.random.default_rng(1).uniform(0.0, 0.05, 40)
    got = step_average(stiffness, t0, h, f)
    for t, g in zip(t0, got):
        # breakpoints of k inside the step, so that quad integrates each smooth piece
        cycles = np.arange(math.floor(t * f), math.ceil((t + h) * f) + 1)
        pts = [(c + ph) / f for c in cycles for ph in stiffness.switch_phases()]
        pts = [p for p in pts if t < p < t + h]
        ref = quad(lambda s: float(stiffness.k_of_time(s, f)), t, t + h, points=pts or None,
                   epsabs=0.0, epsrel=1e-13, limit=200)[0] / h
        assert abs(g / ref - 1.0) < 1e-12


def test_orbit_period_finds_whole_orbits_and_refuses_others():
    f = mesh_frequency_hz(1800.0, P.N1)  # 870 Hz: 10 us steps make 10000 steps per 87 periods
    assert orbit_period(1e-5, f) == (10000, 87)
    assert orbit_period(1.0 / f / 297, f) == (297, 1)
    with pytest.raises(Exception, match="whole number of mesh periods"):
        orbit_period(1e-5 * math.sqrt(2.0) / 1.4, f)


def test_prediction_equals_the_mujoco_orbit_at_the_old_10us_default():
    """10 us at 1800 rpm, where RK4 resolves the 32.7 kHz mode poorly: the bias is predicted.

    With the stiffness held at its step mean the variance of theta_1 is 4.2 % high and that
    of theta_2 1.9 % low at this step (midpoint sampling made it 9 % and, on theta_m, 12 %).

    The MC after 0.3 s (the start decayed by exp(-15)) over one whole orbit of 10000 steps
    (87 mesh periods) against the predicted orbit variance: measured within 4e-8.
    """
    ref, _ = _exact(RECT, 1800.0)
    run = _run(RECT, 1800.0, 1e-5, 10000, transient_s=0.3, window_s=0.1)
    b = run.integrator_bias
    assert b is not None and b.orbit_steps == 10000 and b.orbit_cycles == 87
    measured = run.stats.variance[0] / ref.periodic_sd ** 2 - 1.0
    assert b.relative[run.dofs.index("theta_1")] > 0.03  # large: the comparison can fail
    assert b.relative[run.dofs.index("theta_2")] < -0.01
    np.testing.assert_allclose(measured, b.relative, rtol=0, atol=1e-6)


@pytest.mark.parametrize("stiffness", [RECT, TABLE], ids=["rectangular", "table"])
@pytest.mark.parametrize("rpm", [600.0, 1800.0, 3000.0, 4500.0])
def test_every_dof_matches_the_exact_periodic_response_at_the_default_step(stiffness, rpm):
    """The default step (``T_mesh / N`` meeting the 1e-3 bound) and the default transient.

    Every DOF's SD within 1e-3 of the exact periodic SD (the variance's predicted bias is
    within 1e-3, so the SD's within 5e-4, plus the start's residue), and the measured
    variance bias within :data:`RESIDUE` of the predicted one.
    """
    ref, _ = _exact(stiffness, rpm)
    lc = LoadedConfig(stiffness, speed_rpm=rpm, input_torque_nm=M1)
    choice = loaded_timestep(None, lc, Integrator.RK4)
    b = choice.bias
    assert b.worst <= DEFAULT_BIAS_BOUND and b.orbit_cycles == 1
    run = _run(stiffness, rpm, choice.timestep_s, b.orbit_steps)
    np.testing.assert_allclose(run.integrator_bias.relative, b.relative, rtol=0, atol=1e-12)
    sd = np.sqrt(run.stats.variance[0])
    for i, d in enumerate(run.dofs):
        assert abs(sd[i] / ref.periodic_sd[i] - 1.0) <= 1e-3, d
        measured = sd[i] ** 2 / ref.periodic_sd[i] ** 2 - 1.0
        assert abs(measured - b.relative[i]) <= RESIDUE, (d, measured, b.relative[i])


def test_random_part_takes_the_linear_guard_and_weights_by_variance():
    """With an error the prediction mixes the periodic and random biases by their variances."""
    ref, system = _exact(RECT, 1800.0)
    spec = band_limited_white(0.0, 200.0, sd_m=1e-6)
    lc = LoadedConfig(RECT, speed_rpm=1800.0, input_torque_nm=M1)
    b = loaded_timestep(spec, lc, Integrator.RK4).bias
    assert np.all(b.random_variance > 0) and np.all(b.periodic_variance > 0)
    mix = ((b.periodic_relative * b.periodic_variance + b.random_relative * b.random_variance)
           / (b.periodic_variance + b.random_variance))
    np.testing.assert_allclose(b.relative, mix, rtol=1e-12, atol=0)
    np.testing.assert_allclose(b.periodic_variance, ref.periodic_sd ** 2, rtol=1e-9)
    assert b.worst <= DEFAULT_BIAS_BOUND


LOADED_CLI = ["mc", "--mesh-stiffness", "rectangular", "--speed-rpm", "1800", "--input-torque",
              "200", "--error-sd", "0", "--band", "0", "200", "--rollouts", "1", "--threads",
              "1", "--quiet", "--json"]


def test_cli_chooses_the_step_says_so_and_reports_every_dofs_bias(capsys):
    """``gearmj mc`` of a loaded case without --timestep: the chosen step on stderr, the bias
    of every DOF in the JSON, each within the bound (a short window: 0.16 s, 0.15 kept)."""
    assert main(LOADED_CLI + ["--duration", "0.16", "--transient", "0.15"]) == 0
    captured = capsys.readouterr()
    js = json.loads(captured.out)
    assert "297 steps per mesh period" in captured.err and "within 0.001" in captured.err
    assert js["timestep"] == pytest.approx(1.0 / (870.0 * 297), rel=1e-12)
    # every DOF within the bound (the step is chosen on the DOFs); the forces' bias beside
    bias = js["integrator_bias"]
    assert set(bias) == set(js["dofs"]) | set(js["forces"])
    assert max(abs(bias[d]) for d in js["dofs"]) <= 1e-3
    parts = js["integrator_bias_parts"]
    assert parts["orbit_steps"] == 297 and parts["orbit_mesh_periods"] == 1
    assert parts["combined"] == {d: bias[d] for d in js["dofs"]}


@pytest.mark.parametrize("extra, match", [
    (["--timestep", "1e-5"], "use --timestep 3.87012e-06 s"),
    (["--timestep", str(1e-5 * math.sqrt(2.0) / 1.4)], "whole number of mesh periods"),
    (["--bias-bound", "1e-9"], "no timestep down to"),
])
def test_cli_refuses_a_step_it_cannot_vouch_for(capsys, extra, match):
    assert main(LOADED_CLI + ["--duration", "0.16", "--transient", "0.15"] + extra) == 2
    err = capsys.readouterr().err
    assert match in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
