"""Benchmark (issue 12, item 6): variance reduction of the loaded Monte Carlo's control variate.

Run with ``python benchmarks/bench_control_variate.py`` (``--rollouts R``, ``--seeds ...``).

Case: Table 3's loaded rows as this project runs them: Table 1 pair, rectangular mesh stiffness,
1800 rpm, 200 N m balanced, band-limited white error of SD 1 and 2.5 um over 0-200 Hz, RK4 at
10 us, rollouts of 0.6 s (0.137 s transient discarded), 2 threads.

For each error SD and seed, one ``run_loaded`` gives both estimates of the y1 SD from the *same*
rollouts: the plain Student-t one and the control-variate one
(:mod:`gearmj.sim.control_variate`).  ``variance_reduction`` is the plain squared standard error
over the controlled one: the factor by which the plain estimate needs more rollouts for the same
interval.  ``1/(1-rho^2)`` is the large-R value of the same factor.  The rollouts needed for a
1 % half-width are scaled from each measured half-width as ``R (hw / 1 %)^2``.

Cost: for the first seed, the same run is repeated with ``control_variate=False`` (its plain SD
must be bit-identical) and the wall times compared; and the per-rollout control computation
(:func:`gearmj.sim.control_variate.window_control` for every rollout) is timed on its own.

Prints a markdown table and writes ``benchmarks/results/control_variate.json``.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from gearmj.analytic.lptv.response import lptv_response
from gearmj.analytic.lptv.model import pair_load
from gearmj.analytic.lptv.meshstiffness import MeshStiffness, mesh_frequency_hz
from gearmj.analytic.description.params import GearParams
from gearmj.analytic.excitation.spectra import band_limited_white
from gearmj.analytic.lti.system import eq11_system
from gearmj.sim.control_variate import window_control
from gearmj.sim.strategies import compiled_model
from gearmj.sim.loaded import LoadedConfig, plan_loaded, run_loaded
from gearmj.sim.ensemble import MonteCarloConfig, realisation

RESULTS = Path(__file__).resolve().parent / "results" / "control_variate.json"
RPM, TORQUE, DURATION_S = 1800.0, 200.0, 0.6


def _control_cost_s(spec, cfg, lc) -> float:
    """Wall time of every rollout's control, as the kernel computes it."""
    plan = plan_loaded(spec, cfg, lc)
    _, system = compiled_model(plan.params, plan.config.timestep_s, plan.config.integrator,
                               False)
    dt = plan.config.timestep_s
    n = plan.n_steps - plan.first_kept
    signals = [realisation(spec, plan.config, i) for i in range(plan.rollouts)]
    t0 = time.perf_counter()
    for s in signals:
        window_control(system, [s], [spec], (plan.first_kept + 1) * dt, dt, n)
    return time.perf_counter() - t0


def table(rows: list[dict]) -> str:
    """The markdown summary of the benchmark rows."""
    out = ["| SD [um] | seed | R | analytic [um] | plain [um] (hw) | controlled [um] (hw) "
           "| rho | var. red. | 1/(1-rho^2) | plain R for the controlled hw |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['error_sd_um']:g} | {r['seed']} | {r['rollouts']} | "
                   f"{r['analytic_sd_um']:.5f} | {r['plain_sd_um']:.4f} "
                   f"({100 * r['plain_half_width_rel']:.2f} %) | {r['cv_sd_um']:.5f} "
                   f"({100 * r['cv_half_width_rel']:.3f} %) | {r['rho']:.5f} | "
                   f"{r['variance_reduction']:.0f} | {r['large_r_reduction']:.0f} | "
                   f"{r['rollouts'] * r['variance_reduction']:,.0f} |")
    for r in rows:
        if "plain_run_wall_s" in r:
            out.append(f"\nSD {r['error_sd_um']:g} um: run {r['run_wall_s']:.2f} s with the "
                       f"control, {r['plain_run_wall_s']:.2f} s without; controls alone "
                       f"{r['control_cost_s']:.3f} s; plain figure identical: "
                       f"{r['plain_identical']}")
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rollouts", type=int, default=24)
    ap.add_argument("--seeds", type=int, nargs="+", default=[11, 12])
    args = ap.parse_args()
    p = GearParams()
    rect = MeshStiffness.rectangular(p)
    lc = LoadedConfig(rect, speed_rpm=RPM, input_torque_nm=TORQUE)
    system = eq11_system(p)
    rows = []
    for sd_um in (1.0, 2.5):
        spec = band_limited_white(0.0, 200.0, sd_m=sd_um * 1e-6)
        analytic = float(lptv_response(
            system, [rect], [spec], f_mesh_hz=mesh_frequency_hz(RPM, p.N1),
            force=pair_load(system, TORQUE, TORQUE * p.R_b2 / p.R_b1)).sd[0])
        for k, seed in enumerate(args.seeds):
            cfg = MonteCarloConfig(rollouts=args.rollouts, duration_s=DURATION_S, seed=seed,
                                   threads=2)
            run = run_loaded(spec, cfg, lc)
            c = run.controlled()["y1"]
            row = {
                "error_sd_um": sd_um, "seed": seed, "rollouts": run.completed,
                "analytic_sd_um": analytic * 1e6,
                "plain_sd_um": c.sd_plain.value * 1e6,
                "plain_ci95_um": [c.sd_plain.lo * 1e6, c.sd_plain.hi * 1e6],
                "plain_half_width_rel": c.sd_plain.half_width / c.sd_plain.value,
                "cv_sd_um": c.sd.value * 1e6, "cv_ci95_um": [c.sd.lo * 1e6, c.sd.hi * 1e6],
                "cv_half_width_rel": c.sd.half_width / c.sd.value,
                "rho": c.rho, "variance_reduction": c.variance_reduction,
                "large_r_reduction": 1.0 / (1.0 - c.rho ** 2),
                "run_wall_s": run.elapsed_s,
            }
            for tag in ("plain", "cv"):
                row[f"{tag}_rollouts_for_1pct"] = (
                    run.completed * (row[f"{tag}_half_width_rel"] / 0.01) ** 2)
            if k == 0:
                off = run_loaded(spec, cfg, lc, control_variate=False)
                row["plain_run_wall_s"] = off.elapsed_s
                row["plain_identical"] = bool(
                    np.array_equal(off.stats.variance, run.stats.variance))
                row["control_cost_s"] = _control_cost_s(spec, cfg, lc)
            rows.append(row)
    meta = {"date_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "python": platform.python_version(), "numpy": np.__version__,
            "cpus": os.cpu_count(), "load_average": list(os.getloadavg()),
            "case": f"rectangular, {RPM:g} rpm, {TORQUE:g} N m, 0-200 Hz, "
                    f"{DURATION_S:g} s rollouts, RK4 10 us, 2 threads"}
    RESULTS.parent.mkdir(exist_ok=True)
    RESULTS.write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    print(table(rows))
    print(f"\n{meta}")


if __name__ == "__main__":
    main()
