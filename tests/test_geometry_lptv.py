"""The tooth-geometry stiffness and its static TE in the LPTV method.

* ``k_eff`` of ``examples/paper_gears.toml`` at each mesh's static torque through the one
  stiffness dispatch (the torque recovered from the operating point's static mesh force);
* the periodic response to the load plus the TE's mesh error, by harmonic balance, against an
  independent time-domain integration (DOP853 between the stiffness nodes, the periodic orbit
  from the monodromy), harmonics 1 to 3 of every DOF, each with its own tolerance;
* at a crawl, the mesh deflection equals the quasi-static ``W / k - e`` (the loaded TE at the
  nodes);
* the exact contact ratio where the gears carry the geometry keys.
"""

from __future__ import annotations

import dataclasses
import math
from importlib import resources

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gearmj.analytic.description.files import load_train
from gearmj.analytic.description.operating import drive_of, geometric_contact_ratio
from gearmj.analytic.errors import InputError
from gearmj.analytic.lptv.geometrymesh import (exact_contact_ratio, geometry_builder,
                                               geometry_mesh, static_mesh_forces)
from gearmj.analytic.lptv.meshstiffness import MeshStiffness, stiffness_from_keys
from gearmj.analytic.lptv.model import MeshError, lptv_model, torque_load
from gearmj.analytic.lptv.response import build_model, lptv_response
from gearmj.cli.model_option import model_of

TORQUE_NM = 200.0
#: relative accuracy asked of the harmonic balance in the time-domain comparison
RTOL = 2e-5


@pytest.fixture(scope="module")
def train():
    with resources.as_file(resources.files("gearmj.examples") / "paper_gears.toml") as p:
        return load_train(p)


@pytest.fixture(scope="module")
def system(train):
    return model_of(train).system


def _load(system, drive):
    i, o = drive.dofs[drive.bodies.index("motor")], drive.dofs[drive.bodies.index("load")]
    ratio = (drive.speed_by_radius[drive.bodies.index("load")])
    balance = TORQUE_NM * ratio[1] / ratio[0] if ratio[0] else TORQUE_NM
    return torque_load(system, {i: TORQUE_NM, o: -balance})


def test_geometry_builder_takes_the_static_torque_of_the_mesh(train, system):
    drive = drive_of(train)
    force = _load(system, drive)
    f = static_mesh_forces(system, force)
    gm0 = geometry_mesh(train, 0, torque_nm=TORQUE_NM)
    rb = gm0.design.pair.driver.base_radius_m
    # statics: the mesh carries the input torque over the driver's base radius
    assert abs(abs(f[0]) * rb - TORQUE_NM) < 1e-9 * TORQUE_NM
    build, built = geometry_builder(train, system, force)
    keys = drive.mesh_keys(model=None, contact_ratio=None, table_file=None, phase_rad=None)
    assert keys[0].model == "geometry"
    stiff = stiffness_from_keys(keys[0], geometry=build)
    np.testing.assert_allclose(stiff.k_n_per_m, gm0.stiffness.k_n_per_m, rtol=1e-9)
    assert abs(built[keys[0].name].loaded.torque_nm - TORQUE_NM) < 1e-9 * TORQUE_NM
    with pytest.raises(InputError, match="needs the gears' teeth"):
        stiffness_from_keys(keys[0])
    with pytest.raises(InputError, match="carries none"):
        geometry_builder(train, system, np.zeros(system.n))[0](keys[0])


