"""Report sizing (full / quick) and the one Monte Carlo spot-check primitive.

Every spot check is a pure function of (parameters, spectrum, size, seed), so the report's
sweep points can run anywhere with the same numbers: :func:`mc_points` submits several of
them together to an executor of :mod:`gearmj.sim.runner` (in process, or Dask).
"""

from __future__ import annotations

import dataclasses
import sys
import time
from collections.abc import Sequence

import numpy as np

from gearmj.analytic.lti.meansquare import mean_square
from gearmj.analytic.description.params import GearParams
from gearmj.analytic.excitation.spectra import ErrorSpectrum
from gearmj.model.extract import extract_system
from gearmj.sim.integrator import DEFAULT_TIMESTEP_S, stability_limit_s
from gearmj.model.template import Integrator, build_model
from gearmj.sim.runner import Executor, run_plans
from gearmj.sim.ensemble import MonteCarloConfig, MonteCarloRun, Start, plan_ensemble
from gearmj.sim.results import summarise
from gearmj.sim.loadedstep import loaded_timestep

from .checks import t_p_value, z_limit

__all__ = ["ReportSize", "FULL", "QUICK", "McPoint", "PointCase", "mc_point", "mc_points",
           "loaded_step_s",
           "case_seed", "log"]


@dataclasses.dataclass(frozen=True)
class ReportSize:
    """Ensemble sizes of one report mode (durations in seconds)."""

    name: str
    fig4_points: int
    fig4_rollouts: int
    fig4_duration_s: float
    table3_rollouts: int
    table3_duration_s: float
    spot_rollouts: int
    spot_duration_s: float
    variable_rollouts: int
    variable_duration_s: float
    trace_s: float = 0.1
    #: errata #12 evidence: realisations of the paper's case as long as the paper's run
    realisation_rollouts: int = 24
    realisation_s: float = 2.0
    #: LPTV run-up (time-varying mesh): speeds of the analytic curve, and its MC points
    runup_speeds: int = 300
    runup_rollouts: int = 8
    runup_duration_s: float = 1.0
    #: production run-up: gearboxes simulated at each confirmation speed
    production_gearboxes: int = 16
    #: gear-train section (examples/two_stage.toml)
    train_rollouts: int = 16
    train_duration_s: float = 1.0


FULL = ReportSize("full", fig4_points=6, fig4_rollouts=16, fig4_duration_s=1.0,
                  table3_rollouts=24, table3_duration_s=2.0,
                  spot_rollouts=8, spot_duration_s=0.75,
                  variable_rollouts=8, variable_duration_s=1.0)
QUICK = ReportSize("quick", fig4_points=4, fig4_rollouts=16, fig4_duration_s=0.25,
                   table3_rollouts=8, table3_duration_s=0.4,
                   spot_rollouts=6, spot_duration_s=0.25,
                   variable_rollouts=3, variable_duration_s=0.35, realisation_rollouts=6,
                   runup_speeds=120, runup_rollouts=3, runup_duration_s=0.35,
                   production_gearboxes=4, train_rollouts=6, train_duration_s=0.25)


_T0 = time.perf_counter()


def log(message: str) -> None:
    """Progress line on stderr, with the seconds since the report started."""
    print(f"gearmj report [{time.perf_counter() - _T0:6.1f} s]: {message}", file=sys.stderr,
          flush=True)


def loaded_step_s(spectrum, loaded_config, params: GearParams) -> float:
    """The step a loaded run of the report uses: the one ``gearmj mc`` would choose, the
    largest ``T_mesh / N`` whose predicted bias meets the default bound on every DOF [s].

    Parameters
    ----------
    spectrum : ErrorSpectrum or None
        The run's random error (two-sided per rad/s); None: no error.
    loaded_config : gearmj.sim.loaded.LoadedConfig
        Stiffness, speed and torques of the run.
    params : GearParams
        The pair's parameters.
    """
    return loaded_timestep(spectrum, loaded_config, Integrator.RK4, params=params).timestep_s


def case_seed(root: int, *key: int) -> int:
    """A reproducible per-case seed derived from the root seed and a case key."""
    return int(np.random.SeedSequence([root, *key]).generate_state(1)[0])


