"""Every analysis on every model, through the command line's ``--json``.

Twelve analyses (the constant-mesh analytic method, the sweep, the stationary quality class,
the stationary Monte Carlo, the LPTV analytic method and its run-up, the production run-up,
quality class and Monte Carlo, the loaded and the backlash Monte Carlo, and ``quality
--confirm``) on four models: the packaged pair (no ``--train``), ``examples/paper_pair.toml``,
``examples/two_stage.toml`` and ``tests/data/branched_three_stage.toml`` (a motor driving a
pinion that meshes with two wheels on two output shafts, one of which drives a third stage).

Each run is checked three ways:

* it exits 0 and its JSON names every DOF and every bearing and mesh force of the model;
* against its own reference: the analytic figures against the Monte Carlo (the exact law of
  the ensemble mean square with the predicted integrator bias, or the Student t interval
  widened by it), a sweep's nominal point and a quality class against the analytic method,
  a run-up's point against the method at that speed, the production percentiles against the
  production Monte Carlo (KS p-values);
* ``paper_pair.toml`` against the packaged pair: every number the two JSONs share, DOF and
  force names mapped, equal to 1e-12 relative.

Small settings and fixed seeds; every run is made once (a module-wide cache).  On the two
trains the LPTV method runs without an error spectrum (its periodic response to the load);
the loaded MC with errors on a train is checked against the LPTV method in
tests/test_loaded_train.py.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from scipy import stats as sps

from gearmj.analytic.description.files import load_train
from gearmj.analytic.description.params import GearParams
from gearmj.cli.main import main
from gearmj.sim.measured import model_of

ROOT = Path(__file__).resolve().parents[1]
TRAINS = {"paper": ROOT / "examples" / "paper_pair.toml",
          "two": ROOT / "examples" / "two_stage.toml",
          "branch": ROOT / "tests" / "data" / "branched_three_stage.toml"}
MODELS = ("pair", "paper", "two", "branch")
#: the driving gear's y DOF and its bearing stiffness key (1e7 N/m in every model)
DOF = {"pair": "y1", "paper": "y_g1", "two": "y_g1", "branch": "y_p1a"}
PARAM = {"pair": "k_y1", "paper": "gear.g1.bearing_stiffness_n_m",
         "two": "gear.g1.bearing_stiffness_n_m", "branch": "gear.p1a.bearing_stiffness_n_m"}
#: the packaged pair's names -> paper_pair.toml's
PAIR_NAMES = {"y1": "y_g1", "y2": "y_g2", "theta_1": "theta_g1", "theta_2": "theta_g2",
              "theta_m": "theta_motor", "theta_b": "theta_load", "F_bearing_1": "F_bearing_g1",
              "F_bearing_2": "F_bearing_g2", "F_mesh": "F_mesh_0", "gear1": "g1",
              "gear2": "g2", "mesh": "mesh_0"}
ERR = ["--error-sd", "1e-6", "--band", "0", "200"]
LOAD = ["--mesh-stiffness", "rectangular", "--speed-rpm", "1800", "--input-torque", "200"]
#: two-sided 99 % normal quantile
Z99 = sps.norm.ppf(0.995)


#: the loaded runs' step on the trains: a fixed fraction of the common period (one turn of
#: the intermediate shaft, 49 / (30 * 29) s; one motor turn, 1 / 30 s), about 5 us; the
#: automatic choice within the default bias bound tries some twenty steps, each with an exact
#: periodic-orbit bias prediction (a minute on these trains).  The step's predicted bias
#: (0.27 % and 0.52 % at most) is above the default bound 1e-3, so the bound is raised to 1 %:
#: the predicted bias is in the JSON and widens every z.
STEP = {"two": repr(49 / (30 * 29) / 10733), "branch": repr(1 / 30 / 6400)}


def _loaded_step(model: str) -> list[str]:
    return ["--timestep", STEP[model], "--bias-bound", "0.01"] if model in STEP else []


def _loaded_error(model: str) -> list[str]:
    """The error of the LPTV runs: the band on the pair, none on the trains (see above)."""
    return ERR if model in ("pair", "paper") else []


def _argv(model: str, analysis: str) -> list[str]:
    cmd = {
        "analytic": ["analytic", *ERR],
        "sweep": ["sweep", "--param", PARAM[model], "--start", "1e6", "--stop", "1e8",
                  "--num", "3", "--log", *ERR],
        "quality": ["quality", "--limit", "1.5e-6", "--dof", DOF[model]],
        "mc": ["mc", *ERR, "--rollouts", "4", "--duration", "0.3", "--seed", "7"],
        "lptv": ["analytic", *LOAD, *_loaded_error(model)],
        "lptv_runup": ["runup", "--mesh-stiffness", "rectangular", "--input-torque", "200",
                       "--speed-rpm", "1800", "3600", "--num", "2"],
        "production_runup": ["runup", "--error-model", "production", "--class", "7",
                             "--speed-rpm", "6000", "7000", "--num", "2"],
        "production_quality": ["quality", "--error-model", "production", "--limit", "5e-6",
                               "--dof", DOF[model], "--percentile", "95", "--speed-rpm",
                               "6000"],
        "production_mc": ["mc", "--error-model", "production", "--class", "7", "--speed-rpm",
                          "6000", "--rollouts", "4", "--seed", "1"],
        "loaded_mc": ["mc", *LOAD, *(ERR if model in ("pair", "paper") else
                                     ["--error-sd", "0", "--band", "0", "200"]),
                      "--rollouts", "3", "--duration", "0.06", "--transient", "0.03",
                      "--seed", "3", *_loaded_step(model)],
        "backlash_mc": ["mc", *LOAD, *(ERR if model in ("pair", "paper") else
                                       ["--error-sd", "0", "--band", "0", "200"]),
                        "--backlash", "2e-5", "--rollouts", "3", "--duration", "0.04",
                        "--transient", "0.02", "--seed", "1", *_loaded_step(model)],
        "confirm": ["quality", "--class", "7", "--confirm", "7", "--rollouts", "3",
                    "--duration", "0.3"],
    }[analysis]
    train = [] if model == "pair" else ["--train", str(TRAINS[model])]
    quiet = ["--quiet"] if cmd[0] == "mc" else []
    return [cmd[0], *train, *cmd[1:], *quiet, "--json"]


ANALYSES = ("analytic", "sweep", "quality", "mc", "lptv", "lptv_runup", "production_runup",
            "production_quality", "production_mc", "loaded_mc", "backlash_mc", "confirm")


@pytest.fixture(scope="module")
def cache() -> dict:
    return {}


def run(capsys, cache: dict, model: str, analysis: str) -> dict:
    """The JSON of one analysis on one model, made once per module."""
    key = (model, analysis)
    if key not in cache:
        capsys.readouterr()
        code = main(_argv(model, analysis))
        out = capsys.readouterr()
        assert code == 0, (key, out.err)
        cache[key] = json.loads(out.out)
    return cache[key]


def _outputs(model: str) -> tuple[list[str], list[str]]:
    """The model's DOFs and its bearing and mesh forces."""
    description = GearParams() if model == "pair" else load_train(str(TRAINS[model]))
    system, outputs, _ = model_of(description)
    dofs = list(system.dofs)
    return dofs, [n for n in outputs.names if n not in dofs]


