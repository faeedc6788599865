"""The packaged pair's one-mesh train (``schema.as_train``): the same model as Eq. 11 and as
``examples/paper_pair.toml``, under Eq. 11's names, for every function that reads a train."""

from fractions import Fraction
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from gearmj.analytic.description.files import load_train
from gearmj.analytic.description.operating import drive_of, operating_point
from gearmj.analytic.description.params import GearParams
from gearmj.analytic.description.schema import as_train
from gearmj.analytic.excitation.gearspeeds import GearSpec, gear_specs
from gearmj.analytic.lptv.meshstiffness import contact_ratio
from gearmj.analytic.lti.assembly import force_outputs, train_system
from gearmj.analytic.lti.outputs import pair_force_outputs
from gearmj.analytic.lti.system import DOFS, eq11_system
from gearmj.analytic.quality.permesh import drivers_of, pair_drivers
from gearmj.analytic.quality.stationary import ClassMapping
from gearmj.model.build import compile_description, extract
from gearmj.model.spec import build_train_model, extract_train_system

ROOT = Path(__file__).resolve().parents[1]
#: Table 1 and a set with every dynamic value moved (radii no longer 3 x teeth / 2)
PARAMS = (GearParams(), GearParams().replace(m1=1.3, I2=0.02, k_y2=3e7, c_p=120.0, k_t=3.1e8,
                                             c_t=800.0, R_b1=0.09, N2=53, I_b=0.7))


@pytest.mark.parametrize("p", PARAMS)
def test_its_assembly_is_eq11_bit_for_bit_under_eq11_names(p):
    train = as_train(p)
    assert train.dofs == DOFS and train.mesh_names == ("mesh",)
    a, b = train_system(train), eq11_system(p)
    for k in ("M", "C", "K", "mesh_J", "mesh_k", "mesh_c"):
        assert np.array_equal(getattr(a, k), getattr(b, k)), k


@pytest.mark.parametrize("p", PARAMS)
def test_its_generated_mjcf_is_the_packaged_one(p):
    """The train's generated model has Eq. 11's joints and the packaged MJCF's matrices (both
    read by central differences: equal to their round-off)."""
    gen = extract_train_system(build_train_model(as_train(p)))
    pkg = extract(compile_description(p))
    assert gen.dofs == pkg.dofs == DOFS and gen.mesh_names == pkg.mesh_names
    for k in ("M", "C", "K", "mesh_J"):
        np.testing.assert_allclose(getattr(gen, k), getattr(pkg, k), rtol=1e-12,
                                   atol=1e-12 * np.abs(getattr(pkg, k)).max(), err_msg=k)


@pytest.mark.parametrize("p", PARAMS)
def test_forces_gears_drivers_and_drive_are_the_pairs(p):
    system = eq11_system(p)
    f, g = force_outputs(p, system), pair_force_outputs(p, system)
    assert f.names == g.names == ("F_bearing_1", "F_bearing_2", "F_mesh")
    for k in ("Dx", "Dv", "De", "Ded"):
        assert np.array_equal(getattr(f, k), getattr(g, k)), k
    alpha = math.radians(p.pressure_angle_deg)
    assert gear_specs(p) == (GearSpec("gear1", p.N1, p.module, alpha, Fraction(1), 0),
                             GearSpec("gear2", p.N2, p.module, alpha, Fraction(p.N1, p.N2), 0))
    assert drivers_of(p, ClassMapping()) == pair_drivers(p)
    drive = drive_of(as_train(p))
    assert dict(zip(drive.bodies, drive.dofs)) == {
        "g1": "theta_1", "g2": "theta_2", "motor": "theta_m", "load": "theta_b"}
    (keys,) = drive.mesh_keys(model="rectangular", contact_ratio=None, table_file=None,
                              phase_rad=None)
    assert keys.contact_ratio == contact_ratio(p) and keys.k_mean_n_m == p.k_t
    op = operating_point(drive, speed_rpm=1800.0, input_torque_nm=200.0, load_torque_nm=None)
    assert (op.input_dof, op.load_dof) == ("theta_m", "theta_b")
    assert op.f_base_hz == 1800.0 / 60.0 * p.N1 and op.orders == (1,)
    assert op.load_torque_nm == pytest.approx(200.0 * p.R_b2 / p.R_b1, rel=1e-15)


def test_it_is_paper_pair_toml_under_other_names():
    """Every value of the file's train equals the view's (names, labels and source aside; the
    file gives the contact ratio as a key and leaves out the face width, which the view takes
    from the parameters)."""
    view, file = as_train(GearParams()), load_train(ROOT / "examples" / "paper_pair.toml")
    for a, b in zip(view.gears + view.inertias + view.shafts + view.meshes,
                    file.gears + file.inertias + file.shafts + file.meshes):
        da, db = dataclasses.asdict(a), dataclasses.asdict(b)
        for k in ("name", "contact_ratio", "face_width_m"):
            da.pop(k, None), db.pop(k, None)
        assert da == db, (a.name, b.name)
    assert file.meshes[0].contact_ratio == pytest.approx(contact_ratio(GearParams()), rel=1e-15)
