"""The loaded pair by the LPTV method in the report: Table 3's analytic column
and the run-up of the y1 SD against speed, with MuJoCo points at three speeds.

The LPTV answer (:func:`gearmj.analytic.lptv.response.lptv_response`) is the SD of y1 about its cycle
mean, periodic part (static transmission error) and random part together: the same figure
as the MuJoCo rows, which take each rollout's SD about its own time mean.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from gearmj.analytic.lptv.floquet import ParametricInstability
from gearmj.analytic.lptv.response import lptv_response
from gearmj.analytic.lptv.meshstiffness import MeshStiffness, mesh_frequency_hz
from gearmj.analytic.lti.modes import modes
from gearmj.analytic.description.params import GearParams
from gearmj.analytic.excitation.spectra import ErrorSpectrum, band_limited_white
from gearmj.analytic.lti.system import LinearSystem
from gearmj.sim.runner import Executor, run_plans
from gearmj.model.build import system_of
from gearmj.sim.loaded import LoadedConfig, plan_loaded, resolve_point
from gearmj.sim.ensemble import MonteCarloConfig
from gearmj.sim.stats import t_interval

from .cases import ReportSize, case_seed, loaded_step_s, log

__all__ = ["LoadedPair", "LptvPoint", "mesh_crossings", "unstable_ranges", "lptv_runup",
           "RUNUP_RPM", "RUNUP_MC_RPM", "RUNUP_HARMONICS"]

#: speed range of the run-up [rpm], and the speeds of its MuJoCo points
RUNUP_RPM = (300.0, 6000.0)
RUNUP_MC_RPM = (1200.0, 1800.0, 4500.0)
#: mesh harmonics whose natural-frequency crossings are marked
RUNUP_HARMONICS = 3
BAND = (0.0, 200.0)
TORQUE_NM = 200.0


@dataclasses.dataclass(frozen=True, eq=False)
class LptvPoint:
    """The LPTV y1 figures at one speed, or the reason there are none.

    Attributes
    ----------
    speed_rpm : float
    sd_m : float or None
        Total y1 SD about the cycle mean [m]; ``None`` where the motion is unstable.
    periodic_sd_m, random_rms_m : float or None
        Its periodic (no error) and random parts [m].
    floquet_multiplier : float
        Largest Floquet multiplier modulus (>= 1: parametric instability).
    harmonics : int
        Harmonic count used (0 where unstable).
    elapsed_s : float
        Wall time of the computation [s].
    """

    speed_rpm: float
    sd_m: float | None
    periodic_sd_m: float | None
    random_rms_m: float | None
    floquet_multiplier: float
    harmonics: int
    elapsed_s: float

    @property
    def stable(self) -> bool:
        return self.sd_m is not None

    def statement(self) -> str:
        """One line for a table cell: the SD in um, or the instability."""
        if self.stable:
            return f"{self.sd_m * 1e6:.4f}"
        return f"unstable (Floquet multiplier {self.floquet_multiplier:.4g} >= 1)"

    def row_keys(self) -> dict:
        """The Table 3 row keys (um, s) of this point."""
        um = (lambda v: None if v is None else v * 1e6)
        return {"analytic_sd_um": um(self.sd_m), "analytic_periodic_sd_um": um(self.periodic_sd_m),
                "analytic_random_rms_um": um(self.random_rms_m),
                "analytic_stable": self.stable, "analytic_statement": self.statement(),
                "floquet_multiplier_max": self.floquet_multiplier,
                "harmonics": self.harmonics, "analytic_wall_s": self.elapsed_s,
                "analytic_method": ("LPTV (Floquet; exact level-by-level steady state of the "
                                    "rectangular stiffness)")}


@dataclasses.dataclass(frozen=True, eq=False)
class LoadedPair:
    """The loaded pair as the LPTV method sees it (the MJCF model at the stiffness mean)."""

    system: LinearSystem
    stiffness: MeshStiffness
    force: np.ndarray
    teeth: int

    @classmethod
    def of(cls, p: GearParams, stiffness: MeshStiffness, input_torque_nm: float) -> "LoadedPair":
        """Build it as ``gearmj analytic --mesh-stiffness`` does (balanced load torque): the
        static load of the loaded plan's operating point (:func:`resolve_point`)."""
        lc = LoadedConfig(stiffness, speed_rpm=1.0, input_torque_nm=input_torque_nm)
        q, inputs = resolve_point(lc, p)
        return cls(system_of(q), stiffness, inputs["force"], int(p.N1))

    def at(self, speed_rpm: float, spectrum: ErrorSpectrum) -> LptvPoint:
        """The LPTV answer at ``speed_rpm`` [rpm] for the error PSD ``spectrum``."""
        f_mesh = mesh_frequency_hz(speed_rpm, self.teeth)
        try:
            r = lptv_response(self.system, [self.stiffness], [spectrum], f_mesh_hz=f_mesh,
                              force=self.force)
        except ParametricInstability as exc:
            return LptvPoint(float(speed_rpm), None, None, None, float(exc.multiplier), 0, 0.0)
        j = r.dofs.index("y1")
        return LptvPoint(float(speed_rpm), float(r.sd[j]), float(r.periodic_sd[j]),
                         float(r.random_rms[j]), float(r.floquet_multiplier_max),
                         int(r.harmonics), float(r.elapsed_s))


