"""``gearmj quality --confirm``: one block for the packaged pair and for any ``--train``.

The pair written as a one-mesh train (``examples/paper_pair.toml``) has the packaged pair's
matrices exactly, so its MuJoCo check must give the pair's numbers: the same seed, the same
step, the same ensemble bit for bit (the two MuJoCo models are built from the same values),
the same analytic reference.  The check is also what the pair's ``gearmj mc`` gives at the
class's error SD, so the confirmation is the Monte Carlo of the same case, not a copy of it.
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import pytest

from gearmj.cli.main import build_parser, main

ROOT = Path(__file__).resolve().parents[1]
PAIR = str(ROOT / "examples" / "paper_pair.toml")
#: Eq. 11's DOF names of the packaged pair -> the names of paper_pair.toml's model
NAMES = {"y1": "y_g1", "y2": "y_g2", "theta_1": "theta_g1", "theta_2": "theta_g2",
         "theta_m": "theta_motor", "theta_b": "theta_load"}
#: the packaged pair's forces -> paper_pair.toml's
FORCES = {"F_bearing_1": "F_bearing_g1", "F_bearing_2": "F_bearing_g2", "F_mesh": "F_mesh_0"}
CHECK = ["--class", "7", "--confirm", "7", "--confirm", "9", "--rollouts", "2",
         "--duration", "0.05", "--seed", "5", "--json"]


def _json(capsys, argv: list[str]) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


@pytest.fixture(scope="module")
def checks():
    """The confirmations of the packaged pair and of paper_pair.toml, run once (``capsys``
    is per test, so stdout is caught here)."""
    out = {}
    for key, argv in (("pair", ["quality", *CHECK]),
                      ("train", ["quality", "--train", PAIR, *CHECK])):
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            assert main(argv) == 0
        out[key] = json.loads(buf.getvalue())["mc_confirmation"]
    return out


def test_the_pair_as_a_train_confirms_with_the_pairs_numbers(checks):
    pair, train = checks["pair"], checks["train"]
    assert [c["class"] for c in pair] == [c["class"] for c in train] == [7, 9]
    for p, t in zip(pair, train):
        assert p["seed"] == t["seed"] and p["timestep"] == t["timestep"]
        assert set(t["error_sd_by_mesh"]) == {"mesh_0"}
        assert t["error_sd_by_mesh"]["mesh_0"] == pytest.approx(p["error_sd"], rel=1e-12)
        for d, n in NAMES.items():
            # the same model from two builders: equal to rounding, the ensemble bit for bit
            assert t["analytic_rms"][n] == pytest.approx(p["analytic_rms"][d], rel=1e-9)
            assert t["mc_rms"][n] == pytest.approx(p["mc_rms"][d], rel=1e-12), (p["class"], d)
            assert t["mc_rms_ci95"][n] == pytest.approx(p["mc_rms_ci95"][d], rel=1e-12)
        # both check every bearing and mesh force as well, with the same figures
        assert set(p["mc_rms"]) == set(NAMES) | set(FORCES)
        assert set(t["mc_rms"]) == set(NAMES.values()) | set(FORCES.values())
        for f, n in FORCES.items():
            assert t["analytic_rms"][n] == pytest.approx(p["analytic_rms"][f], rel=1e-9)
            assert t["mc_rms"][n] == pytest.approx(p["mc_rms"][f], rel=1e-12), (p["class"], f)
        for c in (p, t):
            assert set(c["z_mean_square"]) == set(c["mc_rms"]) == set(c["analytic_rms"])


def test_the_check_is_the_pairs_monte_carlo_at_the_class_sd(checks, capsys):
    """``gearmj mc`` with the class's SD, seed and step gives the confirmation's ensemble."""
    c7 = checks["pair"][0]
    run = _json(capsys, ["mc", "--error-sd", repr(c7["error_sd"]), "--band", "0", "200",
                         "--rollouts", "2", "--duration", "0.05", "--seed", str(c7["seed"]),
                         "--timestep", repr(c7["timestep"]), "--quiet", "--json"])
    for d in NAMES:
        assert run["rms"][d] == pytest.approx(c7["mc_rms"][d], rel=1e-12), d


def test_every_command_has_one_module_and_keeps_its_place_in_the_help():
    parser = build_parser()
    action = parser._subparsers._group_actions[0]
    names = [a.dest for a in action._choices_actions]
    assert names[:4] == ["analytic", "sweep", "mc", "quality"]
    for name in ("analytic", "sweep", "mc", "quality", "runup", "report", "build", "import",
                 "mesh"):
        handler = action.choices[name].get_default("run")
        assert handler.__module__ == f"gearmj.cli.cmd_{name}", (name, handler.__module__)
