"""Evidence: MuJoCo Monte Carlo of the train against the analytic value of every output.

At three input speeds (near the worst resonance of the run-up, mid-range, top speed) every
mesh carries a Gaussian error of the production model's own size: white, with the SD of that
mesh's expected production TE, over 0 Hz to that mesh's frequency at the speed.  So each
ensemble puts energy on every mode the run-up crosses below the mesh frequency, and its band
moves with the speed.  The analytic value is the closed-form mean square of the
constant-mesh model (the transfer paths that also carry the production lines); the MC value
is an ensemble of independent rollouts of the compiled MJCF, with its 95 % Student-t
interval, and ``z`` is judged against the report's Student-t limit
(:func:`gearmj.reports.checks.z_limit`).

At the top speed a production ensemble (:mod:`gearmj.sim.batchcheck`) simulates whole
gearboxes of the report's class, each with its own random line amplitudes, and tests every
output's gearbox RMS against its exact law (the law of the simulated window when the common
period is long) with a Kolmogorov-Smirnov p-value.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import NDArray

from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.production import ProductionModel
from gearmj.analytic.excitation.spectra import band_limited_white
from gearmj.analytic.lti.outputs import combine, dof_outputs, output_mean_square
from gearmj.sim.runner import run_plans
from gearmj.sim.batchcheck import plan_production, production_check
from gearmj.sim.ensemble import MonteCarloConfig
from gearmj.sim.ensemble import plan_ensemble

from ..cases import case_seed
from ..checks import t_p_value, z_limit
from .case import DesignCase
from .runup import RunUpSection

__all__ = ["EvidenceRow", "EvidenceSection", "evidence_section", "evidence_speeds"]


@dataclasses.dataclass(frozen=True)
class EvidenceRow:
    """One output at one speed: analytic RMS, MC RMS with its 95 % interval, z and verdict."""

    speed_rpm: float
    output: str
    unit: str
    analytic_rms: float
    mc_rms: float
    mc_ci95: tuple[float, float]
    z: float
    z_limit: float
    p_value: float

    @property
    def agrees(self) -> bool:
        """``|z|`` inside the Student-t limit."""
        return bool(abs(self.z) < self.z_limit)


@dataclasses.dataclass(frozen=True)
class EvidenceSection:
    """Every evidence row, with the ensemble sizes and what the error was."""

    speeds_rpm: tuple[float, ...]
    speed_roles: tuple[str, ...]
    rows: tuple[EvidenceRow, ...]
    rollouts: int
    duration_s: float
    timestep_s: float
    error_sd_m: tuple[float, ...]
    band_top_hz: tuple[tuple[float, ...], ...]
    quick: bool
    production_mc: str
    production_speed_rpm: float = float("nan")
    production_rollouts: int = 0
    production_ks_pvalue: dict = dataclasses.field(default_factory=dict)

    @property
    def all_agree(self) -> bool:
        """Whether every row agrees."""
        return all(r.agrees for r in self.rows)


def evidence_speeds(runup: RunUpSection) -> tuple[tuple[float, ...], tuple[str, ...]]:
    """Near the worst resonance, mid-range and top speed of the run-up grid [rpm].

    The worst resonance is the run-up peak standing highest over its output's median over
    the range (without peaks, the largest such ratio below the top speed).
    """
    s = runup.speed_rpm
    med = np.maximum(np.median(runup.random, axis=0), np.finfo(float).tiny)
    if runup.peaks:
        top = max(runup.peaks, key=lambda p: p.rms / med[runup.names.index(p.output)])
        worst = top.speed_rpm
    else:   # no peak: the largest value relative to its median below the top speed
        rel = runup.random[:-1] / med
        worst = float(s[np.unravel_index(np.argmax(rel), rel.shape)[0]])
    mid = float(s[np.argmin(np.abs(s - 0.5 * (s[0] + s[-1])))])
    return (worst, mid, float(s[-1])), ("worst resonance", "mid-range", "top speed")


def _timestep(case: DesignCase, spectra_all, rollouts: int, duration_s: float) -> float:
    """The model's step, halved until every ensemble's predicted RK4 bias is within bound.

    :func:`gearmj.sim.ensemble.plan_ensemble` refuses a step whose predicted bias of a mean
    square exceeds the bound; RK4's bias falls as the fourth power of the step, so a few
    halvings suffice.
    """
    dt = case.timestep_s
    for _ in range(4):
        try:
            for spectra in spectra_all:
                plan_ensemble(spectra, MonteCarloConfig(
                    rollouts=rollouts, duration_s=duration_s, timestep_s=dt), model=case.train)
            return dt
        except InputError as exc:
            if "bias" not in str(exc):
                raise
            dt /= 2
    raise InputError(f"no Monte Carlo step down to {dt:g} s keeps the predicted bias within "
                     "its bound for these mesh frequencies")


def evidence_section(case: DesignCase, model: ProductionModel, runup: RunUpSection, *,
                     rollouts: int, duration_s: float, seed: int, quick: bool,
                     production_rollouts: int = 8, executor=None) -> EvidenceSection:
    """Run the three ensembles and the production ensemble (submitted together) and
    compare every output.

    The production ensemble simulates ``production_rollouts`` gearboxes of the report's
    class at the top speed (the shortest window of the exact window law,
    :func:`gearmj.sim.batchcheck.production_window`) and tests each output's gearbox RMS
    against its exact law with Kolmogorov-Smirnov.
    """
    speeds, roles = evidence_speeds(runup)
    sd = tuple(float(math.sqrt(v)) for v in model.variance_m2())
    outputs = combine(dof_outputs(case.system), case.outputs)
    plans, spectra_all, tops = [], [], []
    for i, speed in enumerate(speeds):
        top = tuple(float(f) for f in case.mesh_frequency_hz(speed)[0])
        spectra = tuple(band_limited_white(0.0, f, sd_m=s) for f, s in zip(top, sd))
        spectra_all.append(spectra)
        tops.append(top)
    dt = _timestep(case, spectra_all, rollouts, duration_s)
    for i, spectra in enumerate(spectra_all):
        cfg = MonteCarloConfig(rollouts=rollouts, duration_s=duration_s, timestep_s=dt,
                               seed=case_seed(seed, 24, i))
        plans.append(plan_ensemble(spectra, cfg, model=case.train, outputs=outputs))
    # production MC at the top speed (the shortest window of the exact window law)
    p_speed = float(speeds[-1])
    # the production check's law comes with every DOF already: only the forces and TEs are
    # added (the DOFs twice would double their share of the window law's cost)
    plans.append(plan_production(model, p_speed, case.train, rollouts=production_rollouts,
                                 seed=case_seed(seed, 24, len(speeds)), outputs=case.outputs))
    *runs, p_run = run_plans(plans, executor=executor)
    check = production_check(model, p_speed, case.train, p_run, outputs=case.outputs)
    ks = {k: v for k, v in check.ks_pvalue().items() if k.startswith(("y_", "F_", "TE_"))}
    rows = []
    for speed, spectra, run in zip(speeds, spectra_all, runs):
        an = output_mean_square(case.system, outputs, spectra)
        n = run.completed
        lim = z_limit(n)
        ms = np.asarray(run.force_stats.mean_square)          # (R, nout)
        mean = ms.mean(axis=0)
        se = ms.std(axis=0, ddof=1) / math.sqrt(n)
        from scipy import stats

        tq = float(stats.t.ppf(0.975, n - 1))
        for o, (name, unit) in enumerate(zip(outputs.names, outputs.units)):
            if not name.startswith(("y_", "F_", "TE_")):
                continue   # rotations are free (the rigid mode); their RMS is not an output
            z = float((mean[o] - an.mean_square[o]) / se[o])
            lo, hi = max(mean[o] - tq * se[o], 0.0), mean[o] + tq * se[o]
            rows.append(EvidenceRow(float(speed), name, unit, float(math.sqrt(an.mean_square[o])),
                                    float(math.sqrt(mean[o])), (math.sqrt(lo), math.sqrt(hi)),
                                    z, lim, t_p_value(z, n)))
    return EvidenceSection(speeds, roles, tuple(rows), rollouts, duration_s, dt,
                           sd, tuple(tops), quick,
                           f"{production_rollouts} gearboxes of class {model.quality_class} at "
                           f"{p_speed:.0f} rpm"
                           + (" (quick mode: few gearboxes, a weak test)" if quick else "")
                           + "; each gearbox's RMS of every output against the exact law of "
                           + ("its window" if not check.whole_periods else "whole periods")
                           + f"; smallest KS p-value {min(ks.values()):.3g} "
                           f"({min(ks, key=ks.get)})",
                           p_speed, production_rollouts, ks)
