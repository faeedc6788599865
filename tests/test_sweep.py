"""Vectorised parameter sweeps (:mod:`gearmj.analytic.lti.sweep`) against point-by-point evaluation."""

from __future__ import annotations

import math

import numpy as np
import pytest

import gearmj.analytic.lti.stacksweep as stacksweep_module
from gearmj.analytic.errors import InputError
from gearmj.analytic.lti.frf import Quantity
from gearmj.analytic.lti.meansquare import mean_square
from gearmj.analytic.lti.outputs import output_mean_square, pair_force_outputs
from gearmj.analytic.description.params import GearParams
from gearmj.analytic.excitation.spectra import band_limited_white, from_callable, from_table
from gearmj.analytic.lti.sweep import Spacing, sweep, sweep_values
from gearmj.analytic.lti.system import DOFS, eq11_system

#: The sweep and a single mean_square run the same operations (Eq. 11 assembly, reduction,
#: eigen-decomposition, closed form) on a stack of N systems and on a stack of one; LAPACK is
#: called matrix by matrix either way, so only the order of vectorised sums can differ: a few
#: ulp, amplified at most by the eigenvector condition (~1e5..1e6 here) -> < 1e-10 in the worst
#: case, ~0 in practice (the results are bit-identical today).  1e-12 as the issue asks.
RTOL = 1e-12

WHITE = band_limited_white(0.0, 200.0, sd_m=1e-6)


def _point_by_point(base: GearParams, param: str, values, spectrum,
                    quantity: Quantity = Quantity.DISPLACEMENT) -> np.ndarray:
    """Mean squares of every DOF, one :func:`mean_square` call per value.

    Returns
    -------
    ndarray, shape (len(values), 6)
    """
    return np.array([mean_square(eq11_system(base.replace(**{param: float(v)})), spectrum,
                                 quantity=quantity).mean_square for v in values])


SWEEPS = [  # (parameter, start, stop, spacing)
    ("k_y1", 1e6, 1e9, Spacing.LOG),
    ("k_y2", 1e6, 1e9, Spacing.LINEAR),
    ("c_y1", 0.0, 1e4, Spacing.LINEAR),
    ("c_t", 0.0, 3000.0, Spacing.LINEAR),
    ("k_p", 1e5, 1e9, Spacing.LOG),
    ("k_t", 1e7, 1e10, Spacing.LOG),
    ("R_b1", 0.02, 0.3, Spacing.LOG),
    ("I_m", 1e-3, 10.0, Spacing.LOG),
    ("m2", 0.1, 20.0, Spacing.LINEAR),
]


@pytest.mark.parametrize("param,start,stop,spacing", SWEEPS,
                         ids=[f"{s[0]}-{s[3].value}" for s in SWEEPS])
def test_sweep_equals_point_by_point(param, start, stop, spacing):
    base = GearParams()
    values = sweep_values(start, stop, 17, spacing=spacing)
    got = sweep(base, param, values, WHITE)
    assert got.param == param and got.dofs == DOFS
    np.testing.assert_array_equal(got.values, values)
    np.testing.assert_allclose(got.mean_square, _point_by_point(base, param, values, WHITE),
                               rtol=RTOL, atol=0)
    np.testing.assert_array_equal(got.rms, np.sqrt(got.mean_square))
    np.testing.assert_array_equal(got.rms_of("y1"), got.rms[:, 0])
    assert got.elapsed_s >= 0


@pytest.mark.parametrize("spacing", list(Spacing))
def test_sweep_velocity_and_table_spectrum(spacing):
    base = GearParams()
    spec = from_table([0.0, 50.0, 80.0, 90.0, 400.0], [1e-12, 2e-12, 5e-12, 1e-12, 0.0])
    values = sweep_values(1e6, 1e8, 9, spacing=spacing)
    got = sweep(base, "k_y2", values, spec, quantity=Quantity.VELOCITY)
    np.testing.assert_allclose(
        got.mean_square, _point_by_point(base, "k_y2", values, spec, Quantity.VELOCITY),
        rtol=RTOL, atol=0)


