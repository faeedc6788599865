"""The report's computations, one function per section; each returns JSON-able data.

Plots and HTML (``gearmj.reports.figures``, ``gearmj.reports.html``) only read what these return.
"""

from __future__ import annotations

import json
import time
from importlib import resources

import numpy as np

from gearmj.analytic.lti.frf import frequency_response
from gearmj.analytic.lti.meansquare import mean_square, response_psd
from gearmj.analytic.lti.modes import modes
from gearmj.analytic.lti.assembly import force_outputs
from gearmj.analytic.description.params import FIELD_UNITS, GearParams
from gearmj.analytic.quality.permesh import drivers_of, quality_table
from gearmj.analytic.quality.stationary import ClassMapping, required_class
from gearmj.analytic.excitation.spectra import PsdReading, band_limited_white
from gearmj.analytic.lti.sweep import Spacing, sweep, sweep_values
from gearmj.analytic.lti.system import eq11_system
from gearmj.model.extract import extract_system
from gearmj.sim.integrator import default_transient_s
from gearmj.model.template import build_model
from gearmj.sim.ensemble import MonteCarloConfig, Start, run_ensemble
from gearmj.sim.stats import t_interval

from gearmj.sim.runner import Executor

from .cases import PointCase, ReportSize, case_seed, log, mc_point, mc_points
from .paper_table3 import table3_constant_evidence

__all__ = ["load_reference", "table1", "table2", "frf", "fig4", "table3", "table3_rest",
           "table3_evidence", "convergence",
           "parameter_studies", "study_spectrum", "timing", "quality"]

BAND = (0.0, 200.0)
VALIDATION = band_limited_white(*BAND, level_m2_per_rad_s=1e-6)  # Fig. 4's PSD
STUDY_SD = 1e-6  # Figs. 7-9: SD 1 um over 0-200 Hz


#: the paper's numbers, shipped inside the package (``gearmj.reports.data``)
REFERENCE_FILE = "paper_reference.json"


