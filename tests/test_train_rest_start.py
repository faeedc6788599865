"""A train's Monte Carlo started at rest: the default transient of the whole train.

* The default transient of a rest start is ``ln(1e3) / sigma_min`` with ``sigma_min`` the
  slowest decay rate among the eigenvalues of the full (unreduced) state matrix of the
  two-stage train, computed here independently of the package's rigid-mode reduction.
* Same seed, rest against stationary start: the model is linear and both runs see the same
  errors, so rollout 0's kept traces differ by exactly the free response from minus the
  stationary state, propagated by RK4's one-step map; that difference is checked sample by
  sample, and its share of each DOF's mean square bounds the rest start's mean square
  against the stationary start's (Cauchy-Schwarz).
* Both starts' 99 % Student-t intervals of every DOF's mean square overlap (fixed seed).
* ``mc --train`` with ``--start rest`` and with an implicit integrator (whose default start is
  rest) runs and reports the start and transient it used.
* What the docs and messages say about a train's Monte Carlo holds: ``quality --train
  --confirm`` points to ``mc --train``, and ``docs/trains.md`` shows what ``modes --train``
  and ``analytic --train`` print today.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as sps

from gearmj.analytic.description.files import load_train
from gearmj.analytic.excitation.spectra import band_limited_white
from gearmj.cli.main import main
from gearmj.model.template import Integrator
from gearmj.sim.bias import one_step_map
from gearmj.sim.ensemble import MonteCarloConfig, Start
from gearmj.sim.integrator import default_transient_s
from gearmj.sim.ensemble import run_ensemble
from gearmj.sim.streams import mesh_realisations, stationary_state
from gearmj.sim.strategies import compiled_train

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
WHITE = band_limited_white(0.0, 200.0, sd_m=1e-6)
DECAY = 1e-3  # default_transient_s's decay factor


@pytest.fixture(scope="module")
def two_stage():
    return load_train(EXAMPLES / "two_stage.toml")


@pytest.fixture(scope="module")
def runs(two_stage):
    """Rest and stationary starts of the same seed, with rollout 0's kept trace."""
    out = {}
    for start in Start:
        cfg = MonteCarloConfig(rollouts=4, duration_s=0.32, seed=7, threads=2,
                               trace_s=0.05 if start is Start.REST else 0.3, start=start,
                               transient_s=None if start is Start.REST else 0.0)
        out[start] = run_ensemble((WHITE, WHITE), cfg, model=two_stage)
    return out


def test_rest_start_transient_is_the_whole_trains_slowest_decay(two_stage, runs):
    _, system = compiled_train(two_stage, 1e-5, Integrator.RK4)
    n = system.n
    A = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(system.M, system.K), -np.linalg.solve(system.M, system.C)]])
    lam = np.linalg.eigvals(A)
    elastic = lam[np.abs(lam) > 1e-6 * np.abs(lam).max()]  # drop the free rotation's pair
    assert elastic.size == 2 * n - 2
    expected = np.log(1 / DECAY) / (-elastic.real).min()
    assert default_transient_s(system) == pytest.approx(expected, rel=1e-9)
    assert runs[Start.REST].config.transient_s == pytest.approx(expected, rel=1e-12)
    assert runs[Start.REST].config.start is Start.REST


