"""One loaded plan: the packaged pair and ``examples/paper_pair.toml`` go through the same planner.

``gearmj mc`` with a time-varying mesh builds its plan with
:func:`gearmj.sim.loadedmeshes.plan_loaded_meshes` for the packaged pair (its parameters,
compiled from its own MJCF with Eq. 11's DOF names) and for a train alike; the library's
front-end for a :class:`gearmj.sim.config.LoadedConfig` (:func:`gearmj.sim.loaded.plan_loaded`)
resolves into the same function.  Each plan is caught on its way out of that function; the
two models' plans are the same kind of object, and their rollouts give the same figures.

Tolerance: the pair's MJCF and the train's generated model have the same M, C, K and J up to
the rounding of their numbers (``tests/test_every_method.py`` holds every shared JSON number
to 1e-12 relative), so the rollouts are compared to 1e-12 relative too.  Tiny settings: 2
rollouts of 0.02 s with a 0.01 s transient at 1800 rpm (the mesh period / 160).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import gearmj.cli.mc_loaded as mc_loaded
import gearmj.sim.loaded as loaded
from gearmj.analytic.description.params import GearParams
from gearmj.analytic.description.schema import Train
from gearmj.analytic.excitation.spectra import band_limited_white
from gearmj.analytic.lptv.meshstiffness import parse_stiffness
from gearmj.cli.main import main
from gearmj.sim.config import LoadedConfig, MonteCarloConfig
from gearmj.sim.loadedmeshes import plan_loaded_meshes
from gearmj.sim.plan import EnsemblePlan, ForceModel, LoadedSetup
from gearmj.sim.runner import run_plans
from gearmj.sim.runs import LoadedRun

ROOT = Path(__file__).resolve().parents[1]
PAPER = str(ROOT / "examples" / "paper_pair.toml")
DT = 1.0 / 870.0 / 160.0
ARGV = ["mc", "--mesh-stiffness", "rectangular", "--speed-rpm", "1800", "--input-torque", "200",
        "--error-sd", "1e-6", "--band", "0", "200", "--rollouts", "2", "--duration", "0.02",
        "--transient", "0.01", "--seed", "4", "--timestep", repr(DT), "--threads", "1",
        "--quiet", "--json"]
REL = 1e-12


def _spy(monkeypatch, module) -> list:
    """Record every plan ``module``'s ``plan_loaded_meshes`` returns."""
    made = []

    def spy(*args, **kwargs):
        plan = plan_loaded_meshes(*args, **kwargs)
        made.append(plan)
        return plan

    monkeypatch.setattr(module, "plan_loaded_meshes", spy)
    return made


@pytest.fixture(scope="module")
def plans():
    """The plan ``gearmj mc`` makes for the packaged pair and for paper_pair.toml, each with
    and without backlash."""
    out = {}
    with pytest.MonkeyPatch.context() as mp:
        made = _spy(mp, mc_loaded)
        for name, extra in (("pair", []), ("paper", ["--train", PAPER]),
                            ("pair_gap", ["--backlash", "2e-5"]),
                            ("paper_gap", ["--train", PAPER, "--backlash", "2e-5"])):
            assert main([ARGV[0], *extra, *ARGV[1:]]) == 0
            assert len(made) == 1, name
            out[name] = made.pop()
    return out


@pytest.fixture(scope="module")
def runs(plans):
    return {k: run_plans([p])[0] for k, p in plans.items()}


@pytest.mark.parametrize("gap", ["", "_gap"])
def test_the_pair_and_its_toml_get_the_same_kind_of_plan(plans, gap):
    pair, paper = plans["pair" + gap], plans["paper" + gap]
    for plan in (pair, paper):
        assert type(plan) is EnsemblePlan and type(plan.loaded) is LoadedSetup
        assert plan.force is (ForceModel.BACKLASH if gap else ForceModel.TIME_VARYING)
        assert len(plan.mesh_spectra) == 1 and plan.outputs is not None
    assert isinstance(pair.description, GearParams) and pair.train is None
    assert isinstance(paper.description, Train) and paper.params is None
    assert pair.dofs == ("y1", "y2", "theta_1", "theta_2", "theta_m", "theta_b")
    assert len(paper.dofs) == len(pair.dofs) and paper.dofs != pair.dofs
    for key in ("n_steps", "first_kept", "block"):
        assert getattr(pair, key) == getattr(paper, key), key
    assert pair.config.timestep_s == paper.config.timestep_s == DT
    a, b = pair.loaded, paper.loaded
    assert a.orders == b.orders == (1,) and a.backlash_m == b.backlash_m
    np.testing.assert_allclose(a.static_force, b.static_force, rtol=REL, atol=0)
    np.testing.assert_allclose(a.static_deflection, b.static_deflection, rtol=REL,
                               atol=REL * np.abs(a.static_deflection).max())
    assert a.base_frequency_hz == pytest.approx(b.base_frequency_hz, rel=REL)


@pytest.mark.parametrize("gap", ["", "_gap"])
def test_their_rollouts_give_the_same_figures(runs, gap):
    pair, paper = runs["pair" + gap], runs["paper" + gap]
    assert type(pair) is type(paper) is LoadedRun
    assert pair.method == paper.method == ("mj_step+mjcb_passive" if gap else "rollout")
    for name in ("mean", "variance", "mean_square"):
        x, y = getattr(pair.stats, name), getattr(paper.stats, name)
        np.testing.assert_allclose(x, y, rtol=REL, atol=REL * np.abs(x).max(), err_msg=name)
    fx, fy = pair.force_stats.variance, paper.force_stats.variance
    assert len(pair.forces) == len(paper.forces) == 3
    np.testing.assert_allclose(fx, fy, rtol=REL, atol=0)
    np.testing.assert_array_equal(pair.contact_loss_per_rollout, paper.contact_loss_per_rollout)
    np.testing.assert_allclose(pair.control_variance, paper.control_variance, rtol=REL,
                               atol=REL * np.abs(pair.control_variance).max())
    # a 1 um error under the 8.4 um static deflection: the rollouts scatter, so equal figures
    # are equal rollouts, not one repeated orbit
    assert np.all(np.ptp(pair.stats.variance, axis=0) > 0)


def test_the_loaded_config_front_end_resolves_into_the_same_planner(plans, monkeypatch):
    """:func:`gearmj.sim.loaded.plan_loaded` of the options' operating point is the plan the
    command line made for the pair."""
    made = _spy(monkeypatch, loaded)
    p = GearParams()
    cfg = MonteCarloConfig(rollouts=2, duration_s=0.02, transient_s=0.01, timestep_s=DT,
                           seed=4, threads=1)
    plan = loaded.plan_loaded(band_limited_white(0.0, 200.0, sd_m=1e-6), cfg,
                              LoadedConfig(parse_stiffness("rectangular", p), speed_rpm=1800.0,
                                           input_torque_nm=200.0))
    assert made == [plan]
    cli = plans["pair"]
    assert plan.dofs == cli.dofs and plan.n_steps == cli.n_steps
    np.testing.assert_array_equal(plan.loaded.static_force, cli.loaded.static_force)
    np.testing.assert_array_equal(plan.loaded.static_deflection, cli.loaded.static_deflection)
    assert plan.params == cli.params
    assert plan.integrator_bias.relative.tolist() == cli.integrator_bias.relative.tolist()
