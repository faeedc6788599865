"""MuJoCo confirmation of the production distribution, for the pair or any train.

Every rollout is a different gearbox drawn from the production model (its own
``SeedSequence.spawn`` stream), started on its own stationary state.  The window simulated:

* whole common periods of all lines (whole revolutions of every gear) when they last at most
  :data:`MAX_WHOLE_PERIOD_S`: each rollout's time-averaged mean square is then exactly the
  quadratic form of :mod:`gearmj.analytic.population.distribution`;
* otherwise (a train whose gears come back into step only after minutes) whole periods of
  the slowest *mesh*: the rollout's mean square is then the finite-window quadratic form of
  :mod:`gearmj.analytic.population.window`, which keeps the cross terms of lines that the
  window does not separate.

The rollouts' RMS values of every DOF and every bearing and mesh force are compared with the
exact distribution: sample percentiles with distribution-free order-statistic intervals
against the long-run percentiles, and a Kolmogorov-Smirnov test against the exact CDF of
what was simulated.

Order-statistic interval: for the ``p``-quantile ``xi`` of a continuous distribution and
order statistics ``X_(1) <= ... <= X_(n)``, ``P(X_(l) <= xi < X_(u)) = P(l <= B < u)`` with
``B ~ Binomial(n, p)``; ``l`` and ``u`` are the binomial quantiles at ``(1 - level) / 2`` and
``(1 + level) / 2`` (plus one for ``u``), and the coverage actually reached is reported.  When
``u`` would exceed ``n`` the interval has no finite upper end (JSON null).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from gearmj.analytic.description.schema import Train
from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.production import ProductionModel
from gearmj.analytic.lti.outputs import OutputMap
from gearmj.analytic.population import gchisq
from gearmj.analytic.population.distribution import PopulationStats, population
from gearmj.analytic.population.window import window_weights

from gearmj.sim.integrator import DEFAULT_TIMESTEP_S
from gearmj.analytic.description.params import GearParams
from gearmj.model.template import Integrator
from gearmj.sim.config import MonteCarloConfig, Progress, Start, window
from gearmj.sim.ensemble import plan_ensemble
from gearmj.sim.linesignal import ProductionExcitation, production_timestep_s
from gearmj.sim.plan import EnsemblePlan, MonteCarloRun
from gearmj.sim.runner import Executor, run_plans
from gearmj.sim.strategies import compiled_linear

__all__ = ["PERCENTS", "MAX_WHOLE_PERIOD_S", "ProductionCheck", "order_statistic_interval",
           "production_window", "run_production", "plan_production", "production_check"]

PERCENTS: tuple[float, ...] = (50.0, 90.0, 95.0)
#: a common period of all lines up to this long is simulated whole [s]
MAX_WHOLE_PERIOD_S: float = 20.0


def order_statistic_interval(samples: NDArray, p: float, *, level: float = 0.99
                             ) -> tuple[float, float, float]:
    """Distribution-free interval ``[X_(l), X_(u)]`` for the ``p``-quantile, and its coverage.

    Raises
    ------
    InputError
        For ``p`` or ``level`` outside (0, 1) or an empty sample.
    """
    from scipy import stats

    x = np.sort(np.asarray(samples, float))
    n = x.size
    if n == 0 or not (0 < p < 1) or not (0 < level < 1):
        raise InputError("an order-statistic interval needs samples and 0 < p, level < 1")
    a = (1 - level) / 2
    lo_rank = max(int(stats.binom.ppf(a, n, p)), 1)          # 1-based ranks
    hi_rank = int(stats.binom.ppf(1 - a, n, p)) + 1
    cover = stats.binom.cdf(min(hi_rank, n + 1) - 1, n, p) - stats.binom.cdf(lo_rank - 1, n, p)
    hi = x[hi_rank - 1] if hi_rank <= n else float("inf")
    if hi_rank > n:
        cover = 1.0 - stats.binom.cdf(lo_rank - 1, n, p)
    return float(x[lo_rank - 1]), float(hi), float(cover)


@dataclasses.dataclass(frozen=True, eq=False)
class ProductionCheck:
    """Rollout RMS values against the exact distribution.

    Attributes
    ----------
    quality_class : int or None
        The class of the gears without one of their own.
    speed_rpm : float
    rms : ndarray, shape (R, nout)
        Per-gearbox RMS of every output (``analytic.names``) of each rollout [unit].
    analytic : PopulationStats
        Exact long-run distribution at ``speed_rpm`` (weights kept).
    run : MonteCarloRun
        The raw ensemble.
    whole_periods : bool
        Whether the window was whole common periods of all lines.
    window_lam, window_nu : ndarray or None
        Exact law of the window's mean square (when not whole periods): weights
        (nout, W) and degrees of freedom (W,).
    """

    quality_class: int | None
    speed_rpm: float
    rms: NDArray[np.float64]
    analytic: PopulationStats
    run: MonteCarloRun
    whole_periods: bool = True
    window_lam: NDArray[np.float64] | None = None
    window_nu: NDArray[np.float64] | None = None

    @property
    def dofs(self) -> tuple[str, ...]:
        """Every output: the DOFs, then the forces."""
        return self.analytic.names or self.analytic.dofs

    def cdf_rms(self, rms: NDArray, j: int) -> NDArray:
        """Exact CDF of output ``j``'s rollout RMS: the window's law, else the long-run one."""
        if self.window_lam is None:
            return self.analytic.cdf_rms(rms, dof=self.dofs[j])
        r = np.asarray(rms, float)
        return gchisq.cdf(self.window_lam[j], self.window_nu, np.where(r > 0, r, 0.0) ** 2)

    def ks_pvalue(self) -> dict[str, float]:
        """Kolmogorov-Smirnov p-value of each output's rollout RMS against its exact CDF."""
        from scipy import stats

        return {d: float(stats.kstest(self.rms[:, j], lambda r, j=j: self.cdf_rms(r, j)).pvalue)
                for j, d in enumerate(self.dofs)}

    def to_json(self) -> dict:
        """``percentiles`` (name -> analytic/mc/mc_ci99), ``ks_pvalue`` and the run's facts."""
        pct = {}
        cover = {}
        for j, d in enumerate(self.dofs):
            mc, ci = {}, {}
            for p in PERCENTS:
                lo, hi, cov = order_statistic_interval(self.rms[:, j], p / 100)
                mc[f"p{p:g}"] = float(np.quantile(self.rms[:, j], p / 100))
                ci[f"p{p:g}"] = [lo, hi]
                cover[f"p{p:g}"] = cov
            pct[d] = {"analytic": {f"p{p:g}": float(self.analytic.percentiles[p][0, j])
                                   for p in PERCENTS}, "mc": mc, "mc_ci99": ci}
            if self.window_lam is not None:
                pct[d]["window_law"] = {
                    f"p{p:g}": float(np.sqrt(gchisq.quantile(self.window_lam[j], self.window_nu,
                                                             p / 100)))
                    for p in PERCENTS}
        cfg = self.run.config
        st = self.analytic
        out = {
            "error_model": "production", "class": self.quality_class,
            "speed_rpm": self.speed_rpm, "assumption": st.assumption,
            "mesh_frequency_hz": float(st.mesh_frequency_hz[0]),
            "rollouts": self.run.completed, "seed": cfg.seed,
            "duration_s": cfg.duration_s, "timestep_s": cfg.timestep_s,
            "integrator": cfg.integrator.value, "start": cfg.start_mode.value,
            "percentiles": pct, "ci99_coverage": cover, "ks_pvalue": self.ks_pvalue(),
            "mean_rms": {"analytic": dict(zip(self.dofs, st.mean_rms[0].tolist())),
                         "mc": dict(zip(self.dofs, self.rms.mean(axis=0).tolist()))},
            "rollout_rms": {d: self.rms[:, j].tolist() for j, d in enumerate(self.dofs)},
            "steps_per_second": self.run.steps_per_second, "interrupted": self.run.interrupted,
            "window": {"whole_common_periods": self.whole_periods,
                       "law": ("long-run quadratic form (whole common periods)"
                               if self.whole_periods else
                               "finite-window quadratic form (cross terms of the window kept)")},
        }
        if st.mesh_frequencies_hz is not None:
            out["meshes"] = {m: {"mesh_frequency_hz": float(st.mesh_frequencies_hz[0, i])}
                             for i, m in enumerate(st.mesh_names)}
        if st.units:
            out["units"] = dict(zip(self.dofs, st.units))
        return out


