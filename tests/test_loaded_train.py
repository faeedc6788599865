"""The loaded Monte Carlo on a gear train: time-varying meshes at their own frequencies.

Every DOF and every bearing and mesh force of ``examples/two_stage.toml`` (rectangular
stiffness on both meshes, 1800 rpm, 200 N m, 1 um error in 0-200 Hz) against the LPTV method;
the pair as the one-mesh train against the default pair; backlash and ``quality --confirm``
on a train.  Fixed seeds, short rollouts.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as sps

from gearmj.analytic.lptv.meshstiffness import MeshStiffness
from gearmj.cli.main import main
from gearmj.cli.loaded_reference import window_share
from gearmj.sim.control_variate import regression_estimate
from gearmj.sim.loadedmeshes import plan_bias
from gearmj.sim.periodicbias import step_average

ROOT = Path(__file__).resolve().parents[1]
TWO = str(ROOT / "examples" / "two_stage.toml")
PAIR = str(ROOT / "examples" / "paper_pair.toml")
CASE = ["--mesh-stiffness", "rectangular", "--speed-rpm", "1800", "--input-torque", "200",
        "--error-sd", "1e-6", "--band", "0", "200"]


def _json(capsys, argv):
    code = main(argv)
    out = capsys.readouterr()
    assert code == 0, out.err
    return json.loads(out.out)


@pytest.fixture(scope="module")
def two_stage_run():
    """The library run behind ``gearmj mc --train two_stage.toml`` (4 rollouts x 0.3 s)."""
    import argparse

    from gearmj.cli.loaded_setup import loaded_case
    from gearmj.cli.main import build_parser
    from gearmj.cli.mc_loaded import _step_choice, loaded_inputs
    from gearmj.sim.runner import run_plans
    from gearmj.analytic.lptv.response import lptv_response
    from gearmj.model.template import Integrator
    from gearmj.sim.ensemble import MonteCarloConfig
    from gearmj.sim.loadedmeshes import plan_loaded_meshes

    args = build_parser().parse_args(["mc", "--train", TWO, *CASE, "--rollouts", "4",
                                      "--duration", "0.3", "--seed", "3"])
    assert isinstance(args, argparse.Namespace)
    case = loaded_case(args, speed_rpm=1800.0, command="mc")
    model, spectra, inputs, _, _ = loaded_inputs(args)
    dt = _step_choice(model, spectra[0], Integrator.RK4, inputs, bound=1e-3).timestep_s
    cfg = MonteCarloConfig(rollouts=4, duration_s=0.3, timestep_s=dt, seed=3, threads=2)
    op = case.op
    plan = plan_loaded_meshes(case.choice.train, case.spectra, cfg, stiffness=case.stiffness,
                              f_base_hz=op.f_base_hz, orders=op.orders, force=case.force,
                              input_dof=op.input_dof, load_torque_nm=op.load_torque_nm,
                              backlash_m=(None, None), outputs=case.outputs)
    run = run_plans([plan])[0]
    ref = lptv_response(case.choice.system, case.stiffness, case.spectra,
                        f_mesh_hz=op.f_base_hz, force=case.force, orders=op.orders,
                        outputs=case.outputs)
    return run, ref, plan


def test_two_stage_every_output_within_its_99_interval_widened_by_its_bias(two_stage_run):
    run, ref, plan = two_stage_run
    b = plan_bias(plan, kept=True)  # the kept window's prediction, every output
    assert b is not None and b.orbit_steps > 0
    bias = dict(zip(b.dofs, b.relative))
    assert set(bias) == set(run.dofs) | set(run.forces)
    window = window_share(run, b)  # the kept window's share of the slow random motion
    assert set(window) == set(run.dofs)
    z = run.control_variance - run.control_expected
    for i, d in enumerate(run.dofs):  # DOFs: the control-variate estimate of the variance
        cv = regression_estimate(run.stats.variance[:, i], z[:, i], level=0.99)
        target = ref.sd[i] ** 2 * (1.0 + bias[d] + window[d])
        assert cv.variance.lo <= target <= cv.variance.hi, (d, cv.variance, target)
    v = run.force_stats.variance  # forces: the plain Student t interval of the variance
    t99 = sps.t.ppf(0.995, v.shape[0] - 1)
    for j, f in enumerate(run.forces):
        half = t99 * v[:, j].std(ddof=1) / math.sqrt(v.shape[0])
        target = ref.force_sd[j] ** 2 * (1.0 + bias[f])
        assert abs(v[:, j].mean() - target) <= half, (f, v[:, j].mean(), half, target)


def test_two_stage_control_variate_reduces_the_variance_tenfold(two_stage_run):
    run, _, _ = two_stage_run
    cv = run.controlled()
    red = {d: c.variance_reduction for d, c in cv.items()}
    assert min(red.values()) >= 10.0, red


def test_cli_two_stage_loaded_json_lists_every_output(capsys):
    """The issue's command, shortened: every DOF and force with sd, interval, bias and z."""
    T = 49.0 / (1800.0 / 60.0 * 29.0)  # common period: one turn of the intermediate shaft
    data = _json(capsys, ["mc", "--train", TWO, *CASE, "--rollouts", "3", "--duration",
                          "0.06", "--transient", "0.03", "--seed", "3", "--timestep",
                          repr(T / 10733), "--threads", "2", "--json", "--quiet"])
    outs = data["dofs"] + data["forces"]
    assert len(data["dofs"]) == 10 and len(data["forces"]) == 6
    for key in ("lptv_sd", "integrator_bias", "z_sd"):
        assert set(data[key]) == set(outs), key
    assert all(data["integrator_bias"][o] is not None for o in outs)
    assert all(math.isfinite(data["z_sd"][o]) for o in outs)
    assert set(data["meshes"]) == {"mesh_0", "mesh_1"}
    assert data["timestep"] == T / 10733