#: where each analysis lists its per-output figures (the union must hold every output)
NAMED = {
    "analytic": lambda d: [d["rms"], d.get("force_rms", {})],
    "sweep": lambda d: [d["rms"], d.get("force_rms", {})],
    "quality": lambda d: [d["classes"][0]["rms"], d["classes"][0].get("force_rms", {})],
    "mc": lambda d: [d["rms"], d.get("force_rms", {})],
    "lptv": lambda d: [d["sd"], d.get("force_sd", {})],
    "lptv_runup": lambda d: [d["outputs"]],
    "production_runup": lambda d: [d["outputs"]],
    "production_quality": lambda d: [d["outputs_at_class"]["mean_rms"]],
    "production_mc": lambda d: [d["mean_rms"]["analytic"]],
    "loaded_mc": lambda d: [d["sd"], d.get("force_sd", {})],
    "backlash_mc": lambda d: [d["sd"], d.get("force_sd", {})],
    "confirm": lambda d: [d["mc_confirmation"][0]["z_mean_square"]],
}


def _named(analysis: str, data: dict) -> set[str]:
    return set().union(*(set(k) for k in NAMED[analysis](data)))


#: what the JSON still leaves out, as a ratchet: each entry fails (strict xfail) once mended,
#: and must then go.  Every analysis of every model lists every output today.
KNOWN_GAPS: dict[tuple[str, str], str] = {}


