"""One linear-error plan: the packaged pair and ``examples/paper_pair.toml`` go through the same planner.

``gearmj mc`` with a stationary error, ``gearmj mc --error-model production`` and
``gearmj quality --confirm`` build their plans with :func:`gearmj.sim.ensemble.plan_ensemble`
for the packaged pair (its parameters, compiled from its own MJCF with Eq. 11's DOF names) and
for a train alike.  Each plan is caught on its way out of that function; the two models'
plans are the same kind of object, each mesh draws from its own stream (with one mesh, the
rollout's own), and their rollouts give the same figures.

Tolerance: the pair's MJCF and the train's generated model have the same M, C, K and J up to
the rounding of their numbers (``tests/test_every_method.py`` holds every shared JSON number
to 1e-12 relative), so the rollouts are compared to 1e-12 relative too.  Tiny settings: 2
rollouts of 0.02 s (2000 steps of 1e-5 s).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import gearmj.sim.ensemble as ensemble
from gearmj.analytic.description.params import GearParams
from gearmj.analytic.description.schema import Train
from gearmj.analytic.excitation.spectra import band_limited_white
from gearmj.cli.main import main
from gearmj.sim.config import MonteCarloConfig
from gearmj.sim.plan import EnsemblePlan, ForceModel
from gearmj.sim.runner import run_plans
from gearmj.sim.streams import mesh_signals, realisation

ROOT = Path(__file__).resolve().parents[1]
PAPER = str(ROOT / "examples" / "paper_pair.toml")
ARGV = ["mc", "--error-sd", "1e-6", "--band", "0", "200", "--rollouts", "2", "--duration",
        "0.02", "--seed", "4", "--timestep", "1e-5", "--threads", "1", "--quiet", "--json"]
REL = 1e-12


@pytest.fixture(scope="module")
def plans():
    """The plan ``gearmj mc`` makes for the packaged pair and for paper_pair.toml."""
    out = {}
    with pytest.MonkeyPatch.context() as mp:
        made = []

        def spy(*args, **kwargs):
            plan = plan_ensemble(*args, **kwargs)
            made.append(plan)
            return plan

        plan_ensemble = ensemble.plan_ensemble
        mp.setattr(ensemble, "plan_ensemble", spy)
        for name, extra in (("pair", []), ("paper", ["--train", PAPER])):
            assert main([ARGV[0], *extra, *ARGV[1:]]) == 0
            assert len(made) == 1, name
            out[name] = made.pop()
    return out


def test_the_pair_and_its_toml_get_the_same_kind_of_plan(plans):
    pair, paper = plans["pair"], plans["paper"]
    for plan in (pair, paper):
        assert type(plan) is EnsemblePlan and plan.loaded is None
        assert plan.force is ForceModel.LINEAR_ERROR
        assert len(plan.mesh_spectra) == 1 and plan.outputs is not None
    assert isinstance(pair.description, GearParams) and pair.train is None
    assert isinstance(paper.description, Train) and paper.params is None
    assert pair.dofs == ("y1", "y2", "theta_1", "theta_2", "theta_m", "theta_b")
    assert len(paper.dofs) == len(pair.dofs) and paper.dofs != pair.dofs
    for key in ("n_steps", "first_kept", "block", "amplitude"):
        assert getattr(pair, key) == getattr(paper, key), key
    assert pair.config == paper.config
    assert pair.spectrum.band_rad_s == paper.spectrum.band_rad_s
    assert pair.spectrum.variance_m2 == paper.spectrum.variance_m2
    np.testing.assert_allclose(pair.integrator_bias.relative, paper.integrator_bias.relative,
                               rtol=1e-9, atol=0)


def test_one_stream_per_mesh_is_the_rollouts_own_stream(plans):
    """The kernel draws every model's errors one stream per mesh; with one mesh that is,
    bit for bit, the pair's historical draw (:func:`gearmj.sim.streams.realisation`)."""
    for plan in plans.values():
        rows = mesh_signals(plan, range(2))
        for i, (sig,) in enumerate(rows):
            ref = realisation(plan.spectrum, plan.config, i)
            np.testing.assert_array_equal(sig.period_e, ref.period_e)
            np.testing.assert_array_equal(sig.period_edot, ref.period_edot)
            assert sig.shift == ref.shift
    a, b = (mesh_signals(p, range(2)) for p in plans.values())
    np.testing.assert_array_equal(a[1][0].period_e, b[1][0].period_e)
    assert not np.array_equal(a[0][0].period_e, a[1][0].period_e)  # rollouts differ