def mesh_crossings(natural_hz, teeth: int, lo_rpm: float, hi_rpm: float, *,
                   harmonics: int = RUNUP_HARMONICS) -> list[dict]:
    """Speeds in ``[lo_rpm, hi_rpm]`` where mesh harmonic ``m`` meets a natural frequency.

    Harmonic ``m`` of the mesh frequency ``teeth * rpm / 60`` equals ``f_n`` at
    ``rpm = 60 f_n / (m teeth)``.

    Parameters
    ----------
    natural_hz : array_like
        Natural frequencies [Hz] (zeros, the rigid-body mode, are skipped).
    teeth : int
        Teeth of the driving gear.
    lo_rpm, hi_rpm : float
        Speed range [rpm].
    harmonics : int
        Highest mesh harmonic marked.
    """
    out = []
    for fn in np.atleast_1d(np.asarray(natural_hz, float)):
        if fn <= 0:
            continue
        for m in range(1, harmonics + 1):
            rpm = 60.0 * fn / (m * teeth)
            if lo_rpm <= rpm <= hi_rpm:
                out.append({"speed_rpm": float(rpm), "harmonic": m,
                            "natural_frequency_hz": float(fn)})
    return sorted(out, key=lambda c: c["speed_rpm"])


def unstable_ranges(speed_rpm, stable) -> list[list[float]]:
    """The runs of consecutive unstable grid speeds, as ``[first, last]`` pairs [rpm]."""
    res: list[list[float]] = []
    run: list[float] | None = None
    for s, ok in zip(speed_rpm, stable):
        if not ok:
            run = [float(s), float(s)] if run is None else [run[0], float(s)]
        elif run is not None:
            res.append(run)
            run = None
    if run is not None:
        res.append(run)
    return res


def lptv_runup(p: GearParams, size: ReportSize, seed: int, *,
               executor: Executor | None = None) -> dict:
    """y1 SD against speed (rectangular stiffness, 200 N m, SD 1 um over 0-200 Hz).

    The analytic curve has ``size.runup_speeds`` speeds; the MuJoCo ensembles at
    :data:`RUNUP_MC_RPM` are submitted together to ``executor``.
    """
    stiff = MeshStiffness.rectangular(p)
    pair = LoadedPair.of(p, stiff, TORQUE_NM)
    spec = band_limited_white(*BAND, sd_m=1e-6)
    speeds = np.linspace(*RUNUP_RPM, size.runup_speeds)
    log(f"LPTV run-up: {speeds.size} speeds, MC at {len(RUNUP_MC_RPM)} speeds submitted "
        f"together ({size.runup_rollouts} x {size.runup_duration_s} s each)")
    pts = [pair.at(s, spec) for s in speeds]
    fn = modes(pair.system).natural_frequencies_hz
    configs = [LoadedConfig(stiff, speed_rpm=rpm, input_torque_nm=TORQUE_NM)
               for rpm in RUNUP_MC_RPM]
    plans = [plan_loaded(spec, MonteCarloConfig(rollouts=size.runup_rollouts,
                                                duration_s=size.runup_duration_s,
                                                timestep_s=loaded_step_s(spec, lc, p),
                                                seed=case_seed(seed, 13, k)), lc, params=p)
             for k, lc in enumerate(configs)]
    mc = []
    for rpm, run in zip(RUNUP_MC_RPM, run_plans(plans, executor=executor)):
        m, lo, hi = (float(v[0]) for v in t_interval(run.stats.variance[:, :1]))
        an = pair.at(rpm, spec)
        mc.append({"speed_rpm": rpm, "mc_sd_um": math.sqrt(m) * 1e6,
                   "mc_sd_ci95_um": [math.sqrt(max(lo, 0.0)) * 1e6, math.sqrt(hi) * 1e6],
                   "rollouts": run.completed, "duration_s": run.config.duration_s,
                   "transient_s": run.config.transient_s, "mc_wall_s": run.elapsed_s,
                   "contact_loss_fraction": run.contact_loss_fraction, **an.row_keys()})
    stable = [q.stable for q in pts]
    out = {"speed_rpm": speeds.tolist(),
           "sd_y1_um": [None if q.sd_m is None else q.sd_m * 1e6 for q in pts],
           "periodic_sd_y1_um": [None if q.periodic_sd_m is None else q.periodic_sd_m * 1e6
                                 for q in pts],
           "floquet_multiplier_max": [q.floquet_multiplier for q in pts],
           "unstable_ranges_rpm": unstable_ranges(speeds, stable),
           "natural_frequencies_hz": [float(v) for v in fn if v > 0],
           "crossings": mesh_crossings(fn, pair.teeth, *RUNUP_RPM),
           "mc_points": mc, "error_sd_um": 1.0, "band_hz": list(BAND),
           "input_torque_nm": TORQUE_NM, "stiffness_model": stiff.describe(),
           "analytic_wall_s": float(sum(q.elapsed_s for q in pts)),
           "harmonics_max": max(q.harmonics for q in pts)}
    return out