def _cases(models, analyses):
    return [pytest.param(m, a, marks=pytest.mark.xfail(strict=True, reason=KNOWN_GAPS[m, a]))
            if (m, a) in KNOWN_GAPS else (m, a) for m in models for a in analyses]


# ------------------------------------------------------------------ every output listed
@pytest.mark.parametrize(("model", "analysis"), _cases(MODELS, ANALYSES))
def test_every_dof_and_force_in_the_json(capsys, cache, model, analysis):
    data = run(capsys, cache, model, analysis)
    dofs, forces = _outputs(model)
    named = _named(analysis, data)
    missing = [o for o in dofs + forces if o not in named]
    assert not missing, (model, analysis, missing)


# ------------------------------------------------------------------ each against its reference
@pytest.mark.parametrize("model", MODELS)
def test_analytic_against_the_stationary_mc(capsys, cache, model):
    """The MC's reference is the analytic command's figure (1e-12), and every output's
    ``z`` (the exact law of the ensemble mean square, the analytic value widened by the
    predicted integrator bias) lies within the two-sided 99 % normal limit."""
    ana, mc = run(capsys, cache, model, "analytic"), run(capsys, cache, model, "mc")
    assert mc["ci_method"]["z_mean_square"] == mc["ci_method"]["z_force_mean_square"] \
        == "quadratic_form"
    for d, v in ana["rms"].items():
        assert mc["analytic_rms"][d] == pytest.approx(v, rel=1e-12), d
        assert abs(mc["z_mean_square"][d]) <= Z99, (d, mc["z_mean_square"][d])
    for f, v in ana.get("force_rms", {}).items():
        assert mc["analytic_force_rms"][f] == pytest.approx(v, rel=1e-12), f
        assert abs(mc["z_force_mean_square"][f]) <= Z99, (f, mc["z_force_mean_square"][f])


@pytest.mark.parametrize("model", MODELS)
def test_sweep_at_the_nominal_value_is_the_analytic_method(capsys, cache, model):
    """The sweep's middle point is the description's own 1e7 N/m; the sweep integrates its
    points numerically (measured difference to the closed form 7e-13 on two_stage)."""
    ana, sw = run(capsys, cache, model, "analytic"), run(capsys, cache, model, "sweep")
    assert sw["values"][1] == pytest.approx(1e7, rel=1e-15)
    for d, v in ana["rms"].items():
        assert sw["rms"][d][1] == pytest.approx(v, rel=1e-9), d
    for f, v in sw.get("force_rms", {}).items():
        assert v[1] == pytest.approx(ana["force_rms"][f], rel=1e-9), f


@pytest.mark.parametrize("model", MODELS)
def test_quality_class_7_is_the_analytic_method_and_the_class_meets_the_limit(capsys, cache,
                                                                                model):
    """iso-step class 7 is 1 um in 0-200 Hz, the analytic command's error."""
    ana, q = run(capsys, cache, model, "analytic"), run(capsys, cache, model, "quality")
    c7 = next(c for c in q["classes"] if c["class"] == 7)
    assert c7["error_sd"] == pytest.approx(1e-6, rel=1e-12)
    for d, v in ana["rms"].items():
        assert c7["rms"][d] == pytest.approx(v, rel=1e-12), d
    req = q["required_class"]
    by = {c["class"]: c["rms"][DOF[model]] for c in q["classes"]}
    assert by[req] == q["rms_at_required"] <= 1.5e-6
    if req + 1 in by:
        assert by[req + 1] > 1.5e-6


@pytest.mark.parametrize("model", MODELS)
def test_lptv_runup_at_1800_rpm_is_the_lptv_method(capsys, cache, model):
    """The run-up's first speed is the analytic command's: its periodic SD of every output."""
    lp, ru = run(capsys, cache, model, "lptv"), run(capsys, cache, model, "lptv_runup")
    assert ru["speed_rpm"][0] == 1800.0 and all(ru["stable"])
    for d, v in lp["periodic_sd"].items():
        assert ru["outputs"][d]["periodic_sd"][0] == pytest.approx(v, rel=1e-9), d


