"""Monte Carlo of a gear train with several meshes (gearmj.sim.ensemble and the kernel).

* The threaded, chunked kernel equals a plain Python ``mj_step`` loop bit for bit for the
  two-stage train (two meshes, one error stream each, forces summed into qfrc_applied), for
  both starts; the streamed force outputs equal the forces evaluated on that loop's states
  with the errors summed line by line at the state times.
* Same seed, same numbers for any threads, chunk and group size, and on a Dask cluster.
* A one-mesh train draws exactly the pair's error stream.
* Agreement with the analytic method: tolerance from the ensemble's own interval (3.5
  standard errors, the done-when criterion) plus the predicted integrator bias, fixed seed.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from gearmj.analytic.lti.meansquare import mean_square
from gearmj.analytic.lti.outputs import output_mean_square
from gearmj.analytic.excitation.spectra import band_limited_white, from_table
from gearmj.analytic.description.files import load_train
from gearmj.analytic.lti.assembly import train_force_outputs, train_system
from gearmj.cli.main import main
from gearmj.sim.runner import run_plans
from gearmj.sim.meshforces import error_qfrc
from gearmj.sim.ensemble import MonteCarloConfig, Start, realisation
from gearmj.sim.ensemble import plan_ensemble, run_ensemble
from gearmj.sim.streams import mesh_realisations, stationary_state
from gearmj.sim.strategies import compiled_train

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
WHITE = band_limited_white(0.0, 200.0, sd_m=1e-6)
# a second, different error for mesh 1: coloured, one-sided per Hz over 0-300 Hz
COLOURED = from_table([0.0, 50.0, 120.0, 300.0], [0.0, 4e-15, 6e-15, 1e-15])


@pytest.fixture(scope="module")
def two_stage():
    return load_train(EXAMPLES / "two_stage.toml")


def _reference(train, spectra, cfg, run, start):
    """Rollout 0 by a plain mj_step loop: its qpos trace and its outputs' mean squares."""
    tm, system = compiled_train(train, cfg.timestep_s, cfg.integrator)
    sigs = mesh_realisations(spectra, seed=cfg.seed, index=0, timestep_s=cfg.timestep_s,
                             period_s=cfg.period_s)
    e = np.stack([s.sample(0, run.n_steps)[0] for s in sigs], axis=-1)
    ed = np.stack([s.sample(0, run.n_steps)[1] for s in sigs], axis=-1)
    qfrc = error_qfrc(system, tm.qvel_index, tm.model.nv, e, ed)
    d = mujoco.MjData(tm.model)
    if start is Start.STATIONARY:
        x0, v0 = stationary_state(system, sigs)
        d.qpos[tm.qpos_index] = x0
        d.qvel[tm.qvel_index] = v0
    x = np.empty((run.n_steps, system.n))
    v = np.empty((run.n_steps, system.n))
    for n in range(run.n_steps):
        d.qfrc_applied[:] = qfrc[n]
        mujoco.mj_step(tm.model, d)
        x[n] = d.qpos[tm.qpos_index]
        v[n] = d.qvel[tm.qvel_index]
    t = (1 + np.arange(run.n_steps)) * cfg.timestep_s  # state n holds time (n + 1) dt
    es = np.stack([s.at_times(t)[0] for s in sigs], axis=-1)   # direct sum of the lines
    eds = np.stack([s.at_times(t)[1] for s in sigs], axis=-1)
    f = train_force_outputs(train, system).evaluate(x, v, es, eds)
    return x, np.mean(f ** 2, axis=0)


@pytest.mark.parametrize("start", list(Start))
def test_two_mesh_rollout_equals_plain_mj_step_loop(two_stage, start):
    spectra = (WHITE, COLOURED)
    cfg = MonteCarloConfig(rollouts=2, duration_s=0.02, transient_s=0.0, seed=3, threads=2,
                           chunk_steps=333, trace_s=0.02, start=start)
    run = run_ensemble(spectra, cfg, model=two_stage)
    x, f_ms = _reference(two_stage, spectra, cfg, run, start)
    assert run.trace.shape == x.shape
    assert np.array_equal(run.trace, x)
    assert np.any(x != 0)
    assert run.forces == train_force_outputs(two_stage, train_system(two_stage)).names
    # the kernel re-samples the errors at the state times by FFT, the reference sums lines
    np.testing.assert_allclose(run.force_stats.mean_square[0], f_ms, rtol=1e-9)


