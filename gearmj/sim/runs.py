"""How the groups of a plan join into its run, and the runs of a loaded plan.

:func:`assemble` joins the :class:`gearmj.sim.plan.GroupResult` of one plan (consecutive,
from rollout 0) into its run: a :class:`gearmj.sim.plan.MonteCarloRun` for a linear plan, a
:class:`LoadedRun` for a loaded plan (of any model).  A linear plan simulated its error divided by a power of two, which
the join multiplies back exactly.  The loaded run adds what a loaded plan measures: the
contact loss, the rigid acceleration, the PSD peaks and, with a control variate, each
rollout's control and its exact mean (:mod:`gearmj.sim.control_variate`).

Where the groups ran does not enter: :mod:`gearmj.sim.runner` calls :func:`assemble` with
whatever an executor returned.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from gearmj.analytic.description.params import GearParams

from gearmj.io.output import jsonable
from gearmj.sim.control_variate import ControlledFigure, control_json, regression_estimate
from gearmj.sim.periodicbias import LoadedBias
from gearmj.sim.plan import EnsemblePlan, ForceModel, GroupResult, LoadedSetup, MonteCarloRun
from gearmj.sim.results import summarise
from gearmj.sim.stats import RolloutStats

__all__ = ["assemble", "LoadedRun", "loaded_run", "psd_peaks"]


def assemble(plan: EnsemblePlan, parts: Sequence[GroupResult], elapsed_s: float,
             interrupted: bool) -> MonteCarloRun:
    """Join the groups of one plan (consecutive, from rollout 0) into its run."""
    # a linear plan simulated its error divided by ``amplitude`` (a power of two): multiply
    # the response back, exactly
    stats = RolloutStats.concatenate([p.stats for p in parts]).scaled(plan.amplitude)
    trace = parts[0].trace * plan.amplitude
    cfg = plan.config
    t_trace = (plan.first_kept + 1 + np.arange(trace.shape[0])) * cfg.timestep_s
    completed = sum(p.count for p in parts)
    if plan.loaded is not None:
        return loaded_run(plan, parts, stats, elapsed_s, completed, interrupted, t_trace, trace)
    forces, force_stats = (), None
    if plan.outputs is not None:
        forces = plan.outputs.names
        force_stats = RolloutStats.concatenate([p.output_stats for p in parts]).scaled(
            plan.amplitude)
    return MonteCarloRun(cfg, stats, plan.dofs, plan.n_steps, elapsed_s, completed,
                         interrupted, t_trace, trace, integrator_bias=plan.integrator_bias,
                         forces=forces, force_stats=force_stats)


def psd_peaks(freq_hz: NDArray, psd: NDArray, count: int = 3) -> tuple[float, ...]:
    """Frequencies of the ``count`` largest local maxima of ``psd`` (DC and last bin skipped)."""
    p = np.asarray(psd, float)
    i = np.arange(1, p.size - 1)
    idx = i[(p[i] > p[i - 1]) & (p[i] >= p[i + 1]) & (p[i] > 0)]
    return tuple(float(f) for f in freq_hz[idx[np.argsort(p[idx])[::-1][:count]]])


@dataclasses.dataclass(frozen=True, eq=False)
class LoadedRun(MonteCarloRun):
    """Outcome of a loaded plan (:func:`gearmj.sim.loadedmeshes.plan_loaded_meshes`; SI units,
    the model's DOF order).

    The :class:`gearmj.sim.plan.MonteCarloRun` figures plus: ``setup`` (the operating point:
    static load and deflection, each mesh's stiffness, frequency and gap), ``mesh_names``,
    ``params`` (the packaged pair's resolved parameters, ``k_t`` the stiffness mean and
    ``c_t`` the mesh damping; ``None`` for a train), ``contact_loss_per_rollout`` (R, nmesh:
    share of kept samples with ``J_m . x + e_m <= 0``), ``spectrum_peaks_hz`` (three largest
    peaks of each DOF's ensemble Welch PSD), ``mean_acceleration_rad_s2`` (the rigid rate of
    change of the input DOF measured over the kept window, ensemble mean, from the rigid-body
    momentum ``phi^T M v``, which the vibration does not enter), ``method`` (``rollout`` or
    ``mj_step+mjcb_passive``) and, with a control variate, ``control_variance`` and
    ``control_expected`` (R, ndof): each rollout's control and its exact mean
    (:mod:`gearmj.sim.control_variate`).
    """

    setup: LoadedSetup
    mesh_names: tuple[str, ...]
    params: GearParams | None
    contact_loss_per_rollout: NDArray[np.float64]
    spectrum_peaks_hz: dict[str, tuple[float, ...]]
    mean_acceleration_rad_s2: float
    method: str
    control_variance: NDArray[np.float64] | None = None
    control_expected: NDArray[np.float64] | None = None

    @property
    def contact_loss_fraction(self) -> float:
        """Share of kept samples out of contact, over every rollout and mesh [-]."""
        return float(self.contact_loss_per_rollout.mean())

    @property
    def static_deflection(self) -> NDArray[np.float64]:
        """The start state ``x``, the static equilibrium of the mean stiffnesses [m, rad]."""
        return self.setup.static_deflection

    @property
    def static_mesh_deflection_m(self) -> float:
        """``J . x`` of the first mesh at the start state [m]."""
        return self.setup.static_mesh_deflection_m

    @property
    def expected_acceleration_rad_s2(self) -> float:
        """Rigid acceleration of the input DOF from the net torque [rad/s^2]."""
        return self.setup.expected_acceleration_rad_s2

    def as_monte_carlo_run(self) -> MonteCarloRun:
        """The run as a plain :class:`MonteCarloRun` (it is one)."""
        return self

    def controlled(self) -> dict[str, ControlledFigure] | None:
        """Per DOF, the control-variate estimate of the SD about the rollout mean.

        ``None`` without controls or with fewer than 3 rollouts (the plain figure stands).
        """
        if self.control_variance is None or self.completed < 3:
            return None
        z = self.control_variance - self.control_expected
        return {d: regression_estimate(self.stats.variance[:, i], z[:, i])
                for i, d in enumerate(self.dofs)}

    def _contact_and_point(self) -> tuple[dict, dict, dict]:
        """The contact loss, the operating point and the static keys of the JSON.

        Each mesh's share out of contact, by name; an operating point given as a
        :class:`gearmj.sim.config.LoadedConfig` (``setup.config``, the packaged pair's one
        mesh) is reported as given: its one mesh's share and its share per rollout, its
        stiffness, speed, torques, gap and mesh damping, and the mesh's static deflection.
        """
        lost, lc = self.contact_loss_per_rollout, self.setup.config
        if lc is None:
            return {"contact_loss_fraction": dict(zip(self.mesh_names, lost.mean(axis=0)))}, \
                {}, {}
        return ({"contact_loss_fraction": self.contact_loss_fraction,
                 "contact_loss_per_rollout": lost[:, 0]},
                {"mesh_stiffness": lc.stiffness.describe(), "speed_rpm": lc.speed_rpm,
                 "mesh_frequency_hz": self.setup.mesh_frequency_hz,
                 "input_torque_nm": lc.input_torque_nm,
                 "load_torque_nm": self.setup.load_torque_nm,
                 "backlash_m": lc.backlash_m, "mesh_damping_n_s_per_m": self.params.c_t},
                {"static_mesh_deflection_m": self.static_mesh_deflection_m})

    def to_json(self) -> dict:
        """The ``gearmj mc --json`` keys plus the loaded figures: the contact loss, the PSD
        peaks, the operating point, the static deflection, the accelerations, the method,
        the bias parts and the control variate, in this order."""
        contact, point, static = self._contact_and_point()
        base = summarise(self).to_json()
        bias = self.integrator_bias
        base.update(jsonable({
            **contact,
            "spectrum_peaks_hz": {d: list(v) for d, v in self.spectrum_peaks_hz.items()},
            **point,
            "static_deflection": dict(zip(self.dofs, self.setup.static_deflection)),
            **static,
            "expected_acceleration_rad_s2": self.expected_acceleration_rad_s2,
            "mean_acceleration_rad_s2": self.mean_acceleration_rad_s2, "method": self.method,
            "integrator_bias_parts": bias.to_json() if isinstance(bias, LoadedBias) else None,
        }))
        base.update(control_json(self.controlled(), self.dofs, self.completed,
                                 self.control_expected, base))
        return base


def loaded_run(plan: EnsemblePlan, parts: Sequence[GroupResult], stats: RolloutStats,
               elapsed_s: float, completed: int, interrupted: bool, trace_t_s: NDArray,
               trace: NDArray) -> LoadedRun:
    """The :class:`LoadedRun` of a loaded plan from its joined groups: the PSD peaks of every
    DOF, the mean measured acceleration, the method, the controls and the contact loss."""
    psd = stats.psd_m2_per_rad_s.mean(axis=0)
    peaks = {d: psd_peaks(stats.psd_freq_hz, psd[:, i]) for i, d in enumerate(plan.dofs)}
    accel = np.concatenate([p.acceleration_rad_s2 for p in parts])
    cv_x = cv_m = None
    if all(p.control_variance is not None for p in parts):
        cv_x = np.concatenate([p.control_variance for p in parts])
        cv_m = np.concatenate([p.control_expected for p in parts])
    method = "mj_step+mjcb_passive" if plan.force is ForceModel.BACKLASH else "rollout"
    lost = np.concatenate([p.contact_loss.reshape(p.count, -1) for p in parts])
    forces, force_stats = (), None
    if plan.outputs is not None:
        forces = plan.outputs.names
        force_stats = RolloutStats.concatenate([p.output_stats for p in parts])
    return LoadedRun(
        plan.config, stats, plan.dofs, plan.n_steps, elapsed_s, completed, interrupted,
        trace_t_s, trace, plan.loaded, plan.loaded.mesh_names, plan.params, lost, peaks,
        float(accel.mean()), method, cv_x, cv_m, integrator_bias=plan.integrator_bias,
        forces=forces,
        force_stats=force_stats)
