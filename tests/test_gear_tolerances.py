"""A gear's own tolerances (``[[gear]]`` keys ``single_pitch_tolerance_m`` ... ``runout_tolerance_m``)
in place of its ISO 1328 class's, in the production model and the commands that use it."""

import json
from pathlib import Path

import numpy as np
import pytest

from gearmj.analytic.description.files import load_train
from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.gearspeeds import TOLERANCE_KEYS, gear_specs
from gearmj.analytic.excitation.production import production_model
from gearmj.cli.main import main

TWO = Path(__file__).resolve().parents[1] / "examples" / "two_stage.toml"
KEY = {sym: key for key, sym in TOLERANCE_KEYS}


def _own(gear: str, tolerances: dict[str, float]) -> tuple[str, ...]:
    """``--set`` assignments that give ``gear`` the tolerances ``{symbol: metres}``."""
    return tuple(f"gear.{gear}.{KEY[s]}={v!r}" for s, v in tolerances.items())


def _class_tolerances(quality_class: int) -> dict[str, dict[str, float]]:
    model = production_model(gear_specs(load_train(TWO)), quality_class)
    return {s.name: dict(s.tolerances_m) for s in model.sizes}


def test_a_gear_given_its_class_values_is_that_class_to_the_bit():
    """g1 given the five tolerances of class 7 (and no class): every line coefficient of the
    model equals class 7's, whatever class the other gears take."""
    own = _class_tolerances(7)["g1"]
    train = load_train(TWO, assignments=_own("g1", own))
    for c in (7, 9):
        plain, given = (production_model(gear_specs(t), c) for t in (
            load_train(TWO, assignments=("gear.g1.iso_class=7",)), train))
        for a, b in zip(plain.blocks, given.blocks, strict=True):
            assert np.array_equal(a.coef, b.coef) and np.array_equal(a.line_index, b.line_index)
        assert given.gear_classes() == {"g1": None, "g2": c, "g3": c, "g4": c}
        assert "g1's own f_pT, F_pT, f_falphaT, f_HalphaT, F_rT" in given.describe()


def test_one_own_tolerance_changes_its_own_component_only():
    base = production_model(gear_specs(load_train(TWO)), 7).sizes
    f_pt = _class_tolerances(7)["g3"]["f_pT"]
    own = production_model(gear_specs(load_train(TWO, assignments=_own(
        "g3", {"f_pT": 2.0 * f_pt}))), 7).sizes
    for a, b in zip(base, own):
        for comp, sd in a.sd_m.items():
            want = 2.0 * sd if (a.name, comp) == ("g3", "single-pitch") else sd
            assert b.sd_m[comp] == pytest.approx(want, rel=1e-15), (a.name, comp)
    assert own[2].tolerances_m["f_pT"] == 2.0 * f_pt


def test_a_class_is_needed_only_where_a_tolerance_is_missing():
    every = sum((_own(g, t) for g, t in _class_tolerances(6).items()), ())
    model = production_model(gear_specs(load_train(TWO, assignments=every)), None)
    assert model.gear_classes() == {g: None for g in ("g1", "g2", "g3", "g4")}
    ref = production_model(gear_specs(load_train(TWO)), 6)
    for a, b in zip(ref.blocks, model.blocks):
        assert np.array_equal(a.coef, b.coef)
    short = tuple(a for a in every if not a.startswith("gear.g4.runout"))
    with pytest.raises(InputError, match="gear g4 has no ISO 1328 class"):
        production_model(gear_specs(load_train(TWO, assignments=short)), None)


@pytest.mark.parametrize("value", ["0", "-1e-6"])
def test_a_tolerance_must_be_positive(value):
    with pytest.raises(InputError, match="runout_tolerance_m"):
        load_train(TWO, assignments=(f"gear.g2.runout_tolerance_m={value}",))


def test_runup_and_quality_commands_take_them(capsys):
    """The run-up of g1's own class-7 tolerances equals the class-7 run-up's numbers and says
    whose tolerances it used; with every gear's own, a class search is refused."""
    speeds = ["--speed-rpm", "600", "3000", "--num", "3", "--json"]
    common = ["runup", "--train", str(TWO), "--error-model", "production", "--class", "7"]
    assert main([*common, "--set", "gear.g1.iso_class=7", *speeds]) == 0
    plain = json.loads(capsys.readouterr().out)
    assert main([*common, *sum((["--set", a] for a in _own("g1", _class_tolerances(7)["g1"])),
                               []), *speeds]) == 0
    given = json.loads(capsys.readouterr().out)
    assert given["outputs"] == plain["outputs"]
    assert given["gear_classes"]["g1"] is None and plain["gear_classes"]["g1"] == 7
    assert "g1's own" in given["assumption"]
    every = sum((["--set", a] for g, t in _class_tolerances(6).items() for a in _own(g, t)), [])
    rc = main(["quality", "--train", str(TWO), "--error-model", "production", "--limit", "1e-6",
               "--dof", "y_g1", "--percentile", "95", "--speed-rpm", "1800", *every])
    err = capsys.readouterr().err
    assert rc == 2 and "own iso_class or tolerances" in err


def test_the_design_reports_dynamic_factor_takes_a_gears_own_deviations():
    """ISO 6336's K_v (Method B) reads the larger f_pT and f_falphaT of the mesh's two gears:
    a gear's own tolerance where it gives one."""
    from importlib import resources

    from gearmj.reports.design.case import DesignInputs, design_case
    from gearmj.reports.design.runup import dynamic_factor_section, runup_section
    from gearmj.reports.design.spread import output_population
    from gearmj.reports.design.structure import campbell_section, modes_section

    speeds = np.array([1500.0, 4000.0])
    out = {}
    with resources.as_file(resources.files("gearmj.examples") / "paper_gears.toml") as path:
        for own in ((), ("gear.g1.single_pitch_tolerance_m=5e-05",
                         "gear.g2.profile_form_tolerance_m=4e-05")):
            case = design_case(load_train(path, assignments=own),
                               DesignInputs((1000.0, 5500.0), 200.0, 7, "test"))
            model = production_model(case.gear_specs(), 7, n_mesh=1)
            pop = output_population(model, case.system, case.outputs, speeds)
            fn = modes_section(case).natural_frequencies_hz
            ru = runup_section(case, pop, campbell_section(case, fn), model, fn)
            out[own] = dynamic_factor_section(case, pop, ru).iso_inputs[0]
    plain, given = out.values()
    assert plain["pitch_deviation_m"] < 5e-5 and plain["profile_form_deviation_m"] < 4e-5
    assert given["pitch_deviation_m"] == 5e-5 and given["profile_form_deviation_m"] == 4e-5