def test_backlash_on_a_train_exits_0_with_every_output(capsys, tmp_path):
    """A mesh's own ``backlash_m`` key wins; ``--backlash`` fills the mesh without one."""
    text = Path(TWO).read_text()
    head, sep, tail = text.rpartition("[[mesh]]")
    toml = tmp_path / "gapped.toml"
    toml.write_text(head + sep + tail.replace("damping_n_s_m = 3000",
                                              "damping_n_s_m = 3000\nbacklash_m = 3e-5"))
    T = 49.0 / (1800.0 / 60.0 * 29.0)
    data = _json(capsys, ["mc", "--train", str(toml), *CASE, "--backlash", "2e-5",
                          "--rollouts", "2", "--duration", "0.04", "--transient", "0.02",
                          "--seed", "1", "--timestep", repr(T / 10733), "--json", "--quiet"])
    assert data["method"] == "mj_step+mjcb_passive"
    assert data["backlash_m"] == {"mesh_0": 2e-5, "mesh_1": 3e-5}
    assert "no backlash" in data["lptv_reference"]
    for o in data["dofs"] + data["forces"]:
        assert math.isfinite(data["sd"].get(o, data.get("force_sd", {}).get(o)))


def test_pair_as_train_equals_the_default_pair(capsys):
    """paper_pair.toml through the train path against the default pair's own path: the same
    model values, error stream, step and arithmetic, so bitwise the same figures."""
    common = [*CASE, "--rollouts", "3", "--duration", "0.12", "--transient", "0.06",
              "--seed", "3", "--timestep", repr(1.0 / 870.0 / 460), "--json", "--quiet",
              "--threads", "2"]  # 460 steps per mesh period (870 Hz)
    pair = _json(capsys, ["mc", *common])
    train = _json(capsys, ["mc", "--train", PAIR, *common])
    names = {"y1": "y_g1", "y2": "y_g2", "theta_1": "theta_g1", "theta_2": "theta_g2",
             "theta_m": "theta_motor", "theta_b": "theta_load"}
    for d, t in names.items():
        for key in ("sd", "sd_plain", "mean"):
            assert train[key][t] == pair[key][d], (key, d)


def test_quality_confirm_on_a_train(capsys):
    data = _json(capsys, ["quality", "--train", TWO, "--class", "7", "--confirm", "7",
                          "--rollouts", "3",
                          "--duration", "0.4", "--json"])
    chk = data["mc_confirmation"][0]
    outs = data["dofs"] + data["forces"]
    assert set(chk["z_mean_square"]) == set(outs)
    # 3 rollouts: Student t with 2 degrees of freedom at 99.9 %
    assert max(abs(v) for v in chk["z_mean_square"].values()) < sps.t.ppf(0.9995, 2)