def test_their_rollouts_give_the_same_figures(plans):
    pair, paper = run_plans([plans["pair"]])[0], run_plans([plans["paper"]])[0]
    for name in ("mean", "variance", "mean_square"):
        x, y = getattr(pair.stats, name), getattr(paper.stats, name)
        np.testing.assert_allclose(x, y, rtol=REL, atol=REL * np.abs(x).max(), err_msg=name)
    assert len(pair.forces) == len(paper.forces) == 3
    np.testing.assert_allclose(pair.force_stats.variance, paper.force_stats.variance,
                               rtol=REL, atol=0)
    assert np.all(np.ptp(pair.stats.variance, axis=0) > 0)  # two different rollouts


def test_one_planner_refuses_a_spectrum_count_that_is_not_the_mesh_count():
    from gearmj.analytic.errors import InputError
    from gearmj.analytic.description.files import load_train

    white = band_limited_white(0.0, 200.0, sd_m=1e-6)
    cfg = MonteCarloConfig(rollouts=1, duration_s=0.01)
    train = load_train(ROOT / "examples" / "two_stage.toml")
    with pytest.raises(InputError, match="1 error spectrum for the 2 meshes"):
        ensemble.plan_ensemble(white, cfg, model=train)
    with pytest.raises(InputError, match="2 error spectra for the 1 meshes"):
        ensemble.plan_ensemble((white, white), cfg)


def test_a_compiled_model_is_refused_by_name():
    from gearmj.model.template import build_model

    with pytest.raises(TypeError, match="not GearModel"):
        ensemble.plan_ensemble(band_limited_white(0.0, 200.0, sd_m=1e-6),
                               MonteCarloConfig(rollouts=1, duration_s=0.01),
                               model=build_model(GearParams()))


@pytest.fixture(scope="module")
def production_plans():
    """The production plans of the packaged pair, paper_pair.toml and two_stage.toml at class
    7 and 1800 rpm, each caught leaving :func:`gearmj.sim.ensemble.plan_ensemble` (2
    gearboxes; only their error signals are drawn, nothing is simulated)."""
    import gearmj.sim.batchcheck as batchcheck
    from gearmj.analytic.description.files import load_train
    from gearmj.analytic.excitation.gearspeeds import train_gear_specs
    from gearmj.analytic.excitation.production import pair_gears, production_model

    out = {}
    with pytest.MonkeyPatch.context() as mp:
        made = []

        def spy(*args, **kwargs):
            plan = ensemble.plan_ensemble(*args, **kwargs)
            made.append(plan)
            return plan

        mp.setattr(batchcheck, "plan_ensemble", spy)
        p = GearParams()
        models = {"pair": (production_model(pair_gears(p), 7), p)}
        for name in ("paper_pair", "two_stage"):
            train = load_train(ROOT / "examples" / f"{name}.toml")
            models[name] = (production_model(train_gear_specs(train), 7,
                                             n_mesh=len(train.meshes)), train)
        for name, (model, target) in models.items():
            plan = batchcheck.plan_production(model, 1800.0, target, rollouts=2, seed=1)
            assert made == [plan], name
            made.clear()
            out[name] = plan
    return out


def test_production_plans_come_from_the_one_planner(production_plans):
    pair, paper, two = (production_plans[k] for k in ("pair", "paper_pair", "two_stage"))
    for plan in (pair, paper, two):
        assert plan.force is ForceModel.LINEAR_ERROR and plan.integrator_bias is None
        assert plan.amplitude == 1.0 and plan.outputs is None
    # one mesh: the excitation is that mesh's own, drawn from the rollout's stream; two
    # meshes: one joint draw a gearbox feeds both (plan.mesh_spectra empty)
    assert pair.mesh_spectra == (pair.spectrum,) and paper.mesh_spectra == (paper.spectrum,)
    assert two.mesh_spectra == ()
    assert pair.config == paper.config and pair.n_steps == paper.n_steps
    a, b, c = (mesh_signals(p, range(2)) for p in (pair, paper, two))
    for i in range(2):
        np.testing.assert_array_equal(a[i][0].period_e, b[i][0].period_e)
        ref = realisation(pair.spectrum, pair.config, i)
        np.testing.assert_array_equal(a[i][0].period_e, ref.period_e)
        assert len(c[i]) == 2
    assert not np.array_equal(a[0][0].period_e, a[1][0].period_e)  # two gearboxes