def test_sweep_with_callable_spectrum_goes_point_by_point():
    """A callable spectrum has no batched closed form: every point goes through mean_square."""
    base = GearParams()
    spec = from_callable(lambda f: 1e-12 / (1 + (np.asarray(f) / 60.0) ** 2), 0.0, 200.0)
    values = sweep_values(1e6, 1e9, 5, spacing=Spacing.LOG)
    got = sweep(base, "k_y1", values, spec)
    np.testing.assert_array_equal(got.mean_square, _point_by_point(base, "k_y1", values, spec))


def test_ill_conditioned_points_are_recomputed_in_place(monkeypatch):
    """The re-do path (error bound above MAX_BOUND) keeps every point in place.

    Lowering the threshold to 0 sends every output of every point to the quadrature of its
    pole-residue form; each must still equal its own single evaluation (so the index
    bookkeeping of the re-do loop is right).
    """
    base = GearParams()
    values = sweep_values(1e6, 1e9, 7, spacing=Spacing.LOG)
    monkeypatch.setattr(stacksweep_module, "MAX_BOUND", 0.0)
    got = sweep(base, "k_y1", values, WHITE)
    np.testing.assert_allclose(got.mean_square, _point_by_point(base, "k_y1", values, WHITE),
                               rtol=RTOL, atol=0)


def test_single_point_sweep():
    base = GearParams()
    got = sweep(base, "k_y1", sweep_values(2e7, 5e7, 1), WHITE)
    assert got.values.tolist() == [2e7]
    np.testing.assert_allclose(got.mean_square, _point_by_point(base, "k_y1", [2e7], WHITE),
                               rtol=RTOL, atol=0)


# --------------------------------------------------------------------------- sweep_values
def test_sweep_values_linear_and_log():
    np.testing.assert_array_equal(sweep_values(1.0, 3.0, 5), np.linspace(1.0, 3.0, 5))
    np.testing.assert_array_equal(sweep_values(1e6, 1e9, 4, spacing=Spacing.LOG),
                                  np.geomspace(1e6, 1e9, 4))
    assert sweep_values(5.0, 7.0, 1).tolist() == [5.0]
    assert sweep_values(-2.0, 2.0, 3).tolist() == [-2.0, 0.0, 2.0]  # linear: any finite ends
    assert sweep_values(1.0, 2.0, np.int64(3)).size == 3
    assert sweep_values(1.0, 2.0, 3.0).size == 3  # a whole float is a whole number


BAD_VALUES = {
    "num-zero": dict(start=1.0, stop=2.0, num=0),
    "num-negative": dict(start=1.0, stop=2.0, num=-3),
    "num-fraction": dict(start=1.0, stop=2.0, num=2.5),
    "num-bool": dict(start=1.0, stop=2.0, num=True),
    "num-string": dict(start=1.0, stop=2.0, num="3"),
    "log-start-zero": dict(start=0.0, stop=2.0, num=3, spacing=Spacing.LOG),
    "log-start-negative": dict(start=-1.0, stop=2.0, num=3, spacing=Spacing.LOG),
    "log-stop-zero": dict(start=1.0, stop=0.0, num=3, spacing=Spacing.LOG),
    "log-stop-negative": dict(start=1.0, stop=-2.0, num=3, spacing=Spacing.LOG),
    "start-nan": dict(start=math.nan, stop=2.0, num=3),
    "stop-inf": dict(start=1.0, stop=math.inf, num=3),
    "log-stop-inf": dict(start=1.0, stop=math.inf, num=3, spacing=Spacing.LOG),
}


@pytest.mark.parametrize("name", list(BAD_VALUES))
def test_sweep_values_refuses(name):
    with pytest.raises(InputError):
        sweep_values(**BAD_VALUES[name])