def test_exact_contact_ratio_is_used_where_the_gears_carry_the_geometry(train):
    eps = exact_contact_ratio(train, 0)
    a, b = (train.gear(g) for g in train.meshes[0].gears)
    # unshifted, standard tips: the exact ratio is the closed form's
    std = geometric_contact_ratio(a.module_m, (a.teeth, b.teeth), a.pressure_angle_deg)
    assert abs(eps - std) < 1e-12
    # a shift changes the exact one; the rectangular model takes it
    shifted = dataclasses.replace(train, gears=tuple(
        dataclasses.replace(g, profile_shift=0.3) if g.name == a.name else g
        for g in train.gears))
    eps_s = exact_contact_ratio(shifted, 0)
    assert abs(eps_s - std) > 1e-3
    drive = drive_of(shifted, exact_ratio=lambda i: exact_contact_ratio(shifted, i))
    keys = drive.mesh_keys(model="rectangular", contact_ratio=None, table_file=None,
                           phase_rad=None)
    assert keys[0].model == "geometry"  # the mesh's own key wins over the command line
    plain = dataclasses.replace(shifted, meshes=tuple(
        dataclasses.replace(m, stiffness_model=None) for m in shifted.meshes))
    drive = drive_of(plain, exact_ratio=lambda i: exact_contact_ratio(plain, i))
    keys = drive.mesh_keys(model="rectangular", contact_ratio=None, table_file=None,
                           phase_rad=None)
    assert keys[0].contact_ratio == eps_s
    assert drive_of(plain).mesh_keys(model="rectangular", contact_ratio=None, table_file=None,
                                     phase_rad=None)[0].contact_ratio == std


def _orbit(model, rtol):
    """Periodic orbit of ``z' = A(t) z + b_s + B u(t)`` by DOP853 between the nodes of ``k``
    and ``e``; returns the output harmonics 0..nh-1 from 2048 samples per period."""
    st, err = model.stiffness[0], model.errors[0]
    f = model.f_base_hz
    T = 1.0 / f
    c = float(model.mesh_c[0])
    nodes = np.unique(np.concatenate([st.switch_phases(), err.phase, [0.0, 1.0]]))
    s2 = model.n_state
    kbar = model.mesh_k_mean[0]
    slope_e = np.diff(np.append(err.error_m, err.error_m[0])) / np.diff(
        np.append(err.phase, err.phase[0] + 1.0))

    def rhs(t, y, edot):
        Z = y.reshape(s2, s2 + 1)
        p = f * t
        k = float(st.k_of_phase(p))
        A = model.A0 + (k - kbar) * model.A1[0]
        u = -(k * float(err.of_phase(p)) + c * edot)
        out = A @ Z
        out[:, -1] += model.b_static + model.B[0] * u
        return out.ravel()

    Z = np.hstack([np.eye(s2), np.zeros((s2, 1))])
    samples = np.arange(2048) / 2048.0
    dense = []
    for a, b in zip(nodes[:-1], nodes[1:]):
        seg = np.searchsorted(err.phase, 0.5 * (a + b), side="right") - 1
        edot = slope_e[seg] * f
        sol = solve_ivp(rhs, (a * T, b * T), Z.ravel(), method="DOP853", rtol=rtol,
                        atol=rtol * 1e-12, dense_output=True, args=(edot,))
        dense.append((a, b, sol.sol))
        Z = sol.y[:, -1].reshape(s2, s2 + 1)
    Phi, zp = Z[:, :-1], Z[:, -1]
    z0 = np.linalg.solve(np.eye(s2) - Phi, zp)
    ys = []
    for p in samples:
        a, b, sol = next(d for d in dense if d[0] <= p < d[1])
        Zp = sol(p * T).reshape(s2, s2 + 1)
        ys.append(model.out @ (Zp[:, :-1] @ z0 + Zp[:, -1]))
    ys = np.array(ys)
    return np.fft.fft(ys, axis=0) / ys.shape[0]