def production_window(exc: ProductionExcitation, periods: int) -> tuple[float, bool]:
    """The simulated window [s] and whether it is whole common periods of all lines.

    ``periods`` common periods when one lasts at most :data:`MAX_WHOLE_PERIOD_S`, else
    ``periods`` periods of the slowest mesh.
    """
    tp = exc.common_period_s
    if tp <= MAX_WHOLE_PERIOD_S:
        return tp * int(periods), True
    slowest = max(exc.mesh_period_s(m) for m in range(exc.model.n_mesh))
    return slowest * int(periods), False


def run_production(model: ProductionModel, speed_rpm: float, target: "GearParams | Train", *,
                   rollouts: int, seed: int = 0, periods: int = 1,
                   max_timestep_s: float = DEFAULT_TIMESTEP_S,
                   threads: int | None = None, chunk_steps: int = 5000,
                   integrator: Integrator = Integrator.RK4,
                   outputs: OutputMap | None = None,
                   progress: Progress | None = None,
                   executor: Executor | None = None) -> ProductionCheck:
    """Simulate ``rollouts`` gearboxes of ``model`` on MuJoCo and compare with the exact law.

    :func:`plan_production` and :func:`production_check` are its two halves, for callers
    that submit several plans together (:func:`gearmj.sim.runner.run_plans`).

    Parameters
    ----------
    model : ProductionModel
        Random line model (its meshes are the target's).
    speed_rpm : float
        Driving speed [rpm].
    target : GearParams, GearModel or Train
        The packaged pair (its parameters or its compiled model), or a train description.
    rollouts : int
        Gearboxes (>= 2 for a KS test).
    seed : int
        Root seed; gearbox ``i`` uses ``SeedSequence(seed).spawn(R)[i]``.
    periods : int
        Windows simulated (:func:`production_window`).
    max_timestep_s : float
        Largest allowed step [s]; the step used divides every mesh period exactly.
    threads, chunk_steps, integrator, progress
        As for :class:`~gearmj.sim.config.MonteCarloConfig`.
    outputs : OutputMap, optional
        Outputs (bearing and mesh forces) simulated and checked beside the DOFs.
    executor : gearmj.sim.runner.Executor, optional
        Where the rollouts run (default: :class:`gearmj.sim.runner.InProcessExecutor`); the
        numbers do not depend on it.

    Raises
    ------
    InputError
        For a speed <= 0, ``periods < 1`` or ``rollouts < 2``.
    """
    plan = plan_production(model, speed_rpm, target, rollouts=rollouts, seed=seed,
                           periods=periods, max_timestep_s=max_timestep_s, threads=threads,
                           chunk_steps=chunk_steps, integrator=integrator, outputs=outputs)
    run = run_plans([plan], executor=executor, progress=progress)[0]
    return production_check(model, speed_rpm, target, run, outputs=outputs)


