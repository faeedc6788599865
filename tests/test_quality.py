"""Quality class <-> vibration (issue 7): mappings, forward table, exact inverse, CLI."""

from __future__ import annotations

import json
import math

import pytest

from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.iso1328 import Tolerance
from gearmj.analytic.lti.meansquare import mean_square
from gearmj.analytic.lti.outputs import output_mean_square, pair_force_outputs
from gearmj.analytic.quality.permesh import equivalent_class, pair_drivers, quality_table
from gearmj.analytic.quality.stationary import ClassMapping, Mapping, required_class
from gearmj.analytic.excitation.spectra import band_limited_white, from_table
from gearmj.cli.main import main


def _table(system, params, **kw):
    """The packaged pair's class table (every DOF and force)."""
    return quality_table(system, pair_force_outputs(params, system), pair_drivers(params),
                         **kw).table


def test_iso_step_and_paper_mappings(table1):
    iso = ClassMapping(Mapping.ISO_STEP)
    assert iso.sd_m(7, table1) == 1e-6
    assert iso.sd_m(9, table1) == pytest.approx(2e-6, rel=1e-15)  # the ISO step: 2x in 2 classes
    paper = ClassMapping(Mapping.PAPER)
    assert paper.classes() == (7, 9)
    assert paper.sd_m(9, table1) == 2.5e-6  # the paper's 2.5x is not the ISO step
    with pytest.raises(InputError, match="7 and 9"):
        paper.sd_m(8, table1)


def test_fraction_mapping_uses_iso_tolerance(table1):
    # pinion d = 29 * 3 = 87 mm, m = 3 mm: class-5 F_alpha = sqrt(5.287^2 + 6.65^2) = 8.4956 um
    # -> rounds to 8.5 um (0.5 um step); SD = 8.5 / 6 um
    m = ClassMapping(Mapping.FRACTION, tolerance=Tolerance.TOTAL_PROFILE, k=6.0)
    assert m.sd_m(5, table1) == pytest.approx(8.5e-6 / 6, rel=1e-12)


def test_forward_matches_analytic_for_same_sd(mj_system, table1):
    table = _table(mj_system, table1, mapping=ClassMapping(), band_hz=(0.0, 200.0))
    assert [r.quality_class for r in table.rows] == list(range(1, 12))
    for r in table.rows:
        ref = mean_square(mj_system, band_limited_white(0, 200, sd_m=r.error_sd_m))
        for i, dof in enumerate(ref.dofs):
            assert r.rms[dof] == pytest.approx(ref.rms[i], rel=1e-12)
    y1 = [r.rms["y1"] for r in table.rows]
    assert all(a < b for a, b in zip(y1, y1[1:]))


def test_forward_gives_every_force_of_the_pair(mj_system, table1):
    """Bearing and mesh forces of every class equal the output mean square at its SD."""
    forces = pair_force_outputs(table1, mj_system)
    table = _table(mj_system, table1, mapping=ClassMapping())
    for r in table.rows:
        ref = output_mean_square(mj_system, forces, band_limited_white(0, 200, sd_m=r.error_sd_m))
        assert set(ref.names) == {"F_bearing_1", "F_bearing_2", "F_mesh"}
        for name, v in zip(ref.names, ref.rms):
            assert r.rms[name] == pytest.approx(float(v), rel=1e-12), (r.quality_class, name)


@pytest.mark.parametrize("limit", [1.5e-6, 0.2e-6, 1.0e-6, 3.4e-6])
def test_inverse_gives_loosest_class_meeting_limit(mj_system, table1, limit):
    table = _table(mj_system, table1, mapping=ClassMapping())
    ans = required_class(table, dof="y1", limit=limit)
    assert ans.rms_at_required <= limit
    nxt = [r for r in table.rows if r.quality_class == ans.required_class + 1]
    assert not nxt or nxt[0].rms["y1"] > limit
    assert ans.margin == pytest.approx(limit / ans.rms_at_required - 1)


def test_inverse_boundary_is_inclusive(mj_system, table1):
    """A limit equal to a class's RMS admits that class; a hair below it admits only the
    next finer class (the RMS is linear in the error SD, so the classes are exact)."""
    table = _table(mj_system, table1, mapping=ClassMapping())
    at7 = next(r for r in table.rows if r.quality_class == 7).rms["y1"]
    assert required_class(table, dof="y1", limit=at7).required_class == 7
    assert required_class(table, dof="y1", limit=at7 * (1 - 1e-9)).required_class == 6