def test_periodic_response_with_the_te_matches_a_time_domain_integration(train, system):
    gm = geometry_mesh(train, 0, torque_nm=TORQUE_NM, positions=32)
    k = gm.stiffness.mean_n_per_m
    sysk = model_of(dataclasses.replace(train, meshes=tuple(
        dataclasses.replace(m, stiffness_n_m=k) for m in train.meshes))).system
    force = _load(sysk, drive_of(train))
    err = gm.mesh_error()
    assert np.ptp(err.error_m) > 1e-7  # the relief makes a real excitation
    res = lptv_response(sysk, [gm.stiffness], None, f_mesh_hz=870.0, force=force,
                        rtol=RTOL, errors=[err])
    est = res.periodic.error_estimate
    assert est <= RTOL
    model = build_model(sysk, [gm.stiffness], 870.0, force, errors=[err])
    fine, coarse = _orbit(model, 1e-12), _orbit(model, 1e-9)
    X = res.periodic.harmonics  # harmonics 0..N of the DOFs
    for h in (1, 2, 3):
        for d in range(sysk.n):
            ref = fine[h, d]
            # integration: the fine orbit's error is below the coarse-fine difference (rtol
            # 1e-9 against 1e-12); truncation: the balance stopped where the SDs changed by
            # est <= RTOL from one step to the next, and the remaining error of a harmonic is
            # at most a few such steps of the SD (the ladder grows N by ~1.4 and the change
            # falls like N^-3, so the tail sums to < 2 est; 4 est allowed); the 2048 samples
            # alias only harmonics beyond 2045, whose size is below 1e-9 of the first
            tol = 10 * abs(fine[h, d] - coarse[h, d]) + 4 * est * res.periodic.sd[d]
            assert abs(X[h, d] - ref) <= tol, (model.dofs[d], h, X[h, d], ref, tol)
    # and without the error the TE part is gone: the error changes the answer
    bare = lptv_response(sysk, [gm.stiffness], None, f_mesh_hz=870.0, force=force, rtol=RTOL)
    assert np.max(np.abs(bare.periodic_sd - res.periodic_sd) / res.periodic_sd) > 1e-3


def _run(argv, capsys):
    from gearmj.cli.main import main

    code = main(argv)
    return code, capsys.readouterr()


def test_cli_analytic_takes_k_eff_and_the_te_at_the_mesh_torque(capsys, train):
    import json

    with resources.as_file(resources.files("gearmj.examples") / "paper_gears.toml") as p:
        code, out = _run(["analytic", "--train", str(p), "--input-torque", "200", "--json"],
                         capsys)
        assert code == 0, out.err
        d = json.loads(out.out)
        mesh = d["meshes"][train.meshes[0].name]
        assert mesh["stiffness_model"] == "geometry"
        assert abs(mesh["geometry_torque_nm"] - TORQUE_NM) < 1e-9 * TORQUE_NM
        gm = geometry_mesh(train, 0, torque_nm=TORQUE_NM)
        assert abs(mesh["mean_stiffness_n_m"] - gm.stiffness.mean_n_per_m) < 1e-9 * (
            gm.stiffness.mean_n_per_m)
        assert d["periodic_method"] == "harmonic-balance"
        # no torque: the geometry model has no operating load and says so
        code, out = _run(["analytic", "--train", str(p)], capsys)
        assert code == 2 and "give --input-torque" in out.err
        # a constant-mesh command has no torque for k_eff's mean: refused, not ignored
        code, out = _run(["modes", "--train", str(p)], capsys)
        assert code == 2 and "stiffness_model = 'geometry'" in out.err
    code, out = _run(["analytic", "--mesh-stiffness", "geometry", "--input-torque", "200"],
                     capsys)
    assert code == 2 and "no tooth geometry" in out.err