@dataclasses.dataclass(frozen=True, eq=False)
class McPoint:
    """One Monte Carlo check against the analytic method (y1 unless stated).

    Attributes
    ----------
    analytic_rms, mc_rms, ci95_lo, ci95_hi : float
        RMS values [m] and the MC 95 % interval.
    z : float
        ``(MC - analytic (1 + b)) / SE`` of the mean square (Student t, ``rollouts - 1`` dof),
        ``b`` the predicted integrator bias; it agrees when ``|z|`` is below
        :func:`gearmj.reports.checks.z_limit`.
    run : MonteCarloRun
        The raw run (for PSDs, traces, convergence).
    analytic_ms : ndarray, shape (6,)
        Analytic mean squares of all DOFs.
    integrator_bias : float
        Predicted relative bias ``b`` of the checked DOF's mean square (0 if not predicted).
    """

    analytic_rms: float
    mc_rms: float
    ci95_lo: float
    ci95_hi: float
    z: float
    run: MonteCarloRun
    analytic_ms: np.ndarray
    integrator_bias: float = 0.0

    def as_dict(self) -> dict:
        n = self.run.completed
        return {"analytic_rms": self.analytic_rms, "mc_rms": self.mc_rms,
                "mc_ci95_lo": self.ci95_lo, "mc_ci95_hi": self.ci95_hi, "z": self.z,
                "z_limit": z_limit(n), "p_value": t_p_value(self.z, n),
                "agrees": bool(abs(self.z) < z_limit(n)),
                "integrator_bias": self.integrator_bias, "rollouts": self.run.completed, "duration_s": self.run.config.duration_s,
                "timestep_s": self.run.config.timestep_s, "mc_wall_s": self.run.elapsed_s}


@dataclasses.dataclass(frozen=True, eq=False)
class PointCase:
    """The inputs of one Monte Carlo spot check (see :func:`mc_point`)."""

    params: GearParams
    spectrum: ErrorSpectrum
    rollouts: int
    duration_s: float
    seed: int
    dof: str = "y1"
    trace_s: float = 0.0
    start: Start | None = None


def _point_plan(case: PointCase):
    """The ensemble plan of a spot check and the analytic figures it is compared with.

    The timestep is the default 10 us, or 80 % of the RK4 stability limit if that is smaller
    (stiff parameter sets raise the highest natural frequency).  ``start`` is passed to
    :class:`MonteCarloConfig` (``None``: the integrator's default start).
    """
    gm = build_model(case.params)
    system = extract_system(gm)
    dt = min(DEFAULT_TIMESTEP_S, 0.8 * stability_limit_s(gm, system, Integrator.RK4))
    cfg = MonteCarloConfig(rollouts=case.rollouts, duration_s=case.duration_s, timestep_s=dt,
                           seed=case.seed, trace_s=case.trace_s, start=case.start)
    return plan_ensemble(case.spectrum, cfg, model=case.params), mean_square(system, case.spectrum)


def mc_points(cases: Sequence[PointCase], *, executor: Executor | None = None) -> list[McPoint]:
    """Run several spot checks as independent ensembles submitted together, in order."""
    planned = [_point_plan(c) for c in cases]
    runs = run_plans([p for p, _ in planned], executor=executor)
    out = []
    for case, (_, an), run in zip(cases, planned, runs):
        res = summarise(run, analytic_rms=dict(zip(an.dofs, map(float, an.rms))))
        fig = res.rms[case.dof]
        bias = run.integrator_bias
        b = float(bias.relative[bias.dofs.index(case.dof)]) if bias is not None else 0.0
        out.append(McPoint(res.analytic_rms[case.dof], fig.value, fig.lo, fig.hi,
                           res.z_scores()[case.dof], run, an.mean_square, b))
    return out


def mc_point(params: GearParams, spectrum: ErrorSpectrum, *, rollouts: int, duration_s: float,
             seed: int, dof: str = "y1", trace_s: float = 0.0,
             start: Start | None = None, executor: Executor | None = None) -> McPoint:
    """Run one ensemble for ``params`` and compare ``dof`` with the analytic RMS.

    The timestep is the default 10 us, or 80 % of the RK4 stability limit if that is smaller
    (stiff parameter sets raise the highest natural frequency).  ``executor`` chooses where
    the rollouts run (default: in this process); the numbers do not depend on it.
    """
    return mc_points([PointCase(params, spectrum, rollouts, duration_s, seed, dof, trace_s,
                                start)], executor=executor)[0]
