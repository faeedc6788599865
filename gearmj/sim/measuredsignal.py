"""Measured angle records as the excitation of the Monte Carlo ensemble.

:class:`MeasuredExcitation` stands where :func:`gearmj.sim.ensemble.run_ensemble` expects an
error spectrum, as :class:`gearmj.sim.linesignal.ProductionExcitation` does.  It injects the
measured signal itself: each record is interpolated in its gear's angle by a periodic cubic
spline, ``e(t) = spline_g(theta_g0 + r_g Omega t)`` summed over the records of the mesh, and
``e'(t) = r_g Omega spline_g'(...)``.  The signal repeats after the common period of all
records (whole records of every gear).

Every rollout starts at its own time ``tau`` into that period, drawn uniformly from its own
stream, on the exact periodic steady state there (lines at every DFT bin of the records,
:func:`gearmj.sim.steady.steady_state`).  A rollout's mean square over any window is then
random, and its expectation over ``tau`` is exactly the periodic mean square over the whole
period: the ensemble mean estimates the exact response to the records without bias, and
its spread gives the interval.
"""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction
from typing import TYPE_CHECKING

import numpy as np

from gearmj.analytic.errors import InputError
from gearmj.analytic.excitation.measured import AngleRecord, order_spectrum
from gearmj.analytic.excitation.production import GearSpec
from gearmj.analytic.lti.measuredresponse import gear_of, record_lines

from gearmj.sim.signals import ErrorSignal, period_samples

if TYPE_CHECKING:
    from gearmj.sim.plan import MonteCarloRun

__all__ = ["MeasuredExcitation", "MeasuredCheck", "plan_measured", "measured_check",
           "NYQUIST_MARGIN"]

#: the step keeps the records' highest line below this fraction of the Nyquist frequency
NYQUIST_MARGIN = 0.8


@dataclasses.dataclass(frozen=True, eq=False)
class MeasuredExcitation:
    """The records of one mesh, injected as measured, at driving speed ``speed_rpm``.

    Parameters
    ----------
    records : sequence of AngleRecord
        One per gear, each naming its gear.
    gears : sequence of GearSpec
        The model's gears (all on mesh 0: the ensemble drives one mesh).
    speed_rpm : float
        Driving speed [rpm].
    start_grid_s : float, optional
        Draw the start time from the multiples of this step [s] (the mesh period, so that a
        time-varying stiffness keeps its phase to the records); default: any time.

    Raises
    ------
    InputError
        For a speed <= 0, no record, a record of an unknown gear, or a gear off mesh 0.
    """

    records: tuple[AngleRecord, ...]
    gears: tuple[GearSpec, ...]
    speed_rpm: float
    start_grid_s: float | None = None
    _lines: object = dataclasses.field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        s = float(self.speed_rpm)
        if not (math.isfinite(s) and s > 0):
            raise InputError(f"speed {self.speed_rpm!r} rpm must be > 0")
        if not self.records:
            raise InputError("give at least one angle record")
        for r in self.records:
            if gear_of(self.gears, r.gear).mesh != 0:
                raise InputError(f"gear {r.gear!r} is not on the ensemble's one mesh")
        object.__setattr__(self, "records", tuple(self.records))
        object.__setattr__(self, "gears", tuple(self.gears))
        object.__setattr__(self, "_lines", record_lines([order_spectrum(r) for r in self.records],
                                                        self.gears, n_mesh=1, every_bin=True))

    def _ratio(self, r: AngleRecord) -> Fraction:
        return Fraction(gear_of(self.gears, r.gear).speed_ratio)

    @property
    def common_period_s(self) -> float:
        """Whole records of every gear [s]."""
        revs = [Fraction(r.revolutions) / self._ratio(r) for r in self.records]  # driving revs
        num = math.lcm(*(q.numerator for q in revs))
        den = math.gcd(*(q.denominator for q in revs))
        return float(Fraction(num, den)) * 60.0 / float(self.speed_rpm)

    @property
    def variance_m2(self) -> float:
        """Sum of the records' mean squares about their means [m^2] (for messages)."""
        return float(sum(np.var(r.te_m) for r in self.records))

    def lines(self):
        """Every DFT bin of the records as lines (:func:`record_lines`, one mesh)."""
        return self._lines

    @property
    def band_rad_s(self) -> tuple[float, float]:
        """Lowest and highest line frequency [rad/s]."""
        w = self.lines().omega_rad_s(self.speed_rpm)
        return float(w.min()), float(w.max())

    def error_signal(self, *, timestep_s: float, period_s: float, rng: np.random.Generator,
                     offset: float = 0.5) -> ErrorSignal:
        """The records from a random time into their period, sampled at ``(n + offset) dt``.

        Raises
        ------
        InputError
            When ``period_s`` is not a whole number of common periods and of timesteps, or
            the records hold content above the Nyquist frequency of the timestep.
        """
        from scipy.interpolate import CubicSpline

        n = period_samples(timestep_s, period_s)
        tp = self.common_period_s
        reps = period_s / tp
        if abs(n * timestep_s - period_s) > 1e-9 * period_s or abs(reps - round(reps)) > 1e-9:
            raise InputError(f"signal period {period_s:.9g} s must be a whole number of "
                             f"timesteps and of the records' common period {tp:.9g} s")
        lines = self.lines()
        w = lines.omega_rad_s(self.speed_rpm)
        if w.max() >= np.pi / timestep_s:
            raise InputError(f"the records reach {w.max() / 2 / np.pi:g} Hz, above the Nyquist "
                             f"frequency {0.5 / timestep_s:g} Hz of the timestep")
        if self.start_grid_s is None:
            tau = rng.uniform(0.0, tp)
        else:
            tau = self.start_grid_s * int(rng.integers(0, int(round(tp / self.start_grid_s))))
        t = (np.arange(n) + offset) * timestep_s + tau
        omega = float(self.speed_rpm) * 2 * math.pi / 60.0
        e = np.zeros(n)
        edot = np.zeros(n)
        for r in self.records:
            rate = float(self._ratio(r)) * omega                       # shaft speed [rad/s]
            span = 2 * math.pi * r.revolutions
            x = np.arange(r.samples + 1) * r.step_rad
            te = r.te_m - np.mean(r.te_m)          # the mean is a static offset, not vibration
            spline = CubicSpline(x, np.append(te, te[0]), bc_type="periodic")
            # shaft angle rate t, as the analytic lines take it; the spline counts from the
            # record's first sample
            theta = np.mod(rate * t - r.start_rad, span)
            e += spline(theta)
            edot += rate * spline(theta, 1)
        # the steady state at t = 0 is that of the lines shifted by tau
        amp = lines.amplitude_m[:, 0] * np.exp(1j * w * tau)
        dw = 2 * np.pi / (n * timestep_s)
        return ErrorSignal(timestep_s, offset, 0.0, dw, e.astype(complex), edot.astype(complex),
                           w, amp)