def test_error_input_harmonics_match_a_sampled_product():
    from gearmj.analytic.lptv.mesherror import error_input_coefficients

    st = MeshStiffness.two_level(3e8, 1.6).with_phase(0.7)  # levels, and an offset
    err = MeshError(np.array([0.0, 0.3, 0.55, 0.8]), np.array([1e-6, -2e-6, 0.5e-6, 0.0]))
    c, w = 1000.0, 2 * math.pi * 870.0
    u = error_input_coefficients(st, err, c, 5, w)
    # the product sampled at M points (the error read in the stiffness's own phase): its
    # level jumps alias like 1/M, so M = 2^20 leaves ~1e-6 of the largest harmonic
    M = 1 << 20
    p = (np.arange(M) + 0.5) / M
    q = p + st.offset_cycles
    x = np.append(err.phase, 1.0)
    slope = np.diff(np.append(err.error_m, err.error_m[0])) / np.diff(x)
    edot = slope[np.searchsorted(err.phase, np.mod(q, 1.0), side="right") - 1] * 870.0
    sig = -(st.k_of_phase(p) * err.of_phase(q) + c * edot)
    ref = np.fft.fft(sig)[:6] / M * np.exp(-1j * np.pi * np.arange(6) / M)
    np.testing.assert_allclose(u, ref, rtol=0, atol=1e-5 * np.abs(ref).max())
    # orders keep the mean and the first harmonics only
    cut = MeshError(err.phase, err.error_m, orders=2).fourier_coefficients(5)
    assert np.all(cut[3:] == 0) and np.allclose(cut[:3], err.fourier_coefficients(2),
                                                rtol=1e-15)
    with pytest.raises(InputError):
        MeshError(np.array([0.0, 0.0]), np.array([0.0, 1.0]))


def test_at_a_crawl_the_mesh_deflection_is_the_loaded_te(train):
    # quasi-static: the mesh force is W, so delta(p) = s W / k(p) - e(p), which is s TE at the
    # nodes (between them k and e are interpolated linearly, so W / k is not); the dynamic
    # part of harmonic n is of relative order (n w_mesh / |lambda|_min)^2 (the slowest pole
    # of the mean system) and the damping's of order n w_mesh c / k
    from gearmj.analytic.lptv.harmonics import mesh_htf
    from gearmj.analytic.lptv.htf import balance_static

    gm = geometry_mesh(train, 0, torque_nm=TORQUE_NM, positions=32)
    k = gm.stiffness.mean_n_per_m
    sysk = model_of(dataclasses.replace(train, meshes=tuple(
        dataclasses.replace(m, stiffness_n_m=k) for m in train.meshes))).system
    force = _load(sysk, drive_of(train))
    W = static_mesh_forces(sysk, force)[0]
    sign = float(np.sign(W))
    err = dataclasses.replace(gm, load_sign=sign).mesh_error()
    # the identity at the nodes: the quasi-static deflection there is the loaded TE
    nodes = gm.stiffness.phase
    np.testing.assert_allclose(W / gm.stiffness.k_of_phase(nodes) - err.of_phase(nodes),
                               sign * gm.te_m, rtol=1e-12)
    f_mesh = 0.01 / 60.0 * 29  # 0.01 rpm: harmonic 157 still far below the slowest pole
    model = build_model(sysk, [gm.stiffness], f_mesh, force, errors=[err])
    N, N_low = 157, 111  # the last two counts of the response ladder
    X = balance_static(h := mesh_htf(model, N))[:, sysk.n]  # delta_mesh_0
    X_low = balance_static(h_low := mesh_htf(model, N_low))[:, sysk.n]
    M = 1 << 16
    p = (np.arange(M) + 0.5) / M
    qs = W / gm.stiffness.k_of_phase(p) - err.of_phase(p)
    ref = np.fft.fft(qs)[:6] / M * np.exp(-1j * np.pi * np.arange(6) / M)
    lam_min = float(np.min(np.abs(np.linalg.eigvals(model.A0))))
    c = float(sysk.mesh_c[0])
    scale = np.abs(ref[1:]).max()
    for n in range(0, 6):
        w = 2 * math.pi * max(n, 1) * f_mesh
        got = X[h.harm == n][0]
        # truncation: ten times the change from the previous count; dynamics and damping at
        # this harmonic; the midpoint samples of a curve with kinks alias like 1/M^2
        trunc = abs(got - X_low[h_low.harm == n][0])
        tol = 10 * trunc + (10 * ((w / lam_min) ** 2 + w * c / k) + 10.0 / M ** 2) * scale
        assert abs(got - ref[n]) <= tol, (n, got, ref[n], tol)