def load_reference() -> dict:
    """The paper's printed numbers in SI, with their sources (package data, never a checkout path).

    Raises
    ------
    FileNotFoundError
        When the installed package lacks its data file (a broken install).
    """
    res = resources.files("gearmj.reports.data").joinpath(REFERENCE_FILE)
    try:
        return json.loads(res.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise FileNotFoundError(2, "the installed package lacks its data file (reinstall "
                                   "gearmj)", f"gearmj.reports.data/{REFERENCE_FILE}") from None


def table1(p: GearParams, ref: dict) -> dict:
    paper = ref["table1_parameters"]
    return {"rows": [{"name": n, "value": v, "unit": FIELD_UNITS[n], "paper": paper.get(n)}
                     for n, v in p.as_dict().items()]}


def table2(p: GearParams, ref: dict) -> dict:
    mj = modes(extract_system(build_model(p)))
    eq = modes(eq11_system(p))
    return {"mujoco_hz": mj.natural_frequencies_hz.tolist(),
            "eq11_hz": eq.natural_frequencies_hz.tolist(),
            "paper_hz": ref["table2_natural_frequencies_hz"],
            "damping_ratios": mj.damping_ratios.tolist(),
            "mode_shapes": mj.mode_shapes.tolist(), "dofs": list(mj.dofs),
            "max_abs_diff_vs_paper_hz": float(np.max(np.abs(
                mj.natural_frequencies_hz - np.asarray(ref["table2_natural_frequencies_hz"]))))}


def frf(p: GearParams) -> dict:
    system = extract_system(build_model(p))
    f = np.geomspace(1.0, 5e4, 1500)
    fr = frequency_response(system, 2 * np.pi * f)
    return {"f_hz": f.tolist(), "abs_H_y1": np.abs(fr.dof("y1")).tolist(),
            "abs_H_y2": np.abs(fr.dof("y2")).tolist(),
            "natural_frequencies_hz": modes(system).natural_frequencies_hz.tolist()}


def fig4(p: GearParams, size: ReportSize, seed: int, *,
         executor: Executor | None = None) -> dict:
    """Driving-bearing RMS against k_y1 and c_y1 at the validation PSD: curve + MC points.

    The MC points are independent ensembles, submitted together to ``executor`` (default:
    in this process); their numbers do not depend on where they run.
    """
    out: dict = {"psd_m2_per_rad_s": 1e-6, "band_hz": list(BAND), "curves": {}, "points": []}
    specs = {"k_y1": (1e6, 1e8, Spacing.LOG), "c_y1": (1000.0, 16000.0, Spacing.LINEAR)}
    keys, cases = [], []
    for k, (name, (a, b, spacing)) in enumerate(specs.items()):
        curve = sweep(p, name, sweep_values(a, b, 200, spacing=spacing), VALIDATION)
        out["curves"][name] = {"values": curve.values.tolist(), "rms_y1": curve.rms_of("y1").tolist()}
        for j, v in enumerate(sweep_values(a, b, size.fig4_points, spacing=spacing)):
            keys.append((name, float(v)))
            cases.append(PointCase(p.replace(**{name: float(v)}), VALIDATION,
                                   size.fig4_rollouts, size.fig4_duration_s,
                                   case_seed(seed, 4, k, j)))
    log(f"Fig. 4: {len(cases)} points submitted together (MC {size.fig4_rollouts} x "
        f"{size.fig4_duration_s} s each)")
    for (name, v), pt in zip(keys, mc_points(cases, executor=executor)):
        out["points"].append({"param": name, "value": v, **pt.as_dict()})
    out["max_abs_z"] = max(abs(q["z"]) for q in out["points"])
    return out


def table3(p: GearParams, size: ReportSize, seed: int, ref: dict, *,
           executor: Executor | None = None) -> tuple[dict, dict]:
    """Constant-stiffness rows: SD 1 and 2.5 um under both PSD readings (ERRATA #10, #12)."""
    system = extract_system(build_model(p))
    paper = {r["error_sd_um"]: r for r in ref["table3"] if r["mesh_stiffness"] == "constant"}
    keys, cases = [], []
    for k, sd_um in enumerate((1.0, 2.5)):
        for reading in (PsdReading.TWO_SIDED, PsdReading.PAPER):
            spec = band_limited_white(*BAND, sd_m=sd_um * 1e-6, reading=reading)
            keys.append((sd_um, reading, spec))
            cases.append(PointCase(p, spec, size.table3_rollouts, size.table3_duration_s,
                                   case_seed(seed, 3, k, len(cases)), trace_s=size.trace_s))
    log(f"Table 3: {len(cases)} cases submitted together (MC {size.table3_rollouts} x "
        f"{size.table3_duration_s} s each)")
    rows, runs = [], {}
    for (sd_um, reading, spec), pt in zip(keys, mc_points(cases, executor=executor)):
        runs[(sd_um, reading.value)] = (pt, spec)
        rows.append({"mesh_stiffness": "constant", "error_sd_um": sd_um,
                     "psd_reading": reading.value, "analytic_sd_um": pt.analytic_rms * 1e6,
                     "mc_sd_um": pt.mc_rms * 1e6, "mc_ci95_um": [pt.ci95_lo * 1e6, pt.ci95_hi * 1e6],
                     "analytic_variance_um2": pt.analytic_rms ** 2 * 1e12,
                     "z": pt.z, "paper_sd_um": paper[sd_um]["bearing_sd_um"],
                     "paper_variance_um2": paper[sd_um]["bearing_variance_um2"]})
    # Fig. 6a: Welch PSD of y1 over the analytic |H|^2 S (SD 1 um, two-sided reading)
    pt, spec = runs[(1.0, "two-sided")]
    st = pt.run.stats
    f = st.psd_freq_hz
    keep = (f > 0) & (f <= 1500)
    psd, lo, hi = t_interval(st.psd_m2_per_rad_s[:, keep, 0])
    analytic_psd = response_psd(system, spec, 2 * np.pi * f[keep])[:, 0]
    fig6 = {"f_hz": f[keep].tolist(), "mc_psd": psd.tolist(), "mc_lo": lo.tolist(),
            "mc_hi": hi.tolist(), "analytic_psd": analytic_psd.tolist(),
            "convention": "two-sided per rad/s",
            "traces": {"0.0": _zero_error_trace(p, size, executor=executor)}}
    for sd_um in (1.0, 2.5):
        r = runs[(sd_um, "two-sided")][0].run
        fig6["traces"][str(sd_um)] = {"t_s": r.trace_t_s.tolist(), "y1": r.trace[:, 0].tolist()}
    return {"rows": rows}, {"fig6": fig6, "runs": runs}


def _zero_error_trace(p: GearParams, size: ReportSize, *,
                      executor: Executor | None = None) -> dict:
    """Fig. 6b's zero-error trace, simulated: MuJoCo from rest with an error of SD 0."""
    spec = band_limited_white(*BAND, sd_m=0.0)
    cfg = MonteCarloConfig(rollouts=1, duration_s=size.trace_s, transient_s=0.0,
                           trace_s=size.trace_s, start=Start.REST, seed=0)
    run = run_ensemble(spec, cfg, model=p, executor=executor)
    y1 = run.trace[:, run.dofs.index("y1")]
    return {"t_s": run.trace_t_s.tolist(), "y1": y1.tolist(),
            "max_abs_y1_m": float(np.max(np.abs(y1))),
            "source": (f"MuJoCo run of {size.trace_s:g} s from rest in the static equilibrium with "
                       "a zero error (constant stiffness): nothing excites the linear model")}


def table3_rest(p: GearParams, size: ReportSize, seed: int, stationary, *,
                executor: Executor | None = None) -> dict:
    """Table 3's SD 1 um two-sided case again, every rollout started at rest.

    The stationary start takes each rollout's initial state from the analytic FRF; this run
    starts at rest, discards the decay-based transient and keeps a window as long as the
    stationary run's, so the agreement with the analytic value does not depend on a start
    computed by the analytic side.
    """
    system = extract_system(build_model(p))
    transient = default_transient_s(system)
    spec = band_limited_white(*BAND, sd_m=1e-6)
    log(f"Table 3: SD 1.0 um, two-sided, start at rest (MC {size.table3_rollouts} x "
        f"({size.table3_duration_s} + {transient:.3f}) s)")
    pt = mc_point(p, spec, rollouts=size.table3_rollouts,
                  duration_s=size.table3_duration_s + transient, seed=case_seed(seed, 3, 9),
                  start=Start.REST, executor=executor)
    a, b = pt.run.stats.mean_square[:, 0], stationary.run.stats.mean_square[:, 0]
    diff = a.mean() - b.mean()
    se = float(np.sqrt(a.var(ddof=1) / a.size + b.var(ddof=1) / b.size))
    return {"error_sd_um": 1.0, "psd_reading": "two-sided", "start": pt.run.config.start_mode.value,
            "transient_s": pt.run.config.transient_s, **pt.as_dict(),
            "stationary_z": stationary.z, "stationary_mc_rms": stationary.mc_rms,
            "rest_minus_stationary_ms_rel": float(diff / b.mean()),
            "rest_minus_stationary_z": float(diff / se) if se > 0 else float("nan")}


def table3_evidence(p: GearParams, size: ReportSize, seed: int, ref: dict, runs: dict, *,
                    executor: Executor | None = None) -> dict:
    """Errata #12 evidence from single realisations of the paper's case (paper reading, 1 um)."""
    paper = {r["error_sd_um"]: r["bearing_sd_um"] * 1e-6 for r in ref["table3"]
             if r["mesh_stiffness"] == "constant"}
    pt, spec = runs[(1.0, "paper")]
    if (size.realisation_rollouts, size.realisation_s) != (pt.run.completed,
                                                           pt.run.config.duration_s):
        log(f"Table 3 evidence: SD 1.0 um, paper reading (MC {size.realisation_rollouts} x "
            f"{size.realisation_s} s)")
        pt = mc_point(p, spec, rollouts=size.realisation_rollouts,
                      duration_s=size.realisation_s, seed=case_seed(seed, 12),
                      executor=executor)
    sd = np.sqrt(pt.run.stats.variance[:, 0])
    out = table3_constant_evidence(sd, error_sd_m=1e-6, analytic_sd_m=pt.analytic_rms,
                                   paper_sd_m=paper[1.0], paper_sd_scaled_m=paper[2.5],
                                   scale=2.5, realisation_s=pt.run.config.duration_s,
                                   other_reading_sd_m=runs[(1.0, "two-sided")][0].analytic_rms)
    out["seed"] = pt.run.config.seed
    return out


def convergence(pt) -> dict:
    """Cumulative MC estimate of the y1 RMS against the number of rollouts, with its band."""
    ms = pt.run.stats.mean_square[:, 0]
    rows = []
    for r in range(2, ms.size + 1):
        m, lo, hi = t_interval(ms[:r, None])
        rows.append({"rollouts": r, "rms": float(np.sqrt(m[0])),
                     "lo": float(np.sqrt(max(lo[0], 0))), "hi": float(np.sqrt(hi[0]))})
    return {"analytic_rms": pt.analytic_rms, "rows": rows}


def _trend(values, rms, sign: int) -> tuple[float, str]:
    """Share of the sweep steps moving in direction ``sign``, and where the sense changes."""
    x, y = np.asarray(values), np.asarray(rms)
    d = np.sign(np.diff(y))
    share = float(np.mean(d == sign))
    turns = [f"{x[i + 1]:.3g}" for i in range(d.size - 1) if d[i] != d[i + 1] and d[i + 1] != 0]
    where = f"; the sense changes at {', '.join(turns)}" if turns else "; no change of sense"
    return share, f"{100 * share:.0f} % of steps {'rising' if sign > 0 else 'falling'}{where}"


def _claims(curves: dict) -> dict:
    """The paper's qualitative claims as pass/fail over our sweep ranges.

    A "raises"/"lowers" claim passes when at least 90 % of the sweep steps move that way; the
    "can lower or raise" claim passes when both senses occur; "not sensitive over most of the
    range" passes when ``|d ln rms / d ln k| < 0.1`` on more than half of the log range.
    """
    out = {}
    d = np.sign(np.diff(curves["k_y1"]["rms_y1"]))
    both = bool(np.any(d > 0) and np.any(d < 0))
    share2, text2 = _trend(curves["k_y2"]["values"], curves["k_y2"]["rms_y1"], +1)
    _, text1 = _trend(curves["k_y1"]["values"], curves["k_y1"]["rms_y1"], +1)
    out["fig7"] = {"passed": both and share2 >= 0.9,
                   "evidence": f"k_y1: {text1}. k_y2: {text2}."}
    res = [_trend(curves[n]["values"], curves[n]["rms_y1"], -1) for n in ("c_y1", "c_y2")]
    out["fig8"] = {"passed": all(sh >= 0.9 for sh, _ in res),
                   "evidence": f"c_y1: {res[0][1]}. c_y2: {res[1][1]}."}
    frac = {}
    for name in ("k_p", "k_g"):
        x = np.log(np.asarray(curves[name]["values"]))
        y = np.log(np.asarray(curves[name]["rms_y1"]))
        frac[name] = float(np.mean(np.abs(np.gradient(y, x)) < 0.1))
    out["fig9"] = {"passed": all(v > 0.5 for v in frac.values()),
                   "evidence": ("share of the log range where |d ln rms / d ln k| < 0.1: "
                                + ", ".join(f"{k} {100 * v:.0f} %" for k, v in frac.items())
                                + " (criterion: more than 50 %)")}
    return out


def study_spectrum():
    """The error PSD of Figs. 7-9 (SD 1 um over the band, two-sided reading)."""
    return band_limited_white(*BAND, sd_m=STUDY_SD)


def parameter_studies(p: GearParams, size: ReportSize, seed: int, *,
                      executor: Executor | None = None) -> dict:
    """Figs. 7-9: analytic y1 RMS against six parameters (SD 1 um), MC checks at 3 points.

    The 18 spot checks are submitted together to ``executor`` (default: in this process).
    """
    spec = study_spectrum()
    ranges = {"k_y1": (1e6, 1e9, Spacing.LOG), "k_y2": (1e6, 1e9, Spacing.LOG),
              "c_y1": (500.0, 20000.0, Spacing.LINEAR), "c_y2": (500.0, 20000.0, Spacing.LINEAR),
              "k_p": (1e6, 1e8, Spacing.LOG), "k_g": (1e6, 1e8, Spacing.LOG)}
    curves, keys, cases = {}, [], []
    for k, (name, (a, b, spacing)) in enumerate(ranges.items()):
        res = sweep(p, name, sweep_values(a, b, 300, spacing=spacing), spec)
        curves[name] = {"values": res.values.tolist(), "rms_y1": res.rms_of("y1").tolist(),
                        "elapsed_s": res.elapsed_s}
        for j, v in enumerate(sweep_values(a, b, 3, spacing=spacing)):
            keys.append((name, float(v)))
            cases.append(PointCase(p.replace(**{name: float(v)}), spec, size.spot_rollouts,
                                   size.spot_duration_s, case_seed(seed, 7, k, j)))
    log(f"Figs. 7-9: {len(cases)} spot checks submitted together (MC {size.spot_rollouts} x "
        f"{size.spot_duration_s} s each)")
    spots = [{"param": name, "value": v, **pt.as_dict()}
             for (name, v), pt in zip(keys, mc_points(cases, executor=executor))]
    return {"error_sd_m": STUDY_SD, "band_hz": list(BAND), "curves": curves, "mc_points": spots,
            "claims": _claims(curves)}


def timing(p: GearParams, pt) -> dict:
    """Analytic against MC wall time for the same case (Table 3, SD 1 um, two-sided)."""
    system = extract_system(build_model(p))
    spec = band_limited_white(*BAND, sd_m=1e-6)
    reps = 200
    t0 = time.perf_counter()
    for _ in range(reps):
        mean_square(system, spec)
    analytic_s = (time.perf_counter() - t0) / reps
    res = sweep(p, "k_y1", sweep_values(1e6, 1e9, 1000, spacing=Spacing.LOG), spec)
    return {"analytic_one_case_s": analytic_s, "analytic_sweep_1000_s": res.elapsed_s,
            "mc_case_s": pt.run.elapsed_s, "mc_rollouts": pt.run.completed,
            "mc_duration_s": pt.run.config.duration_s, "mc_steps_per_second": pt.run.steps_per_second,
            "mc_relative_ci_halfwidth": (pt.ci95_hi - pt.ci95_lo) / 2 / pt.mc_rms,
            "speedup": pt.run.elapsed_s / analytic_s}


def quality(p: GearParams, *, limit_m: float = 1.0e-6) -> dict:
    """Vibration against ISO 1328 class (iso-step mapping) and a worked design question."""
    system = extract_system(build_model(p))
    mapping = ClassMapping()
    table = quality_table(system, force_outputs(p, system), drivers_of(p, mapping),
                          mapping=mapping, band_hz=BAND).table
    ans = required_class(table, dof="y1", limit=limit_m)
    return {"assumption": mapping.describe(), "band_hz": list(BAND),
            "classes": [{"class": r.quality_class, "error_sd": r.error_sd_m, "rms": r.rms}
                        for r in table.rows],
            "question": {"dof": "y1", "limit_m": limit_m, "required_class": ans.required_class,
                         "rms_at_required": ans.rms_at_required, "margin": ans.margin}}
