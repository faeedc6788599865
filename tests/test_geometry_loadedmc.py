"""The loaded Monte Carlo of a train with a ``geometry`` mesh: ``k_eff`` and the static TE.

``examples/paper_gears.toml`` (the paper's 29/49 teeth, 0.01 mm parabolic tip relief) at
1800 rpm and 200 N m.  Each step holds ``k_eff`` at its exact mean over the step, and the
static TE enters as its equivalent periodic error ``e = W / k_eff - TE`` beside the random
error, in the force law ``k (delta + e) + c (delta' + e')``.  The references are the LPTV
method with the same ``k_eff`` and error (harmonic balance), and the predicted integrator
bias of the discrete periodic orbit with the same step forces.

The step is 10 us (an RK4 bias of up to 2.5 % on a variance, predicted: the comparison
widened by it can fail when the prediction is wrong) and the default transient; fixed seeds.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as sps

from gearmj.analytic.errors import InputError
from gearmj.analytic.lptv.mesherror import MeshError
from gearmj.analytic.lptv.response import lptv_response
from gearmj.cli.main import build_parser
from gearmj.cli.loaded_setup import loaded_case
from gearmj.cli.loaded_reference import window_share
from gearmj.sim.runner import run_plans
from gearmj.sim.ensemble import MonteCarloConfig
from gearmj.sim.loadedmeshes import plan_bias, plan_loaded_meshes
from gearmj.sim.streams import at_offset
from gearmj.sim.periodicerror import PeriodicErrorSignal, WithPeriodicError
from gearmj.sim.signals import synthesise
from gearmj.analytic.excitation.spectra import band_limited_white

ROOT = Path(__file__).resolve().parents[1]
GEARS = str(ROOT / "examples" / "paper_gears.toml")
STEP = 1e-5
DURATION = 0.8  # the default transient (0.637 s) and a 0.16 s window
#: start residue between an error-free run and its predicted orbit variance, as a share of
#: the variance, with the default transient and this window: measured at most 3.0e-4 on the
#: rotations (theta_motor) and 1.7e-7 on the translations and forces; with the transient 1.5
#: times longer 2.0e-5 and 1.3e-8 (it is the start's decaying free motion, slowest on the
#: rotations).  The bounds leave a factor 2 and 3.
RESIDUE_ROTATION = 6e-4
RESIDUE_LINE = 5e-7


@functools.lru_cache(maxsize=None)
def _case(sd: float):
    """The loaded case of the paper's gears (shared: building it is pure and costs seconds)."""
    args = build_parser().parse_args(
        ["mc", "--train", GEARS, "--speed-rpm", "1800", "--input-torque", "200",
         "--error-sd", str(sd), "--band", "0", "200", "--rollouts", "2",
         "--duration", str(DURATION)])
    return loaded_case(args, speed_rpm=1800.0, command="mc")


def _run(case, rollouts: int, seed: int, *, errors=True):
    op = case.op
    cfg = MonteCarloConfig(rollouts=rollouts, duration_s=DURATION, timestep_s=STEP, seed=seed,
                           threads=2)
    plan = plan_loaded_meshes(case.choice.train, case.spectra, cfg, stiffness=case.stiffness,
                              f_base_hz=op.f_base_hz, orders=op.orders, force=case.force,
                              input_dof=op.input_dof, load_torque_nm=op.load_torque_nm,
                              backlash_m=(None,), outputs=case.outputs,
                              errors=case.errors if errors else None)
    run = run_plans([plan])[0]
    ref = lptv_response(case.choice.system, case.stiffness, case.spectra,
                        f_mesh_hz=op.f_base_hz, force=case.force, orders=op.orders,
                        outputs=case.outputs, errors=case.errors if errors else None)
    return run, ref, plan


@pytest.fixture(scope="module")
def random_run():
    """4 rollouts with a 0.3 um white error in 0-200 Hz beside the static TE (the random
    part about a tenth of y_g1's variance, most of the rotations')."""
    case = _case(3e-7)
    return (case, *_run(case, 4, 5))


