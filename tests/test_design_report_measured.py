"""The design report's "Measured transmission error" section on the packaged two-stage train."""

from __future__ import annotations

import json
import re
from importlib import resources

import numpy as np
import pytest

from gearmj.analytic.description.files import load_train
from gearmj.analytic.excitation.measured import ErrorKind
from gearmj.cli.main import main
from gearmj.reports.design.build import DesignSize, build_design_report
from gearmj.reports.design.case import DesignInputs
from gearmj.reports.design.measured import QUICK_SPEEDS, MeasuredInputs
from gearmj.sim.measured import MeasuredConfig, measured_runup

TRAIN = resources.files("gearmj.examples") / "two_stage.toml"
SMALL = DesignSize("quick", speeds=6, rollouts=2, duration_s=0.05, production_rollouts=2)
SPEED = (600.0, 4800.0)


@pytest.fixture(scope="module")
def record(tmp_path_factory):
    """Two revolutions of gear g1: a once-per-rev line, a mesh line and a little noise."""
    theta = np.arange(2 * 360) * 0.5
    t = np.radians(theta)
    e = 2e-6 * np.cos(t) + 0.5e-6 * np.sin(29 * t) \
        + 0.05e-6 * np.random.default_rng(3).standard_normal(t.size)
    path = tmp_path_factory.mktemp("rec") / "g1.csv"
    np.savetxt(path, np.c_[theta, e], delimiter=",", header="angle_deg,te_m", comments="",
               fmt=["%.4f", "%.12e"])
    return path


@pytest.fixture(scope="module")
def report(record, tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    train = load_train(str(TRAIN))
    inputs = DesignInputs(SPEED, 150.0, 8, "--class")
    res = build_design_report(train, out, inputs, quick=True, seed=5, size=SMALL,
                              measured=MeasuredInputs((str(record),), ErrorKind.ANGLE))
    return res, json.loads(res.results.read_text()), res.html.read_text()


def test_section_and_figure_in_the_html(report):
    res, _, html = report
    assert "Measured transmission error" in html
    assert "alt='measured transmission error'" in html
    srcs = re.findall(r"src='([^']*)'", html)
    assert srcs and all(s.startswith("data:") for s in srcs)
    assert any(p.name == "design_measured.png" for p in res.figures)


def m_html(report) -> str:
    """The section's paragraph in the report's HTML."""
    html = report[2]
    return html[html.index("Measured transmission error"):]


def test_json_equals_a_direct_measured_runup(report, record):
    _, doc, _ = report
    m = doc["measured"]
    grid = np.linspace(*SPEED, QUICK_SPEEDS)
    assert np.array_equal(m["speed_rpm"], grid)
    direct = measured_runup(load_train(str(TRAIN)), [str(record)],
                            MeasuredConfig(ErrorKind.ANGLE, SPEED[0]), grid)
    assert m["outputs"] == list(direct[0].names)
    assert m["method"] == "lti" and "constant-mesh model" in m_html(report)
    for j, n in enumerate(direct[0].names):
        lines = np.sqrt([r.lines_mean_square[j] for r in direct])
        resid = np.sqrt([r.residual_mean_square[j] for r in direct])
        total = np.sqrt([r.mean_square[j] for r in direct])
        for key, want in (("rms", total), ("lines_rms", lines), ("residual_rms", resid)):
            assert np.allclose(m[key][n], want, rtol=1e-12, atol=0), (key, n)
        assert m["worst_speed_rpm"][n] == grid[np.argmax(total)]
    # the record's lines reach the force of the mesh g1 drives at every speed
    assert min(m["lines_rms"]["F_mesh_0"]) > 0


@pytest.mark.parametrize("argv, says", [
    (["--error-file", "g1.csv", "--error-kind", "angle"], "design report only: give --train"),
    (["--error-kind", "time"], "needs --error-file")])
def test_records_need_train(argv, says, capsys, tmp_path):
    assert main(["report", "--out", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err
    assert says in err and err.count("\n") == 1


def test_error_kind_needs_error_file(capsys, tmp_path):
    assert main(["report", "--train", str(TRAIN), "--out", str(tmp_path),
                 "--error-kind", "angle"]) == 2
    assert "--error-file" in capsys.readouterr().err


def test_time_record_section_equals_measured_prediction(tmp_path):
    from gearmj.reports.design.measured import (FIGURE, measured_figure, measured_html,
                                                measured_json, measured_section)
    from gearmj.sim.measured import measured_prediction

    n, fs = 4096, 20000.0
    e = np.random.default_rng(2).standard_normal(n) * 1e-7
    path = tmp_path / "mesh_0.csv"
    np.savetxt(path, np.c_[np.arange(n) / fs, e], delimiter=",", header="time_s,te_m",
               comments="", fmt=["%.8f", "%.12e"])
    train = load_train(str(TRAIN))
    s = measured_section(train, MeasuredInputs((str(path),), ErrorKind.TIME), SPEED, speeds=4)
    direct = measured_prediction(train, [str(path)], MeasuredConfig(ErrorKind.TIME))
    doc = measured_json(s)
    for j, name in enumerate(direct.names):
        assert np.isclose(doc["rms"][name], np.sqrt(direct.mean_square[j]), rtol=1e-12, atol=0)
        lo, hi = doc["interval_rms"][name]
        assert np.isclose(lo, np.sqrt(direct.interval[0, j]), rtol=1e-12, atol=0)
        assert np.isclose(hi, np.sqrt(direct.interval[1, j]), rtol=1e-12, atol=0)
    html = measured_html(s, {FIGURE: measured_figure(s)}, 8)
    assert "Measured transmission error" in html and "src='data:image/png" in html