def plan_production(model: ProductionModel, speed_rpm: float, target: "GearParams | Train", *,
                    rollouts: int, seed: int = 0, periods: int = 1,
                    max_timestep_s: float = DEFAULT_TIMESTEP_S, threads: int | None = None,
                    chunk_steps: int = 5000, integrator: Integrator = Integrator.RK4,
                    outputs: OutputMap | None = None) -> EnsemblePlan:
    """The ensemble plan of :func:`run_production` (same parameters, same checks).

    Raises
    ------
    InputError
        For a speed <= 0, ``periods < 1`` or ``rollouts < 2``.
    """
    if isinstance(periods, bool) or int(periods) != periods or periods < 1:
        raise InputError(f"--periods {periods!r}: must be a whole number >= 1")
    if isinstance(rollouts, bool) or int(rollouts) != rollouts or rollouts < 2:
        raise InputError(f"--rollouts {rollouts!r}: the distribution check needs >= 2")
    if isinstance(getattr(target, "params", None), GearParams):   # a compiled GearModel
        target = target.params
    exc = ProductionExcitation(model, speed_rpm)
    span, _ = production_window(exc, int(periods))
    dt = production_timestep_s(exc.grid_period_s(), max_timestep_s)
    cfg = MonteCarloConfig(rollouts=int(rollouts), duration_s=span, transient_s=0.0,
                           timestep_s=dt, integrator=integrator, threads=threads, seed=seed,
                           chunk_steps=chunk_steps, signal_period_s=span,
                           start=Start.STATIONARY)
    return plan_ensemble(exc, cfg, model=target, outputs=outputs)


def production_check(model: ProductionModel, speed_rpm: float, target: "GearParams | Train",
                     run: MonteCarloRun, *, outputs: OutputMap | None = None) -> ProductionCheck:
    """Compare the finished run of a :func:`plan_production` plan with the exact law.

    ``target`` and ``outputs`` are those the plan was made with.
    """
    cfg = run.config
    if isinstance(getattr(target, "params", None), GearParams):   # a compiled GearModel
        target = target.params
    system = compiled_linear(target, cfg.timestep_s, cfg.integrator)[1]
    ms = run.stats.mean_square
    if outputs is not None and run.force_stats is not None:
        ms = np.concatenate([ms, run.force_stats.mean_square], axis=1)
    analytic = population(model, system, [speed_rpm], percentiles=PERCENTS, outputs=outputs)
    _, whole = production_window(ProductionExcitation(model, speed_rpm), 1)
    lam = nu = None
    if not whole:   # the kept states are at (j + 1) dt, j = first_kept .. n_steps - 1
        dt = cfg.timestep_s
        first_kept, _ = window(cfg, run.n_steps)
        lam, nu = window_weights(model, system, speed_rpm, t0_s=(first_kept + 1) * dt,
                                 timestep_s=dt, n_samples=run.n_steps - first_kept,
                                 outputs=outputs)
    return ProductionCheck(model.quality_class, float(speed_rpm), np.sqrt(ms), analytic, run,
                           whole, lam, nu)