def test_step_average_honours_the_stiffness_phase():
    """The exact step mean of a phased rectangular stiffness against a fine midpoint sum."""
    k = MeshStiffness.two_level(2.0e8, 1.4).with_phase(1.1)
    f, h = 870.0, 7.3e-5
    t = np.array([0.0, 1.3e-4, 4.41e-4])
    fine = np.array([k.k_of_time(t0 + (np.arange(20000) + 0.5) * h / 20000, f).mean()
                     for t0 in t])
    # the midpoint sum misplaces each jump by at most h / 20000: an error <= (k_max - k_min)
    # / 20000 per jump, 2 jumps at most in 0.064 mesh cycles: < 5e-5 of the mean
    np.testing.assert_allclose(step_average(k, t, h, f), fine, rtol=1e-4)
    assert not np.allclose(step_average(k.with_phase(0.0), t, h, f), fine, rtol=1e-2)


def test_a_diverging_train_run_fails_loudly(capsys):
    """An error of 100 m drives accelerations past MuJoCo's 1e10 limit: a one-line error and
    exit status 2, never a silently reset state."""
    T = 49.0 / (1800.0 / 60.0 * 29.0)
    argv = ["mc", "--train", TWO, *CASE, "--rollouts", "1", "--duration", "0.03",
            "--transient", "0.01", "--seed", "1", "--timestep", repr(T / 10733), "--json",
            "--quiet"]
    argv[argv.index("1e-6")] = "100"
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error" in err[0], err


def test_same_numbers_for_any_grouping_chunking_threads_and_pickling(two_stage_run):
    """A loaded train plan is a pure function of (plan, rollout id): groups, chunk sizes,
    thread counts and a pickle round trip (what a Dask worker receives) change no bit."""
    import dataclasses
    import pickle

    from gearmj.sim.kernel import simulate_group

    _, _, plan = two_stage_run
    short = dataclasses.replace(plan, n_steps=3000, first_kept=1000, block=256,
                                outputs=plan.outputs)
    a = simulate_group(short, range(0, 2), threads=2)
    other = pickle.loads(pickle.dumps(dataclasses.replace(
        short, config=dataclasses.replace(short.config, chunk_steps=777))))
    b = [simulate_group(other, range(i, i + 1), threads=1) for i in (0, 1)]
    for name in ("variance", "mean", "mean_square"):
        joined = np.concatenate([getattr(g.stats, name) for g in b])
        assert np.array_equal(getattr(a.stats, name), joined), name
        fj = np.concatenate([getattr(g.output_stats, name) for g in b])
        assert np.array_equal(getattr(a.output_stats, name), fj), name
    assert np.array_equal(a.control_variance, np.concatenate([g.control_variance for g in b]))


def test_two_stage_z_sd_of_every_output_within_the_99_limit(two_stage_run):
    """The CLI's ``z_sd`` (:func:`gearmj.cli.loaded_reference.reference_keys`: the bias over
    the kept window, the window's random share and the random part's sampling share) of
    every DOF and force within the 99 % limit of its interval's normal reading; the
    sampling share is computed for every output and is far below the intervals here."""
    from gearmj.cli.loaded_reference import reference_keys
    from gearmj.cli.loaded_setup import loaded_case
    from gearmj.cli.main import build_parser

    run, ref, plan = two_stage_run
    args = build_parser().parse_args(["mc", "--train", TWO, *CASE, "--rollouts", "4",
                                      "--duration", "0.3", "--seed", "3"])
    case = loaded_case(args, speed_rpm=1800.0, command="mc")
    keys = reference_keys(run.to_json(), run, case, ref, plan_bias(plan, kept=True),
                          gapped=False)
    outs = set(run.dofs) | set(run.forces)
    assert set(keys["z_sd"]) == outs and set(keys["sampling_bias_random"]) == outs
    limit = sps.norm.ppf(0.995)
    bad = {o: z for o, z in keys["z_sd"].items() if not abs(z) < limit}
    assert not bad, bad
    assert max(map(abs, keys["sampling_bias_random"].values())) < 1e-4