def test_the_case_carries_the_static_te_as_a_periodic_error():
    case = _case(0.0)
    (err,) = case.errors
    gm = case.geometry["mesh_0"]
    np.testing.assert_allclose(err.error_m, gm.load_sign * gm.mesh_error_m(), rtol=0, atol=0)
    assert np.ptp(err.error_m) > 1e-6  # the relief leaves micrometres of equivalent error


def test_error_free_run_sits_on_the_predicted_orbit_for_every_output():
    """Deterministic: every DOF's and force's variance against the LPTV periodic variance
    times (1 + the predicted bias of the same step forces), within the start's residue."""
    case = _case(0.0)
    run, ref, plan = _run(case, 1, 1)
    b = plan_bias(plan, kept=True)  # the kept window's prediction, every output
    assert b is not None and set(b.dofs) == set(run.dofs) | set(run.forces)
    bias = dict(zip(b.dofs, b.relative))
    assert max(abs(x) for x in bias.values()) > 0.01  # a bias large enough to matter
    measured = {d: run.stats.variance[0, i] / ref.periodic_sd[i] ** 2 - 1.0
                for i, d in enumerate(run.dofs)}
    measured.update({f: run.force_stats.variance[0, j] / ref.force_periodic_sd[j] ** 2 - 1.0
                     for j, f in enumerate(run.forces)})
    for name, m in measured.items():
        tol = RESIDUE_ROTATION if name.startswith("theta") else RESIDUE_LINE
        assert abs(m - bias[name]) <= tol, (name, m, bias[name])


def _plain_half(v, level=0.99):
    """Half width of the Student t interval of the mean of the rollouts' variances."""
    return sps.t.ppf(0.5 + level / 2, v.shape[0] - 1) * v.std(ddof=1) / math.sqrt(v.shape[0])


def test_every_output_within_its_99_interval_widened_by_its_bias(random_run):
    """Every DOF and force: the mean of the rollouts' variances, with its Student t 99 %
    interval, against the LPTV variance times (1 + predicted bias [+ the window's share of
    the slow random motion, DOFs]).  The plain interval: on this pair the control-variate
    interval of the random-dominated rotations is narrower than what the window-share
    prediction resolves (measured with a 1 um error, seed 5: the rotations' controlled
    variance 1.7e-3 below the prediction, interval half-width 7e-4, with or without the TE
    and at 2.5 us as at 10 us)."""
    case, run, ref, plan = random_run
    b = plan_bias(plan, kept=True)  # the kept window's prediction, every output
    bias = dict(zip(b.dofs, b.relative))
    window = window_share(run, b)
    v = run.stats.variance
    for i, d in enumerate(run.dofs):
        target = ref.sd[i] ** 2 * (1.0 + bias[d] + window[d])
        half = _plain_half(v[:, i])
        assert abs(v[:, i].mean() - target) <= half, (d, v[:, i].mean(), half, target)
    v = run.force_stats.variance
    for j, f in enumerate(run.forces):
        target = ref.force_sd[j] ** 2 * (1.0 + bias[f])
        half = _plain_half(v[:, j])
        assert abs(v[:, j].mean() - target) <= half, (f, v[:, j].mean(), half, target)


def test_leaving_out_the_te_would_fail_the_comparison(random_run):
    """The LPTV variance without the TE lies far outside the run's interval (every mesh-line
    output: y_g1, y_g2 and the forces)."""
    case, run, ref, plan = random_run
    without = lptv_response(case.choice.system, case.stiffness, case.spectra,
                            f_mesh_hz=case.op.f_base_hz, force=case.force,
                            orders=case.op.orders, outputs=case.outputs)
    for d in ("y_g1", "y_g2"):
        i = run.dofs.index(d)
        half = _plain_half(run.stats.variance[:, i])
        assert abs(without.sd[i] ** 2 - ref.sd[i] ** 2) > 3.0 * half, d
    for j, f in enumerate(run.forces):
        half = _plain_half(run.force_stats.variance[:, j])
        assert abs(without.force_sd[j] ** 2 - ref.force_sd[j] ** 2) > 3.0 * half, f