@pytest.mark.parametrize(("model", "analysis"), _cases(MODELS, ["loaded_mc"]))
def test_lptv_against_the_loaded_mc(capsys, cache, model, analysis):
    """The loaded MC's reference is the LPTV command's SD of every output (1e-9).  With the
    random error (the pair) every output's ``z`` (the MC variance against the LPTV variance
    widened by the predicted bias: its interval's Student-t statistic as a normal score)
    lies within the two-sided 99 % normal limit; on the trains, run without an error, the rollouts are alike and the
    statistical check is tests/test_loaded_train.py's."""
    lp, mc = run(capsys, cache, model, "lptv"), run(capsys, cache, model, analysis)
    ref = {**lp["sd"], **lp.get("force_sd", {})}
    assert set(mc["lptv_sd"]) == set(ref)
    for o, v in mc["lptv_sd"].items():
        assert v == pytest.approx(ref[o], rel=1e-9), o
    sd = {**mc["sd"], **mc.get("force_sd", {})}
    assert all(math.isfinite(sd[o]) and sd[o] > 0 for o in ref), sd
    assert set(mc["integrator_bias"]) == set(ref)
    if _loaded_error(model):
        for o, z in mc["z_sd"].items():
            assert abs(z) <= Z99, (o, z)


def _per_mesh(data: dict, key: str) -> dict:
    """A loaded run's per-mesh figure as ``{mesh: value}``: a train's JSON gives the dict; the
    packaged pair's keeps the one number of its one mesh that it printed before it listed
    every output."""
    value = data[key]
    return value if isinstance(value, dict) else {m: value for m in data["meshes"]}


@pytest.mark.parametrize(("model", "analysis"), _cases(MODELS, ["backlash_mc"]))
def test_backlash_mc_against_the_linear_mesh(capsys, cache, model, analysis):
    """A 20 um gap under 200 N m.  On the pair the drive flank never opens (static
    deflection about 8 um, the dynamic part a few tenths of a micrometre), so the LPTV
    method of the linear mesh is the reference: every output's normal-scaled ``z`` within
    the two-sided 99 % limit.  On the trains (no error) each mesh reports its gap and its share of
    time out of contact."""
    mc = run(capsys, cache, model, analysis)
    assert "no backlash" in mc["lptv_reference"]
    loss, gap = _per_mesh(mc, "contact_loss_fraction"), _per_mesh(mc, "backlash_m")
    assert set(loss) == set(gap) == set(mc["meshes"]) and all(0 <= v <= 1 for v in loss.values())
    assert all(v == 2e-5 for v in gap.values())
    if _loaded_error(model):
        assert all(v == 0.0 for v in loss.values()), loss
        for o, z in mc["z_sd"].items():
            assert abs(z) <= Z99, (o, z)


@pytest.mark.parametrize("model", MODELS)
def test_quality_confirm_agrees(capsys, cache, model):
    """Every output's ``z`` of the confirmation run within Student t at 99.9 % (3 rollouts)."""
    q = run(capsys, cache, model, "confirm")
    chk = q["mc_confirmation"][0]
    limit = float(sps.t.ppf(0.9995, chk["rollouts"] - 1))
    for o, z in chk["z_mean_square"].items():
        assert abs(z) < limit, (o, z, limit)


@pytest.mark.parametrize("model", MODELS)
def test_production_runup_quality_and_mc_agree(capsys, cache, model):
    """At 6000 rpm, class 7: the run-up's P95 and mean equal the quality command's class 7
    (the same exact law, 1e-9), the MC's analytic mean its run-up's, and the MC's rollout
    RMS follow the exact law (KS p above 1 % shared over the outputs, Bonferroni)."""
    ru = run(capsys, cache, model, "production_runup")
    q = run(capsys, cache, model, "production_quality")
    mc = run(capsys, cache, model, "production_mc")
    d = DOF[model]
    c7 = next(c for c in q["classes"] if c["class"] == 7)
    assert ru["speed_rpm"][0] == q["speed_rpm"] == mc["speed_rpm"] == 6000.0
    assert c7["percentile_rms"] == pytest.approx(ru["outputs"][d]["p95_rms"][0], rel=1e-9)
    assert c7["mean_rms"] == pytest.approx(ru["outputs"][d]["mean_rms"][0], rel=1e-9)
    for o, v in mc["mean_rms"]["analytic"].items():
        assert v == pytest.approx(ru["outputs"][o]["mean_rms"][0], rel=1e-9), o
    p = mc["ks_pvalue"]
    assert min(p.values()) > 0.01 / len(p), p


