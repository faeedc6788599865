"""The report's gear-train section: ``examples/two_stage.toml``, analytic against MuJoCo.

The description ships inside the package (``gearmj.examples``), so the installed report reads
nothing outside it.  Both methods run on the model generated from the description: its modes,
and for every bearing (DOF and dynamic bearing force) and mesh force the closed-form RMS
against a MuJoCo ensemble, with the 95 % interval and the Student-t z-score.
"""

from __future__ import annotations

from importlib import resources
from typing import TYPE_CHECKING

from gearmj.analytic.lti.meansquare import mean_square
from gearmj.analytic.lti.modes import modes
from gearmj.analytic.lti.outputs import output_mean_square
from gearmj.analytic.excitation.spectra import band_limited_white
from gearmj.analytic.description.files import load_train
from gearmj.analytic.lti.assembly import mesh_spectra, train_force_outputs
from gearmj.sim.ensemble import MonteCarloConfig
from gearmj.sim.results import summarise
from gearmj.sim.ensemble import run_ensemble
from gearmj.sim.strategies import compiled_train

from .cases import ReportSize, case_seed, log
from .checks import t_p_value, z_limit

if TYPE_CHECKING:
    from gearmj.sim.runner import Executor

__all__ = ["EXAMPLE", "two_stage"]

#: the packaged example the section studies
EXAMPLE = "two_stage.toml"
BAND_HZ = (0.0, 200.0)
ERROR_SD_M = 1e-6


def _row(name: str, unit: str, analytic: float, fig, z: float, n: int) -> dict:
    lim = z_limit(n)
    return {"output": name, "unit": unit, "analytic_rms": analytic, "mc_rms": fig.value,
            "mc_ci95": [fig.lo, fig.hi], "z": z, "z_limit": lim, "p_value": t_p_value(z, n),
            "agrees": bool(abs(z) < lim)}


def two_stage(size: ReportSize, seed: int, *, executor: "Executor | None" = None) -> dict:
    """Modes and analytic-against-MC figures of the packaged two-stage reducer (JSON-able).

    Every mesh carries a white error of SD 1 um over 0-200 Hz (independent between meshes).
    ``executor`` chooses where the rollouts run; the numbers do not depend on it.
    """
    res = resources.files("gearmj.examples").joinpath(EXAMPLE)
    with resources.as_file(res) as path:
        train = load_train(path)
    cfg = MonteCarloConfig(rollouts=size.train_rollouts, duration_s=size.train_duration_s,
                           seed=case_seed(seed, 11))
    _, system = compiled_train(train, cfg.timestep_s, cfg.integrator)
    spectra = mesh_spectra(train, band_limited_white(*BAND_HZ, sd_m=ERROR_SD_M))
    forces = train_force_outputs(train, system)
    an = mean_square(system, spectra)
    fa = output_mean_square(system, forces, spectra)
    log(f"gear train {EXAMPLE}: MC {cfg.rollouts} x {cfg.duration_s} s")
    run = run_ensemble(spectra, cfg, model=train, executor=executor)
    result = summarise(run, analytic_rms=dict(zip(an.dofs, map(float, an.rms))),
                       analytic_force_rms=dict(zip(fa.names, map(float, fa.rms))))
    n = run.completed
    zd, zf = result.z_scores(), result.force_z_scores()
    rows = [_row(d, "m", result.analytic_rms[d], result.rms[d], zd[d], n)
            for d in result.dofs if d.startswith("y_")]
    rows += [_row(f, "N", result.analytic_force_rms[f], result.force_rms[f], zf[f], n)
             for f in result.forces]
    md = modes(system)
    return {"example": EXAMPLE, "dofs": list(system.dofs), "meshes": list(system.mesh_names),
            "gears": [g.name for g in train.gears], "error_sd_m": ERROR_SD_M,
            "band_hz": list(BAND_HZ),
            "natural_frequencies_hz": md.natural_frequencies_hz.tolist(),
            "damping_ratios": md.damping_ratios.tolist(),
            "rollouts": n, "duration_s": cfg.duration_s, "timestep_s": run.config.timestep_s,
            "mc_wall_s": run.elapsed_s, "rows": rows,
            "all_agree": all(r["agrees"] for r in rows)}