def test_inverse_none_when_unreachable(mj_system, table1):
    ans = required_class(_table(mj_system, table1, mapping=ClassMapping()),
                         dof="y1", limit=1e-12)
    assert ans.required_class is None


def test_measured_psd_equivalent_class(table1):
    # flat one-sided 2e-15 m^2/Hz over 0-200 Hz: variance 4e-13 m^2, SD 0.632 um
    spec = from_table([0.0, 200.0], [2e-15, 2e-15])
    sd, cls = equivalent_class(spec, ClassMapping(), pair_drivers(table1))
    assert sd == pytest.approx(math.sqrt(4e-13), rel=1e-12)
    # iso-step SDs: class 5 = 0.5 um < 0.632 um <= class 6 = 0.707 um
    assert cls == 6


def _cli(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_cli_limit_json(capsys):
    rc, out, _ = _cli(capsys, "quality", "--limit", "1.5e-6", "--dof", "y1", "--mapping",
                      "iso-step", "--json")
    assert rc == 0
    d = json.loads(out)
    assert len(d["classes"]) == 11
    meets = [c["class"] for c in d["classes"] if c["rms"]["y1"] <= 1.5e-6]
    assert d["required_class"] == max(meets)
    assert d["rms_at_required"] <= 1.5e-6 and d["margin"] >= 0
    # the same RMS as `gearmj analytic` for that class's SD
    sd = [c["error_sd"] for c in d["classes"] if c["class"] == d["required_class"]][0]
    rc, out2, _ = _cli(capsys, "analytic", "--error-sd", repr(sd), "--band", "0", "200", "--json")
    assert json.loads(out2)["rms"]["y1"] == pytest.approx(d["rms_at_required"], rel=1e-12)


@pytest.mark.parametrize("argv, needle", [
    (["quality", "--class", "12"], "1 to 11"), (["quality", "--class", "0"], "1 to 11"),
    (["quality", "--limit", "0", "--dof", "y1"], "positive"),
    (["quality", "--limit", "-1e-6", "--dof", "y1"], "positive"),
    (["quality", "--limit", "1e-6", "--dof", "y9"], "unknown DOF"),
    (["quality", "--limit", "1e-6"], "--dof"),
])
def test_cli_bad_input(capsys, argv, needle):
    rc, out, err = _cli(capsys, *argv)
    assert rc == 2 and out == "" and needle in err and len(err.strip().splitlines()) == 1


def test_cli_mc_confirmation(capsys):
    """`--confirm` runs MuJoCo at a class; its interval covers the analytic figure.

    With 4 rollouts of 0.3 s the 95 % interval is wide; the check is that it is computed from
    a real ensemble for the class's own SD and carries its z-score (|z| < 4.5: t with 3
    degrees of freedom exceeds 4.5 with probability ~2 %, at a fixed seed it is deterministic).
    """
    rc, out, _ = _cli(capsys, "quality", "--class", "9", "--confirm", "9", "--rollouts", "4",
                      "--duration", "0.3", "--json")
    assert rc == 0
    d = json.loads(out)
    chk = d["mc_confirmation"][0]
    assert chk["class"] == 9 and chk["error_sd"] == pytest.approx(2e-6)
    lo, hi = chk["mc_rms_ci95"]["y1"]
    assert lo <= chk["analytic_rms"]["y1"] <= hi  # at this fixed seed the MC covers it
    assert chk["analytic_rms"]["y1"] == pytest.approx(d["rms"]["y1"])
    assert abs(chk["z_mean_square"]["y1"]) < 4.5


def test_cli_mc_confirmation_uses_the_given_parameters(capsys):
    """`--confirm` simulates the model of `--set`, not Table 1 (same seed, other result)."""
    args = ["quality", "--class", "7", "--confirm", "7", "--rollouts", "2", "--duration",
            "0.1", "--json"]
    _, a, _ = _cli(capsys, *args)
    _, b, _ = _cli(capsys, *args, "--set", "c_y1=500")
    ca, cb = json.loads(a)["mc_confirmation"][0], json.loads(b)["mc_confirmation"][0]
    assert ca["seed"] == cb["seed"]
    assert ca["mc_rms"]["y1"] != cb["mc_rms"]["y1"]
    # c_y1 = 500 N s/m raises the analytic y1 RMS by ~30 %; the MC follows it
    assert cb["analytic_rms"]["y1"] > 1.2 * ca["analytic_rms"]["y1"]
    assert cb["mc_rms"]["y1"] > 1.1 * ca["mc_rms"]["y1"]