def test_rest_start_differs_from_stationary_by_the_free_response(two_stage, runs):
    rest, stat = runs[Start.REST], runs[Start.STATIONARY]
    cfg = rest.config
    _, system = compiled_train(two_stage, cfg.timestep_s, cfg.integrator)
    sigs = mesh_realisations((WHITE, WHITE), seed=cfg.seed, index=0,
                             timestep_s=cfg.timestep_s, period_s=cfg.period_s)
    x0, v0 = stationary_state(system, sigs)
    P, _ = one_step_map(system, cfg.integrator, cfg.timestep_s)
    first = int(np.ceil(cfg.transient_s / cfg.timestep_s - 1e-9)) - 1  # first kept state
    z = np.linalg.matrix_power(P, first + 1) @ -np.concatenate([x0, v0])
    nt = rest.trace.shape[0]
    free = np.empty((nt, system.n))
    for j in range(nt):
        free[j] = z[:system.n]
        z = P @ z
    # the stationary run keeps every state from the first: align it on the rest run's window
    assert stat.config.transient_s == 0.0 and stat.trace.shape[0] >= first + nt
    diff = rest.trace - stat.trace[first:first + nt]
    scale = np.abs(free).max(axis=0)
    assert np.all(scale > 0)
    # both traces are states of size |x0| and differ by ~1e-3 |x0|: their rounding
    # (~1e-16 |x0| per step over 3e4 steps) is far below 1e-4 of the difference
    for i, name in enumerate(system.dofs):
        np.testing.assert_allclose(diff[:, i], free[:, i], rtol=0, atol=1e-4 * scale[i],
                                   err_msg=name)
    # the transient's effect on each DOF's kept mean square (rollout 0, the traced window):
    # |ms_rest - ms_stat| <= 2 sqrt(ms_stat ms_free) + ms_free, and ms_free is small
    ms_stat = np.mean(stat.trace[first:first + nt] ** 2, axis=0)
    ms_rest = np.mean(rest.trace ** 2, axis=0)
    ms_free = np.mean(free ** 2, axis=0)
    assert np.all(np.abs(ms_rest - ms_stat) <= 2 * np.sqrt(ms_stat * ms_free) + ms_free
                  + 1e-12 * ms_stat)
    # the slowest mode is down by DECAY when the window opens and faster ones further, so
    # the free response's share is decay^2 (|x0| / rms)^2 at most; |x0| / rms < 3 for a
    # Gaussian state, hence the bound 10 decay^2
    assert np.all(ms_free / ms_stat < 10 * DECAY ** 2)  # measured: at most 3.0e-7


def test_rest_and_stationary_mean_squares_agree(runs):
    rest, stat = runs[Start.REST], runs[Start.STATIONARY]
    R = rest.config.rollouts
    t = sps.t.ppf(0.995, R - 1)
    checked = 0
    for i, name in enumerate(rest.dofs):
        a, b = rest.stats.mean_square[:, i], stat.stats.mean_square[:, i]
        # the two ensembles' own 99 % Student-t intervals overlap
        ha = t * a.std(ddof=1) / np.sqrt(R)
        hb = t * b.std(ddof=1) / np.sqrt(R)
        assert abs(a.mean() - b.mean()) <= ha + hb, name
        checked += 1
    assert checked == 10


@pytest.mark.parametrize("extra", [["--start", "rest"],
                                   ["--integrator", "implicitfast", "--bias-bound", "1"]])
def test_cli_mc_train_starts_at_rest(capsys, two_stage, extra):
    rc = main(["mc", "--train", str(EXAMPLES / "two_stage.toml"), "--error-sd", "1e-6",
               "--band", "0", "200", "--rollouts", "1", "--duration", "0.25", "--seed", "1",
               "--json", "--quiet", "--threads", "1", *extra])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    _, system = compiled_train(two_stage, 1e-5, Integrator.RK4)
    assert doc["start"] == "rest"
    assert doc["transient"] == pytest.approx(default_transient_s(system), rel=1e-12)
    assert doc["rms"]["theta_load"] > 0


def test_quality_confirm_runs_the_train_monte_carlo(capsys):
    rc = main(["quality", "--train", str(EXAMPLES / "two_stage.toml"), "--class", "7",
               "--confirm", "7", "--rollouts", "2", "--duration", "0.05"])
    out = capsys.readouterr().out
    assert rc == 0 and "MuJoCo check, class 7: 2 rollouts x 0.05 s" in out


def _doc_block(text: str, command: str) -> list[str]:
    """The output lines shown under ``$ command`` in a fenced block of a doc."""
    lines = text.splitlines()
    i = lines.index(f"$ {command}")
    out = []
    for line in lines[i + 1:]:
        if line.startswith("```"):
            break
        out.append(line)
    return out


@pytest.mark.parametrize("command", [
    "gearmj modes --train examples/two_stage.toml | head -7",
    "gearmj analytic --train examples/two_stage.toml --error-sd 1e-6 --band 0 200",
])
def test_trains_doc_shows_what_the_commands_print(capsys, command):
    doc = (EXAMPLES.parent / "docs" / "trains.md").read_text()
    shown = _doc_block(doc, command)
    argv = command.split("|")[0].split()[1:]
    argv[argv.index("examples/two_stage.toml")] = str(EXAMPLES / "two_stage.toml")
    assert main(argv) == 0
    printed = capsys.readouterr().out.splitlines()
    if "head -7" in command:
        assert shown == printed[:7]
    else:  # the doc elides the middle rows with "..."
        cut = [ln.strip() for ln in shown].index("...")
        assert shown[:cut] == printed[:cut] and shown[cut + 1:] == printed[-(len(shown) - cut - 1):]
    assert "does not\ntake `--train`" not in doc and "mc`) does not" not in doc