def test_the_periodic_signal_is_the_error_curve_and_its_slope():
    err = MeshError(np.array([0.0, 0.3, 0.55, 0.8]), np.array([1e-6, -2e-6, 0.5e-6, 3e-6]))
    f, dt, off = 870.0, 1e-5, 0.25
    sig = PeriodicErrorSignal(err, f, off, dt)
    e, ed = sig.sample(3, 500)
    t = (np.arange(3, 503) + 0.5) * dt
    np.testing.assert_allclose(e, err.of_phase(f * t + off), rtol=0, atol=1e-20)
    h = 1e-9  # central difference inside a segment (no node within h of these samples)
    fd = (err.of_phase(f * (t + h) + off) - err.of_phase(f * (t - h) + off)) / (2 * h)
    np.testing.assert_allclose(ed, fd, rtol=1e-6, atol=1e-9)
    ends = sig.at_offset(1.0).sample(3, 500)[0]
    np.testing.assert_allclose(ends, err.of_phase(f * (t + 0.5 * dt) + off), atol=1e-20)
    rnd = synthesise(band_limited_white(0.0, 200.0, sd_m=1e-6), timestep_s=dt, period_s=0.1,
                     rng=np.random.default_rng(0))
    both = WithPeriodicError(rnd, sig)
    np.testing.assert_array_equal(both.sample(3, 500)[0], rnd.sample(3, 500)[0] + e)
    moved = at_offset(both, 1.0)
    np.testing.assert_allclose(moved.sample(3, 500)[0],
                               at_offset(rnd, 1.0).sample(3, 500)[0] + ends, atol=1e-20)
    assert both.line_omega_rad_s is rnd.line_omega_rad_s  # the control sees the random lines


def test_plan_refuses_errors_it_would_not_apply():
    case = _case(0.0)
    op = case.op
    cfg = MonteCarloConfig(rollouts=1, duration_s=DURATION, timestep_s=STEP, seed=1)
    common = dict(stiffness=case.stiffness, f_base_hz=op.f_base_hz, orders=op.orders,
                  force=case.force, input_dof=op.input_dof, load_torque_nm=op.load_torque_nm,
                  backlash_m=(None,))
    (err,) = case.errors
    with pytest.raises(InputError, match="orders=8"):
        plan_loaded_meshes(case.choice.train, case.spectra, cfg, **common,
                           errors=(MeshError(err.phase, err.error_m, orders=8),))
    with pytest.raises(InputError, match="2 periodic mesh errors for 1 meshes"):
        plan_loaded_meshes(case.choice.train, case.spectra, cfg, **common,
                           errors=(err, err))


def test_cli_json_carries_the_te_and_one_rollout_has_no_z(capsys):
    """``gearmj mc --train paper_gears.toml``: the LPTV reference includes the TE, the mesh
    entry its equivalent error, and a single rollout (no interval) gives null ``z``."""
    import json

    from gearmj.cli.main import main

    code = main(["mc", "--train", GEARS, "--speed-rpm", "1800", "--input-torque", "200",
                 "--error-sd", "0", "--band", "0", "200", "--rollouts", "1",
                 "--duration", "0.1", "--transient", "0.05", "--timestep", str(STEP),
                 "--bias-bound", "0.05", "--json"])
    out = capsys.readouterr()
    assert code == 0, out.err
    d = json.loads(out.out)
    case = _case(0.0)
    ref = lptv_response(case.choice.system, case.stiffness, case.spectra,
                        f_mesh_hz=case.op.f_base_hz, force=case.force, orders=case.op.orders,
                        errors=case.errors)
    assert d["lptv_sd"]["y_g1"] == pytest.approx(ref.sd[0], rel=1e-9)
    gm = case.geometry["mesh_0"]
    assert d["meshes"]["mesh_0"]["periodic_error_peak_to_peak_m"] == pytest.approx(
        np.ptp(gm.mesh_error_m()), rel=1e-12)
    assert set(d["z_sd"]) == set(d["dofs"]) | set(d["forces"])
    assert all(z is None for z in d["z_sd"].values())