def test_one_mesh_train_draws_the_pairs_stream():
    train = load_train(EXAMPLES / "paper_pair.toml")
    cfg = MonteCarloConfig(rollouts=3, duration_s=0.1, seed=9)
    for i in range(3):
        (mine,) = mesh_realisations((WHITE,), seed=9, index=i, timestep_s=cfg.timestep_s,
                                    period_s=cfg.period_s)
        pair = realisation(WHITE, cfg, i)
        assert np.array_equal(mine.period_e, pair.period_e)
        assert np.array_equal(mine.line_amplitude_m, pair.line_amplitude_m)
    assert len(train.meshes) == 1


@pytest.mark.parametrize("threads, chunk, group", [(1, 20000, 1), (2, 777, 3)])
def test_same_seed_same_train_numbers_for_any_threads_and_chunks(two_stage, threads, chunk,
                                                                 group):
    base = dict(rollouts=4, duration_s=0.1, seed=5, transient_s=0.02)
    spectra = (WHITE, COLOURED)
    ref = run_ensemble(spectra, MonteCarloConfig(**base, threads=2, chunk_steps=20000),
                       model=two_stage)
    got = run_ensemble(spectra, MonteCarloConfig(
        **base, threads=threads, chunk_steps=chunk, group=group), model=two_stage)
    for field in ("mean", "mean_square", "variance", "psd_m2_per_rad_s"):
        assert np.array_equal(getattr(got.stats, field), getattr(ref.stats, field)), field
        assert np.array_equal(getattr(got.force_stats, field),
                              getattr(ref.force_stats, field)), field


@pytest.mark.skipif(importlib.util.find_spec("distributed") is None,
                    reason="dask[distributed] is not installed")
def test_train_plan_identical_on_dask_cluster(two_stage):
    from gearmj.execution.dask_cluster import connect

    plan = plan_ensemble((WHITE, COLOURED),
                         MonteCarloConfig(rollouts=3, duration_s=0.05, seed=4, threads=1),
                         model=two_stage)
    ref = run_plans([plan])[0]
    with connect("local:2", rollouts_per_task=1) as ex:
        got = run_plans([plan], executor=ex)[0]
    for field in ("mean_square", "psd_m2_per_rad_s"):
        assert np.array_equal(getattr(got.stats, field), getattr(ref.stats, field))
        assert np.array_equal(getattr(got.force_stats, field), getattr(ref.force_stats, field))


@pytest.mark.slow
def test_different_mesh_spectra_combine_bias_per_mesh(two_stage):
    """The per-mesh bias prediction against the bias measured on the same rollouts: each
    rollout's MuJoCo mean square over the exact continuous response to its own lines
    (sampled at the state times, as :mod:`gearmj.sim.steady` does for one mesh).

    A realisation's bias is the line-power-weighted mean of the per-frequency bias, so it
    scatters about the prediction with the random line powers: the pooled measurement must
    agree within 3.5 standard errors of that scatter between rollouts, plus 2 % of the
    prediction for the line grid's Riemann sum.  A wide band (0-2 kHz on the first mesh)
    makes the bias large enough to measure.  Measured at seed 8 (the meshes on one line
    grid): the pooled bias is within 1.9 standard errors of the prediction on every DOF,
    0.87-1.04 of it on all but theta_g1 (0.34, within 0.9 standard errors).
    """
    from gearmj.analytic.lti.frf import frequency_response

    wide = band_limited_white(0.0, 2000.0, sd_m=1e-6)
    spectra = (wide, COLOURED)
    cfg = MonteCarloConfig(rollouts=24, duration_s=0.1, transient_s=0.0, seed=8,
                           bias_bound=None, start=Start.STATIONARY)
    plan = plan_ensemble(spectra, cfg, model=two_stage)
    b = plan.integrator_bias
    assert b is not None and b.dofs == plan.dofs and np.all(np.isfinite(b.relative))
    run = run_plans([plan])[0]
    system = train_system(two_stage)
    cols = [system.dofs.index(d) for d in run.dofs]
    t = (1 + np.arange(run.n_steps)) * cfg.timestep_s  # state n holds time (n + 1) dt
    exact = np.empty((cfg.rollouts, len(cols)))
    for r in range(cfg.rollouts):
        x = np.zeros((t.size, len(cols)))
        for m, sig in enumerate(mesh_realisations(spectra, seed=cfg.seed, index=r,
                                                  timestep_s=cfg.timestep_s,
                                                  period_s=cfg.period_s)):
            c = frequency_response(system, sig.line_omega_rad_s, mesh=m).H[:, cols] \
                * sig.line_amplitude_m[:, None]
            for s0 in range(0, t.size, 2000):
                ph = np.exp(1j * np.outer(t[s0:s0 + 2000], sig.line_omega_rad_s))
                x[s0:s0 + 2000] += np.real(ph @ c)
        exact[r] = np.mean(x * x, axis=0)
    ratio = run.stats.mean_square / exact - 1.0           # each rollout's measured bias
    pooled = run.stats.mean_square.sum(axis=0) / exact.sum(axis=0) - 1.0
    se = ratio.std(axis=0, ddof=1) / np.sqrt(cfg.rollouts)
    assert np.max(np.abs(b.relative)) > 1e-4              # measurable
    np.testing.assert_array_less(np.abs(pooled - b.relative),
                                 3.5 * se + 0.02 * np.abs(b.relative) + 1e-9)