# ------------------------------------------------------------------ the pair as a train
SKIP = {"elapsed_s", "steps_per_second", "execution", "train", "threads"}


def _compare(a, b, path, out):
    """Every number of ``a`` (the packaged pair's JSON) against ``b`` (paper_pair.toml's)."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k, v in a.items():
            kb = PAIR_NAMES.get(k, k)
            if k not in SKIP and kb in b:
                _compare(v, b[kb], path + (k,), out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) == len(b):
            for i, (x, y) in enumerate(zip(a, b)):
                _compare(x, y, path + (i,), out)
        else:
            out.append((path, f"lengths {len(a)} and {len(b)}"))
    elif isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        out.append((path, None if a == b or abs(a - b) <= 1e-12 * max(abs(a), abs(b))
                    else (a, b)))


#: the top-level JSON keys whose numbers still differ between the packaged pair and
#: paper_pair.toml, as a ratchet (the set must shrink exactly when one is mended).  None do:
#: the loaded runs of both report the whole orbit's bias (``integrator_bias``) and the kept
#: window's part of it (``integrator_bias_window``), from the one loaded plan.
KNOWN_PAIR_DIFF: dict[str, set[str]] = {}


@pytest.mark.parametrize("analysis", ANALYSES)
def test_paper_pair_toml_gives_the_default_pairs_numbers(capsys, cache, analysis):
    pair, paper = run(capsys, cache, "pair", analysis), run(capsys, cache, "paper", analysis)
    out = []
    _compare(pair, paper, (), out)
    bad = {p[0] for p, v in out if v is not None}
    assert bad == KNOWN_PAIR_DIFF.get(analysis, set()), sorted(
        (p, v) for p, v in out if v is not None and p[0] not in KNOWN_PAIR_DIFF.get(analysis, ()))[:10]
    same = {p[0] for p, v in out if v is None}
    assert len(same) >= 2, same    # figures besides the known differences were compared


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("analysis", ["loaded_mc", "backlash_mc"])
def test_every_model_reports_the_whole_orbit_bias_and_its_window_part(capsys, cache, model,
                                                                        analysis):
    """Every model's loaded run gives, for every output, the whole orbit's predicted bias
    (``integrator_bias``) and the kept window's part of it (``integrator_bias_window``), and
    its ``z_sd`` takes their sum (with the random part's window and sampling shares): the
    ``z`` recomputed from the JSON's own figures is the reported one (to a few units in the
    last place: the same formula on the same numbers, summed in another order)."""
    from gearmj.cli.loaded_reference import interval_dof, sd_z

    mc = run(capsys, cache, model, analysis)
    dof_nu, force_nu = interval_dof(mc)
    whole, window = mc["integrator_bias"], mc["integrator_bias_window"]
    outputs = set(mc["dofs"]) | set(mc["forces"])
    assert set(whole) == set(window) == outputs
    assert all(math.isfinite(whole[o]) and math.isfinite(window[o]) for o in outputs)
    sd = {**mc["sd"], **mc.get("force_sd", {})}
    ci = {**mc["sd_ci95"], **mc.get("force_sd_ci95", {})}
    shares = [mc.get("window_bias_random") or {}, mc.get("sampling_bias_random") or {}]
    for o, z in mc["z_sd"].items():
        b = whole[o] + window[o] + sum(x.get(o, 0.0) for x in shares)
        want = sd_z(sd[o], ci[o], mc["lptv_sd"][o], b,
                    dof=dof_nu if o in mc["dofs"] else force_nu)
        assert (z is None and not math.isfinite(want)) or z == pytest.approx(want, rel=1e-9,
                                                                              abs=1e-12), (o, z)