@pytest.mark.parametrize("num", [math.nan, math.inf], ids=["nan", "inf"])
def test_sweep_values_refuses_non_finite_num(num):
    with pytest.raises(InputError):
        sweep_values(1.0, 2.0, num)


# --------------------------------------------------------------------------- sweep refusals
@pytest.mark.parametrize("param", ["k_y3", "K_Y1", "", "tip_relief"])
def test_unknown_parameter_is_refused(param):
    with pytest.raises(InputError, match="unknown parameter"):
        sweep(GearParams(), param, np.array([1.0, 2.0]), WHITE)


@pytest.mark.parametrize("param", ["N1", "N2", "module", "pressure_angle_deg", "face_width",
                                   "backlash"])
def test_non_sweepable_parameter_is_refused(param):
    base = GearParams()
    value = getattr(base, param)
    with pytest.raises(InputError, match="does not enter the linear model"):
        sweep(base, param, np.array([value, value]), WHITE)


BAD_RANGES = {
    "k_y1-from-minus-1": ("k_y1", sweep_values(-1.0, 1e7, 5)),
    "k_y1-from-0": ("k_y1", sweep_values(0.0, 1e7, 5)),
    "c_y1-from-minus-1": ("c_y1", sweep_values(-1.0, 1e4, 5)),
    "m1-to-minus-1": ("m1", sweep_values(1.0, -1.0, 5)),
    "R_b2-to-0": ("R_b2", sweep_values(0.2, 0.0, 3)),
    "k_t-with-nan": ("k_t", np.array([1e8, math.nan, 1e9])),
    "k_t-with-inf": ("k_t", np.array([1e8, math.inf])),
}


@pytest.mark.parametrize("name", list(BAD_RANGES))
def test_invalid_value_range_is_refused(name):
    param, values = BAD_RANGES[name]
    with pytest.raises(InputError):
        sweep(GearParams(), param, values, WHITE)


def test_damping_range_may_start_at_zero():
    got = sweep(GearParams(), "c_y1", sweep_values(0.0, 100.0, 3), WHITE)
    assert np.all(np.isfinite(got.mean_square)) and np.all(got.mean_square > 0)


def test_empty_value_array_is_refused():
    with pytest.raises(InputError, match="non-empty"):
        sweep(GearParams(), "k_y1", np.array([]), WHITE)

#: the forces' closed form and quadrature against output_mean_square, one system at a time:
#: measured 3.3e-12 at most over 1000 points of k_y1 1e6..1e9 (the closed form's bound
#: MAX_BOUND = 1e-10 is the promise), as the train sweep's tests hold
FORCE_RTOL = 1e-10


@pytest.mark.parametrize("param,start,stop,spacing", SWEEPS[:6],
                         ids=[f"{s[0]}-{s[3].value}" for s in SWEEPS[:6]])
def test_sweep_gives_every_force_of_the_pair(param, start, stop, spacing):
    """``F_bearing_1``, ``F_bearing_2`` and ``F_mesh`` of every point equal the one-system
    output mean square of the MJCF-equal Eq. 11 model with the pair's force map."""
    base = GearParams()
    values = sweep_values(start, stop, 9, spacing=spacing)
    got = sweep(base, param, values, WHITE)
    assert got.forces == ("F_bearing_1", "F_bearing_2", "F_mesh")
    for i, v in enumerate(values):
        p = base.replace(**{param: float(v)})
        system = eq11_system(p)
        ref = output_mean_square(system, pair_force_outputs(p, system), WHITE)
        assert ref.names == got.forces
        np.testing.assert_allclose(got.force_mean_square[i], ref.mean_square, rtol=FORCE_RTOL)
    np.testing.assert_array_equal(got.force_rms, np.sqrt(got.force_mean_square))


def test_velocity_sweep_lists_no_forces():
    got = sweep(GearParams(), "k_y1", sweep_values(1e6, 1e8, 3), WHITE, quantity=Quantity.VELOCITY)
    assert got.forces == () and got.force_mean_square.shape == (3, 0)