def test_per_mesh_bias_equals_whole_train_bias_for_equal_spectra(two_stage):
    """Superposition: two equal (but distinct) spectra take the per-mesh path, one shared
    spectrum the whole-train prediction; a 0-2 kHz band makes the bias large enough to
    compare (up to 5e-4).  They differ only by the exact weights against the quadrature."""
    wide = band_limited_white(0.0, 2000.0, sd_m=1e-6)
    twin = band_limited_white(0.0, 2000.0, sd_m=1e-6)
    cfg = MonteCarloConfig(rollouts=1, duration_s=0.1, bias_bound=None)
    whole = plan_ensemble((wide, wide), cfg, model=two_stage).integrator_bias.relative
    per_mesh = plan_ensemble((wide, twin), cfg, model=two_stage).integrator_bias.relative
    assert np.max(np.abs(whole)) > 1e-4
    np.testing.assert_allclose(per_mesh, whole, rtol=1e-6)


def test_train_ensemble_agrees_with_analytic_on_bearings(two_stage):
    """Bearing DOFs and bearing forces within 3.5 SE of their own ensemble plus the bias."""
    spectra = (WHITE, WHITE)
    cfg = MonteCarloConfig(rollouts=8, duration_s=0.5, seed=3, threads=2)
    run = run_ensemble(spectra, cfg, model=two_stage)
    system = train_system(two_stage)
    exact = mean_square(system, spectra).mean_square
    forces = output_mean_square(system, train_force_outputs(two_stage, system), spectra)
    bias = run.integrator_bias.relative
    R = cfg.rollouts
    checked = 0
    for stats, names, target, rel in ((run.stats, run.dofs, exact, bias),
                                      (run.force_stats, run.forces, forces.mean_square, None)):
        for i, name in enumerate(names):
            if not (name.startswith("y_") or name.startswith("F_bearing_")):
                continue
            ms = stats.mean_square[:, i]
            se = ms.std(ddof=1) / np.sqrt(R)
            b = rel[i] if rel is not None else 0.0
            assert abs(ms.mean() - target[i] * (1 + b)) <= 3.5 * se, name
            checked += 1
    assert checked == 8


