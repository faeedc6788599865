"""The time-varying mesh on gear trains: common period, Floquet, forces, operating point."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import scipy.integrate

from gearmj.analytic.description.files import load_train
from gearmj.analytic.description.operating import common_period, drive_of, operating_point
from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.spectra import band_limited_white
from gearmj.analytic.lptv.floquet import floquet, periodic_exact
from gearmj.analytic.lptv.hill import harmonic_transfer, random_variance
from gearmj.analytic.lptv.htf import balance_static, harmonic_set, mesh_htf, random_response
from gearmj.analytic.lptv.meshstiffness import MeshStiffness, stiffness_from_keys
from gearmj.analytic.lptv.model import lptv_model, torque_load
from gearmj.analytic.lptv.response import build_model, lptv_response
from gearmj.analytic.lti.assembly import train_force_outputs, train_system
from gearmj.analytic.lti.outputs import output_mean_square
from gearmj.cli.main import main

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
TWO = load_train(EXAMPLES / "two_stage.toml")
ERR = band_limited_white(0.0, 200.0, sd_m=1e-6)


def _case(speed_rpm=1800.0, torque=200.0, model="rectangular"):
    """two_stage.toml with every mesh at ``model``: system, stiffness, operating point."""
    drive = drive_of(TWO)
    keys = drive.mesh_keys(model=model, contact_ratio=None, table_file=None, phase_rad=None)
    stiff = [stiffness_from_keys(k) for k in keys]
    system = train_system(TWO)
    op = operating_point(drive, speed_rpm=speed_rpm, input_torque_nm=torque)
    force = torque_load(system, {op.input_dof: op.input_torque_nm,
                                 op.load_dof: -op.load_torque_nm})
    return system, stiff, op, force


def run(capsys, *argv):
    rc = main(list(argv))
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


# ------------------------------------------------------------------ kinematics
def test_two_stage_shares_one_revolution_of_the_intermediate_shaft():
    system, stiff, op, _ = _case()
    assert op.orders == (49, 25)
    assert op.f_base_hz == pytest.approx(1800 / 60 * 29 / 49, rel=1e-15)
    assert op.mesh_frequencies_hz == pytest.approx((870.0, 870.0 * 25 / 49), rel=1e-15)
    # the load balances the input through both stages (base radii 87/147 and 25/61 teeth)
    assert op.load_torque_nm == pytest.approx(200 * 147 / 87 * 61 / 25, rel=1e-12)
    # contact ratios: stage 1 from its key (Table 1), stage 2 from module, teeth, angle
    assert stiff[0].contact_ratio == 1.5015062224385953
    assert stiff[1].contact_ratio == pytest.approx(1.699465977024775, rel=1e-15)
    from fractions import Fraction
    assert common_period((Fraction(29), Fraction(29))) == (Fraction(29), (1, 1))


def test_no_short_period_and_missing_teeth_are_refused_in_one_line():
    from fractions import Fraction
    with pytest.raises(InputError, match="no short period"):
        common_period((Fraction(29), Fraction(29 * 25, 9973)))
    text = (EXAMPLES / "two_stage.toml").read_text().replace("teeth = 49\n", "", 1)
    bad = load_train_text(text)
    with pytest.raises(InputError, match="tooth numbers"):
        operating_point(drive_of(bad), speed_rpm=1800.0, input_torque_nm=1.0)


def load_train_text(text):
    import tomllib

    from gearmj.analytic.description.schema import parse_train
    return parse_train(tomllib.loads(text), source="t.toml")


def test_a_rectangular_mesh_without_any_contact_ratio_is_refused():
    # no contact ratio from any source: no key, and no tooth size to compute one from
    text = (EXAMPLES / "two_stage.toml").read_text().replace(
        "contact_ratio = 1.5015062224385953", "").replace(
        "module_m = 0.003          # tooth size (Table 1); the radius stays the given one\n"
        "pressure_angle_deg = 25\n", "")
    drive = drive_of(load_train_text(text))
    with pytest.raises(InputError, match=r"\[mesh.0\].*contact ratio"):
        drive.mesh_keys(model="rectangular", contact_ratio=None, table_file=None,
                        phase_rad=None)
    keys = drive.mesh_keys(model="rectangular", contact_ratio=1.6, table_file=None,
                           phase_rad=None)
    assert [k.contact_ratio for k in keys][0] == 1.6


# ------------------------------------------------------------------ Floquet
def test_floquet_multiplier_equals_a_direct_monodromy_over_the_common_period():
    system, stiff, op, force = _case()
    model = lptv_model(system, stiff, op.f_base_hz, force, orders=op.orders)
    fl = floquet(model)
    # independent: integrate z' = A(t) z from the identity with DOP853 between the switch
    # times of each mesh, found from its own frequency (not from model.segments)
    T = 1.0 / op.f_base_hz
    cuts = {0.0, T}
    for s, f in zip(stiff, op.mesh_frequencies_hz):
        for j in range(int(round(f * T)) + 1):
            for p in s.phase:
                t = (j + p) / f
                if 0 < t < T:
                    cuts.add(t)
    cuts = sorted(cuts)
    Z = np.eye(model.n_state)
    for a, b in zip(cuts[:-1], cuts[1:]):
        mid = 0.5 * (a + b)
        A = model.state_matrix([s.k_of_time(mid, f) for s, f in zip(stiff,
                                                                     op.mesh_frequencies_hz)])
        sol = scipy.integrate.solve_ivp(lambda t, y: (A @ y.reshape(Z.shape)).ravel(), (a, b),
                                        Z.ravel(), method="DOP853", rtol=1e-12, atol=1e-14)
        Z = sol.y[:, -1].reshape(Z.shape)
    direct = np.max(np.abs(np.linalg.eigvals(Z)))
    assert abs(fl.max_modulus - direct) < 1e-9
    assert 0.1 < fl.max_modulus < 1.0


# ------------------------------------------------------------------ periodic part and forces
def test_periodic_response_exact_against_a_direct_integration_and_static_forces():
    system, stiff, op, force = _case()
    outputs = train_force_outputs(TWO, system)
    model = build_model(system, stiff, op.f_base_hz, force, orders=op.orders, outputs=outputs)
    exact = periodic_exact(model)
    # independent: DOP853 through the switch times, the orbit closed from the monodromy
    T = 1.0 / op.f_base_hz
    cuts = sorted({0.0, T, *((j + p) / f for s, f in zip(stiff, op.mesh_frequencies_hz)
                             for j in range(int(round(f * T)) + 1) for p in s.phase
                             if 0 < (j + p) / f < T)})
    cuts = [c for i, c in enumerate(cuts) if i == 0 or c - cuts[i - 1] > 1e-12 * T]
    ns = model.n_state

    def sweep(z0, keep):
        Z, xs = z0, []
        for a, b in zip(cuts[:-1], cuts[1:]):
            k = [s.k_of_time(0.5 * (a + b), f) for s, f in zip(stiff, op.mesh_frequencies_hz)]
            A, rows = model.state_matrix(k), model.output_rows(k)
            rhs = (lambda t, y: (A @ y.reshape(ns, -1)).ravel() + np.tile(
                model.b_static[:, None], (1, y.size // ns)).ravel()) if keep else (
                lambda t, y: (A @ y.reshape(ns, -1)).ravel())
            grid = np.linspace(a, b, 400)
            sol = scipy.integrate.solve_ivp(rhs, (a, b), Z.ravel(), method="DOP853",
                                            rtol=1e-11, atol=1e-16, t_eval=grid)
            if keep:
                xs.append((grid, rows @ sol.y))
            Z = sol.y[:, -1].reshape(Z.shape)
        return Z, xs

    Phi, _ = sweep(np.eye(ns), False)
    g, _ = sweep(np.zeros((ns, 1)), True)
    z0 = np.linalg.solve(np.eye(ns) - Phi, g)
    _, parts = sweep(z0, True)
    t = np.concatenate([p[0] for p in parts])
    y = np.concatenate([p[1] for p in parts], axis=1)
    mean = scipy.integrate.trapezoid(y, t, axis=1) / T
    sd = np.sqrt(scipy.integrate.trapezoid((y - mean[:, None]) ** 2, t, axis=1) / T)
    n = system.n
    # the trapezoid error falls as h^2: measured 2.6e-3 at 40 points per level, so about
    # 3e-5 at 400 (1.2e-5 seen): the tolerance is that bound, not the exact route's error
    assert np.allclose(sd, exact.sd, rtol=5e-5)
    assert np.allclose(mean[n:], exact.mean[n:], rtol=1e-6)
    names = model.dofs
    for mesh, r in ((0, TWO.gear("g1").base_radius_m), (1, TWO.gear("g3").base_radius_m)):
        torque = op.input_torque_nm * (1.0 if mesh == 0 else 147 / 87)
        assert exact.mean[names.index(f"F_mesh_{mesh}")] == pytest.approx(torque / r, rel=1e-9)


def test_constant_stiffness_forces_equal_the_time_invariant_closed_form():
    system, stiff, op, force = _case(model="constant")
    outputs = train_force_outputs(TWO, system)
    res = lptv_response(system, stiff, [ERR, ERR], f_mesh_hz=op.f_base_hz, force=force,
                        orders=op.orders, outputs=outputs)
    ref = output_mean_square(system, outputs, [ERR, ERR])
    assert res.force_names == outputs.names
    assert np.allclose(res.force_random_rms, ref.rms, rtol=1e-7)


def test_multi_frequency_htf_equals_the_full_hill_matrix():
    system, stiff, op, force = _case(speed_rpm=3000.0)
    model = lptv_model(system, stiff, op.f_base_hz, force, orders=op.orders)
    fl = floquet(model)
    N = 2
    fast = random_response(mesh_htf(model, N), [ERR, ERR], fl.multipliers, n_phases=0).average
    hill = random_variance(harmonic_transfer(model, N), [ERR, ERR])[0]
    assert np.allclose(fast, hill, rtol=1e-8)


def test_stiffness_phase_shifts_time_only_for_one_mesh():
    system, stiff, op, force = _case()
    pair = load_train(EXAMPLES / "paper_pair.toml")
    sysp = train_system(pair)
    rect = MeshStiffness.two_level(2.75e8, 1.5015062224385953)
    F = torque_load(sysp, {"theta_motor": 200.0, "theta_load": -200.0 * 0.147 / 0.087})
    a = periodic_exact(lptv_model(sysp, [rect], 870.0, F))
    b = periodic_exact(lptv_model(sysp, [rect.with_phase(1.0)], 870.0, F))
    assert np.allclose(a.sd, b.sd, rtol=1e-10) and not np.allclose(a.harmonics, b.harmonics)
    # two meshes: the relative phase changes the response (2.2e-4 on theta_motor measured)
    c = periodic_exact(lptv_model(system, [stiff[0], stiff[1].with_phase(2.0)], op.f_base_hz,
                                  force, orders=op.orders))
    d = periodic_exact(lptv_model(system, stiff, op.f_base_hz, force, orders=op.orders))
    assert np.max(np.abs(c.sd / d.sd - 1.0)) > 1e-5


# ------------------------------------------------------------------ command line
LOADED = ("--mesh-stiffness", "rectangular", "--speed-rpm", "1800", "--input-torque", "200",
          "--error-sd", "1e-6", "--band", "0", "200", "--json")


def test_paper_pair_toml_gives_the_default_pairs_lptv_numbers(capsys):
    rc, out, err = run(capsys, "analytic", *LOADED)
    assert rc == 0 and err == ""
    pair = json.loads(out)
    rc, out, err = run(capsys, "analytic", "--train", str(EXAMPLES / "paper_pair.toml"), *LOADED)
    assert rc == 0 and err == ""
    train = json.loads(out)
    for key in ("sd", "periodic_sd", "random_rms", "mean"):
        a, b = list(pair[key].values()), list(train[key].values())
        assert len(a) == len(b) == 9  # 6 DOFs, 2 bearing forces, 1 mesh force
        assert np.allclose(a, b, rtol=1e-12, atol=0.0), key
    assert train["floquet_multiplier_max"] == pytest.approx(pair["floquet_multiplier_max"],
                                                            rel=1e-12)
    mesh = train["meshes"]["mesh_0"]
    assert mesh["stiffness_model"] == "rectangular" and mesh["mesh_frequency_hz"] == 870.0
    assert mesh["static_force_n"] == pytest.approx(200 / 0.087, rel=1e-9)
    assert pair["speed_rpm"] == 1800.0 and pair["operating_point"]["input"] == "motor"


def test_runup_on_paper_pair_toml_equals_the_default_pair(capsys):
    args = ("runup", "--mesh-stiffness", "rectangular", "--input-torque", "200",
            "--speed-rpm", "600", "3000", "--num", "3", "--json")
    rc, out, _ = run(capsys, *args)
    assert rc == 0
    pair = json.loads(out)
    rc, out, _ = run(capsys, *args, "--train", str(EXAMPLES / "paper_pair.toml"))
    assert rc == 0
    train = json.loads(out)
    for (a, fa), (b, fb) in zip(pair["outputs"].items(), train["outputs"].items()):
        for key in ("sd", "periodic_sd"):
            assert np.allclose(fa[key], fb[key], rtol=1e-12, atol=0.0), (a, b, key)


def test_two_stage_periodic_response_and_forces_from_the_cli(capsys):
    rc, out, err = run(capsys, "analytic", "--train", str(EXAMPLES / "two_stage.toml"),
                       "--mesh-stiffness", "rectangular", "--input-torque", "200", "--json")
    assert rc == 0 and err == ""
    d = json.loads(out)
    assert d["speed_rpm"] == 1800.0 and d["error_variance_m2"] == 0.0
    for name in ("y_g1", "theta_load", "F_bearing_g4", "F_mesh_0", "F_mesh_1"):
        assert d["sd"][name] == d["periodic_sd"][name] > 0 and d["random_rms"][name] == 0
    assert d["meshes"]["mesh_1"]["cycles_per_common_period"] == 25
    assert d["meshes"]["mesh_1"]["static_force_n"] == pytest.approx(
        200 * 147 / 87 / TWO.gear("g3").base_radius_m, rel=1e-9)


@pytest.mark.parametrize("extra, needle", [
    (("--contact-ratio", "1.6", "--mesh-stiffness", "constant", "--input-torque", "1"),
     "--contact-ratio"),
    (("--mesh-stiffness", "geometry"), "geometry"),
    (("--mesh-stiffness", "rectangular", "--input", "nowhere"), "--input 'nowhere'"),
    (("--mesh-stiffness", "rectangular", "--load", "load"), "--load load"),
    (("--mesh-stiffness", "rectangular", "--stiffness-phase", "1", "--speed-rpm", "0"),
     "speed > 0"),
    (("--rtol", "1e-3", "--error-sd", "1e-6", "--band", "0", "200"), "--rtol"),
])
def test_bad_or_unused_loaded_options_are_one_line_exit_2(capsys, extra, needle):
    rc, out, err = run(capsys, "analytic", "--train", str(EXAMPLES / "two_stage.toml"), *extra)
    assert rc == 2 and out == "" and needle in err and err.count("\n") == 1, err


def test_two_stage_runup_of_the_periodic_part(capsys):
    rc, out, err = run(capsys, "runup", "--train", str(EXAMPLES / "two_stage.toml"),
                       "--mesh-stiffness", "rectangular", "--input-torque", "200",
                       "--speed-rpm", "1200", "1800", "--num", "2", "--json")
    assert rc == 0 and err == ""
    d = json.loads(out)
    assert d["speed_rpm"] == [1200.0, 1800.0] and all(d["stable"])
    assert d["mesh_frequencies_hz"]["mesh_1"][1] == pytest.approx(870 * 25 / 49, rel=1e-14)
    assert set(d["outputs"]) >= {"y_g4", "theta_load", "F_bearing_g3", "F_mesh_1"}
    # the last speed is the point gearmj analytic gives at 1800 rpm
    rc, out, _ = run(capsys, "analytic", "--train", str(EXAMPLES / "two_stage.toml"),
                     "--mesh-stiffness", "rectangular", "--input-torque", "200", "--json")
    point = json.loads(out)
    for name, fig in d["outputs"].items():
        assert fig["periodic_sd"][1] == point["periodic_sd"][name], name


def test_a_phase_that_changes_no_figure_is_refused_on_the_pair(capsys):
    rc, out, err = run(capsys, "analytic", "--mesh-stiffness", "rectangular",
                       "--stiffness-phase", "1", "--input-torque", "200")
    assert rc == 2 and out == "" and "time origin" in err and err.count("\n") == 1


def test_an_idle_branch_is_named_on_stderr(capsys):
    """The branched tree with its load on load_b: mesh_1 (p1b-w2, towards load_a) carries no
    static force, and the analytic command says so in one line (its JSON agrees: 0 N there,
    the other meshes loaded); two_stage, a chain, says nothing."""
    branched = str(Path(__file__).parent / "data" / "branched_three_stage.toml")
    args = ["--mesh-stiffness", "rectangular", "--input-torque", "200", "--speed-rpm", "1800",
            "--json"]
    assert main(["analytic", "--train", branched, *args]) == 0
    out = capsys.readouterr()
    err = [line for line in out.err.splitlines() if "static force" in line]
    assert len(err) == 1 and "mesh_1 carries no static force" in err[0] and "load_b" in err[0]
    static = {m: v["static_force_n"] for m, v in json.loads(out.out)["meshes"].items()}
    assert abs(static["mesh_1"]) <= 1e-9 * max(map(abs, static.values()))
    assert min(abs(static["mesh_0"]), abs(static["mesh_2"])) > 100.0
    assert main(["analytic", "--train", str(EXAMPLES / "two_stage.toml"), *args]) == 0
    assert "static force" not in capsys.readouterr().err