@dataclasses.dataclass(frozen=True, eq=False)
class MeasuredCheck:
    """Rollout mean squares against the exact response to the records.

    Attributes
    ----------
    speed_rpm : float
    gears : tuple of str
    method : str
        ``"lti"`` (constant mesh stiffness) or ``"lptv"`` (time-varying).
    exact_mean_square : ndarray, shape (ndof,)
        Exact time-averaged mean square of the response to the records (every bin) [SI^2].
    analytic : dict
        The analytic result it came from, as JSON.
    run : MonteCarloRun
    level : float
        Confidence level of the ensemble interval.
    """

    speed_rpm: float
    gears: tuple[str, ...]
    method: str
    exact_mean_square: np.ndarray
    analytic: dict
    run: "MonteCarloRun"
    level: float = 0.99

    @property
    def dofs(self) -> tuple[str, ...]:
        """DOF names."""
        return self.run.dofs

    def interval(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Ensemble mean of the rollout mean squares and its Student-t interval (ndof,)."""
        from scipy import stats

        ms = self.run.stats.mean_square
        R = ms.shape[0]
        mean = ms.mean(axis=0)
        if R < 2:
            return mean, np.full_like(mean, -np.inf), np.full_like(mean, np.inf)
        half = stats.t.ppf(0.5 + self.level / 2, R - 1) * ms.std(axis=0, ddof=1) / math.sqrt(R)
        return mean, mean - half, mean + half

    def agrees(self) -> dict[str, bool]:
        """Whether the exact mean square of each DOF lies in the ensemble interval."""
        _, lo, hi = self.interval()
        ex = self.exact_mean_square
        return {d: bool(lo[j] <= ex[j] <= hi[j]) for j, d in enumerate(self.dofs)}

    def to_json(self) -> dict:
        """Exact and ensemble mean squares with the interval, and the run's facts."""
        mean, lo, hi = self.interval()
        cfg = self.run.config
        return {"error_model": "measured", "error_kind": "angle", "speed_rpm": self.speed_rpm,
                "gears": list(self.gears), "method": self.method, "level": self.level,
                "exact_mean_square": dict(zip(self.dofs, map(float, self.exact_mean_square))),
                "mc_mean_square": dict(zip(self.dofs, map(float, mean))),
                "mc_interval": {d: [float(a), float(b)] for d, a, b in zip(self.dofs, lo, hi)},
                "agrees": self.agrees(), "analytic": self.analytic,
                "rollouts": self.run.completed, "seed": cfg.seed, "duration_s": cfg.duration_s,
                "transient_s": cfg.transient_s,
                "timestep_s": cfg.timestep_s, "signal_period_s": cfg.period_s,
                "integrator": cfg.integrator.value,
                "steps_per_second": self.run.steps_per_second,
                "interrupted": self.run.interrupted}


def _varying(stiffness) -> bool:
    return stiffness is not None and stiffness.kind.value != "constant"


def _mesh_hz(excitation: MeasuredExcitation, gm) -> float:
    from gearmj.analytic.lptv.meshstiffness import mesh_frequency_hz

    return mesh_frequency_hz(float(excitation.speed_rpm), gm.params.N1)


def plan_measured(excitation: MeasuredExcitation, gm, *, rollouts: int, duration_s: float,
                  seed: int = 0, max_timestep_s: float = 1e-5, threads: int | None = None,
                  chunk_steps: int = 5000, integrator=None, stiffness=None):
    """The ensemble plan: a random start into the records' period, ``duration_s`` kept.

    Constant mesh stiffness: every rollout starts on its steady state at a uniform random
    time.  A time-varying ``stiffness`` (:class:`~gearmj.analytic.lptv.meshstiffness.MeshStiffness`):
    the start is a random whole number of mesh periods, each rollout starts at rest and
    drops the slowest mode's decay, and the kept window is rounded to whole mesh periods
    (so that the window average over the start grid is the period average).  The step is
    the largest that divides the common period (the mesh period) and is at most
    ``max_timestep_s`` and ``NYQUIST_MARGIN`` of the Nyquist step of the highest line.

    Raises
    ------
    InputError
        For fewer than 2 rollouts or a window shorter than 16 steps.
    """
    from gearmj.model.template import Integrator
    from gearmj.sim.config import MonteCarloConfig, Start
    from gearmj.sim.ensemble import plan_ensemble
    from gearmj.sim.linesignal import production_timestep_s

    if isinstance(rollouts, bool) or int(rollouts) != rollouts or rollouts < 2:
        raise InputError(f"--rollouts {rollouts!r}: the interval needs >= 2")
    hi = excitation.band_rad_s[1]
    dt_max = min(float(max_timestep_s), NYQUIST_MARGIN * math.pi / hi)
    period = excitation.common_period_s
    varying = _varying(stiffness)
    base = 1.0 / _mesh_hz(excitation, gm) if varying else period
    dt = production_timestep_s(base, dt_max)
    if not (math.isfinite(duration_s) and duration_s >= 16 * dt):
        raise InputError(f"--duration {duration_s!r} s must cover at least 16 steps of {dt:.3g} s")
    common = dict(rollouts=int(rollouts), timestep_s=dt, integrator=integrator or Integrator.RK4,
                  threads=threads, seed=seed, chunk_steps=chunk_steps, signal_period_s=period)
    if not varying:
        cfg = MonteCarloConfig(duration_s=float(duration_s), transient_s=0.0,
                               start=Start.STATIONARY, **common)
        return plan_ensemble(excitation, cfg, model=gm.params)
    from gearmj.model.extract import extract_system
    from gearmj.sim.integrator import default_transient_s
    from gearmj.sim.config import LoadedConfig
    from gearmj.sim.loaded import plan_loaded

    window = base * max(1, round(duration_s / base))
    transient = dt * math.ceil(default_transient_s(extract_system(gm)) / dt)
    # the kept states are those after the transient: one more step makes the window whole
    cfg = MonteCarloConfig(duration_s=transient + window - dt, transient_s=transient,
                           start=Start.REST, **common)
    exc = dataclasses.replace(excitation, start_grid_s=base)
    return plan_loaded(exc, cfg, LoadedConfig(stiffness, speed_rpm=float(excitation.speed_rpm)),
                       params=gm.params)


def measured_check(excitation: MeasuredExcitation, gm, run, *, stiffness=None,
                   level: float = 0.99) -> MeasuredCheck:
    """Compare a finished :func:`plan_measured` run with the exact response.

    ``stiffness`` must be the one the plan was made with.  The plan runs anywhere
    (:func:`gearmj.sim.runner.run_plans`); this module does not run it itself.
    """
    from gearmj.analytic.lti.measuredresponse import angle_response, record_lines
    from gearmj.analytic.lti.outputs import dof_outputs
    from gearmj.model.extract import extract_system

    spectra = [order_spectrum(r) for r in excitation.records]
    gears, speed = excitation.gears, float(excitation.speed_rpm)
    names = tuple(r.gear for r in excitation.records)
    if not _varying(stiffness):
        system = extract_system(gm)
        exact = angle_response(system, dof_outputs(system), spectra, gears, speed)
        return MeasuredCheck(speed, names, "lti", exact.record_mean_square, exact.to_json(),
                             run, float(level))
    from gearmj.analytic.lptv.measuredlines import lptv_lines
    from gearmj.model.template import build_model

    system = extract_system(build_model(gm.params.replace(k_t=stiffness.mean_n_per_m)))
    res = lptv_lines(system, [stiffness], record_lines(spectra, gears, n_mesh=1, every_bin=True),
                     speed, f_mesh_hz=_mesh_hz(excitation, gm))
    # the rollouts' mean square is raw: the lines' constant part adds its square
    exact = res.mean_square + res.mean_shift ** 2
    return MeasuredCheck(speed, names, "lptv", exact,
                         {"mean_square": dict(zip(res.dofs, map(float, res.mean_square))),
                          "mean_shift": dict(zip(res.dofs, map(float, res.mean_shift))),
                          "harmonics": res.harmonics, "truncation_error": res.truncation_error,
                          "floquet_multiplier_max": res.floquet_multiplier_max,
                          "mesh_stiffness": stiffness.describe()}, run, float(level))