#: a two-stage train with a geometry mesh on each stage, both at 870 Hz (g2 and g3 share a
#: shaft and have 49 teeth each), with different reliefs: two different periodic errors
TWO_GEOMETRY_MESHES = """
[[inertia]]
name = "motor"
inertia_kg_m2 = 0.6

[[inertia]]
name = "load"
inertia_kg_m2 = 0.5

[[gear]]
name = "g1"
mass_kg = 0.9
inertia_kg_m2 = 0.001
teeth = 29
module_m = 0.003
pressure_angle_deg = 25
face_width_m = 0.02
bore_diameter_m = 0.030
bearing_stiffness_n_m = 1e7
bearing_damping_n_s_m = 4000

[[gear]]
name = "g2"
mass_kg = 2.6
inertia_kg_m2 = 0.01
teeth = 49
module_m = 0.003
pressure_angle_deg = 25
face_width_m = 0.02
bore_diameter_m = 0.035
bearing_stiffness_n_m = 1e7
bearing_damping_n_s_m = 4000

[[gear]]
name = "g3"
mass_kg = 1.85
inertia_kg_m2 = 2.3e-3
module_m = 0.003
pressure_angle_deg = 20
teeth = 49
face_width_m = 0.03
bore_diameter_m = 0.035
bearing_stiffness_n_m = 2e7
bearing_damping_n_s_m = 6000

[[gear]]
name = "g4"
mass_kg = 6.0
inertia_kg_m2 = 0.06
module_m = 0.003
pressure_angle_deg = 20
teeth = 61
face_width_m = 0.03
bore_diameter_m = 0.05
bearing_stiffness_n_m = 2e7
bearing_damping_n_s_m = 6000

[[shaft]]
ends = ["motor", "g1"]
stiffness_nm_rad = 4e7
damping_nms_rad = 300

[[shaft]]
ends = ["g2", "g3"]
stiffness_nm_rad = 4e7
damping_nms_rad = 300

[[shaft]]
ends = ["g4", "load"]
stiffness_nm_rad = 4e7
damping_nms_rad = 300

[[mesh]]
gears = ["g1", "g2"]
stiffness_n_m = 2.75e8
damping_n_s_m = 1000
stiffness_model = "geometry"
tip_relief_shape = "parabolic"
tip_relief_a_m = 1e-5
tip_relief_b_m = 1e-5

[[mesh]]
gears = ["g3", "g4"]
stiffness_n_m = 6e8
damping_n_s_m = 3000
stiffness_model = "geometry"
tip_relief_a_m = 1.5e-5
"""


def test_two_geometry_meshes_each_take_their_own_te(capsys, tmp_path):
    """Error-free, through ``gearmj mc --json``: every output of a two-mesh train on the
    predicted orbit of both meshes' step forces.  Measured residue with the default
    transient (0.778 s) and a 0.42 s window: at most 3.1e-7 of a variance on the
    translations and forces, 2.3e-4 on the rotations (theta_motor); bounds 1e-6 and 6e-4."""
    import json

    from gearmj.cli.main import main

    path = tmp_path / "two_geometry.toml"
    path.write_text(TWO_GEOMETRY_MESHES)
    code = main(["mc", "--train", str(path), "--speed-rpm", "1800", "--input-torque", "200",
                 "--error-sd", "0", "--band", "0", "200", "--rollouts", "1",
                 "--duration", "1.2", "--timestep", str(STEP), "--bias-bound", "0.1",
                 "--json"])
    out = capsys.readouterr()
    assert code == 0, out.err
    d = json.loads(out.out)
    errors = {k: v["periodic_error_peak_to_peak_m"] for k, v in d["meshes"].items()}
    assert len(errors) == 2 and min(errors.values()) > 1e-6
    assert abs(errors["mesh_0"] / errors["mesh_1"] - 1.0) > 0.1  # two different errors
    sd = {**d["sd"], **d["force_sd"]}
    assert set(sd) == set(d["dofs"]) | set(d["forces"]) and len(sd) == 16
    # the kept window's prediction: the whole orbit's plus the window's part
    bias = {o: b + d["integrator_bias_window"][o] for o, b in d["integrator_bias"].items()}
    assert max(abs(b) for b in bias.values()) > 0.01
    for name, v in sd.items():
        residue = v ** 2 / d["lptv_sd"][name] ** 2 - 1.0 - bias[name]
        tol = 6e-4 if name.startswith("theta") else 1e-6
        assert abs(residue) <= tol, (name, residue)