def test_cli_mc_train_json(capsys, two_stage):
    rc = main(["mc", "--train", str(EXAMPLES / "two_stage.toml"), "--error-sd", "1e-6",
               "--band", "0", "200", "--rollouts", "2", "--duration", "0.05", "--seed", "1",
               "--set", "gear.g4.mass_kg=6.5", "--json", "--quiet", "--threads", "1"])
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    assert data["dofs"] == list(two_stage.dofs)
    assert data["forces"] == ["F_bearing_g1", "F_bearing_g2", "F_bearing_g3",
                              "F_bearing_g4", "F_mesh_0", "F_mesh_1"]
    for key in ("rms", "rms_ci95", "z_mean_square", "analytic_rms", "integrator_bias"):
        assert set(data[key]) == set(data["dofs"]), key
    for key in ("force_rms", "force_rms_ci95", "analytic_force_rms", "z_force_mean_square",
                "force_mean", "force_sd"):
        assert set(data[key]) == set(data["forces"]), key
    assert set(data["meshes"]) == {"mesh_0", "mesh_1"}
    # --set reached the model: the analytic figure is that of the edited train
    edited = load_train(EXAMPLES / "two_stage.toml", assignments=["gear.g4.mass_kg=6.5"])
    an = mean_square(train_system(edited), (WHITE, WHITE))
    assert data["analytic_rms"]["y_g4"] == pytest.approx(float(an.rms[3]), rel=1e-9)


@pytest.mark.parametrize("extra, words", [
    (["--input-torque", "5", "--periods", "2"], "--periods"),
    (["--error-model", "production"], "production"),
    (["--params", "x.toml"], "--params"),
])
def test_cli_mc_train_refuses_pair_only_options(capsys, extra, words):
    rc = main(["mc", "--train", str(EXAMPLES / "two_stage.toml"), "--error-sd", "1e-6",
               "--band", "0", "200", "--rollouts", "2", "--duration", "0.05", *extra])
    err = capsys.readouterr().err
    assert rc == 2 and words in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_pair_mc_json_gains_force_names(capsys):
    rc = main(["mc", "--error-sd", "1e-6", "--band", "0", "200", "--rollouts", "2",
               "--duration", "0.05", "--seed", "2", "--json", "--quiet", "--threads", "1"])
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    assert data["forces"] == ["F_bearing_1", "F_bearing_2", "F_mesh"]
    for key in ("mean", "sd", "rms", "rms_ci95", "z_mean_square", "analytic_rms"):
        assert set(data[key]) == {"y1", "y2", "theta_1", "theta_2", "theta_m", "theta_b"}
    assert set(data["analytic_force_rms"]) == set(data["forces"])


@pytest.mark.slow
def test_done_when_two_stage_mc_agrees_with_analytic(capsys):
    """Issue 11's done-when: every bearing DOF and bearing force within |z| < 3.5."""
    train = str(EXAMPLES / "two_stage.toml")
    assert main(["mc", "--train", train, "--error-sd", "1e-6", "--band", "0", "200",
                 "--rollouts", "16", "--duration", "2", "--seed", "7", "--json",
                 "--quiet"]) == 0
    mc = json.loads(capsys.readouterr().out)
    assert main(["analytic", "--train", train, "--error-sd", "1e-6", "--band", "0", "200",
                 "--json"]) == 0
    an = json.loads(capsys.readouterr().out)
    for d in (d for d in mc["dofs"] if d.startswith("y_")):
        assert mc["analytic_rms"][d] == pytest.approx(an["rms"][d], rel=1e-9)
        assert abs(mc["z_mean_square"][d]) < 3.5, d
    for f in (f for f in mc["forces"] if f.startswith("F_bearing_")):
        assert mc["analytic_force_rms"][f] == pytest.approx(an["force_rms"][f], rel=1e-9)
        assert abs(mc["z_force_mean_square"][f]) < 3.5, f


def test_train_timestep_beyond_its_own_stability_limit_is_refused(two_stage):
    from gearmj.analytic.errors import InputError

    # the limit comes from the train's own extracted system: about 13.37 us for RK4
    with pytest.raises(InputError, match="stability limit"):
        plan_ensemble((WHITE, WHITE),
                      MonteCarloConfig(rollouts=1, duration_s=0.01, timestep_s=1.36e-5),
                      model=two_stage)


def test_train_divergence_is_detected_not_returned(two_stage):
    from gearmj.sim.ensemble import SimulationDiverged

    cfg = MonteCarloConfig(rollouts=2, duration_s=0.05, transient_s=0.0, timestep_s=2.0e-5,
                           check_stability=False, chunk_steps=500)
    with pytest.raises(SimulationDiverged):
        run_ensemble((WHITE, WHITE), cfg, model=two_stage)
