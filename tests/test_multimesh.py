"""Several meshes: validation, refusals of one-mesh code, the sum over independent meshes,
and the force outputs (Newton's law, static limit, closed form against quadrature)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gearmj.analytic.errors import InputError
from gearmj.analytic.lti.frf import frequency_response, pole_residue_of
from gearmj.analytic.lti.meansquare import mean_square, mean_square_by_mesh, response_psd
from gearmj.analytic.lti.outputs import (OutputMap, combine, dof_outputs, mesh_force_outputs,
                                     output_frequency_response, output_mean_square)
from gearmj.analytic.description.params import GearParams
from gearmj.analytic.quality.permesh import pair_drivers, quality_table
from gearmj.analytic.quality.stationary import ClassMapping, Mapping
from gearmj.analytic.excitation.spectra import band_limited_white, from_callable, from_table
from gearmj.analytic.lti.system import LinearSystem
from gearmj.analytic.description.files import load_train
from gearmj.analytic.lti.assembly import train_force_outputs, train_system

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def train():
    return load_train(EXAMPLES / "two_stage.toml")


@pytest.fixture(scope="module")
def system(train):
    return train_system(train)


def test_linear_system_shapes_are_validated(system):
    one = LinearSystem(system.dofs, system.M, system.C, system.K, system.mesh_J[:1],
                       [2.75e8], [1e3])
    assert one.J.shape == (10,) and one.k_t == 2.75e8 and one.mesh_names == ("mesh",)
    assert system.mesh_names == ("mesh_0", "mesh_1") and system.mesh_J.shape == (2, 10)
    for bad in (dict(J=system.mesh_J[:, :9]), dict(k_t=[1.0]), dict(c_t=1.0),
                dict(M=system.M[:9, :9]), dict(mesh_names=("a", "a"))):
        args = dict(dofs=system.dofs, M=system.M, C=system.C, K=system.K, J=system.mesh_J,
                    k_t=system.mesh_k, c_t=system.mesh_c)
        args.update(bad)
        with pytest.raises(InputError):
            LinearSystem(**args)


def test_error_force_of_several_meshes_does_no_work_on_the_rigid_rotation(system):
    rng = np.random.default_rng(3)
    e, ed = rng.standard_normal((50, 2)) * 1e-6, rng.standard_normal((50, 2)) * 1e-3
    f = system.error_force(e, ed)
    assert f.shape == (50, 10)
    parts = sum(system.for_mesh(m).error_force(e[:, m], ed[:, m]) for m in range(2))
    np.testing.assert_allclose(f, parts, rtol=1e-14, atol=1e-14 * np.abs(f).max())
    assert np.max(np.abs(f @ system.rigid_mode())) < 1e-12 * np.abs(f).max()
    with pytest.raises(InputError, match="one value per mesh"):
        system.error_force(e[:, 0], ed[:, 0])


def test_one_mesh_code_refuses_several_meshes(system):
    with pytest.raises(InputError, match="name the mesh"):
        frequency_response(system, [1.0])
    with pytest.raises(InputError, match="name the mesh"):
        pole_residue_of(system)
    with pytest.raises(InputError, match="drivers of meshes"):
        quality_table(system, mesh_force_outputs(system), pair_drivers(GearParams()),
                      mapping=ClassMapping(Mapping.FRACTION))
    with pytest.raises(InputError, match="2 meshes"):
        mean_square(system, [band_limited_white(0, 200, sd_m=1e-6)] * 3)
    with pytest.raises(InputError, match="index from 0 to 1"):
        system.for_mesh(2)


def test_mean_square_is_the_sum_of_independent_meshes_and_matches_psd_quadrature(system):
    s0 = band_limited_white(0, 200, sd_m=1e-6)
    s1 = from_table([0, 100, 400], [2e-15, 6e-15, 1e-15])
    total = mean_square(system, [s0, s1])
    parts = mean_square_by_mesh(system, [s0, s1])
    assert total.method == "closed-form"
    np.testing.assert_allclose(total.mean_square, parts[0].mean_square + parts[1].mean_square,
                               rtol=1e-15)
    # independent route: Gauss-Legendre integration of sum_m |H_m|^2 S_m from the direct FRF
    x, wts = np.polynomial.legendre.leggauss(200)
    edges = np.unique(np.concatenate([np.linspace(0, 2 * np.pi * 400, 401),
                                      2 * np.pi * np.array([100.0, 200.0])]))
    a, b = edges[:-1, None], edges[1:, None]
    nodes = (0.5 * (b - a) * x + 0.5 * (a + b)).ravel()
    weights = (0.5 * (b - a) * wts).ravel()
    quad = 2 * weights @ response_psd(system, [s0, s1], nodes)
    np.testing.assert_allclose(total.mean_square, quad, rtol=1e-9)


def test_forces_obey_newton_on_every_gear_and_vanish_statically(train, system):
    forces = train_force_outputs(train, system)
    w = 2 * np.pi * np.array([1.0, 37.0, 80.0, 450.0, 3000.0])
    for m, mesh in enumerate(train.meshes):
        Y = output_frequency_response(system, forces, w, mesh=m)
        H = frequency_response(system, w, mesh=m).H
        F_mesh = Y[:, forces.names.index(f"F_{mesh.name}")]
        for sign, gname in zip((1.0, -1.0), mesh.gears):
            g = train.gear(gname)
            y = H[:, system.dofs.index(f"y_{gname}")]
            F_b = Y[:, forces.names.index(f"F_bearing_{gname}")]
            # m y'' = -F_bearing -/+ F_mesh  (the mesh pushes a along -J, b along +J)
            np.testing.assert_allclose(F_b + sign * F_mesh, g.mass_kg * w ** 2 * y,
                                       rtol=1e-9, atol=1e-9 * np.abs(F_mesh).max())
        # a tree turns freely at w -> 0: the error is taken up without any force
        Y0 = output_frequency_response(system, forces, [1e-4], mesh=m)
        assert np.max(np.abs(Y0)) < 1e-6 * mesh.stiffness_n_m


def test_force_closed_form_matches_quadrature(train, system):
    forces = combine(dof_outputs(system), train_force_outputs(train, system))
    g = 1e-14
    closed = output_mean_square(system, forces, band_limited_white(5, 900, level_m2_per_rad_s=g))
    # the same flat spectrum as a callable goes through composite Gauss quadrature instead
    quad = output_mean_square(system, forces,
                              from_callable(lambda f: np.full_like(f, 4 * np.pi * g), 5, 900))
    assert closed.method == "closed-form" and quad.method == "quadrature"
    np.testing.assert_allclose(closed.mean_square, quad.mean_square, rtol=1e-9)
    # the DOF rows of the output path are the DOF mean squares of mean_square
    ms = mean_square(system, band_limited_white(5, 900, level_m2_per_rad_s=g))
    np.testing.assert_allclose(closed.mean_square[:system.n], ms.mean_square, rtol=1e-11)
    np.testing.assert_allclose(closed.by_mesh.sum(axis=0), closed.mean_square, rtol=1e-15)


def test_output_map_evaluates_time_series(system):
    forces = mesh_force_outputs(system)
    x = np.zeros((3, 10))
    x[:, system.dofs.index("y_g3")] = [1e-6, 2e-6, 0.0]
    e = np.array([[5.0, 1e-6], [5.0, 2e-6], [5.0, -1e-6]])
    e[:, 1] *= -1  # delta + e vanishes in the first two rows: the error takes up the motion
    out = forces.evaluate(x, np.zeros_like(x), e, np.zeros_like(e))
    np.testing.assert_allclose(out[:, 1], [0.0, 0.0, 6e8 * 1e-6], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(out[:, 0], 2.75e8 * 5.0, rtol=1e-15)
    with pytest.raises(InputError):
        OutputMap(("a", "b"), ("N",), np.zeros((2, 10)), np.zeros((2, 10)),
                  np.zeros((2, 2)), np.zeros((2, 2)))


def test_monte_carlo_helpers_refuse_several_meshes(system):
    from gearmj.sim.integrator import default_transient_s
    from gearmj.sim.steady import steady_state
    from gearmj.sim.signals import synthesise

    sig = synthesise(band_limited_white(0, 200, sd_m=1e-6), timestep_s=1e-4, period_s=0.1,
                     rng=np.random.default_rng(0))
    with pytest.raises(InputError, match="2 meshes"):
        steady_state(system, sig)
    assert default_transient_s(system) == default_transient_s(system.for_mesh(1)) > 0  # the poles do not depend on the mesh
